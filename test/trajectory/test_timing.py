"""Time parameterisation: spacing, velocity limits, the duration formula, object poses."""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.cell.geometry import Pose
from gmam_planner.trajectory.timing import (
    MAX_STEP,
    ExecutionTiming,
    MotionSegment,
    densify,
    path_duration,
    piece_durations,
    time_parameterize,
)

# Baxter URDF velocity limits for two arms (s0..e1 1.5 rad/s, w0..w2 4.0 rad/s)
VMAX_ARM = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
VMAX = np.concatenate([VMAX_ARM, VMAX_ARM])
ARMS = ["left", "right"]
NAMES = [f"b/{s}_{j}" for s in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]


def _random_waypoints(rng, n=6):
    return rng.uniform(-2.0, 2.0, size=(n, 14))


def test_densify_spacing_and_endpoints():
    rng = np.random.default_rng(3)
    w = _random_waypoints(rng)
    d = densify(w)
    assert np.max(np.abs(np.diff(d, axis=0))) <= MAX_STEP + 1e-12
    # every original waypoint is kept, in order
    idx = [int(np.argmin(np.linalg.norm(d - p, axis=1))) for p in w]
    assert idx == sorted(idx) and all(np.allclose(d[i], p) for i, p in zip(idx, w))


def test_duration_formula_and_velocity_limits():
    rng = np.random.default_rng(4)
    w = _random_waypoints(rng)
    expected = sum(float(np.max(np.abs(b - a) / VMAX)) for a, b in zip(w[:-1], w[1:]))
    assert path_duration(w, VMAX) == pytest.approx(expected)
    traj = time_parameterize([MotionSegment(w, {}, Pose.of((1, 0, 1)))], ARMS, NAMES, VMAX)
    assert traj.duration == pytest.approx(expected)
    dt = np.diff(traj.times)
    assert np.all(dt > 0)
    vel = np.abs(np.diff(traj.positions, axis=0)) / dt[:, None]
    assert np.all(vel <= VMAX * (1 + 1e-9))
    # each piece is limited by one joint at exactly its limit
    assert np.allclose(np.max(vel / VMAX, axis=1), 1.0)
    assert np.max(np.abs(np.diff(traj.positions, axis=0))) <= MAX_STEP + 1e-12
    assert traj.joint_names == NAMES
    assert np.allclose(traj.positions[0], w[0]) and np.allclose(traj.positions[-1], w[-1])


def test_point_times_give_every_waypoints_time_in_the_trajectory():
    rng = np.random.default_rng(5)
    first, second = _random_waypoints(rng, 4), _random_waypoints(rng, 3)
    second[0] = first[-1]  # consecutive segments share their boundary point
    segments = [MotionSegment(first, {}, Pose.of((1, 0, 1))), MotionSegment(second, {}, Pose.of((1, 0, 1)))]
    times: list[np.ndarray] = []
    ends: list[float] = []
    traj = time_parameterize(segments, ARMS, NAMES, VMAX, segment_ends=ends, point_times=times)
    expected_first = np.concatenate([[0.0], np.cumsum(piece_durations(first, VMAX))])
    expected_second = expected_first[-1] + np.concatenate([[0.0], np.cumsum(piece_durations(second, VMAX))])
    np.testing.assert_allclose(times[0], expected_first)
    np.testing.assert_allclose(times[1], expected_second)
    assert times[1][-1] == pytest.approx(traj.duration) and ends == [times[0][-1], times[1][-1]]
    # each of those times is a trajectory point at that waypoint
    for waypoints, ts in ((first, times[0]), (second, times[1])):
        for q, t in zip(waypoints, ts):
            k = int(np.argmin(np.abs(traj.times - t)))
            np.testing.assert_allclose(traj.positions[k], q, atol=1e-12)


def test_segments_in_sequence_with_object_and_holder():
    a = np.zeros(14)
    b = a.copy()
    b[0] = 0.75  # left s0: 0.5 s
    c = b.copy()
    c[11] = 2.0  # right w0: 0.5 s
    grasp = Pose.of((0, 0, 0.1))

    def object_from_grasp(arm, q, g):
        assert arm == "right" and len(q) == 7
        return Pose.of((q[4], 0.0, 0.0))

    rest = Pose.of((1.0, 2.0, 3.0))
    traj = time_parameterize([MotionSegment(np.array([a, b]), {}, rest),
                              MotionSegment(np.array([b, c]), {"right": grasp}, None)],
                             ARMS, NAMES, VMAX, object_from_grasp)
    assert traj.duration == pytest.approx(1.0)
    assert len(traj.holding) == len(traj.times) == len(traj.object_poses)
    assert traj.holding[0] == "" and traj.holding[-1] == "right"
    assert np.allclose(traj.object_poses[0, :3], rest.position)
    assert traj.object_poses[-1, 0] == pytest.approx(2.0)
    assert np.all(np.diff(traj.times) > 0)


def _pick_and_place(timing=ExecutionTiming()):
    """Approach (0.5 s), carry by the right arm (0.5 s), retreat (0.5 s)."""
    a = np.zeros(14)
    b = a.copy()
    b[7] = 0.75
    c = b.copy()
    c[11] = 2.0
    d = c.copy()
    d[7] = 0.0
    rest, placed = Pose.of((1.0, 2.0, 3.0)), Pose.of((2.0, 0.0, 0.0))
    segments = [MotionSegment(np.array([a, b]), {}, rest),
                MotionSegment(np.array([b, c]), {"right": Pose.identity()}, None),
                MotionSegment(np.array([c, d]), {}, placed)]
    ends: list[float] = []
    traj = time_parameterize(segments, ARMS, NAMES, VMAX, lambda arm, q, g: Pose.of((q[4], 0.0, 0.0)),
                             timing=timing, segment_ends=ends)
    return traj, ends


@pytest.mark.parametrize("amax", [None, np.full(14, 4.0)])
def test_gripper_time_holds_the_arms_still_at_every_grasp_and_release(amax):
    """planner.gripper_time: the point where the holders change is repeated that much later,
    the old holders before and the new ones after, with the object still; nothing else moves."""
    plain, plain_ends = _pick_and_place(ExecutionTiming(max_acceleration=amax))
    traj, ends = _pick_and_place(ExecutionTiming(max_acceleration=amax, gripper_time=0.4))
    assert traj.duration == pytest.approx(plain.duration + 2 * 0.4)
    dt = np.diff(traj.times)
    assert np.all(dt > 0)
    still = [i for i in range(len(dt)) if np.array_equal(traj.positions[i], traj.positions[i + 1])]
    assert len(still) == 2 and np.allclose(dt[still], 0.4)
    assert [(traj.holding[i], traj.holding[i + 1]) for i in still] == [("", "right"), ("right", "")]
    for i in still:
        np.testing.assert_array_equal(traj.object_poses[i], traj.object_poses[i + 1])
    # without the repeated points, the same trajectory
    keep = [i for i in range(len(traj.times)) if i not in {j + 1 for j in still}]
    np.testing.assert_array_equal(traj.positions[keep], plain.positions)
    assert traj.object_poses[-1, 0] == pytest.approx(2.0)
    # a grasp ends the segment that brought the gripper there, a release starts the next
    assert ends == pytest.approx([plain_ends[0] + 0.4, plain_ends[1] + 0.4, plain_ends[2] + 0.8])
    if amax is not None:
        assert not traj.velocities[still[0] + 1].any() and not traj.velocities[still[1] + 1].any()


def _handoff(timing=ExecutionTiming()):
    """The right arm carries (0.5 s), hands off at the point it ends at, the left arm carries on
    (0.5 s); that point too."""
    a = np.zeros(14)
    b = a.copy()
    b[11] = 2.0  # right w0: 0.5 s, carrying
    c = b.copy()
    c[4] = 2.0  # left w0: 0.5 s, carrying
    g = Pose.identity()
    segments = [MotionSegment(np.array([a, b]), {"right": g}, None),
                MotionSegment(np.array([b, c]), {"left": g}, None)]
    return time_parameterize(segments, ARMS, NAMES, VMAX, lambda arm, q, grasp: Pose.of((q[4], 0, 0)),
                             timing=timing), b


def test_gripper_time_at_a_handoff_closes_the_receiving_gripper_then_opens_the_giving_one():
    traj, _ = _handoff(ExecutionTiming(gripper_time=0.25))
    assert traj.duration == pytest.approx(1.5)
    i = traj.holding.index("left+right")
    assert traj.holding[i - 1:i + 2] == ["right", "left+right", "left"]
    assert np.diff(traj.times[i - 1:i + 2]) == pytest.approx([0.25, 0.25])
    assert np.array_equal(traj.positions[i - 1], traj.positions[i + 1])


def test_at_a_handoff_without_gripper_time_both_arms_hold_the_handoff_point():
    traj, b = _handoff()
    i = traj.holding.index("left+right")  # the one point where the receiver has closed, the giver not opened
    np.testing.assert_array_equal(traj.positions[i], b)
    assert set(traj.holding[:i]) == {"right"} and set(traj.holding[i + 1:]) == {"left"}


def test_single_point_and_standstill():
    w = np.zeros((1, 14))
    traj = time_parameterize([MotionSegment(w, {}, Pose.identity())], ARMS, NAMES, VMAX)
    assert traj.duration == 0.0 and len(traj.times) == 1
    assert len(piece_durations(w, VMAX)) == 0


def _grasp_then_regrasp(timing=ExecutionTiming()):
    """The left arm grasps the object the right arm holds (0.5 s approach), then at once lets
    go to grasp it elsewhere (0.5 s): the segments, as the planner builds them, both hold with
    the right arm only; search.assembly.kept_grasp adds the point where both hold it."""
    from types import SimpleNamespace

    from gmam_planner.search.assembly import kept_grasp
    a = np.zeros(14)
    b = a.copy()
    b[4] = 2.0  # left w0: 0.5 s to its grasp
    c = a.copy()
    g, at = Pose.identity(), Pose.of((0.5, 0.0, 1.0))
    approach = MotionSegment(np.array([a, b]), {"right": g}, at)
    regrasp = MotionSegment(np.array([b, c]), {"right": g}, at)
    expander = SimpleNamespace(ctx=SimpleNamespace(grasp_pose={0: g, 1: g}))
    kept = kept_grasp(expander, SimpleNamespace(holding={"right": 0, "left": 1}), approach, regrasp)
    assert kept is not None and set(kept.holding) == {"left", "right"}
    np.testing.assert_array_equal(kept.positions, [b])
    # a state whose holders the segments around it already show needs no such point
    assert kept_grasp(expander, SimpleNamespace(holding={"right": 0}), approach, regrasp) is None
    return time_parameterize([approach, kept, regrasp], ARMS, NAMES, VMAX, None, timing=timing), b


def test_a_grasp_let_go_at_once_still_closes_the_gripper_at_its_point():
    traj, b = _grasp_then_regrasp()
    assert traj.holding.count("left+right") == 1 and traj.duration == pytest.approx(1.0)
    np.testing.assert_array_equal(traj.positions[traj.holding.index("left+right")], b)
    traj, b = _grasp_then_regrasp(ExecutionTiming(gripper_time=0.25))
    i = traj.holding.index("left+right")  # closed for 0.25 s, then open again for 0.25 s
    assert traj.holding[i - 1:i + 2] == ["right", "left+right",
                                         "right"] and traj.duration == pytest.approx(1.5)
    assert np.array_equal(traj.positions[i - 1], traj.positions[i + 1])
