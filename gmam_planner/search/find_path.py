"""Find_Path (Alg. 2's motion query): the motion of one transition, arm by arm.

:meth:`FindPath.find_path` plans the arms that move one after another with the motion planner
(G_MAM's per-arm PRM* roadmaps, or RRT-Connect for Random-MMP; where it finds no route for a
transition at the query's own start or goal pose, the ``fallback`` planner is tried: those IK
configurations are not roadmap vertices), checking every edge ONLINE at the search's resolution
(0.05 rad) against the other arms (standing still) and the object (resting, held still by
others, or carried by the moving arm) (:mod:`.edge_checks`).  The moving arm's hand may touch
the object only at a grasp configuration it holds the object in.  Costs are durations
(seconds, :mod:`gmam_planner.trajectory.timing`).  The object is only released at a stable
pose or while another set holds it.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from ..automaton import stable_name
from ..cell.geometry import Pose
from ..motion.interface import EdgeValid, MotionPlanner
from ..motion.routes import shortcut as shortcut_route
from ..trajectory.timing import MotionSegment, path_duration
from ..util.caches import BoundedCache
from ..world.workcell import away_from_home
from .cartesian import LIFT, RETREAT, CartesianLines
from .context import QueryContext
from .edge_checks import EdgeChecks
from .keys import GOAL_POSE, START_POSE, config_key, pose_key_bytes
from .nodes import START, Candidate, Node, Transition
from .poses import Poses

# rad, the search's step along the straight Cartesian lines (hands close to the object); the
# returned plan's lines are checked again at planner.check_resolution when that is finer
LINE_RESOLUTION = 0.01
MOTION_CACHE_ENTRIES = 100_000  # about 3 KB each (measured on shelves): bounds a long-running node

# what each reason of a failed single-arm motion (``FindPath.fail_reasons``) means
MOTION_FAILURES = {
    "retreat IK": "no straight line onto or off a grasp",
    "lift IK": "no straight lift off or onto a surface",
    "retreat collision": "the straight line onto or off a grasp collides",
    "lift collision": "the straight lift collides",
    "goal collision": "the arm's end configuration collides",
    "roadmap": "no collision-free roadmap route",
    "roadmap carrying": "no collision-free roadmap route carrying the object",
}


class FindPath:
    """One transition's motion: each moving arm's route, checked online."""

    def __init__(self, ctx: QueryContext, poses: Poses, lines: CartesianLines, motion: MotionPlanner,
                 fallback: MotionPlanner | None = None):
        self.ctx, self.poses, self.lines = ctx, poses, lines
        self.motion, self.fallback = motion, fallback
        self.edges = EdgeChecks(ctx)
        # the step of the straight Cartesian lines and of the final verification
        self.fine_resolution = ctx.cell.planner.check_resolution
        # one arm's motion by its whole geometry: see find_path's run()
        self._motion_cache: dict[tuple, tuple] = ctx.shared.setdefault("motion",
                                                                       BoundedCache(MOTION_CACHE_ENTRIES))
        self.motion_cache_hits = 0
        self.fine_replans = 0
        self._fine_mode = False
        self._fallback_on = False
        self.calls = 0
        self.failures = 0
        self.fail_reasons: Counter = Counter()
        self.attempts_by_edge: Counter = Counter()
        self.fail_by_edge: Counter = Counter()
        # transitions before the search's start node: the arms' way home (Planner, homing)
        self.prelude: list[Transition] = []

    def lower_bound(self, parent: Node, child: Node) -> float:
        """A lower bound of the transition's cost (s): every moving arm's straight joint-space
        motion at its velocity limits, one arm after another (a route is never shorter in the
        max-over-joints time than the straight line between its ends)."""
        vmax = self.ctx.vmax
        return sum(float(np.max(np.abs(child.configs[a] - parent.configs[a]) / vmax[a]))
                   for a in self.ctx.arms)

    def home_bound(self, node: Node) -> float:
        """A lower bound of what any plan from ``node`` still costs (s): every plan ends with
        every arm at home, one arm moving at a time, no faster than its straight line."""
        vmax, home = self.ctx.vmax, self.ctx.home
        return sum(float(np.max(np.abs(node.configs[a] - home[a]) / vmax[a])) for a in self.ctx.arms)

    def verify(self, node: Node) -> bool:
        """Re-plan ``node``'s transition from its parent with the routes also checked at
        ``fine_resolution`` (planner.check_resolution, the plan checker's step; the search
        itself checks them at its resolution, which can step over a grazing contact).  The
        search calls this for the transitions of a plan it is about to return.  On success the
        node's transition is replaced by the verified one (the same routes unless a graze forced
        another, then shortcut: :func:`gmam_planner.motion.routes.shortcut`) and True is
        returned; False means no fine-checked motion exists."""
        old = node.transition
        if old is None or old.verified:
            return True
        t = self.fine_transition(node.parent, node, old)
        if t is None:
            return False
        node.transition = t
        return True

    def fine_transition(self, parent: Node, child: Node, like: Candidate | Transition) -> Transition | None:
        """Find_Path with the routes also checked at ``fine_resolution`` (see :meth:`verify`),
        described like ``like`` (its kind, edge type, arms and comment) and marked verified."""
        self._fine_mode = True
        try:
            t = self.find_path(parent, child)
        finally:
            self._fine_mode = False
        if t is None:
            return None
        t.kind, t.edge_type, t.arms, t.comment = like.kind, like.edge_type, tuple(like.arms), like.comment
        t.verified = True
        return t

    def find_path(self, parent: Node, child: Node) -> Transition | None:
        """Plan the motion from ``parent`` to ``child`` arm by arm (see the module docstring).

        Order: arms that release (they go home), then arms that regrasp, then the carriers
        (object attached), then arms that grasp.  Returns the :class:`Transition` (its
        ``kind``/comment are filled in by the caller's candidate) or None.
        """
        ctx = self.ctx
        arms, grasp_pose = ctx.arms, ctx.grasp_pose
        self.calls += 1
        ph, ch = parent.holding, child.holding
        moved = [a for a in arms if config_key(parent.configs[a]) != config_key(child.configs[a])]
        release = [a for a in moved if a in ph and a not in ch]
        carriers = [a for a in moved if a in ph and a in ch and ph[a] == ch[a]]
        regrasp = [a for a in moved if a in ph and a in ch and ph[a] != ch[a]]
        grasp = [a for a in moved if a not in ph and a in ch]
        others = [a for a in moved if a not in ph and a not in ch]
        object_moves = parent.pose_key != child.pose_key
        if others or (object_moves and not carriers) or len(carriers) > 1:
            self.failures += 1
            return None  # k > 1 transfers: closed chain, not supported by decoupled roadmaps
        if carriers and (regrasp or any(a in ch and a not in carriers and a in ph for a in arms
                                        if a not in moved)):
            # a non-moving co-holder would be dragged along
            self.failures += 1
            return None
        parent_pose, child_pose = self.poses.pose_of(parent.pose_key), self.poses.pose_of(child.pose_key)
        current = {a: parent.configs[a].copy() for a in arms}
        holding = dict(ph)
        segments: list[MotionSegment] = []

        def run(arm: str, q_goal: np.ndarray, carry: Pose | None, obj_pose: Pose,
                contact_at: list[tuple[bytes, Pose]], prefix: str | None = None,
                suffix: str | None = None) -> bool:
            """Move ``arm`` from its current configuration to ``q_goal``: an optional straight
            Cartesian prefix (``"retreat"`` off a grasp, ``"lift"`` the carried object off its
            surface), the planner's route, an optional suffix ("approach" a grasp, "lower")."""
            fixed = {a: current[a] for a in arms if a != arm}
            still = {a: grasp_pose[g] for a, g in holding.items() if a != arm}
            # The outcome is a deterministic function of this geometry (no generator is used
            # by the Cartesian lines or the route query), so it is memoised across queries;
            # the planners' cache tags keep motions of different planners (methods) apart
            tag = self.motion.cache_tag + ("+" + self.fallback.cache_tag if self._fallback_on else "")
            key = (tag, self._fine_mode, arm, config_key(current[arm]), config_key(q_goal), prefix, suffix,
                   pose_key_bytes(carry) if carry is not None else None,
                   pose_key_bytes(obj_pose) if carry is None else None,
                   tuple((a, config_key(fixed[a])) for a in sorted(fixed)),
                   tuple((a, pose_key_bytes(still[a])) for a in sorted(still)),
                   tuple((k, pose_key_bytes(g)) for k, g in contact_at))
            memo = self._motion_cache.get(key)
            if memo is None:
                memo = self.arm_motion(arm, current[arm], q_goal, fixed, obj_pose, still, carry, contact_at,
                                           prefix, suffix)
                self._motion_cache[key] = memo
            else:
                self.motion_cache_hits += 1
            wps, why = memo
            if wps is None:
                self.fail_reasons[why] += 1
                return False
            cols = []
            for q in wps:
                full = [current[a] if a != arm else q for a in arms]
                cols.append(np.concatenate(full))
            seg_hold = {a: grasp_pose[g] for a, g in holding.items()}
            if carry is not None:
                seg_hold[arm] = carry
            segments.append(MotionSegment(np.array(cols), seg_hold, None if carry is not None else obj_pose))
            current[arm] = np.asarray(q_goal, float).copy()
            return True

        self._fallback_on = self.fallback is not None and (
            parent.pose_key in (START_POSE, GOAL_POSE) or child.pose_key in (START_POSE, GOAL_POSE))
        resting_parent = self.poses.rests(parent.pose_key)  # the object sits on a surface
        resting_child = self.poses.rests(child.pose_key)

        try:
            # 1. release: only at a stable pose or while another arm keeps holding
            for a in release:
                if not resting_parent and not any(b in holding for b in arms if b != a):
                    return self._fail()
                del holding[a]
                # The start (the grasp) is the current, valid state and is not re-checked;
                # every sample off it must be free of the object.
                if not run(a, child.configs[a], None, parent_pose, [], prefix=RETREAT):
                    return self._fail()
            # 2. regrasp at the same pose
            for a in regrasp:
                g_new = ch[a]
                del holding[a]
                contact = [(config_key(child.configs[a]), grasp_pose[g_new])]
                if not run(a, child.configs[a], None, parent_pose, contact, prefix=RETREAT, suffix=RETREAT):
                    return self._fail()
                holding[a] = g_new
            # 3. carry
            for a in carriers:
                if not run(a, child.configs[a], grasp_pose[holding[a]], parent_pose, [],
                           prefix=LIFT if resting_parent else None, suffix=LIFT if resting_child else None):
                    return self._fail()
            # 4. grasp
            for a in grasp:
                contact = [(config_key(child.configs[a]), grasp_pose[ch[a]])]
                if not run(a, child.configs[a], None, child_pose, contact, suffix=RETREAT):
                    return self._fail()
                holding[a] = ch[a]
        finally:
            ctx.wc.set_configs(parent.configs)
        if not segments:
            return self._fail()
        cost = sum(path_duration(s.positions, ctx.vmax_all) for s in segments)
        return Transition("", "", (), parent.state, child.state, segments, cost)

    def homing(self, start: dict[str, np.ndarray]) -> Transition | None:
        """The motion that brings the arms from ``start`` (every arm's configuration) home, the
        object resting at the query's start: one arm at a time, the others standing still,
        each arm that can go first going first; its routes are checked at ``fine_resolution``
        (the plan's first stage is not re-verified).  None when some arm cannot get home.  An
        arm holding the object (``query.held``) keeps it, and stays where it is."""
        ctx = self.ctx
        arms, home, query = ctx.arms, ctx.home, ctx.query
        held = query.held
        still = {} if held is None else {held[0]: ctx.grasp_pose[held[1]]}
        waiting = [a for a in away_from_home({a: np.asarray(start[a], dtype=float) for a in arms}, home)
                   if a not in still]
        # an arm within AT_HOME of home counts as there, as when no arm is away
        current = {a: np.asarray(start[a] if a in waiting or a in still else home[a], dtype=float).copy()
                   for a in arms}
        segments: list[MotionSegment] = []
        moved: list[str] = []
        self._fine_mode, self._fallback_on = True, self.fallback is not None
        try:
            while waiting:
                for arm in waiting:
                    fixed = {a: current[a] for a in arms if a != arm}
                    wps, _ = self.arm_motion(arm, current[arm], home[arm], fixed, query.start,
                                                 still, None, [], None, None)
                    if wps is not None:
                        break
                else:
                    return None
                cols = [np.concatenate([current[a] if a != arm else q for a in arms]) for q in wps]
                segments.append(MotionSegment(np.array(cols), dict(still), query.start))
                current[arm] = home[arm].copy()
                waiting.remove(arm)
                moved.append(arm)
        finally:
            self._fine_mode, self._fallback_on = False, False
            ctx.wc.set_configs(home)
        cost = sum(path_duration(seg.positions, ctx.vmax_all) for seg in segments)
        state = START if held is None else stable_name((held[0],))
        return Transition("move", "homing", tuple(moved), state, state, segments, cost,
                          f"{', '.join(moved)} to home from the request's start_state")

    def arm_motion(self, arm: str, q_start: np.ndarray, q_goal: np.ndarray, fixed: dict[str, np.ndarray],
                   obj_pose: Pose | None, still: dict[str, Pose], carry: Pose | None,
                   contact_at: list[tuple[bytes, Pose]], prefix: str | None, suffix: str | None
                   ) -> tuple[list[np.ndarray] | None, str | None]:
        """(waypoints, None) of one arm's motion (Cartesian prefix, route, Cartesian suffix),
        or (None, failure reason)."""
        ev = self.edges.checker(arm, fixed, obj_pose, still, carry, contact_at)
        head = [q_start]
        tail = [np.asarray(q_goal, float)]
        if prefix is not None:
            head = self.lines.line(arm, q_start, prefix, carry)
        if suffix is not None:
            rev = self.lines.line(arm, np.asarray(q_goal, float), suffix, carry)
            tail = rev[::-1] if rev is not None else None
        if head is None or tail is None:
            return None, f"{prefix if head is None else suffix} IK"
        # the straight approach / retreat / lift lines move the hand close to the object and
        # to the other hands (handoffs): checked finely, at the plan checker's step when
        # verifying (a finer planner.check_resolution then costs the search little)
        step = self.fine_resolution if self._fine_mode else max(LINE_RESOLUTION, self.fine_resolution)
        fine = self.edges.checker(arm, fixed, obj_pose, still, carry, contact_at, resolution=step,
                                  as_executed=True)
        for name, pieces in ((prefix, head), (suffix, tail)):
            for qa, qb in zip(pieces[:-1], pieces[1:]):
                if not fine(qa, qb):
                    return None, f"{name} collision"
        # where the route must end is checked as a point (a zero-length edge): an edge check
        # samples its far end only, and RRT-Connect checks its goal tree's edges from the
        # goal outwards, so a route could end in a colliding goal (Table query 8 of seed 0,
        # random_mmp_online: an arm released to a home that the other arm's wrist occupies)
        if not fine(tail[0], tail[0]):
            return None, f"{suffix or 'goal'} collision"
        mid = self.route(self.motion, arm, head[-1], tail[0], ev, fine, self._fine_mode)
        if mid is None and self._fallback_on:
            mid = self.route(self.fallback, arm, head[-1], tail[0], ev, fine, self._fine_mode)
        if mid is None:
            return None, "roadmap" + (" carrying" if carry is not None else "")
        return list(head) + list(mid[1:]) + list(tail[1:]), None

    def route(self, planner: MotionPlanner, arm: str, qa: np.ndarray, qb: np.ndarray, ev: EdgeValid,
              fine: EdgeValid, verifying: bool) -> list[np.ndarray] | None:
        """``planner``'s route of ``arm`` from ``qa`` to ``qb`` with the search's checker ``ev``;
        while ``verifying`` a plan, also passing ``fine`` (the check at planner.check_resolution)
        and shortcut (:func:`gmam_planner.motion.routes.shortcut`)."""
        mid = planner.plan_motion((arm,), qa, qb, ev)
        if mid is None or not verifying:
            return mid
        both = lambda a, b: ev(a, b) and fine(a, b)  # noqa: E731  (coarse first: cheaper rejections)
        if not all(fine(a, b) for a, b in zip(mid[:-1], mid[1:])):
            # the route found at the coarse step grazes something between its samples (the
            # final plans are re-checked at the fine step): query again with edges accepted only
            # when they pass both steps
            self.fine_replans += 1
            mid = planner.plan_motion((arm,), qa, qb, both)
        if mid is not None:
            mid = shortcut_route(mid, both)  # the returned plan's routes, from any planner
        return mid

    def _fail(self) -> None:
        self.failures += 1
        return None

    def failure_summary(self, most: int = 3, exhausted: bool = True) -> str:
        """What the search tried and why it failed, for the message of a search that ran out of
        nodes or of time: the counts of the transitions tried and failed, and the ``most``
        frequent reasons of the failed single-arm motions, e.g. ``"2 transitions tried, 2 failed;
        failed motions: 2 x retreat IK (no straight line onto or off a grasp)"``; ``exhausted``: the
        search ran out of nodes (not out of time)."""
        tried, failed = sum(self.attempts_by_edge.values()), sum(self.fail_by_edge.values())
        if not tried:
            return "no transition could be tried (no grasp or pose to go to)" if exhausted else \
                "no transition tried yet"
        text = f"{tried} transition{'s' if tried != 1 else ''} tried, {failed} failed"
        never = sorted(e for e, n in self.attempts_by_edge.items() if self.fail_by_edge[e] == n)
        if never:  # an edge type none of whose transitions worked (the release at the goal, say)
            text += " (every " + ", every ".join(f"{e} tried failed: {self.attempts_by_edge[e]}"
                                                 for e in never) + ")"
        if "release" not in self.attempts_by_edge:  # the last transition of every plan
            text += "; the object never reached the goal pose" + ("" if exhausted else " yet")
        if self.fail_reasons:
            reasons = sorted(self.fail_reasons.items(), key=lambda kv: (-kv[1], kv[0]))[:most]
            text += "; failed motions: " + ", ".join(
                f"{count} x {why}" + (f" ({MOTION_FAILURES[why]})" if why in MOTION_FAILURES else "")
                for why, count in reasons)
        return text

    def transition(self, parent: Node, child: Node, c: Candidate) -> Transition | None:
        """Find_Path plus the candidate's plan-level description."""
        t = self.find_path(parent, child)
        self.attempts_by_edge[c.edge_type] += 1
        if t is None:
            self.fail_by_edge[c.edge_type] += 1
            return None
        t.kind, t.edge_type, t.arms, t.comment = c.kind, c.edge_type, tuple(c.arms), c.comment
        return t


__all__ = ["FindPath", "LINE_RESOLUTION", "MOTION_CACHE_ENTRIES", "MOTION_FAILURES"]
