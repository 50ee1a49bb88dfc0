"""The contact pass's collision filter modes (gmam_planner.world.collision), on the real cell
files (config/shelves.yaml, config/table.yaml; conftest's `shelves` and `table`)."""
from __future__ import annotations

import numpy as np


def test_filter_mode_switches_do_not_change_results(table):
    """arm_valid runs (own filter mode) interleaved with state_valid (full mode) give the same
    answers as each kind of check alone: no stale or missing broadphase pairs."""
    rng = np.random.default_rng(7)
    qs = [{a: table.sample_config(a, rng) for a in table.arms} for _ in range(40)]
    mixed_arm, mixed_state = [], []
    for q in qs:
        for a in table.arms:
            for _ in range(20):  # long enough runs to enter the arm's own mode
                mixed_arm.append(table.arm_valid(a, q[a]))
        mixed_state.append(table.state_valid(q))
    table.set_configs({a: table.home(a) for a in table.arms})
    alone_state = [table.state_valid(q) for q in qs]
    table.set_configs({a: table.home(a) for a in table.arms})
    alone_arm = []
    for q in qs:
        for a in table.arms:
            table.set_configs({b: table.home(b) for b in table.arms})
            alone_arm += [table.arm_valid(a, q[a])] * 20
    assert mixed_state == alone_state
    assert mixed_arm == alone_arm
    table.set_configs({a: table.home(a) for a in table.arms})
