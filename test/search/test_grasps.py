"""The GraspSolver (gmam_planner.search.grasps): IK at the query poses with straight lift and
retreat lines, and grasps the goal admits preferred at handoffs.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.
"""
from __future__ import annotations

import numpy as np
import pytest

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_query_ik_replaces_a_branch_without_lift_and_retreat_lines(setup, monkeypatch):
    """At the query's resting poses an IK solution whose straight lift / retreat lines do not
    exist is useless; the expander tries other IK branches and keeps one that has them."""
    from gmam_planner.search.grasps import GraspSolver
    from gmam_planner.search.keys import GOAL_POSE
    from gmam_planner.search.query import Deadline, Query

    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]

    def expander():
        return planner.expander(Query(start, goal), "gmam", 3, Deadline(60.0))

    plain = expander().grasps
    with_lines = [(a, g) for a in cell.arms for g, q in plain.grasp_confs(a, GOAL_POSE) if plain.has_lines(a,
            q, g)]
    real = GraspSolver.has_lines
    rejected: list[np.ndarray] = []

    def first_branch_lacks_lines(self, a, q, g):
        if not rejected:
            rejected.append(np.array(q))
            return False
        return real(self, a, q, g)

    monkeypatch.setattr(GraspSolver, "has_lines", first_branch_lacks_lines)
    replaced = 0
    for arm, grasp in with_lines:  # some grasps have no second branch within the retries
        rejected.clear()
        q = expander().grasps.ik(arm, GOAL_POSE, grasp, plain.near_seed(arm, GOAL_POSE, grasp))
        assert rejected and q is not None
        if not np.allclose(q, rejected[0]):
            assert real(plain, arm, q, grasp)
            replaced += 1
        # else no other branch had the lines: the first solution is kept, not dropped
    assert replaced >= 1


def test_gmam_receives_a_handoff_with_a_grasp_the_goal_admits(found):
    """At a handoff, G_MAM's receiving arm takes the object with a grasp it can also hold it
    with at the goal, when one is feasible there (no regrasp on the way)."""
    ex, *_ = found
    hits = 0
    from gmam_planner.search.keys import HandoffKey
    from gmam_planner.search.poses import Poses
    for h in ex.poses.handoffs.values():
        carrier = h.first[0].arm
        receiver = next(ag.arm for ag in (*h.first, *h.second) if ag.arm != carrier)
        good = ex.grasps.goal_grasps(receiver)
        for gc in sorted(ex.ctx.grasp_pose):
            pk = HandoffKey(h.index, carrier, gc)
            family = ex.grasps.family_ik(receiver, pk, {carrier: (gc, Poses.handoff_config(h, carrier))},
                                         exclude={gc})
            if not family or not any(g in good for g, _ in family):
                continue
            for _ in range(3):
                (g, _q), = ex.grasps.sample_grasp_option((receiver,), pk).values()
                assert g in good
            hits += 1
            break
    assert hits >= 1


def test_only_the_grasps_a_candidate_changes_decide_its_goal_order(found):
    """In a handoff regrasp the arm that keeps holding may never reach the goal (shelves: the
    left arm); the candidate counts as goal-admitted when the regrasping arm's new grasp is."""
    ex, *_ = found
    grasps = ex.grasps
    right_ok = sorted(grasps.goal_grasps("right"))
    right_no = sorted(set(ex.ctx.grasp_pose) - set(right_ok))
    assert right_ok and right_no and not grasps.goal_grasps("left")
    before = {"left": 0, "right": right_no[0]}
    assert grasps.admits_new_grasps(before, {"left": 0, "right": right_ok[0]})
    assert not grasps.admits_new_grasps(before, {"left": 0, "right": right_no[-1]})
    assert not grasps.admits_new_grasps(before, dict(before))  # nothing changes: nothing admitted
    assert grasps.admits_new_grasps({}, {"right": right_ok[0]})  # an approach
