"""RRT-Connect (gmam_planner.motion.rrt_connect), Random-MMP's single-mode planner, in synthetic
joint spaces."""
from __future__ import annotations

import numpy as np
import pytest

from cspace_fixtures import wall_with_gap
from gmam_planner.motion.rrt_connect import RRTConnect


def test_finds_a_collision_free_path_through_the_gap():
    edge_valid, _, _ = wall_with_gap()
    rrt = RRTConnect("arm", [0, 0], [1, 1], seed=4)
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.1])
    path = rrt.path(start, goal, edge_valid)
    assert path is not None
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal)
    assert len(path) > 2 and all(edge_valid(a, b) for a, b in zip(path[:-1], path[1:]))


def test_the_same_seed_and_query_give_the_same_path_and_another_seed_another():
    edge_valid, _, _ = wall_with_gap()
    start, goal = np.array([0.1, 0.1]), np.array([0.9, 0.1])
    a = RRTConnect("arm", [0, 0], [1, 1], seed=4).path(start, goal, edge_valid)
    rrt = RRTConnect("arm", [0, 0], [1, 1], seed=4)
    rrt.path(np.array([0.2, 0.3]), np.array([0.7, 0.2]), edge_valid)  # an earlier query changes nothing
    b = rrt.path(start, goal, edge_valid)
    c = RRTConnect("arm", [0, 0], [1, 1], seed=5).path(start, goal, edge_valid)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert len(a) != len(c) or any(not np.array_equal(x, y) for x, y in zip(a, c))


def test_a_free_straight_line_is_the_path():
    rrt = RRTConnect("arm", [0, 0], [1, 1])
    path = rrt.path(np.array([0.1, 0.1]), np.array([0.3, 0.9]), lambda a, b: True)
    assert len(path) == 2


def test_an_unreachable_goal_fails_after_the_sample_budget():
    edge_valid, _, calls = wall_with_gap()

    def closed(a, b):
        return edge_valid(a, b) and not (a[0] > 0.55 or b[0] > 0.55)

    rrt = RRTConnect("arm", [0, 0], [1, 1], samples=200)
    assert rrt.path(np.array([0.1, 0.1]), np.array([0.9, 0.1]), closed) is None
    assert rrt.failures == 1 and len(calls) >= 200


@pytest.mark.parametrize("lo,hi,samples", [([0, 0], [1], 10), ([0, 1], [1, 1], 10), ([0], [1], 0)])
def test_bad_bounds_or_budget_are_refused(lo, hi, samples):
    with pytest.raises(ValueError):
        RRTConnect("arm", lo, hi, samples=samples)
