"""Whether a carried object can get from one pose to another at all: a grid search over its
position and yaw, the object alone against the static scene and within every holding wrist's
reach.

The closed-chain planner (:mod:`.closed_chain`) is a sampling planner: running out of time
tells nothing about whether a carry exists.  Every pose of a carry has the object free of the
obstacles and the robots' bodies and every grasp within its arm's wrist reach
(:meth:`~gmam_planner.world.kinematics.Kinematics.wrist_reaches`, a necessary condition for
IK), so when no chain of such poses, a grid step apart, joins the start to the goal inside the
planner's bounds, the carry is impossible at that resolution.  The arms' own collisions are
left out, which keeps the test a necessary condition: it may let a blocked carry through,
never block a possible one (but for passages narrower than the grid).

Two A* searches grow from the start and the goal towards each other, one cell each in turn:
an enclosed goal exhausts its side after the few cells of its enclosure, an open space joins
the two within a few dozen cells.
"""
from __future__ import annotations

import heapq
import itertools
from enum import Enum
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..util.stdio import quiet_stdout
from ..world.collision import CONTACT_TOLERANCE

with quiet_stdout((1, 2)):  # the module prints its build time on import
    import pybullet

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from ..world.workcell import Workcell

# the four coordinates (x, y, z, yaw): one step along one of them
_MOVES = [np.eye(4, dtype=np.int64)[i] * s for i in range(4) for s in (1, -1)]


class Passage(Enum):
    """What the grid search found between the two poses."""

    OPEN = "open"  # a chain of free cells joins them
    BLOCKED = "blocked"  # one side's cells are exhausted: no such chain at this resolution
    UNKNOWN = "unknown"  # the cell budget or the time ran out first


class ObjectFree:
    """The object alone at a pose against the static scene (obstacles, the robots' bodies):
    the contacts an arm-free ``state_valid`` would report for it."""

    def __init__(self, wc: Workcell):
        scene = wc.scene
        self._wc, self._cid, self._object = wc, scene.cid, scene.object
        self._static = set(scene.obstacle_bodies.values()) | set(scene.proxy_names)

    def __call__(self, pose: Pose) -> bool:
        self._wc.set_object_pose(pose)
        lo, hi = pybullet.getAABB(self._object, physicsClientId=self._cid)
        near = pybullet.getOverlappingObjects(lo, hi, physicsClientId=self._cid) or ()
        for body in {b for b, _ in near if b in self._static}:
            for c in pybullet.getClosestPoints(self._object, body, 0.0, physicsClientId=self._cid):
                if c[8] < -CONTACT_TOLERANCE:
                    return False
        return True


def object_passage(start: np.ndarray, goal: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   free: Callable[[np.ndarray], bool], steps: np.ndarray, max_cells: int = 20000,
                   expired: Callable[[], bool] = lambda: False) -> Passage:
    """Whether the pose coordinates ``start`` and ``goal`` (x, y, z, yaw) are joined by free
    cells of the grid ``lo + i * steps`` inside [lo, hi] (``free`` of a coordinate vector).

    Each end enters the grid through the corners of the grid cell it lies in; the ends
    themselves are taken as free (the caller checks them)."""
    lo, hi, steps = (np.asarray(v, float) for v in (lo, hi, steps))
    shape = np.floor((hi - lo) / steps + 1e-9).astype(np.int64) + 1
    memo: dict[tuple, bool] = {}

    def cell_free(c: tuple) -> bool:
        ok = memo.get(c)
        if ok is None:
            ok = memo[c] = bool(free(lo + np.asarray(c) * steps))
        return ok

    def corners(x: np.ndarray) -> list[tuple]:
        base = np.floor((np.asarray(x, float) - lo) / steps + 1e-9).astype(np.int64)
        out = []
        for d in itertools.product((0, 1), repeat=4):
            c = base + np.asarray(d)
            if np.all(c >= 0) and np.all(c < shape):
                out.append(tuple(int(v) for v in c))
        return out

    ends = (np.asarray(start, float), np.asarray(goal, float))
    seen: list[dict[tuple, None]] = [{}, {}]
    heaps: list[list] = [[], []]
    counter = itertools.count()

    def push(side: int, c: tuple) -> None:
        if c in seen[side] or not cell_free(c):
            return
        seen[side][c] = None
        # towards the other end, in steps (the grid's own metric)
        h = float(np.linalg.norm((lo + np.asarray(c) * steps - ends[1 - side]) / steps))
        heapq.heappush(heaps[side], (h, next(counter), c))

    for side in (0, 1):
        for c in corners(ends[side]):
            push(side, c)
    target = [set(corners(ends[1])), set(corners(ends[0]))]
    cells = 0
    while True:
        for side in (0, 1):
            if not heaps[side]:
                return Passage.BLOCKED
            if cells >= max_cells or expired():
                return Passage.UNKNOWN
            _, _, c = heapq.heappop(heaps[side])
            cells += 1
            # a corner of the other end's cell joins it: it is within one step of that end
            if c in seen[1 - side] or c in target[side]:
                return Passage.OPEN
            for m in _MOVES:
                n = tuple(int(v) for v in np.asarray(c) + m)
                if all(0 <= v < s for v, s in zip(n, shape)):
                    push(side, n)


def grid_steps(position: float, yaw: float) -> np.ndarray:
    """The (x, y, z, yaw) steps of a grid of ``position`` m and ``yaw`` rad."""
    return np.array([position, position, position, yaw], dtype=float)


__all__ = ["ObjectFree", "Passage", "grid_steps", "object_passage"]
