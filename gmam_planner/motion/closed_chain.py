"""Closed-chain motion: several arms carrying one object rigidly, each arm's grasp fixed in the
object's frame.

An object-centric RRT-Connect (:class:`ClosedChainPlanner`).  The trees grow in the object's
pose space, its position and its yaw about the world z axis (its tilt stays the start's), and
every tree vertex also holds the configuration of every arm: a step of the object is followed
by each arm's IK onto its grasp, seeded from the arm's previous configuration, so the arms
move continuously and every vertex satisfies the grasps by construction (each arm's IK within
0.3 mm and 0.001 rad of the object's nominal pose, so that two arms' errors stay within the
contract's 1 mm and 0.01 rad of each other).  A step is refused when an IK fails, when a joint
jumps more than ``max_joint_step``, when the grasps are off midway along the straight
joint-space piece, or when the piece fails ``edge_valid``.

Trees meet in joint space, not only in pose space: a 7-DOF arm has a self-motion, so two
trees at the same object pose generally hold different arm configurations.  The connecting
motion therefore steers each IK seed a share of the remaining way towards the other tree's
configuration (a projection of the straight joint-space line onto the grasps), and the last
point is that configuration itself.

Before searching, :meth:`ClosedChainPlanner.plan` proves what it can: start and goal must
satisfy the grasps, be valid, lie in the pose space and within every wrist's reach, and the
object alone must have a passage between them (:mod:`.pose_grid`).  A carry that fails one of
these is ``IMPOSSIBLE``; a search that runs out of time is ``TIMEOUT``.  Deterministic by seed:
the generator is seeded from the seed and the start and goal, and the budget ends the search
only, never changes its steps.
"""
from __future__ import annotations

import math
import time
import zlib
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..cell.geometry import Pose, yaw_quat
from ..world.kinematics import IK_LINE_DAMPING
from .interface import EdgeValid, Route
from .pose_grid import ObjectFree, Passage, grid_steps, object_passage

if TYPE_CHECKING:
    from ..world.workcell import Workcell

GRASP_TOLERANCE_M = 1e-3  # the contract: every point's grasps within 1 mm ...
GRASP_TOLERANCE_RAD = 0.01  # ... and 0.01 rad
MAX_JOINT_STEP = 0.1  # rad per joint between consecutive points: the search's step
# planner.check_resolution's default: at the search's 0.05 rad, 3 of 10 routes of the tests'
# carry had a piece failing at 0.01, which costs little more (0.84-1.90 s, not 0.79-1.69 s)
CARRY_RESOLUTION = 0.01


class Expiry(Protocol):
    """A time budget that can end (the search's ``Deadline``)."""

    def expired(self) -> bool: ...


class ChainStatus(Enum):
    FOUND = "found"
    IMPOSSIBLE = "impossible"  # proven: no carry exists (at the grid's resolution)
    TIMEOUT = "timeout"  # none found in the time given; one may exist


@dataclass
class ChainResult:
    status: ChainStatus
    route: Route | None
    reason: str  # why not found; for FOUND, empty
    seconds: float
    vertices: int = 0  # in both trees


@dataclass(frozen=True)
class ChainSettings:
    """The planner's steps and tolerances (defaults measured on the Shelves Baxter)."""

    position_step: float = 0.01  # m of object motion between points (about 0.04 rad of joint)
    yaw_step: float = 0.02  # rad of object yaw between points
    max_joint_step: float = MAX_JOINT_STEP
    # about the object's nominal pose: two arms' errors add, and the first one's angle moves
    # the others' grasps by their spacing times it: 0.3 + 0.3 mm + 0.4 m * 0.001 rad <= 1 mm
    ik_tolerance_m: float = 0.3e-3
    ik_tolerance_rad: float = 0.001
    ik_iterations: int = 50
    extend: float = 0.15  # m (weighted pose distance) of one tree extension
    yaw_weight: float = 0.25  # m per rad of yaw in the pose metric: about a bar's half-length
    margin: float = 0.25  # m around the start and goal positions: the sampling box
    yaw_margin: float = math.pi / 4
    grid: float = 0.05  # m, the passage test's position step
    grid_yaw: float = math.pi / 12
    grid_cells: int = 20000
    goal_ik_restarts: int = 8  # random seeds per arm for a goal given as an object pose
    shortcuts: int = 30  # attempts at shortening a found route


class _OutOfTime(Exception):
    """The query's time is up (raised from inside the search, answered as TIMEOUT)."""


class _Tree:
    def __init__(self, x: np.ndarray, q: np.ndarray, weights: np.ndarray):
        self.x, self.q, self.parent = [x], [q], [-1]
        self._w = weights
        self._xs = x[None, :] * weights

    def nearest(self, x: np.ndarray) -> int:
        d = self._xs - x * self._w
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))

    def add_chain(self, parent: int, points: list[tuple[np.ndarray, np.ndarray]]) -> int:
        for x, q in points:
            self.x.append(x)
            self.q.append(q)
            self.parent.append(parent)
            parent = len(self.x) - 1
        self._xs = np.vstack([self._xs, np.array([x for x, _ in points]) * self._w])
        return parent

    def branch(self, i: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """(pose coordinates, configuration) from the root to ``i``."""
        out = []
        while i >= 0:
            out.append((self.x[i], self.q[i]))
            i = self.parent[i]
        return out[::-1]


class ClosedChainPlanner:
    """Plans motions of arms holding one object with fixed ``grasps`` (arm -> grasp frame in
    the object frame) in ``wc``; a :class:`~.interface.MotionPlanner` (see the module
    docstring).  ``seconds``: each query's time limit; ``deadline``: a budget of the caller's
    that ends queries too."""

    def __init__(self, wc: Workcell, grasps: dict[str, Pose], seed: int = 0, seconds: float = 20.0,
                 settings: ChainSettings | None = None, deadline: Expiry | None = None):
        self.wc, self.grasps, self.seed, self.seconds = wc, dict(grasps), int(seed), float(seconds)
        self.settings = settings or ChainSettings()
        self.deadline = deadline
        self.cache_tag = f"chain:{self.seed}:{self.settings!r}:" + ";".join(
            f"{a}={g.as_list()}" for a, g in sorted(self.grasps.items()))
        self.last: ChainResult | None = None
        self._free = ObjectFree(wc)
        s = self.settings
        self._weights = np.array([1.0, 1.0, 1.0, s.yaw_weight])

    # ---- the MotionPlanner interface ------------------------------------------------------

    def plan_motion(self, arms: tuple[str, ...], start: np.ndarray, goal: np.ndarray,
                    edge_valid: EdgeValid) -> Route | None:
        """The route of :meth:`plan`, or None; :attr:`last` keeps the whole answer."""
        return self.plan(arms, start, goal, edge_valid).route

    # ---- kinematics -----------------------------------------------------------------------

    def _split(self, arms: tuple[str, ...], q: np.ndarray) -> dict[str, np.ndarray]:
        cuts = np.cumsum([self.wc.dof(a) for a in arms])[:-1]
        return dict(zip(arms, np.split(np.asarray(q, float), cuts)))

    def object_pose(self, arm: str, q: np.ndarray) -> Pose:
        """Where ``arm`` at ``q`` holds the object."""
        return self.wc.kinematics.fk(arm, q) * self.grasps[arm].inverse()

    def grasp_error(self, arms: tuple[str, ...], q: np.ndarray) -> tuple[Pose, float, float]:
        """The object pose the first arm holds, and how far (m, rad) the other arms' grasp
        frames are from where that pose puts their grasps."""
        parts = self._split(arms, q)
        obj = self.object_pose(arms[0], parts[arms[0]])
        dm = da = 0.0
        for a in arms[1:]:
            got, want = self.wc.kinematics.fk(a, parts[a]), obj * self.grasps[a]
            dm, da = max(dm, got.distance(want)), max(da, got.angle(want))
        return obj, dm, da

    def _pose(self, x: np.ndarray) -> Pose:
        turn = Pose.of((0, 0, 0), yaw_quat(float(x[3])))
        return Pose(np.array(x[:3], float), (turn * self._tilt).orientation)

    def _coords(self, pose: Pose) -> np.ndarray | None:
        """(x, y, z, yaw) of ``pose`` in the pose space, None when it is tilted otherwise."""
        rel = (Pose.of((0, 0, 0), pose.orientation) * self._tilt.inverse()).orientation
        yaw = 2.0 * math.atan2(float(rel[2]), float(rel[3]))
        yaw = math.atan2(math.sin(yaw), math.cos(yaw))
        x = np.array([*pose.position, yaw])
        return x if self._pose(x).angle(pose) <= GRASP_TOLERANCE_RAD else None

    def _solve(self, arms: tuple[str, ...], x: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        """Every arm's IK onto its grasp with the object at ``x``, each from its part of
        ``seed`` (the line damping: a near seed converges within tolerance in a few steps)."""
        s, obj, kin = self.settings, self._pose(x), self.wc.kinematics
        out = []
        for a, qa in self._split(arms, seed).items():
            q = kin.ik(a, obj * self.grasps[a], self._ik_rng, seed_q=qa, restarts=0,
                       tol_pos=s.ik_tolerance_m, tol_ang=s.ik_tolerance_rad,
                       max_iterations=s.ik_iterations, check_collision=False, damping=IK_LINE_DAMPING)
            if q is None:
                return None
            out.append(q)
        return np.concatenate(out)

    def _follow(self, arms, x0, q0, x1, edge_valid, q1=None) -> list[tuple[np.ndarray, np.ndarray]]:
        """Points from (x0, q0) towards x1, a step apart, as far as they are valid; with
        ``q1`` (a configuration at x1) the seeds are steered to it, ending there."""
        s = self.settings
        d = x1 - x0
        n = max(1, math.ceil(max(float(np.linalg.norm(d[:3])) / s.position_step,
                                 abs(float(d[3])) / s.yaw_step)))
        prev, out = q0, []
        for k in range(1, n + 1):
            if self._expired():
                raise _OutOfTime
            x = x0 + d * (k / n)
            seed = prev if q1 is None else prev + (q1 - prev) / (n - k + 1)
            q = self._solve(arms, x, seed)
            if q is None or not self._piece_ok(arms, prev, q, edge_valid):
                break
            out.append((x, q))
            prev = q
        return out

    def _piece_ok(self, arms, qa: np.ndarray, qb: np.ndarray, edge_valid: EdgeValid) -> bool:
        """The straight piece from ``qa`` to ``qb`` within the joint step, holding the grasps
        midway too (midway errors reached 0.9 mm on the benchmark's block carry), and valid."""
        if float(np.max(np.abs(qb - qa))) > self.settings.max_joint_step:
            return False
        _, dm, da = self.grasp_error(arms, (qa + qb) / 2)
        return dm <= GRASP_TOLERANCE_M and da <= GRASP_TOLERANCE_RAD and edge_valid(qa, qb)

    def _expired(self) -> bool:
        return time.monotonic() >= self._end or (self.deadline is not None and self.deadline.expired())

    # ---- the query ------------------------------------------------------------------------

    def plan(self, arms: tuple[str, ...], start: np.ndarray, goal: np.ndarray | Pose,
             edge_valid: EdgeValid, seconds: float | None = None) -> ChainResult:
        """A route of every arm of ``arms`` (configurations concatenated in that order) from
        ``start`` to ``goal``: a configuration, or the object's pose there (the arms' goal
        configuration is then found by IK).  See the module docstring."""
        t0 = time.monotonic()
        self._end = t0 + (self.seconds if seconds is None else float(seconds))
        start = np.asarray(start, float)
        self._ik_rng = np.random.default_rng(0)  # unused: IK here never restarts
        # the workcell is shared with the caller: its arms and object are put back
        saved = {a: self.wc.config(a) for a in arms}, self.wc.object_pose
        try:
            result = self._plan(tuple(arms), start, goal, edge_valid)
        except _OutOfTime:
            result = ChainResult(ChainStatus.TIMEOUT, None, "no carry found in the time given", 0.0)
        finally:
            self.wc.set_configs(saved[0])
            self.wc.set_object_pose(saved[1])
        result.seconds = time.monotonic() - t0
        self.last = result
        return result

    def _impossible(self, reason: str) -> ChainResult:
        return ChainResult(ChainStatus.IMPOSSIBLE, None, reason, 0.0)

    def _check_end(self, arms, q: np.ndarray, which: str, edge_valid: EdgeValid) -> str | None:
        """Why the configuration ``q`` cannot be a carry's end, or None."""
        if q.shape != (sum(self.wc.dof(a) for a in arms),):
            raise ValueError(f"{which}: {q.shape[0]} joint values for arms {arms}")
        _, dm, da = self.grasp_error(arms, q)
        if dm > GRASP_TOLERANCE_M or da > GRASP_TOLERANCE_RAD:
            return f"the {which} violates the grasps ({dm * 1000:.1f} mm, {da:.3f} rad apart)"
        if not edge_valid(q, q):
            return f"the {which} configuration is in collision"
        return None

    def _plan(self, arms, start, goal, edge_valid) -> ChainResult:
        missing = [a for a in arms if a not in self.grasps]
        if missing or len(arms) < 2:
            raise ValueError(f"closed-chain arms {arms}: grasps for {missing or 'two arms or more'} needed")
        why = self._check_end(arms, start, "start", edge_valid)
        if why:
            return self._impossible(why)
        start_pose = self.grasp_error(arms, start)[0]
        self._tilt = Pose.of((0, 0, 0), start_pose.orientation)
        goal_q = None if isinstance(goal, Pose) else np.asarray(goal, float)
        if goal_q is not None:
            why = self._check_end(arms, goal_q, "goal", edge_valid)
            if why:
                return self._impossible(why)
            goal_pose = self.grasp_error(arms, goal_q)[0]
        else:
            goal_pose = goal
        xs, xg = self._coords(start_pose), self._coords(goal_pose)
        if xg is None:
            return self._impossible("the goal tilts the object: outside the pose space (position and yaw)")
        far = [a for a in arms if not self.wc.kinematics.wrist_reaches(a, goal_pose * self.grasps[a])]
        if far:
            return self._impossible(f"the goal is out of the reach of {', '.join(far)}")
        if not self._free(goal_pose):
            return self._impossible("the object collides at the goal")
        (lo, hi), (reach_lo, reach_hi) = self._bounds(arms, xs, xg)
        passage = self._passage(arms, xs, xg, reach_lo, reach_hi)
        if passage == Passage.BLOCKED:
            s = self.settings
            return self._impossible(f"the object has no passage to the goal within {s.grid} m and "
                                    f"{s.grid_yaw:.3f} rad (the object and the wrists' reach alone)")
        rng = np.random.default_rng([self.seed & 0xFFFFFFFF, zlib.crc32(start.tobytes() + xg.tobytes())])
        if goal_q is None:
            goal_q = self._goal_configuration(arms, start, xg, edge_valid, rng)
        route, vertices = self._connect_trees(arms, start, xs, goal_q, xg, lo, hi, edge_valid, rng)
        return ChainResult(ChainStatus.FOUND, route, "", 0.0, vertices)

    def _bounds(self, arms, xs: np.ndarray, xg: np.ndarray) -> tuple[tuple, tuple]:
        """The sampling box (the margins around the start and the goal) and the passage
        test's box: every object position at which each grasp is within its arm's reach ball
        (:meth:`~gmam_planner.world.kinematics.Kinematics.grasp_reach`) and half a turn more
        yaw either way, so that its BLOCKED holds wherever the carry could go."""
        s = self.settings
        reach_lo, reach_hi = np.full(3, -np.inf), np.full(3, np.inf)
        for a in arms:
            centre, radius = self.wc.kinematics.grasp_reach(a)
            radius += float(np.linalg.norm(self.grasps[a].position))
            reach_lo, reach_hi = np.maximum(reach_lo, centre - radius), np.minimum(reach_hi, centre + radius)
        ends_lo, ends_hi = np.minimum(xs, xg), np.maximum(xs, xg)
        m = np.array([s.margin] * 3 + [s.yaw_margin])
        lo = np.r_[np.maximum(ends_lo[:3] - m[:3], reach_lo), ends_lo[3] - m[3]]
        hi = np.r_[np.minimum(ends_hi[:3] + m[:3], reach_hi), ends_hi[3] + m[3]]
        reach = np.r_[reach_lo, ends_lo[3] - math.pi], np.r_[reach_hi, ends_hi[3] + math.pi]
        return (lo, hi), reach

    def _passage(self, arms, xs, xg, lo, hi) -> Passage:
        kin = self.wc.kinematics

        def free(x: np.ndarray) -> bool:
            pose = self._pose(x)
            return all(kin.wrist_reaches(a, pose * self.grasps[a]) for a in arms) and self._free(pose)

        s = self.settings
        return object_passage(xs, xg, lo, hi, free, grid_steps(s.grid, s.grid_yaw), s.grid_cells,
                              self._expired)

    def _goal_configuration(self, arms, start, xg, edge_valid, rng) -> np.ndarray:
        """A valid configuration holding the object at ``xg``: the start's arms as seeds
        first, then random seeds for each arm, until one is valid or the time is up."""
        kin, s, obj = self.wc.kinematics, self.settings, self._pose(xg)
        seeds = self._split(arms, start)
        while True:
            parts = []
            for a in arms:
                q = kin.ik(a, obj * self.grasps[a], rng, seed_q=seeds[a], restarts=s.goal_ik_restarts,
                           tol_pos=s.ik_tolerance_m, tol_ang=s.ik_tolerance_rad, max_iterations=500)
                if q is None:
                    break
                parts.append(q)
            if len(parts) == len(arms) and edge_valid(np.concatenate(parts), np.concatenate(parts)):
                return np.concatenate(parts)
            if self._expired():
                raise _OutOfTime
            seeds = {a: self.wc.sample_config(a, rng) for a in arms}

    def _connect_trees(self, arms, qs, xs, qg, xg, lo, hi, edge_valid, rng) -> tuple[Route, int]:
        """RRT-Connect over the object's pose, the arms following (the module docstring)."""
        s = self.settings
        trees = [_Tree(xs, qs, self._weights), _Tree(xg, qg, self._weights)]
        # the direct carry first, as RRT-Connect's connect from the start would try it
        target, it = xg, 0
        while True:
            a, b = trees[it % 2], trees[(it + 1) % 2]
            if it > 0:
                target = rng.uniform(lo, hi)
            it += 1
            i = a.nearest(target)
            step = target - a.x[i]
            dist = float(np.linalg.norm(step * self._weights))
            if dist > s.extend and it > 1:
                step *= s.extend / dist
            points = self._follow(arms, a.x[i], a.q[i], a.x[i] + step, edge_valid)
            if not points:
                if self._expired():
                    raise _OutOfTime
                continue
            ia = a.add_chain(i, points)
            xa, qa = a.x[ia], a.q[ia]
            j = b.nearest(xa)
            back = self._follow(arms, b.x[j], b.q[j], xa, edge_valid, q1=qa)
            if not back:
                continue
            jb = b.add_chain(j, back)
            meets = self._meets(arms, back[-1], xa, qa, edge_valid)
            if meets is not None:
                from_a, from_b = a.branch(ia), b.branch(jb)
                route = from_a + from_b[::-1][1 - meets:]
                if a is trees[1]:
                    route = route[::-1]
                route = self._shorten(arms, route, edge_valid, rng)
                return [np.array(q) for _, q in route], sum(len(t.x) for t in trees)

    def _meets(self, arms, point, x: np.ndarray, q: np.ndarray, edge_valid: EdgeValid) -> int | None:
        """Whether a motion's last ``point`` joins (x, q): None if not, else 1 when it must be
        kept before q (a step away), 0 when it is q."""
        if not np.allclose(point[0], x):
            return None
        if float(np.max(np.abs(point[1] - q))) <= 1e-9:
            return 0
        return 1 if self._piece_ok(arms, point[1], q, edge_valid) else None

    def _shorten(self, arms, route: list, edge_valid: EdgeValid, rng: np.random.Generator) -> list:
        """Random shortcuts, as OMPL's shortcutPath: a straight object motion between two
        points of the route, the arms following, replaces the points between when it moves
        the joints less.  Running out of time keeps the route as it is then."""
        def length(qs: list[np.ndarray]) -> float:
            return sum(float(np.linalg.norm(b - a)) for a, b in zip(qs, qs[1:]))

        try:
            for _ in range(self.settings.shortcuts):
                i, j = sorted(int(v) for v in rng.choice(len(route), 2, replace=False))
                if j - i < 2:
                    continue
                (xi, qi), (xj, qj) = route[i], route[j]
                way = self._follow(arms, xi, qi, xj, edge_valid, q1=qj)
                meets = self._meets(arms, way[-1], xj, qj, edge_valid) if way else None
                if meets is None:
                    continue
                way = way[:len(way) - 1 + meets]
                if length([qi] + [q for _, q in way] + [qj]) < length([q for _, q in route[i:j + 1]]):
                    route = route[:i + 1] + way + route[j:]
        except _OutOfTime:
            pass
        return route


def carry_edge_valid(wc: Workcell, arms: tuple[str, ...], grasps: dict[str, Pose],
                     resolution: float = CARRY_RESOLUTION) -> EdgeValid:
    """edge_valid(qa, qb) of a carry by ``arms`` (configurations concatenated in that order):
    the straight joint-space motion, every ``resolution`` rad, with the object where the
    first arm holds it, and it and every arm checked against everything else
    (:meth:`~gmam_planner.world.workcell.Workcell.segment_valid` with all of them holding)."""
    holding = {a: grasps[a] for a in arms}
    sizes = [wc.dof(a) for a in arms]
    cuts = np.cumsum(sizes)[:-1]

    def split(q: np.ndarray) -> dict[str, np.ndarray]:
        return dict(zip(arms, np.split(np.asarray(q, float), cuts)))

    def edge_valid(qa: np.ndarray, qb: np.ndarray) -> bool:
        return wc.segment_valid(split(qa), split(qb), holding=holding, resolution=resolution)

    return edge_valid


__all__ = ["CARRY_RESOLUTION", "ChainResult", "ChainSettings", "ChainStatus", "ClosedChainPlanner", "Expiry",
           "GRASP_TOLERANCE_M", "GRASP_TOLERANCE_RAD", "MAX_JOINT_STEP", "carry_edge_valid"]
