"""One planning query as the search sees it, and its time budget."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..cell.geometry import Pose

ANGLE_TOLERANCE = 0.1  # rad, orientation tolerance of the goal test


class CancelFlag(Protocol):
    """What a client sets to stop a query (a ``threading.Event``)."""

    def is_set(self) -> bool: ...


class SearchTimeout(Exception):
    """The query's time budget ran out, or the query was cancelled (raised from inside
    collision checks)."""

    def __init__(self, cancelled: bool = False):
        super().__init__("cancelled" if cancelled else "timed out")
        self.cancelled = cancelled


class Deadline:
    """The end of a query's time budget, checked between collision checks; ``cancel`` (from
    any thread) ends it at once."""

    def __init__(self, timeout: float, cancel: CancelFlag | None = None):
        self.start = time.monotonic()
        self.end = self.start + max(0.0, float(timeout))
        self._cancel = cancel
        self.cancelled = False

    def cancel(self) -> None:
        """End the budget now: the search stops at its next check and returns its best plan."""
        self.cancelled = True
        self.end = time.monotonic()

    def shorten(self, end: float) -> None:
        """End the budget at ``end`` (time.monotonic()) if that is sooner."""
        self.end = min(self.end, end)

    def expired(self) -> bool:
        return time.monotonic() >= self.end

    def check(self) -> None:
        if self._cancel is not None and not self.cancelled and self._cancel.is_set():
            self.cancel()
        if time.monotonic() >= self.end:
            raise SearchTimeout(self.cancelled)

    def elapsed(self) -> float:
        return time.monotonic() - self.start


@dataclass(frozen=True)
class Query:
    """A validated request: the object's start and goal, the goal's tolerances, and what
    holds the object at the start."""

    start: Pose
    goal: Pose
    tolerance: float = 0.05  # m
    angle_tolerance: float = ANGLE_TOLERANCE  # rad
    # an arm holding the object at the start: (arm, grasp index, its configuration), and
    # whether the object rests on a surface there (else it is in the air, in that hand)
    held: tuple[str, int, np.ndarray] | None = None
    start_rests: bool = True

    def matches_goal(self, pose: Pose) -> bool:
        """Whether the object at ``pose`` is at the goal, within the tolerances."""
        return pose.distance(self.goal) <= self.tolerance and pose.angle(self.goal) <= self.angle_tolerance


__all__ = ["ANGLE_TOLERANCE", "CancelFlag", "Deadline", "Query", "SearchTimeout"]
