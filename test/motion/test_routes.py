"""Shortcutting one arm's route (gmam_planner.motion.routes), here an RRT-Connect path in a
synthetic joint space."""
from __future__ import annotations

import numpy as np

from cspace_fixtures import wall_with_gap
from gmam_planner.motion.routes import shortcut
from gmam_planner.motion.rrt_connect import RRTConnect


def test_shortcut_keeps_the_path_valid_and_no_longer():
    edge_valid, _, _ = wall_with_gap()
    rrt = RRTConnect("arm", [0, 0], [1, 1], seed=1, range_=0.05)  # short steps: a jagged route
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.1])
    path = rrt.path(start, goal, edge_valid)
    short = shortcut(path, edge_valid)

    def length(p):
        return float(np.sum(np.linalg.norm(np.diff(np.array(p), axis=0), axis=1)))

    assert np.array_equal(short[0], start) and np.array_equal(short[-1], goal)
    assert all(edge_valid(a, b) for a, b in zip(short[:-1], short[1:]))
    assert len(short) < len(path) and length(short) <= length(path) + 1e-12
