"""Overlapping one arm's motion with the next arm's (``planner.overlap_motions``; not in the paper).

Find_Path moves one arm at a time: every :class:`~gmam_planner.timing.MotionSegment` moves
one arm while the others stand still, and that is how it was checked.  On a real cell the next
arm need not wait for the last to stop: the giving arm can retreat home while the receiver
carries the object on, and the receiver can set off towards a handoff while the giver is still
bringing the object there.  :func:`overlap_segments` starts each segment as early during the
one before as a collision check of the arms moving together allows, and joins the two into one
segment.  It never changes a path, only when each arm follows it; so it changes the execution
time, not the plan's transitions or their costs.

What may overlap: consecutive segments that move different arms while the same arms hold the
object with the same grasps (no grasp or release between them: those keep their order).  Where
one of them carries the object, it moves with its carrier throughout.  Every start time is
checked the way ``gmam check`` checks the trajectory (:func:`gmam_planner.plan_check.
trajectory_collisions`), at ``planner.check_resolution``, together with the points on either
side of the joined segment (so a grasp's contact is allowed where the trajectory allows it);
the sequential order, which the search checked, is what remains when no earlier start passes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .geometry import Pose
from .timing import MotionSegment, piece_durations, time_segments, workcell_vmax

# A segment may start at k / CANDIDATES of the segment before it (k = 0 .. CANDIDATES - 1), the
# earliest that passes the check; the coarse check rejects most candidates cheaply.
CANDIDATES = 6
COARSE_RESOLUTION = 0.05  # rad, the search's own step
TIME_EPS = 1e-9  # s, waypoint times closer than this are one point
SAME = 1e-9  # m and rad: poses and configurations this close are the same


@dataclass
class Block:
    """A joined segment under construction: waypoints at paper times (URDF velocity limits),
    and each member segment's start and end time in it."""

    positions: np.ndarray
    times: np.ndarray
    holding: dict[str, Pose]
    object_pose: Pose | None
    moved: set[int]  # column indices that change
    members: list[tuple[int, float, float]] = field(default_factory=list)  # (input index, start, end)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def segment(self) -> MotionSegment:
        return MotionSegment(self.positions, dict(self.holding), self.object_pose)


@dataclass
class Overlapped:
    """The joined segments, and for every input segment ``spans[i]`` = (joined segment index,
    waypoint index where it starts, where it ends) and ``leads[i]`` = seconds (paper timing) it
    starts before the segment it overlaps ends (0 when it does not)."""

    segments: list[MotionSegment]
    spans: list[tuple[int, int, int]]
    leads: list[float]

    @property
    def overlaps(self) -> int:
        return sum(1 for x in self.leads if x > 0.0)


def _times(positions: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(piece_durations(positions, vmax))])


def _moved(positions: np.ndarray) -> set[int]:
    return set(np.flatnonzero(np.ptp(positions, axis=0) > SAME).tolist())


def _same_pose(a: Pose, b: Pose) -> bool:
    return a.distance(b) <= SAME and a.angle(b) <= SAME


def _compatible(block: Block, seg: MotionSegment, moved: set[int]) -> bool:
    if not moved or len(seg.positions) < 2 or moved & block.moved:
        return False
    if set(block.holding) != set(seg.holding):
        return False
    if any(not _same_pose(block.holding[a], seg.holding[a]) for a in seg.holding):
        return False
    if block.object_pose is not None and seg.object_pose is not None:
        return _same_pose(block.object_pose, seg.object_pose)
    # each keeps the other's moving joints where it found them (it was planned that way)
    return True


def _interp(times: np.ndarray, positions: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Positions at ``at`` (clamped to the ends), linear in time between waypoints: in the paper's
    timing every piece moves at constant joint rates."""
    return np.stack([np.interp(at, times, positions[:, j]) for j in range(positions.shape[1])], axis=1)


def _join(block: Block, seg: MotionSegment, seg_times: np.ndarray, moved: set[int], tau: float,
          index: int) -> Block:
    at = np.unique(np.concatenate([block.times, tau + seg_times]))
    keep = np.concatenate([[True], np.diff(at) > TIME_EPS])
    at = at[keep]
    pos = _interp(block.times, block.positions, at)
    cols = sorted(moved)
    pos[:, cols] = _interp(seg_times, seg.positions[:, cols], at - tau)
    obj = None if block.object_pose is None or seg.object_pose is None else block.object_pose
    return Block(pos, at, dict(block.holding), obj, block.moved | moved,
                 block.members + [(index, tau, tau + float(seg_times[-1]))])


def _endpoint(seg: MotionSegment, last: bool) -> MotionSegment:
    return MotionSegment(seg.positions[-1:] if last else seg.positions[:1], dict(seg.holding), seg.object_pose)


def _valid(wc, block: Block, before: MotionSegment | None, after: MotionSegment | None,
           resolution: float) -> bool:
    from .plan_check import trajectory_collisions
    parts = ([_endpoint(before, True)] if before is not None else []) + [block.segment()] + \
        ([_endpoint(after, False)] if after is not None else [])
    tr = time_segments(wc, parts)
    return not trajectory_collisions(wc, tr, COARSE_RESOLUTION) and not trajectory_collisions(wc, tr, resolution)


def _consistent(block: Block, seg: MotionSegment, moved: set[int]) -> bool:
    """The new segment's arm stood where it starts throughout the block, and it keeps the
    block's moving joints where the block left them."""
    mine, theirs = sorted(moved), sorted(block.moved)
    return bool(np.allclose(block.positions[:, mine], seg.positions[0, mine], atol=1e-9)) and \
        bool(np.allclose(seg.positions[:, theirs], block.positions[-1, theirs], atol=1e-9))


def overlap_segments(wc, segments: Sequence[MotionSegment], resolution: float,
                     candidates: int = CANDIDATES) -> Overlapped:
    """Join consecutive segments of different arms into segments where they move together,
    each starting as early as the collision check allows (see the module docstring).  With no
    overlap found, the output segments are the input ones."""
    vmax = workcell_vmax(wc, list(wc.arms))
    blocks: list[Block] = []
    leads = [0.0] * len(segments)

    def start(i: int, seg: MotionSegment, times: np.ndarray, moved: set[int]) -> Block:
        return Block(seg.positions.copy(), times, dict(seg.holding), seg.object_pose, moved,
                     [(i, 0.0, float(times[-1]))])

    block: Block | None = None
    for i, seg in enumerate(segments):
        times = _times(seg.positions, vmax)
        moved = _moved(seg.positions)
        if block is not None and _compatible(block, seg, moved) and _consistent(block, seg, moved):
            before = blocks[-1].segment() if blocks else None
            after = segments[i + 1] if i + 1 < len(segments) else None
            joined = None
            for k in range(candidates):
                tau = block.duration * k / candidates
                trial = _join(block, seg, times, moved, tau, i)
                if _valid(wc, trial, before, after, resolution):
                    joined, leads[i] = trial, block.duration - tau
                    break
            if joined is not None:
                block = joined
                continue
        if block is not None:
            blocks.append(block)
        block = start(i, seg, times, moved)
    if block is not None:
        blocks.append(block)
    spans: list[tuple[int, int, int]] = [(0, 0, 0)] * len(segments)
    for b, blk in enumerate(blocks):
        for i, t0, t1 in blk.members:
            lo = int(np.argmin(np.abs(blk.times - t0)))
            hi = int(np.argmin(np.abs(blk.times - t1)))
            spans[i] = (b, lo, hi)
    if all(len(b.members) == 1 for b in blocks):
        return Overlapped(list(segments), spans, leads)
    return Overlapped([b.segment() for b in blocks], spans, leads)


__all__ = ["CANDIDATES", "Overlapped", "overlap_segments"]
