"""Straight hand motions (gmam_planner.search.cartesian) and the caches they are kept in.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.
"""
from __future__ import annotations

import pytest

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_the_shared_caches_keep_no_line_of_the_query_poses(found):
    """Cartesian lines from the query's own IK configurations stay with the query, so a
    long-running planner's shared caches do not grow with every query it answers."""
    from gmam_planner.search.cartesian import RETREAT
    from gmam_planner.search.keys import START_POSE
    ex, *_ = found
    own = [(a, q) for a in ex.ctx.arms for _, q in ex.grasps.grasp_confs(a,
            START_POSE)]  # IK at the query's pose
    assert own
    for arm, q in own:
        ex.lines.line(arm, q, RETREAT, None)
    assert not [k for k in ex.ctx.shared["cartesian"] if any(k[2] == q.tobytes() for _, q in own)]
