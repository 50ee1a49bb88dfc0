"""planner.overlap_motions: the same plan, each arm setting off while the one before it still
moves, where the collision check of the arms moving together allows it (shelves cell, real
workcell and roadmaps)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import shelves_planning
from gmam_planner.bench.queries import random_queries
from gmam_planner.planner import Planner, PlanningRequest
from gmam_planner.status import Status
from gmam_planner.trajectory.check import check_trajectory
from gmam_planner.trajectory.overlap import overlap_segments
from gmam_planner.trajectory.timing import MotionSegment, path_duration, workcell_vmax

# every test plans on the shipped shelves cell, or times motions in its workcell
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def setup():
    cell, wc, artifacts, automaton = shelves_planning()
    start, goal = random_queries(cell, wc, 1, seed=3)[0]
    yield cell, wc, artifacts, automaton, start, goal
    wc.close()


def _planner(setup, **planner):
    cell, wc, artifacts, automaton, _, _ = setup
    changed = dataclasses.replace(cell, planner=dataclasses.replace(cell.planner, **planner))
    wc.cell = changed
    return Planner(changed, wc, automaton, artifacts)


@pytest.fixture(scope="module")
def plans(setup):
    cell, wc, _, _, start, goal = setup
    request = PlanningRequest(start, goal, 0.0, "gmam", 40.0, 5)
    sequential = _planner(setup).plan(request)
    overlapped = _planner(setup, overlap_motions=True).plan(request)
    again = _planner(setup, overlap_motions=True).plan(request)
    wc.cell = cell
    return sequential, overlapped, again


def _arm_travel(trajectory, arm_index: int, dof: int = 7) -> float:
    q = trajectory.positions[:, arm_index * dof:(arm_index + 1) * dof]
    return float(np.abs(np.diff(q, axis=0)).sum())


def test_the_same_plan_is_executed_sooner_and_passes_the_plan_check(setup, plans):
    cell, wc, artifacts, _, start, goal = setup
    sequential, overlapped, _ = plans
    assert sequential.status == Status.SUCCESS and overlapped.status == Status.SUCCESS, overlapped.message
    a, b = sequential.plan, overlapped.plan
    assert [(t.kind, t.arms, t.from_state, t.to_state, t.cost) for t in a.transitions] == \
           [(t.kind, t.arms, t.from_state, t.to_state, t.cost) for t in b.transitions]
    assert b.statistics.found_path_duration == a.statistics.found_path_duration
    assert b.trajectory.duration < a.trajectory.duration - 0.2
    assert b.statistics.path_duration == pytest.approx(b.trajectory.duration)  # the paper's timing
    home = {arm: artifacts.home[arm] for arm in cell.arms}
    assert not check_trajectory(wc, b.trajectory, home, start, goal, cell.planner.goal_tolerance,
                                cell.planner.check_resolution)
    # only the timing changed: every arm travels the same joint-space path
    for i in range(len(cell.arms)):
        assert _arm_travel(b.trajectory, i) == pytest.approx(_arm_travel(a.trajectory, i), abs=1e-6)


def test_stages_may_overlap_and_say_so(plans):
    _, overlapped, _ = plans
    stages = overlapped.plan.transitions
    assert all(s.start_time <= s.end_time for s in stages)
    assert all(x.start_time <= y.start_time for x, y in zip(stages[:-1], stages[1:]))
    assert stages[0].start_time == 0.0
    assert stages[-1].end_time == pytest.approx(overlapped.plan.trajectory.duration)
    assert any("sets off" in s.comment for s in stages), [s.comment for s in stages]
    # after the handoff the giver retreats home while the receiver already carries the object on
    # (the object stays still until the carrier sets off)
    after_handoff = [s for s in stages if s.kind == "transfer" and "release" in s.comment]
    assert after_handoff and all("sets off" in s.comment for s in after_handoff), [s.comment for s in stages]


def test_arms_away_from_home_go_home_together_and_the_stage_ends_when_the_last_is_there(setup):
    cell, wc, artifacts, _, start, goal = setup
    away = {"left": artifacts.home["left"] + np.array([-0.4, 0.2, 0.3, 0.5, 0.2, 0.1, 0.0]),
            "right": artifacts.home["right"] + np.array([0.3, -0.2, 0.2, 0.3, 0.0, 0.0, 0.0])}
    names = [n for a in cell.arms for n in wc.joint_names(a)]
    positions = [float(v) for a in cell.arms for v in away[a]]
    result = _planner(setup, overlap_motions=True).plan(
        PlanningRequest(start, goal, 0.0, "gmam", 40.0, 3, names, positions))
    wc.cell = cell
    assert result.status == Status.SUCCESS, result.message
    tr, stages = result.plan.trajectory, result.plan.transitions
    assert "to home from the request's start_state" in stages[0].comment and "sets off" in stages[0].comment
    home = np.concatenate([artifacts.home[a] for a in cell.arms])
    both_home = int(np.argmax(np.all(np.abs(tr.positions - home) < 1e-9, axis=1)))
    assert stages[0].end_time == pytest.approx(tr.times[both_home]) == pytest.approx(stages[1].start_time)
    assert not check_trajectory(wc, tr, away, start, goal, cell.planner.goal_tolerance,
                                cell.planner.check_resolution)


def test_overlapping_is_deterministic(plans):
    _, overlapped, again = plans
    np.testing.assert_array_equal(overlapped.plan.trajectory.positions, again.plan.trajectory.positions)
    np.testing.assert_array_equal(overlapped.plan.trajectory.times, again.plan.trajectory.times)


def _segments(setup):
    """Two small motions near home: left, then right (free of each other and the cell)."""
    cell, wc, artifacts, _, start, _ = setup
    left, right = artifacts.home["left"], artifacts.home["right"]
    step = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    a = MotionSegment(np.array([np.concatenate([left, right]), np.concatenate([left + step, right])]), {},
                      start)
    b = MotionSegment(np.array([np.concatenate([left + step, right]), np.concatenate([left + step,
                                                                                      right - step])]),
                      {}, start)
    back = MotionSegment(np.array([np.concatenate([left + step, right - step]),
                                   np.concatenate([left, right - step])]), {}, start)
    return a, b, back


def test_two_free_motions_of_different_arms_start_together(setup):
    cell, wc, *_ = setup
    a, b, _ = _segments(setup)
    joined = overlap_segments(wc, [a, b], cell.planner.check_resolution)
    assert len(joined.segments) == 1 and joined.overlaps == 1
    vmax = workcell_vmax(wc, list(wc.arms))
    both = path_duration(joined.segments[0].positions, vmax)
    assert both == pytest.approx(max(path_duration(a.positions, vmax), path_duration(b.positions, vmax)))
    assert joined.spans == [(0, 0, 0, len(joined.segments[0].positions) - 1)] * 2  # both start at once


def test_one_arms_motions_and_a_change_of_holders_keep_their_order(setup):
    cell, wc, *_ = setup
    a, b, back = _segments(setup)
    same_arm = MotionSegment(a.positions[::-1].copy(), {}, a.object_pose)
    kept = overlap_segments(wc, [a, same_arm], cell.planner.check_resolution)
    assert kept.segments == [a, same_arm] and kept.leads == [0.0, 0.0]
    # b moves the other arm but another arm holds the object (a grasp between them): in order
    grasp = a.object_pose.inverse() * wc.kinematics.fk("left", a.positions[-1, :7])  # the hand, object frame
    held = MotionSegment(b.positions, {"left": grasp}, a.object_pose)
    assert len(overlap_segments(wc, [a, held], cell.planner.check_resolution).segments) == 2
    # a chain: right's motion joins left's; left moved in the joined segment, so its way back
    # waits for it
    chain = overlap_segments(wc, [a, b, back], cell.planner.check_resolution)
    assert len(chain.segments) == 2 and chain.leads[2] == 0.0
