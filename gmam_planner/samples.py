"""The configurations at which a straight joint-space motion is collision-checked.

A plan's final verification (:meth:`FindPath.verify`) and the independent plan check
(:mod:`gmam_planner.plan_check`, ``gmam check``) sample the same points: the trajectory that is
executed is the planner's waypoints densified to ``MAX_STEP`` pieces (:func:`timing.densify`),
and each of its intervals is checked every ``resolution`` rad.  Sampling the waypoint pairs
directly at the same resolution puts the samples elsewhere, and a contact thinner than the
step could then pass one check and fail the other.  Neither is a continuous check.
"""
from __future__ import annotations

import math

import numpy as np

from .timing import MAX_STEP, densify


def interval_steps(qa: np.ndarray, qb: np.ndarray, resolution: float) -> int:
    """How many samples cover the straight interval from ``qa`` to ``qb`` at ``resolution``."""
    return max(1, int(math.ceil(float(np.max(np.abs(qb - qa))) / resolution - 1e-9)))


def interval_samples(qa: np.ndarray, qb: np.ndarray, resolution: float) -> list[np.ndarray]:
    """The samples of one interval, ``qa`` excluded and ``qb`` included, in order."""
    n = interval_steps(qa, qb, resolution)
    return [qa + (qb - qa) * (s / n) for s in range(1, n + 1)]


def motion_samples(qa: np.ndarray, qb: np.ndarray, resolution: float,
                   max_step: float = MAX_STEP) -> list[np.ndarray]:
    """The samples of a waypoint pair as the executed trajectory has it: the intervals of its
    densified pieces, each sampled by :func:`interval_samples`."""
    points = densify(np.stack([np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)]), max_step)
    out: list[np.ndarray] = []
    for a, b in zip(points[:-1], points[1:]):
        out += interval_samples(a, b, resolution)
    return out


__all__ = ["interval_samples", "interval_steps", "motion_samples"]
