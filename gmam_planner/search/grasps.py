"""The grasp configurations of a query: which configurations each arm has for holding the
object at a pose, precomputed at stable poses and handoffs, by IK online at the query's own
poses, and the task-invariant caches a Planner keeps across queries (:meth:`GraspSolver.precompute`).

Results at precomputed poses are seeded by their key, never by the query's generator, so they
are the same whether cached or not.
"""
from __future__ import annotations

import itertools
import zlib
from typing import Callable, Collection, Sequence

import numpy as np

from ..cell.geometry import Pose
from ..cell.model import ArmSet
from ..preprocessing.grasps import ARM_REACH, make_context
from .cartesian import LIFT, RETREAT, CartesianLines
from .context import QueryContext
from .keys import GOAL_POSE, START_POSE, HandoffKey, PoseKey, StableKey
from .poses import Poses

QUERY_IK_BRANCHES = 3  # extra IK seeds at a query pose whose first solution has no lift/retreat line

GraspOption = dict[str, tuple[int, np.ndarray]]  # arm -> (grasp index, its configuration)


class GraspSolver:
    """Grasp configurations and IK for one query (see the module docstring)."""

    def __init__(self, ctx: QueryContext, poses: Poses, lines: CartesianLines):
        self.ctx, self.poses, self.lines = ctx, poses, lines
        settings = ctx.settings
        self.ik_restarts = settings.ik_restarts
        self.query_ik_restarts = settings.ik_restarts if settings.query_ik_restarts is None \
            else settings.query_ik_restarts
        # G_MAM's candidate order: grasps the goal admits first (an arm that takes the object
        # with a grasp the goal does not admit has to regrasp it somewhere on the way)
        self.prefer_goal_grasps = settings.prefer_goal_grasps
        self._goal_grasps: dict[str, frozenset[int]] = {}
        # the precomputed grasp configurations near each stable pose: IK seeds at new poses
        self._grasp_seeds: dict[tuple[str, int], list[tuple[np.ndarray, np.ndarray]]] = {}
        for sp in ctx.artifacts.stable_poses:
            for a, ags in sp.grasps.items():
                for ag in ags:
                    self._grasp_seeds.setdefault((a, int(ag.grasp)), []).append(
                        (np.asarray(sp.pose.position, float), np.asarray(ag.q, float)))
        self._approach_axis = {g: p.matrix()[:3, 2] for g, p in ctx.grasp_pose.items()}
        self.grasp_context = make_context(ctx.wc, ctx.cell, list(ctx.artifacts.grasps))  # the primitives'
        self._shoulders = self.grasp_context.shoulders
        self._ik_shared: dict[tuple, np.ndarray | None] = ctx.shared.setdefault("ik", {})
        self._ik_query: dict[tuple, np.ndarray | None] = {}
        self._confs_shared: dict[tuple, list[tuple[int, np.ndarray]]] = ctx.shared.setdefault("grasp_confs",
                                                                                              {})
        self._confs_query: dict[tuple, list[tuple[int, np.ndarray]]] = {}

    def grasp_in_reach(self, arm: str, pose: Pose, grasp: int) -> bool:
        """The cheap test before any IK: ``grasp`` on the object at ``pose`` within the arm's
        reach of its shoulder."""
        at = (pose * self.ctx.grasp_pose[grasp]).position
        return float(np.linalg.norm(at - self._shoulders[arm])) <= ARM_REACH

    def ik(self, arm: str, pose_key: PoseKey, grasp: int, seed_q: np.ndarray | None,
           others: GraspOption | None = None) -> np.ndarray | None:
        """Cached IK: ``arm``'s grasp frame at ``grasp`` on the object at ``pose_key``, valid
        against the static scene and the object (hand contacts allowed)."""
        ctx = self.ctx
        key = (arm, pose_key, grasp)
        invariant = not self.poses.is_query_pose(pose_key)
        cache = self._ik_shared if invariant else self._ik_query
        if key in cache:
            return cache[key]
        ctx.deadline.check()
        pose = self.poses.pose_of(pose_key)
        target = pose * ctx.grasp_pose[grasp]
        restarts = self.ik_restarts
        if invariant:
            # the same answer in every query: seeded by a precomputed configuration of the arm
            # near that pose (its handoff configuration, a precomputed grasp at that stable
            # pose, else home) and one key-seeded random restart (measured on shelves: 84 % of
            # the solutions of four restarts at 43 % of the time; most failing IK is out of
            # reach and four restarts spent most of the search time on it)
            rng = np.random.default_rng(zlib.crc32(repr((arm, pose_key.as_tuple(), grasp)).encode()))
            seed_q = self.near_seed(arm, pose_key)
            restarts = min(1, restarts)
        else:
            rng = ctx.rng
        configs = {a: ctx.home[a] for a in ctx.arms}
        holding = {arm: ctx.grasp_pose[grasp]}
        for a, (g, qa) in (others or {}).items():
            configs[a] = qa
            holding[a] = ctx.grasp_pose[g]
        wc = ctx.wc

        def valid(q: np.ndarray) -> bool:
            configs[arm] = q
            return wc.state_valid(configs, pose, holding)

        def solve(seed: np.ndarray | None) -> np.ndarray | None:
            q = wc.kinematics.ik(arm, target, rng, seed_q=seed, restarts=restarts, accept=valid)
            if q is not None and not invariant:
                self.lines.mark_query_config(q)
            return q

        q = solve(seed_q)
        if not invariant and not pose_key.in_air and q is not None and not self.has_lines(arm, q, grasp):
            # The object rests at the query's poses: it is lifted off / lowered onto them and
            # the hand backs off along the approach axis.  An IK branch without those straight
            # lines can never be used there, so try other branches (random seeds) first.
            first = q
            for _ in range(QUERY_IK_BRANCHES):
                q = solve(wc.sample_config(arm, rng))
                if q is not None and self.has_lines(arm, q, grasp):
                    break
            else:
                q = first
        cache[key] = q
        return q

    def has_lines(self, arm: str, q: np.ndarray, grasp: int) -> bool:
        """The lift and retreat Cartesian lines exist from ``q`` holding with ``grasp``."""
        return self.lines.line(arm, q, LIFT, self.ctx.grasp_pose[grasp]) is not None and \
            self.lines.line(arm, q, RETREAT, None) is not None

    def near_seed(self, arm: str, pose_key: PoseKey, grasp: int | None = None) -> np.ndarray:
        """An IK seed for ``arm`` at a pose: for the query's poses, its precomputed
        configuration for the same grasp at the nearest stable pose that has one; for a
        handoff, the arm's configuration there; for a stable pose, a precomputed grasp of the
        arm there; else home."""
        poses = self.poses
        if poses.is_query_pose(pose_key) and not pose_key.in_air and grasp is not None:
            near = self._grasp_seeds.get((arm, grasp))
            if near:
                p = poses.pose_of(pose_key).position
                return min(near, key=lambda t: float(np.linalg.norm(t[0] - p)))[1]
        if isinstance(pose_key, HandoffKey):
            h = poses.handoffs[pose_key.index]
            if h.holds(arm):
                return Poses.handoff_config(h, arm)
        elif isinstance(pose_key, StableKey):
            pre = poses.stable[pose_key.index].grasps.get(arm, [])
            if pre:
                return np.asarray(pre[0].q, float)
        return self.ctx.home[arm]

    def grasp_confs(self, arm: str, pose_key: PoseKey) -> list[tuple[int, np.ndarray]]:
        """(grasp index, q) for ``arm`` at a pose: precomputed ones for stable poses and
        handoffs, the grasp family by IK online for the query's start and goal poses."""
        poses = self.poses
        key = (arm, pose_key)
        cache = self._confs_query if poses.is_query_pose(pose_key) else self._confs_shared
        if key in cache:
            return cache[key]
        out: list[tuple[int, np.ndarray]] = []
        if isinstance(pose_key, StableKey):
            out = [(ag.grasp, np.asarray(ag.q, float)) for ag in poses.stable[pose_key.index].grasps.get(arm,
                                                                                                         [])]
        elif isinstance(pose_key, HandoffKey):
            carrier, gc = pose_key.carrier, pose_key.grasp
            h = poses.handoffs[pose_key.index]
            qc = Poses.handoff_config(h, carrier)
            if arm == carrier:
                out = [(gc, qc)]
            elif gc == Poses.handoff_grasp(h, carrier) and h.holds(arm):
                out = [(Poses.handoff_grasp(h, arm), Poses.handoff_config(h, arm))]  # as precomputed
            else:
                out = self.family_ik(arm, pose_key, {carrier: (gc, qc)}, exclude={gc})
        else:
            out = self.family_ik(arm, pose_key, None)
            if not out and pose_key in (START_POSE, GOAL_POSE) and self.query_ik_restarts > self.ik_restarts:
                out = self._retry_unreached(arm, pose_key)
        cache[key] = out
        return out

    def _retry_unreached(self, arm: str, pose_key: PoseKey) -> list[tuple[int, np.ndarray]]:
        """The grasp family at a query pose where ``arm`` found none, again with four times
        the cell's restart count, before it is called unreachable: random seeds rarely
        converge at the edge of the workspace (at seed-3 query 4 of shelves, 8 restarts find
        the left arm's grasps about half of the time)."""
        saved = self.ik_restarts
        self.ik_restarts = 4 * self.query_ik_restarts
        try:
            for g in self.ctx.grasp_pose:
                if self._ik_query.get((arm, pose_key, g), 0) is None:
                    del self._ik_query[(arm, pose_key, g)]
            return self.family_ik(arm, pose_key, None)
        finally:
            self.ik_restarts = saved

    def family_ik(self, arm: str, pose_key: PoseKey, others: GraspOption | None,
                  exclude: Collection[int] = frozenset(),
                  limit: int | None = None, order: Sequence[int] | None = None) -> list[tuple[int,
                                                                                              np.ndarray]]:
        """IK over the grasp family (reachable grasps only), in ``order`` (default: by index),
        at most ``limit`` found.  A grasp approaching along (nearly) the same direction as a
        grasp another arm holds (``others``) is skipped: both hands would occupy the same
        side of the object."""
        grasp_pose = self.ctx.grasp_pose
        pose = self.poses.pose_of(pose_key)
        held_axes = [grasp_pose[g].matrix()[:3, 2] for g, _ in (others or {}).values()]
        out = []
        for g in (sorted(grasp_pose) if order is None else order):
            if g in exclude:
                continue
            if held_axes and any(float(ax @ self._approach_axis[g]) > 0.5 for ax in held_axes):
                continue
            if not self.grasp_in_reach(arm, pose, g):
                continue  # out of reach: skip the IK
            q = self.ik(arm, pose_key, g, self.near_seed(arm, pose_key, g), others)
            if q is not None:
                out.append((g, q))
                if limit is not None and len(out) >= limit:
                    break
        return out

    def held_conf(self, arm: str, pose_key: PoseKey, grasp: int, seed_q: np.ndarray) -> np.ndarray | None:
        """A configuration of ``arm`` holding with ``grasp`` at ``pose_key``: a precomputed one
        with that grasp when there is one, else IK online (cached)."""
        for g, q in self.grasp_confs(arm, pose_key) if isinstance(pose_key, StableKey) else ():
            if g == grasp:
                return q
        if pose_key in (START_POSE, GOAL_POSE):
            for g, q in self.grasp_confs(arm, pose_key):
                if g == grasp:
                    return q
            return None
        if not self.grasp_in_reach(arm, self.poses.pose_of(pose_key), grasp):
            return None  # out of reach: no IK
        return self.ik(arm, pose_key, grasp, seed_q)

    def sample_grasp_option(self, arm_set: ArmSet, pose_key: PoseKey) -> GraspOption | None:
        """One grasp configuration per arm of ``arm_set`` at ``pose_key``, uniformly at random
        among the feasible ones.  For one receiving arm at a handoff pose whose grasps are not
        precomputed: the family in a random order (the query's generator), IK until the first
        feasible grasp (the first feasible of a uniform permutation is uniform over the
        feasible ones), instead of IK over the whole family.  The permutation is drawn every
        time, so the generator's use does not depend on what is cached."""
        rng = self.ctx.rng
        if len(arm_set) == 1 and isinstance(pose_key, HandoffKey):
            (arm,) = arm_set
            carrier, gc = pose_key.carrier, pose_key.grasp
            h = self.poses.handoffs[pose_key.index]
            precomputed = gc == Poses.handoff_grasp(h, carrier) and h.holds(arm)
            # with prefer_goal_grasps, a precomputed receiving grasp the goal does not admit
            # gives way to one it admits (IK at the handoff pose), when there is one
            goal_ik = precomputed and self.prefer_goal_grasps and \
                Poses.handoff_grasp(h, arm) not in self.goal_grasps(arm)
            if arm != carrier and (not precomputed or goal_ik):
                grasps = sorted(self.ctx.grasp_pose)
                order = self._goal_grasps_first(arm, [grasps[j] for j in rng.permutation(len(grasps))])
                if goal_ik:
                    order = [g for g in order if g in self.goal_grasps(arm)]
                found = self.family_ik(arm, pose_key, {carrier: (gc, Poses.handoff_config(h, carrier))},
                                       exclude={gc}, limit=1, order=order)
                if found or not precomputed:
                    return {arm: found[0]} if found else None
        options = self.set_grasp_options(arm_set, pose_key)
        if not options:
            return None
        pick = options[int(rng.integers(len(options)))]
        if self.prefer_goal_grasps and not self._goal_compatible({a: g for a, (g, _) in pick.items()}):
            good = [o for o in options if self._goal_compatible({a: g for a, (g, _) in o.items()})]
            if good:
                pick = good[int(rng.integers(len(good)))]
        return pick

    def goal_grasps(self, arm: str) -> frozenset[int]:
        """The grasps with which ``arm`` can hold the object at the goal pose (memoised:
        candidate ordering asks for every candidate; grasp_confs caches the IK itself)."""
        got = self._goal_grasps.get(arm)
        if got is None:
            got = self._goal_grasps[arm] = frozenset(g for g, _ in self.grasp_confs(arm, GOAL_POSE))
        return got

    def _goal_compatible(self, holding: dict[str, int]) -> bool:
        return bool(holding) and all(g in self.goal_grasps(a) for a, g in holding.items())

    def admits_new_grasps(self, before: dict[str, int], after: dict[str, int]) -> bool:
        """Whether the goal admits every grasp that changes from ``before`` to ``after`` (and
        one does).  Only the changed grasps count: in a handoff regrasp the arm that keeps
        holding may be one that never reaches the goal."""
        return self._goal_compatible({a: g for a, g in after.items() if before.get(a) != g})

    def _goal_grasps_first(self, arm: str, order: list[int]) -> list[int]:
        if not self.prefer_goal_grasps:
            return order
        good = self.goal_grasps(arm)
        return [g for g in order if g in good] + [g for g in order if g not in good]

    def set_grasp_options(self, arm_set: ArmSet, pose_key: PoseKey) -> list[GraspOption]:
        """Every combination of one grasp configuration per arm of ``arm_set`` at a pose."""
        per_arm = [self.grasp_confs(a, pose_key) for a in arm_set]
        if any(not p for p in per_arm):
            return []
        combos = []
        for choice in itertools.product(*per_arm):
            if len(arm_set) > 1 and len({g for g, _ in choice}) < len(choice):
                continue  # two arms cannot take the same grasp
            combos.append(dict(zip(arm_set, choice)))
        return combos

    def reachable_sets(self, pose_key: PoseKey) -> list[ArmSet]:
        """Stable states' arm sets with at least one grasp for every arm at the pose."""
        return [s.arm_sets[0] for s in self.ctx.automaton.stable_states
                if self.set_grasp_options(s.arm_sets[0], pose_key)]

    def precompute(self, progress: Callable[[int, int], None] | None = None) -> None:
        """Fill the task-invariant caches (the context's ``shared``): every arm's held-grasp IK
        at every precomputed stable pose, every receiving arm's grasp family at every handoff
        pose a carrier grasp gives, and the Cartesian retreat / lift lines of all those grasp
        configurations.  Independent of any query (the query's poses are not touched)."""
        ctx, poses, lines = self.ctx, self.poses, self.lines
        jobs: list[tuple[str, object]] = []
        for i in sorted(poses.stable):
            for arm in ctx.arms:
                jobs.append(("stable", (arm, i)))
        for h in sorted(poses.handoffs.values(), key=lambda h: h.index):
            members = [ag.arm for ag in (*h.first, *h.second)]
            for carrier in members:
                for gc in sorted(ctx.grasp_pose):
                    jobs.append(("handoff", (h, carrier, gc, [a for a in members if a != carrier])))
        for n, (kind, job) in enumerate(jobs):
            if kind == "stable":
                arm, i = job
                pk = StableKey(i)
                pose = poses.stable[i].pose
                for g in sorted(ctx.grasp_pose):
                    if not self.grasp_in_reach(arm, pose, g):
                        continue
                    q = self.held_conf(arm, pk, g, ctx.home[arm])
                    if q is not None:
                        lines.line(arm, q, RETREAT, None)
                        lines.line(arm, q, LIFT, ctx.grasp_pose[g])
            else:
                h, carrier, gc, receivers = job
                pk = HandoffKey(h.index, carrier, gc)
                for arm in receivers:
                    for _, q in self.grasp_confs(arm, pk):
                        lines.line(arm, q, RETREAT, None)
                lines.line(carrier, Poses.handoff_config(h, carrier), RETREAT, None)
            if progress is not None:
                progress(n + 1, len(jobs))


__all__ = ["GraspOption", "GraspSolver", "QUERY_IK_BRANCHES"]
