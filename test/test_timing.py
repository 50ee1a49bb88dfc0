"""Time parameterisation: spacing, velocity limits, the duration formula, object poses."""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.geometry import Pose
from gmam_planner.timing import (MAX_STEP, MotionSegment, densify, path_duration, piece_durations,
                                 time_parameterize)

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


def test_single_point_and_standstill():
    w = np.zeros((1, 14))
    traj = time_parameterize([MotionSegment(w, {}, Pose.identity())], ARMS, NAMES, VMAX)
    assert traj.duration == 0.0 and len(traj.times) == 1
    assert len(piece_durations(w, VMAX)) == 0
