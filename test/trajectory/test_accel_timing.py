"""Acceleration-limited timing (planner.max_acceleration): what a trajectory controller
receives stays within the velocity and acceleration limits, at rest at both ends."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gmam_planner.cell.geometry import Pose
from gmam_planner.trajectory.accel_timing import interval_velocities, point_accelerations, rest_to_rest
from gmam_planner.trajectory.timing import (
    ExecutionTiming,
    MotionSegment,
    densify,
    path_duration,
    time_parameterize,
)

VMAX = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])
AMAX = np.full(7, 4.0)
TOL = 1 + 1e-9


def within_limits(q, timed, vmax=VMAX, amax=AMAX) -> bool:
    v = interval_velocities(q, timed.times)
    a = point_accelerations(q, timed.times)
    return bool(np.all(np.abs(v) <= vmax * TOL) and np.all(np.abs(a) <= amax * TOL)
                and np.all(np.abs(timed.velocities) <= vmax * TOL))


def test_a_straight_move_is_close_to_the_trapezoidal_profile():
    q = densify(np.array([np.zeros(7), [2.0, 0, 0, 0, 0, 0, 0]]))
    timed = rest_to_rest(q, VMAX, AMAX)
    # continuous trapezoid: D/v + v/a = 2/1.5 + 1.5/4
    assert timed.duration == pytest.approx(2 / 1.5 + 1.5 / 4, rel=0.01)
    assert timed.duration > path_duration(q, VMAX)
    assert within_limits(q, timed)
    assert np.all(timed.velocities[[0, -1]] == 0.0)  # at rest at both ends
    assert np.max(np.abs(timed.velocities[:, 0])) == pytest.approx(1.5)  # cruises at the limit


def test_a_short_move_never_reaches_the_velocity_limit():
    q = densify(np.array([np.zeros(7), [0.2, 0, 0, 0, 0, 0, 0]]))
    timed = rest_to_rest(q, VMAX, AMAX)
    assert timed.duration == pytest.approx(2 * math.sqrt(0.2 / 4), rel=0.01)  # triangular profile
    assert np.max(np.abs(timed.velocities)) < 1.5 and within_limits(q, timed)


def test_random_polylines_stay_within_both_limits():
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = densify(np.cumsum(rng.uniform(-0.6, 0.6, (8, 7)), axis=0))
        timed = rest_to_rest(q, VMAX, AMAX)
        assert within_limits(q, timed)
        assert np.all(np.diff(timed.times) > 0)


def test_a_sharp_corner_costs_more_than_a_straight_line_of_the_same_length():
    a, b = np.zeros(7), np.array([0.8, 0, 0, 0, 0, 0, 0])
    straight = densify(np.array([a, b, 2 * b]))
    corner = densify(np.array([a, b, b + np.array([0, 0.8, 0, 0, 0, 0, 0])]))
    t_straight = rest_to_rest(straight, VMAX, AMAX).duration
    t_corner = rest_to_rest(corner, VMAX, AMAX).duration
    assert t_corner > t_straight
    assert within_limits(corner, rest_to_rest(corner, VMAX, AMAX))


def test_higher_acceleration_is_faster_and_tends_to_the_papers_timing():
    q = densify(np.cumsum(np.random.default_rng(2).uniform(-0.5, 0.5, (6, 7)), axis=0))
    durations = [rest_to_rest(q, VMAX, np.full(7, a)).duration for a in (2.0, 8.0, 1e4)]
    assert durations[0] > durations[1] > durations[2]
    assert durations[2] == pytest.approx(path_duration(q, VMAX), rel=0.02)


def test_repeated_points_share_their_time_and_standstill_lasts_nothing():
    q = densify(np.array([np.zeros(7), np.ones(7) * 0.3]))
    q = np.vstack([q[:1], q, q[-1:]])  # the first and last points twice
    timed = rest_to_rest(q, VMAX, AMAX)
    assert timed.times[0] == timed.times[1] and timed.times[-1] == timed.times[-2]
    assert within_limits(q, timed)
    still = rest_to_rest(np.zeros((3, 7)), VMAX, AMAX)
    assert still.duration == 0.0 and not still.velocities.any()


def test_time_parameterize_with_limits_gives_velocities_segment_ends_and_same_points():
    rng = np.random.default_rng(5)
    names = [f"b/left_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    w1 = np.cumsum(rng.uniform(-0.5, 0.5, (4, 7)), axis=0)
    w2 = np.vstack([w1[-1], w1[-1] + rng.uniform(-0.5, 0.5, 7)])
    segments = [MotionSegment(w1, {}, Pose.identity()), MotionSegment(w2, {}, Pose.identity())]
    paper = time_parameterize(segments, ["left"], names, VMAX)
    assert paper.velocities is None and paper.accelerations is None
    ends: list[float] = []
    timed = time_parameterize(segments, ["left"], names, VMAX, timing=ExecutionTiming(0.5, AMAX),
                              segment_ends=ends)
    np.testing.assert_array_equal(timed.positions, paper.positions)
    assert timed.velocities.shape == timed.positions.shape == timed.accelerations.shape
    assert len(ends) == 2 and ends[-1] == timed.duration
    boundary = int(np.flatnonzero(np.isclose(timed.times, ends[0]))[0])
    assert not timed.velocities[boundary].any()  # segments meet at rest
    v = interval_velocities(timed.positions, timed.times)
    assert np.all(np.abs(v) <= VMAX * 0.5 * TOL)  # the scaled limits
    assert np.all(np.abs(point_accelerations(timed.positions, timed.times)) <= AMAX * TOL)
    # velocity scaling alone, in the paper's model: every interval twice as long
    slow = time_parameterize(segments, ["left"], names, VMAX, timing=ExecutionTiming(0.5))
    assert slow.duration == pytest.approx(2 * paper.duration) and slow.velocities is None


def test_the_bound_does_not_rest_on_the_passes(monkeypatch):
    """Were the passes to allow too much, the last uniform stretch still keeps the bound."""
    from gmam_planner.trajectory import accel_timing
    # passes that allow too much: every interval at its own cap, whatever its neighbours
    monkeypatch.setattr(accel_timing, "fastest_rate", lambda e, c, h, alpha, cap: cap)
    q = densify(np.cumsum(np.random.default_rng(8).uniform(-0.6, 0.6, (6, 7)), axis=0))
    assert within_limits(q, rest_to_rest(q, VMAX, AMAX))
