"""Executing a plan on a real cell: one trajectory per arm, and the gripper commands read off
``holding`` (gmam_planner.execution), on trajectories timed as the planner times them."""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.cell.geometry import Pose
from gmam_planner.trajectory.execution import GripperEvent, gripper_events, split_by_arm
from gmam_planner.trajectory.timing import ExecutionTiming, MotionSegment, time_parameterize

VMAX_ARM = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
VMAX = np.concatenate([VMAX_ARM, VMAX_ARM])
ARMS = ["a", "b"]  # the cell's names for baxter's left and right arms
NAMES = [f"baxter/{s}_{j}" for s in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]


def handoff_plan(gripper_time: float = 0.0, held_at_start: bool = False):
    """b approaches and grasps, carries, hands off to a, which carries and releases; b and a
    each 0.5 s per motion (one joint of 2 rad at 4 rad/s)."""
    q = [np.zeros(14)]
    for col in (11, 12, 4, 5):  # b w0 (approach), b w1 (carry), a w0 (carry), a w1 (retreat)
        q.append(q[-1].copy())
        q[-1][col] = 2.0
    rest, placed, g = Pose.of((0.5, 0.0, 0.8)), Pose.of((0.9, 0.0, 0.8)), Pose.identity()
    segments = [MotionSegment(np.array([q[1], q[2]]), {"b": g}, None),
                MotionSegment(np.array([q[2], q[3]]), {"a": g}, None),
                MotionSegment(np.array([q[3], q[4]]), {}, placed)]
    if not held_at_start:
        segments.insert(0, MotionSegment(np.array([q[0], q[1]]), {}, rest))
    return time_parameterize(segments, ARMS, NAMES, VMAX, lambda arm, qa, grasp: Pose.of((qa[4], 0, 0)),
                             timing=ExecutionTiming(gripper_time=gripper_time))


def test_each_arm_gets_its_own_joints_and_every_point_and_time():
    traj = handoff_plan(0.3)
    parts = split_by_arm(traj, ARMS)
    assert list(parts) == ARMS
    assert parts["a"].joint_names == [f"left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    assert parts["b"].joint_names[0] == "right_s0"
    for part in parts.values():
        np.testing.assert_array_equal(part.times, traj.times)
        assert part.holding == traj.holding and part.velocities is None
    np.testing.assert_array_equal(np.hstack([parts["a"].positions, parts["b"].positions]), traj.positions)


def test_gripper_events_follow_the_grasps_and_releases_with_their_time():
    g = 0.3
    traj = handoff_plan(g)
    events = gripper_events(traj, ARMS)
    # the receiver closes before the giver opens
    assert [(e.arm, e.action) for e in events] == [("b", "close"), ("a", "close"), ("b", "open"), ("a",
                                                                                                   "open")]
    for e in events:
        assert e.end - e.start == pytest.approx(g)
        during = (traj.times >= e.start - 1e-12) & (traj.times <= e.end + 1e-12)
        assert np.ptp(traj.positions[during], axis=0).max() == 0.0  # every arm still meanwhile
    assert events[1].end == pytest.approx(events[2].start)
    assert events[0].start == pytest.approx(0.5)  # after the 0.5 s approach


def test_without_gripper_time_the_events_are_instants_at_the_grasp_and_release_points():
    traj = handoff_plan(0.0)
    events = gripper_events(traj, ARMS)
    assert [(e.arm, e.action) for e in events] == [("b", "close"), ("a", "close"), ("b", "open"), ("a",
                                                                                                   "open")]
    assert all(e.start == e.end for e in events)
    assert [e.start for e in events] == pytest.approx([0.5, 1.0, 1.0, 1.5])


def test_an_arm_holding_at_the_start_has_closed_already():
    events = gripper_events(handoff_plan(0.0, held_at_start=True), ARMS)
    assert [(e.arm, e.action) for e in events] == [("a", "close"), ("b", "open"), ("a", "open")]


def test_a_trajectory_of_another_cell_is_refused():
    traj = handoff_plan()
    with pytest.raises(ValueError, match="14 joints for 3 arms"):
        split_by_arm(traj, ["a", "b", "c"])
    with pytest.raises(ValueError, match="names an arm not in left, right"):
        gripper_events(traj, ["left", "right"])
    assert GripperEvent("a", "close", 1.0, 1.0).start == 1.0
