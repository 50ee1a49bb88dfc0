"""The Planner facade (gmam_planner.planner.planner) on the shelves cell: the cell's planner
settings (execution timing, gripper time), a request's start_state and start_holding, the
statuses and messages it answers with, the fallback planner, and the README's plan example.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from conftest import ROOT, shelves_planning
from gmam_planner.bench.queries import random_queries
from gmam_planner.cell.geometry import Pose
from gmam_planner.planner import Planner, PlanningRequest
from gmam_planner.status import Status
from gmam_planner.world.workcell import Workcell
from planning_fixtures import TIMEOUT, check_plan, held_at

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_acceleration_limited_timing_times_the_same_plan_for_a_real_arm(setup, gmam_result, monkeypatch):
    """planner.max_acceleration and planner.velocity_scaling change the trajectory's timing
    only: the same points, within the scaled velocity limits and the acceleration limits,
    with velocities and accelerations; the stages follow its times; the search and the
    paper's path quality are unchanged."""
    import dataclasses

    from gmam_planner.trajectory.accel_timing import interval_velocities, point_accelerations
    cell, wc, artifacts, planner, queries = setup
    paper, _ = gmam_result
    start, goal = queries[0]
    amax = (3.0, 3.0, 4.0, 4.0, 6.0, 6.0, 6.0)
    monkeypatch.setattr(wc, "cell", dataclasses.replace(
        cell, planner=dataclasses.replace(cell.planner, max_acceleration=amax, velocity_scaling=0.5)))
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    assert result.status == Status.SUCCESS, result.message
    plan, tr = result.plan, result.plan.trajectory
    assert np.array_equal(tr.positions, paper.plan.trajectory.positions)
    assert [t.cost for t in plan.transitions] == [t.cost for t in paper.plan.transitions]
    assert plan.statistics.path_duration == paper.plan.statistics.path_duration
    assert tr.duration > 2 * paper.plan.trajectory.duration  # half the speed, and ramps
    vmax = np.concatenate([wc.velocity_limits(a) for a in cell.arms]) * 0.5
    a_lim = np.tile(amax, len(cell.arms))
    assert np.all(np.abs(interval_velocities(tr.positions, tr.times)) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(point_accelerations(tr.positions, tr.times)) <= a_lim * (1 + 1e-9))
    assert tr.velocities.shape == tr.accelerations.shape == tr.positions.shape
    assert not tr.velocities[0].any() and not tr.velocities[-1].any()
    assert plan.transitions[0].start_time == 0.0 and plan.transitions[-1].end_time == tr.duration
    for a, b in zip(plan.transitions[:-1], plan.transitions[1:]):
        assert a.end_time == b.start_time and a.end_time in tr.times


def test_gripper_time_adds_a_standstill_at_every_grasp_and_release(setup, gmam_result, monkeypatch):
    """planner.gripper_time: the same plan and points, the arms still that long wherever the
    arms holding the object change; the stages follow; the paper's path quality unchanged."""
    import dataclasses
    cell, wc, artifacts, planner, queries = setup
    paper, _ = gmam_result
    start, goal = queries[0]
    monkeypatch.setattr(wc, "cell", dataclasses.replace(
        cell, planner=dataclasses.replace(cell.planner, gripper_time=0.5)))
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    assert result.status == Status.SUCCESS, result.message
    plan, tr, before = result.plan, result.plan.trajectory, paper.plan.trajectory
    def arms(label):
        return set(filter(None, label.split("+")))
    # one wait per gripper: a handoff closes one and opens the other
    changes = sum(bool(arms(b) - arms(a)) + bool(arms(a) - arms(b))
                  for a, b in zip(before.holding[:-1], before.holding[1:]))
    assert changes >= 2  # at least the pick and the place
    assert tr.duration == pytest.approx(before.duration + 0.5 * changes)
    assert len(tr.times) == len(before.times) + changes
    assert plan.statistics.path_duration == paper.plan.statistics.path_duration
    assert [t.cost for t in plan.transitions] == [t.cost for t in paper.plan.transitions]
    assert plan.transitions[-1].end_time == pytest.approx(tr.duration)
    for a, b in zip(plan.transitions[:-1], plan.transitions[1:]):
        assert a.end_time == b.start_time and a.end_time in tr.times


def test_an_arm_holding_the_object_in_the_air_carries_it_on(setup, gmam_result):
    """start_holding: the plan starts with that arm holding the object where the request's
    start_state has it (mid-carry of an earlier plan), the other arms go home first, and it
    ends with the object released at the goal; the same request gives the same plan."""
    cell, wc, artifacts, planner, queries = setup
    earlier, _ = gmam_result
    _, goal = queries[0]
    pose, names, positions, holder = held_at(planner, earlier.plan, 0.3)
    request = PlanningRequest(pose, goal, 0.0, "gmam", TIMEOUT, 5, names, positions, holder)
    result = planner.plan(request)
    assert result.status == Status.SUCCESS, result.message
    plan, tr = result.plan, result.plan.trajectory
    np.testing.assert_allclose(tr.positions[0], positions, atol=1e-12)
    assert tr.holding[0] == holder and plan.transitions[0].from_state == holder
    assert plan.transitions[-1].to_state == "goal"
    start = {a: np.asarray(positions[i * 7:(i + 1) * 7]) for i, a in enumerate(cell.arms)}
    assert not check_plan(cell, wc, start, plan, tr.object_pose(0), goal, cell.planner.goal_tolerance,
                          start_holding=holder)
    assert tr.object_pose(0).distance(pose) < 1e-6  # the object as that grasp holds it
    again = planner.plan(request)
    np.testing.assert_array_equal(again.plan.trajectory.positions, tr.positions)


def test_an_arm_that_has_grasped_the_resting_object_goes_on_from_there(setup, gmam_result):
    """start_holding with the object still on its surface: the plan goes on from there with no
    approach (the arm may also let go there, the object resting)."""
    cell, wc, artifacts, planner, queries = setup
    earlier, _ = gmam_result
    start, goal = queries[0]
    tr = earlier.plan.trajectory
    i = next(i for i in range(len(tr.times)) if tr.holding[i])  # the grasp at the start pose
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, list(tr.joint_names),
                                          list(tr.positions[i]), tr.holding[i]))
    assert result.status == Status.SUCCESS, result.message
    plan = result.plan
    assert plan.transitions[0].kind != "move" and plan.transitions[0].from_state == tr.holding[i]
    configs = {a: tr.positions[i][j * 7:(j + 1) * 7] for j, a in enumerate(cell.arms)}
    assert not check_plan(cell, wc, configs, plan, plan.trajectory.object_pose(0), goal,
                          cell.planner.goal_tolerance, start_holding=tr.holding[i])
    assert all(t.from_state != "start" for t in plan.transitions)  # no approach: the arm has it


def _away(planner, wc, offset):
    """Joint names and positions with the left arm at home + ``offset`` and the right at home - offset."""
    q = {"left": planner.home["left"] + np.asarray(offset),
         "right": planner.home["right"] - np.asarray(offset)}
    return wc.joint_names("left") + wc.joint_names("right"), list(q["left"]) + list(q["right"]), q


def test_arms_away_from_home_are_brought_home_first(setup, gmam_result):
    """A request's start_state: the plan starts there, a first "move" stage takes the arms
    home one at a time, and then comes the plan from home, unchanged."""
    cell, wc, artifacts, planner, queries = setup
    at_home, _ = gmam_result
    start, goal = queries[0]
    names, positions, q = _away(planner, wc, [-0.4, 0.2, 0.3, 0.5, 0.2, 0.1, 0.0])
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, names, positions))
    assert result.status == Status.SUCCESS, result.message
    plan, home_plan = result.plan, at_home.plan
    first = plan.transitions[0]
    assert (first.kind, first.from_state, first.to_state) == ("move", "start", "start")
    assert set(first.arms) == {"left", "right"} and "start_state" in first.comment
    assert [(t.kind, t.from_state, t.to_state) for t in plan.transitions[1:]] == \
        [(t.kind, t.from_state, t.to_state) for t in home_plan.transitions]
    assert not check_plan(cell, wc, q, plan, start, goal, cell.planner.goal_tolerance)
    n = len(home_plan.trajectory.times)
    np.testing.assert_allclose(plan.trajectory.positions[-n:], home_plan.trajectory.positions, rtol=0,
                               atol=1e-12)
    assert plan.statistics.transitions == len(home_plan.transitions) + 1
    assert plan.statistics.path_duration == pytest.approx(home_plan.statistics.path_duration + first.cost)
    # the same request again: the same plan
    again = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, names, positions))
    np.testing.assert_array_equal(again.plan.trajectory.positions, plan.trajectory.positions)


def test_arms_away_from_home_with_the_object_at_its_goal_just_go_home(setup):
    """Every plan ends with the arms home: here the plan is that one stage and nothing else."""
    cell, wc, artifacts, planner, queries = setup
    start, _ = queries[0]
    names, positions, q = _away(planner, wc, [-0.4, 0.2, 0.3, 0.5, 0.2, 0.1, 0.0])
    result = planner.plan(PlanningRequest(start, start, 0.0, "gmam", TIMEOUT, 5, names, positions))
    assert result.status == Status.SUCCESS and result.message == "the object already rests at the goal"
    stages = [(t.kind, t.from_state, t.to_state) for t in result.plan.transitions]
    assert stages == [("move", "start", "start")]
    assert not check_plan(cell, wc, q, result.plan, start, start, cell.planner.goal_tolerance)


def test_a_start_state_at_home_changes_nothing(setup, gmam_result):
    cell, wc, artifacts, planner, queries = setup
    at_home, _ = gmam_result
    start, goal = queries[0]
    names, positions, _ = _away(planner, wc, np.zeros(7))
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, names, positions))
    np.testing.assert_array_equal(result.plan.trajectory.positions, at_home.plan.trajectory.positions)
    assert len(result.plan.transitions) == len(at_home.plan.transitions)


def test_arms_that_cannot_get_home_make_the_query_unreachable(setup, monkeypatch):
    from gmam_planner.search.find_path import FindPath
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    names, positions, _ = _away(planner, wc, [0.3, 0, 0, 0.2, 0, 0, 0])
    monkeypatch.setattr(FindPath, "arm_motion", lambda self, *a: (None, "roadmap"))
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, names, positions))
    assert result.status == Status.UNREACHABLE
    assert result.message.startswith("start_state: ") and "left, right" in result.message


def test_the_readme_plan_example_is_solved(setup):
    """The `gmam plan` line of the README (the shelves cell) plans, so the example cannot rot."""
    import re

    from gmam_planner.ros.client import pose_from_values
    cell, wc, artifacts, planner, queries = setup
    readme = (ROOT / "README.md").read_text()
    (line,) = [ln for ln in readme.splitlines() if ln.startswith("gmam plan --params config/shelves.yaml")]
    start, goal = (pose_from_values([float(v) for v in re.search(rf"--{f} (\S+)", line).group(1).split(",")])
                   for f in ("start", "goal"))
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 0))
    assert result.status == Status.SUCCESS, result.message
    assert not check_plan(cell, wc, planner.home, result.plan, start, goal, cell.planner.goal_tolerance)


def test_timeout_returns_promptly(setup):
    cell, wc, artifacts, planner, _ = setup
    # a query with no plan over the precomputed poses and grasps: every method is still
    # searching after 5 s (G_MAM exhausts it after about 20 s), so a 0.3 s budget ends in a
    # timeout however fast the machine and however warm the planner's caches
    start, goal = random_queries(cell, wc, 4, seed=777)[3]
    for method in ("gmam", "random_mmp", "random_mmp_roadmap", "random_mmp_online"):
        # the work done, not the wall time: on a loaded machine the process waits for a core,
        # and that wait is no overrun of the deadline; work that ignored the deadline is
        cpu0 = time.process_time()
        result = planner.plan(PlanningRequest(start, goal, 0.0, method, 0.3, 1))
        work = time.process_time() - cpu0
        assert result.status == Status.TIMEOUT, result.message
        assert work < 1.5
        # what it tried by then: "... transitions tried, ... failed", or that it could try none;
        # on a slow or busy machine the 0.3 s can all go to the query poses' grasps (IK)
        # before any search step, and the message says that instead
        _, _, tried = result.message.partition("; ")
        assert "tried" in tried or result.message == "timed out before the search started", result.message
        assert result.statistics is not None and result.statistics.search_time > 0.0


def test_unreachable_and_trivial(setup):
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    # a valid resting pose on the far edge of the floor: no arm reaches it
    floor_like = [s for s in cell.support_surfaces if s == "floor"]
    if floor_like:
        far = Pose.of((1.9, 1.9, cell.obstacle("floor").top + cell.obj.size[2] / 2 + 0.002))
        result = planner.plan(PlanningRequest(start, far))
        assert result.status in (Status.UNREACHABLE, Status.INVALID_REQUEST)
    same = planner.plan(PlanningRequest(start, start))
    assert same.status == Status.SUCCESS and same.plan.transitions == []


@pytest.mark.parametrize("method", ["gmam", "random_mmp"])
def test_the_search_time_includes_the_ik_at_the_query_poses(setup, monkeypatch, method):
    """The grasps at the query's own start and goal poses are found by IK online, before the
    search proper; that is online query resolution too, and counts in search_time."""
    from gmam_planner.search.grasps import GraspSolver

    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    real = GraspSolver.reachable_sets

    def slow(self, pose_key):
        time.sleep(0.5)
        return real(self, pose_key)

    monkeypatch.setattr(GraspSolver, "reachable_sets", slow)
    t0 = time.monotonic()
    result = planner.plan(PlanningRequest(start, goal, 0.0, method, TIMEOUT, 5))
    wall = time.monotonic() - t0
    assert result.status == Status.SUCCESS, result.message
    assert 1.0 <= result.plan.statistics.search_time <= wall


# Shelves query 49 of `gmam queries --seed 0` (rounded): every IK grasp of the start pose lies
# where no straight edge reaches the left arm's roadmap, so only the fallback planner connects it
FALLBACK_QUERY = ([0.623160678611286, 1.206292463248516, 1.122, 0.0, 0.0, 0.444776568452424,
                   0.8956415600873411],
                  [0.5502714967901322, -1.04253257615247, 0.772, 0.0, 0.0, 0.8873903228559565,
                   0.46101888779268174])


def test_the_fallback_planner_connects_query_poses_the_roadmap_cannot(setup, monkeypatch):
    """G_MAM plans on the PRM* roadmaps; where they find no route for a transition at the
    query's own start or goal pose, RRT-Connect is tried (Planner.fallback).  Without it this
    query has no plan at all."""
    cell, wc, artifacts, planner, queries = setup
    start, goal = (Pose(np.array(p[:3]), np.array(p[3:])) for p in FALLBACK_QUERY)
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 49))
    assert result.status == Status.SUCCESS, result.message
    assert not check_plan(cell, wc, planner.home, result.plan, start, goal, cell.planner.goal_tolerance)
    monkeypatch.setattr(planner, "fallback", None)
    without = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 49))
    assert without.status == Status.UNREACHABLE, without.message


def test_a_plan_does_not_depend_on_what_the_process_planned_before():
    # Bullet kept two fingers' contact points from earlier checks and reported a 6 cm
    # penetration where the fingers were 2.6 cm apart: random_mmp's plan of query 0 changed
    # (14 -> 13 transitions) when G_MAM had planned query 1 in the same process first
    cell, wc, artifacts, automaton = shelves_planning()
    other = Workcell(cell)
    try:
        queries = random_queries(cell, wc, 2, seed=0)
        request = PlanningRequest(*queries[0], 0.0, "random_mmp", TIMEOUT, 5)
        after = Planner(cell, wc, automaton, artifacts)
        assert after.plan(PlanningRequest(*queries[1], 0.0, "gmam", TIMEOUT, 5)).status == Status.SUCCESS
        first, alone = after.plan(request), Planner(cell, other, automaton, artifacts).plan(request)
        assert first.status == alone.status == Status.SUCCESS
        assert [(t.kind, t.from_state, t.to_state) for t in first.plan.transitions] == \
            [(t.kind, t.from_state, t.to_state) for t in alone.plan.transitions]
        np.testing.assert_array_equal(first.plan.trajectory.positions, alone.plan.trajectory.positions)
    finally:
        other.close()
        wc.close()
