"""Pose algebra: the rotation angle between poses."""
from __future__ import annotations

import math

import numpy as np

from gmam_planner.cell.geometry import Pose, yaw_quat


def test_angle_is_the_rotation_between_two_orientations():
    a, b = Pose(np.zeros(3), yaw_quat(0.3)), Pose(np.zeros(3), yaw_quat(1.1))
    assert math.isclose(a.angle(b), 0.8, abs_tol=1e-12)
    assert math.isclose(b.angle(a), 0.8, abs_tol=1e-12)


def test_angle_is_zero_between_a_pose_and_itself_or_its_negated_quaternion():
    # q . q rounds to 1 - 2**-53 here: arccos of it gave 4.2e-8 rad, which the plan checker
    # read as the object turning while nobody held it
    q = np.array([-0.3982359927017631, 0.19157674456173793, -0.8783998564754538, -0.1819893876133163])
    assert float(np.dot(q, q)) < 1.0
    p = Pose(np.zeros(3), q)
    assert p.angle(p) == 0.0
    assert p.angle(Pose(np.zeros(3), -q)) == 0.0


def test_angle_of_a_half_turn_is_pi():
    a, b = Pose(np.zeros(3), yaw_quat(0.0)), Pose(np.zeros(3), yaw_quat(math.pi))
    assert math.isclose(a.angle(b), math.pi, abs_tol=1e-12)


def test_yaw_quaternions_are_libms_sines_on_every_cpu():
    # numpy's sin/cos take CPU-specific SIMD paths (AVX-512) that differ from libm in the last
    # bit, and a last bit can change a plan: stable poses' yaws go through libm
    for yaw in np.random.default_rng(0).uniform(-math.pi, math.pi, 1000):
        q = yaw_quat(float(yaw))
        assert (q[2], q[3]) == (math.sin(yaw / 2), math.cos(yaw / 2))
