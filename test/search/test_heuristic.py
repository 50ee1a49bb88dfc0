"""The automaton heuristic of the online search (gmam_planner.search.heuristic).

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.
"""
from __future__ import annotations

import pytest

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_a_handoff_to_a_grasp_the_goal_rejects_looks_one_carry_further(found):
    """c_{U,V} is per automaton state; G_MAM's heuristic adds one carry (c_{G,G}) to a handoff
    node whose receiving arm holds a grasp the goal does not admit, and nothing at a stable
    pose (a regrasp is possible there) or for a node whose grasp the goal admits."""
    from gmam_planner.search.heuristic import AutomatonHeuristic
    from gmam_planner.search.keys import GOAL_POSE, START_POSE

    ex, _, steps, _ = found
    h = AutomatonHeuristic(ex, ex.grasps.reachable_sets(GOAL_POSE), ex.grasps.reachable_sets(START_POSE))
    assert h.regrasp_penalty > 0
    at = next(n for n, _ in steps if n.pose_key.in_air)
    right_ok = sorted(ex.grasps.goal_grasps("right"))
    right_no = sorted(set(ex.ctx.grasp_pose) - set(right_ok) - {at.holding["left"]})

    def variant(pose_key, grasp):
        return ex.node(at.state, pose_key, at.configs, {**at.holding, "right": grasp})

    good, bad = variant(at.pose_key, right_ok[0]), variant(at.pose_key, right_no[0])
    assert h(bad) == pytest.approx(h(good) + h.regrasp_penalty) and h(good) == h.dist[at.state]
    on_surface = next(n for n, _ in steps if not n.pose_key.in_air and n.holding).pose_key
    assert not ex.poses.is_goal_pose(on_surface)
    resting_bad = ex.node("right", on_surface, at.configs, {"right": right_no[0]})
    assert h(resting_bad) == h.dist["right"]
    ex.grasps.prefer_goal_grasps = False  # as for Random-MMP
    try:
        assert h(bad) == h(good)
    finally:
        ex.grasps.prefer_goal_grasps = True
