"""Where motions are collision-checked: the planner's final verification samples each waypoint
pair exactly where the plan check (`gmam check`) samples the executed, densified trajectory."""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.trajectory.samples import interval_samples, motion_samples
from gmam_planner.trajectory.timing import MAX_STEP, MotionSegment, time_parameterize

RESOLUTION = 0.01


def _executed(waypoints: np.ndarray):
    names = [f"j{i}" for i in range(waypoints.shape[1])]
    return time_parameterize([MotionSegment(waypoints)], ["arm"], names, np.ones(waypoints.shape[1]),
                             dof=waypoints.shape[1])


def _check_samples(positions: np.ndarray) -> np.ndarray:
    return np.array([q for a, b in zip(positions[:-1], positions[1:]) for q in interval_samples(a, b,
                                                                                                RESOLUTION)])


@pytest.mark.parametrize("seed", range(5))
def test_verification_samples_are_the_checks_samples_on_the_executed_trajectory(seed):
    rng = np.random.default_rng(seed)
    # jumps larger than MAX_STEP (roadmap edges) and smaller ones (Cartesian lines)
    waypoints = np.cumsum(rng.uniform(-0.4, 0.4, (6, 7)) * rng.choice([0.05, 1.0], (6, 1)), axis=0)
    executed = _executed(waypoints)
    verified = np.array([q for a, b in zip(waypoints[:-1], waypoints[1:]) for q in motion_samples(a, b,
                                                                                                  RESOLUTION)])
    checked = _check_samples(executed.positions)
    assert verified.shape == checked.shape
    np.testing.assert_allclose(verified, checked, rtol=0, atol=1e-12)


def test_sampling_the_waypoint_pair_directly_would_sample_elsewhere():
    a, b = np.zeros(7), np.full(7, 0.37)
    pieces = int(np.ceil(0.37 / MAX_STEP))  # the executed trajectory's points between a and b
    direct = interval_samples(a, b, RESOLUTION)
    executed = motion_samples(a, b, RESOLUTION)
    assert len(direct) == 37 and len(executed) == pieces * int(np.ceil(0.37 / pieces / RESOLUTION))
    assert not np.allclose(direct[4], executed[4])


def test_an_interval_is_sampled_at_most_resolution_apart_ending_at_its_end():
    a, b = np.zeros(3), np.array([0.05, -0.021, 0.0])
    samples = interval_samples(a, b, RESOLUTION)
    assert len(samples) == 5
    np.testing.assert_array_equal(samples[-1], b)
    steps = np.diff(np.vstack([a] + samples), axis=0)
    assert np.max(np.abs(steps)) <= RESOLUTION + 1e-12
    assert len(interval_samples(a, a, RESOLUTION)) == 1  # a motion that does not move: its end
