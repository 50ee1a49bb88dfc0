"""Random-MMP as published (gmam_planner.baselines.online_transitions): the expander that
samples the transition configurations during the search.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.planner import PlanningRequest
from gmam_planner.search.keys import SampledKey
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, check_plan

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_online_random_mmp_solves_a_shelves_query(setup):
    """Random-MMP as published (transition configurations sampled online): a plan that passes
    the independent check, through handoffs it sampled itself, the same for the same seed."""
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[1]
    result = planner.plan(PlanningRequest(start, goal, 0.0, "random_mmp_online", TIMEOUT, 5))
    assert result.status == Status.SUCCESS, result.message
    assert result.plan.statistics.method == "random_mmp_online"
    assert not check_plan(cell, wc, planner.home, result.plan, start, goal, cell.planner.goal_tolerance)
    assert any(t.kind == "handoff" for t in result.plan.transitions)
    again = planner.plan(PlanningRequest(start, goal, 0.0, "random_mmp_online", TIMEOUT, 5))
    assert np.array_equal(again.plan.trajectory.positions, result.plan.trajectory.positions)


def _online_expander(setup, seed: int):
    from gmam_planner.search.query import Deadline, Query
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[1]
    return planner.expander(Query(start, goal), "random_mmp_online", seed, Deadline(30.0))


def _holding_child(ex):
    root = ex.start_node()
    (child, _), = ex.sample(root, ex.ordered_candidates(root, "approach", None), 1)
    return child


def test_online_expander_samples_its_own_transition_configurations(setup):
    """No precomputed stable pose or handoff is offered: a transfer goes to the goal or to a
    pose drawn for that expansion, resting on a support surface and reachable with the grasp
    the carrier holds; a handoff goes to a pose drawn in the air that the carrier's handoff
    configuration gives with that grasp.  The same generator seed draws the same poses."""
    cell, wc, artifacts, planner, queries = setup
    ex = _online_expander(setup, 11)
    n = _holding_child(ex)
    (arm, grasp), = n.holding.items()
    kinds = {}
    for edge_type, edge in ex.edges_for(n):
        if edge_type not in ("transfer", "handoff_transfer"):
            continue
        assert ex.samples_online(n, edge_type, edge)
        for c in ex.ordered_candidates(n, edge_type, edge):  # the goal, when offered, comes first
            n.tried.add(c.descriptor)
        for _ in range(10):
            got = ex.online_candidates(n, edge_type, edge, ex.ordered_candidates(n, edge_type, edge))
            if got:
                break
        assert got, edge_type
        pk = got[0].pose_key
        kinds[edge_type] = pk
        pose = ex.poses.pose_of(pk)
        if edge_type == "transfer":
            assert isinstance(pk, SampledKey)
            assert planner.resting_surface(pose)[0] in cell.support_surfaces
            assert ex.grasps.held_conf(arm, pk, grasp, n.configs[arm]) is not None
            assert min(pose.distance(sp.pose) for sp in artifacts.stable_poses) > 1e-6
        else:
            h = ex.poses.handoffs[pk.index]
            assert (pk.carrier, pk.grasp) == (arm, grasp) and h.first[0].arm == arm
            grasp_in_object = artifacts.grasps[grasp].gripper_in_object
            carried = wc.kinematics.fk(arm, h.first[0].q) * grasp_in_object.inverse()
            assert carried.distance(pose) < 1e-9
            assert min(pose.distance(p.pose) for p in artifacts.handoffs) > 1e-6
    assert set(kinds) == {"transfer", "handoff_transfer"}
    again = _online_expander(setup, 11)
    m = _holding_child(again)
    for edge_type, edge in again.edges_for(m):
        if edge_type == "transfer":
            for c in again.ordered_candidates(m, edge_type, edge):
                m.tried.add(c.descriptor)
            for _ in range(10):
                got = again.online_candidates(m, edge_type, edge, again.ordered_candidates(m, edge_type,
                                                                                           edge))
                if got:
                    break
            assert again.poses.pose_of(got[0].pose_key).distance(ex.poses.pose_of(kinds["transfer"])) == 0.0


def test_online_expander_draws_one_new_grasp_per_regrasp(setup):
    """A regrasp candidate of the online expander carries no grasp until it is resolved; then
    it is a grasp other than the one held, valid at the current pose; each expansion gives a
    new candidate (never "tried")."""
    ex = _online_expander(setup, 12)
    n = _holding_child(ex)
    (arm, grasp), = n.holding.items()
    (edge,) = [e for t, e in ex.edges_for(n) if t == "regrasp"]
    first = ex.online_candidates(n, "regrasp", edge, [])
    second = ex.online_candidates(n, "regrasp", edge, [])
    assert len(first) == len(second) == 1 and first[0].descriptor != second[0].descriptor
    child = None
    for _ in range(5):
        (c,) = ex.online_candidates(n, "regrasp", edge, [])
        child = ex.resolve(n, c)
        if child is not None:
            break
    assert child is not None and child.state == n.state and child.pose_key == n.pose_key
    assert child.holding[arm] != grasp
    assert any(g == child.holding[arm] for g, _ in ex.grasps.grasp_confs(arm, n.pose_key))
