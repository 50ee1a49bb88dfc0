"""The ROS-free planning core behind /gmam/plan_manipulation: requests in, plans out.

:class:`Planner` holds one cell's workcell, automaton and preprocessing artifacts and answers
:class:`~.request.PlanningRequest`s with a :class:`PlanResult`.  Every request is validated
first (:class:`~.request.RequestValidator`, each error naming its field); the search receives
only the validated query.  No input makes :meth:`Planner.plan` raise (unexpected failures come
back as INTERNAL_ERROR).

After validation, reachability (UNREACHABLE): some k-arm set has a collision-free IK grasp at
the start pose, and some k-arm set at the goal pose; arms away from home can get there
(:meth:`~gmam_planner.search.find_path.FindPath.homing`).  Then the method's search runs:
G_MAM's Algorithm 2 (:class:`~gmam_planner.search.gmam.GmamSearch`) or Random-MMP
(:class:`~gmam_planner.baselines.random_mmp.RandomMMP`) over the same primitives.
"""
from __future__ import annotations

import logging
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..automaton import Automaton, build_automaton
from ..baselines.online_transitions import OnlineExpander
from ..baselines.random_mmp import RandomMMP
from ..cell.geometry import Pose
from ..cell.model import Cell, check_planned_k
from ..motion.roadmap import RoadmapGraph, RoadmapPlanner
from ..motion.rrt_connect import DEFAULT_SAMPLES as RRT_SAMPLES
from ..motion.rrt_connect import RRTConnectPlanner
from ..preprocessing.artifacts import Artifacts
from ..preprocessing.cache import cache_key, cache_root
from ..search import warm_cache
from ..search.assembly import assemble
from ..search.context import QueryContext, SearchSettings
from ..search.expansion import Expander
from ..search.gmam import GmamSearch, Progress
from ..search.heuristic import AutomatonHeuristic
from ..search.keys import GOAL_POSE, START_POSE
from ..search.query import CancelFlag, Deadline, Query, SearchTimeout
from ..status import Status
from ..trajectory.plan import METHODS, Plan, PlanStatistics, Trajectory
from ..trajectory.timing import workcell_joint_names
from ..world.workcell import Workcell, away_from_home
from .request import PlanningRequest, RequestError, RequestValidator, ValidatedRequest

FALLBACK_SAMPLES = 500  # RRT-Connect budget where the roadmap fails at the query's poses

logger = logging.getLogger(__name__)


@dataclass
class PlanResult:
    status: Status
    message: str
    plan: Plan | None = None
    # The search's statistics, also when it failed (timeout, exhausted).
    statistics: PlanStatistics | None = None

    @property
    def success(self) -> bool:
        return self.status == Status.SUCCESS


class Planner:
    """One cell's planning service without ROS (see the module docstring)."""

    def __init__(self, cell: Cell, workcell: Workcell, automaton: Automaton, artifacts: Artifacts,
                 per_edge: int = 2, goal_bias: float = 0.1, rrt_samples: int = RRT_SAMPLES):
        check_planned_k(cell)
        self.cell, self.wc, self.automaton, self.artifacts = cell, workcell, automaton, artifacts
        self.per_edge, self.goal_bias, self.rrt_samples = per_edge, goal_bias, rrt_samples
        self.graphs = {a: RoadmapGraph(artifacts.roadmaps[a]) for a in cell.arms}
        # RRT-Connect where the roadmap finds no route at the query's own poses; seeded by the
        # cell, so its routes, like the roadmap's, are the same in every query
        self.fallback = RRTConnectPlanner.for_workcell(workcell, cell.preprocessing.seed, FALLBACK_SAMPLES)
        # the home configurations the roadmaps were built with
        self.home = {a: np.asarray(artifacts.home.get(a, workcell.home(a)), dtype=float) for a in cell.arms}
        # Random-MMP explores the full set of transitions: complete SIGs, no pruning.
        self.full_automaton = build_automaton(cell.arms, cell.k, None, None)
        # task-invariant online results shared by every query (see search.grasps, search.cartesian)
        self.shared: dict = {}
        self.warm_complete = False  # shared holds a full warm-up (computed or loaded)
        self.warm_source: str | None = None  # "loaded" | "computed" after warm_up()
        self.warm_saved = False  # warm_up() wrote the warm cache
        self._artifacts_digest: str | None = None

    @property
    def validator(self) -> RequestValidator:
        """The request checks against the cell as it is now (its run-time settings may change)."""
        return RequestValidator(self.cell, self.wc, self.artifacts, self.home)

    def resting_surface(self, pose: Pose) -> tuple[str | None, str]:
        """The support surface the object rests on at ``pose``, or (None, why not)."""
        return self.validator.resting_surface(pose)

    # ---- warm start ----------------------------------------------------------------------

    def warm_cache_dir(self, cache_dir: str | Path | None = None) -> Path:
        """Where the warm cache lives: ``cache_dir``, else the cell's ``preprocessing.cache_dir``
        (next to the preprocessing artifacts)."""
        return cache_root(self.cell, cache_dir)

    def warm_cache_path(self, cache_dir: str | Path | None = None) -> Path:
        """The manifest of this planner's warm cache entry (it may not exist)."""
        return warm_cache.manifest_path(self.warm_cache_dir(cache_dir), cache_key(self.cell), self.artifacts,
                                        digest=self._digest())

    def _digest(self) -> str:
        if self._artifacts_digest is None:
            self._artifacts_digest = warm_cache.artifacts_digest(self.artifacts)
        return self._artifacts_digest

    def load_warm_cache(self, cache_dir: str | Path | None = None) -> "warm_cache.WarmCache | None":
        """Merge the on-disk warm cache (see :mod:`gmam_planner.warm_cache`) into :attr:`shared`;
        returns it, or None when there is no usable entry (missing, corrupted, stale: logged)."""
        found = warm_cache.load(self.warm_cache_dir(cache_dir), cache_key(self.cell), self.artifacts,
                                digest=self._digest())
        if found is not None:
            for name, entries in found.shared.items():
                self.shared.setdefault(name, {}).update(entries)
            self.warm_complete = self.warm_complete or found.complete
        return found

    def save_warm_cache(self, cache_dir: str | Path | None = None) -> Path:
        """Write the task-invariant part of :attr:`shared` to disk atomically (marked complete
        only after a full :meth:`warm_up`); returns the manifest path."""
        return warm_cache.save(self.warm_cache_dir(cache_dir), cache_key(self.cell), self.artifacts,
                               self.shared,
                               complete=self.warm_complete, digest=self._digest())

    def warm_up(self, progress: Callable[[int, int], None] | None = None, cache_dir: str | Path | None = None,
                use_cache: bool = True) -> float:
        """Fill :attr:`shared` with the task-invariant online work (IK of held grasps at stable
        poses and of receiving grasps at handoff poses, Cartesian approach/retreat/lift lines),
        so queries do not pay for it; returns the seconds it took.  With ``use_cache`` a
        complete warm cache in ``cache_dir`` (default: next to the preprocessing artifacts) is
        loaded instead, and a computed one is saved there.  ``warm_source`` says which
        ("loaded" / "computed"), ``warm_saved`` whether it was written.  Optional: without
        it the same results are computed lazily (and kept) by the first queries; plans are
        the same either way."""
        t0 = time.monotonic()
        if use_cache and not self.warm_complete:
            found = self.load_warm_cache(cache_dir)
            if found is not None and found.complete:
                self.warm_source = "loaded"
                return time.monotonic() - t0
        if not self.warm_complete:
            self._precompute(progress)
            self.warm_complete = True
            self.warm_source = "computed"
            if use_cache:
                try:
                    self.save_warm_cache(cache_dir)
                    self.warm_saved = True
                except OSError as exc:
                    logger.warning("could not write the warm cache in %s: %s",
                                   self.warm_cache_dir(cache_dir), exc)
        return time.monotonic() - t0

    def _precompute(self, progress: Callable[[int, int], None] | None = None) -> None:
        sp = self.artifacts.stable_poses[0].pose if self.artifacts.stable_poses else None
        if sp is None:
            return
        rng = np.random.default_rng(0)  # unused by task-invariant work (key-seeded)
        ex = Expander(self._context(Query(sp, sp), rng, Deadline(1e9), prefer_goal_grasps=False,
                                    query_ik_restarts=None), RoadmapPlanner(self.graphs))
        try:
            ex.grasps.precompute(progress)
        finally:
            self.wc.set_configs(self.home)

    def _context(self, query: Query, rng: np.random.Generator, deadline: Deadline,
                 automaton: Automaton | None = None,
                 prefer_goal_grasps: bool = False, query_ik_restarts: int | None = None,
                 child_candidates: int = 1) -> QueryContext:
        settings = SearchSettings(per_edge=self.per_edge, ik_restarts=min(4,
                self.cell.preprocessing.ik_restarts),
                                  query_ik_restarts=query_ik_restarts, prefer_goal_grasps=prefer_goal_grasps,
                                  child_candidates=child_candidates)
        return QueryContext(self.cell, self.wc, automaton or self.automaton, self.artifacts, query, rng,
                            deadline,
                            settings, self.shared)

    # ---- planning ------------------------------------------------------------------------

    def plan(self, request: PlanningRequest, progress: Callable[[Progress], None] | None = None,
             cancel: CancelFlag | None = None) -> PlanResult:
        """Answer ``request``.  ``progress`` gets G_MAM's :class:`~gmam_planner.search.gmam.Progress`
        at every better plan and at least every 0.5 s; setting ``cancel`` (a
        ``threading.Event``) stops the search, which then returns its best plan so far."""
        t0 = time.monotonic()
        if not isinstance(request, PlanningRequest):
            return PlanResult(Status.INVALID_REQUEST,
                              f"request: expected a PlanningRequest, got {type(request).__name__}")
        try:
            return self._plan(self.validator.validate(request), progress, cancel)
        except RequestError as exc:
            return PlanResult(Status.INVALID_REQUEST, str(exc))
        except SearchTimeout as exc:
            # The time went to the query poses' grasps; no search step ran.
            stats = PlanStatistics(search_time=time.monotonic() - t0, method=request.method or "gmam")
            if exc.cancelled:
                return PlanResult(Status.CANCELED, "cancelled before the search started", statistics=stats)
            return PlanResult(Status.TIMEOUT, "timed out before the search started", statistics=stats)
        except Exception as exc:  # noqa: BLE001 - must not crash on any input
            tb = traceback.format_exc(limit=3)
            return PlanResult(Status.INTERNAL_ERROR, f"internal error: {exc!r}\n{tb}")
        finally:
            try:
                self.wc.set_configs(self.home)
            except Exception:  # noqa: BLE001
                pass

    def expander(self, query: Query, method: str = "gmam", seed: int = 0, deadline: Deadline | None = None
                 ) -> Expander:
        """The expansion of ``query`` with ``method``'s motion planners and settings, as
        :meth:`plan` searches it (for a program that inspects a search's nodes and motions)."""
        motion, fallback = RoadmapPlanner(self.graphs), self.fallback
        if method in ("random_mmp", "random_mmp_online"):
            motion, fallback = RRTConnectPlanner.for_workcell(self.wc, seed, self.rrt_samples), None
        rng = np.random.default_rng(seed % (2 ** 63))
        ctx = self._context(query, rng, deadline or Deadline(self.cell.planner.timeout),
                            self.automaton if method == "gmam" else self.full_automaton,
                            prefer_goal_grasps=method == "gmam",
                            query_ik_restarts=self.cell.preprocessing.ik_restarts,
                            child_candidates=self.cell.planner.child_candidates if method == "gmam" else 1)
        expander = OnlineExpander if method == "random_mmp_online" else Expander
        return expander(ctx, motion, fallback)

    def _plan(self, req: ValidatedRequest, progress: Callable[[Progress], None] | None = None,
              cancel: CancelFlag | None = None) -> PlanResult:
        deadline = Deadline(req.timeout, cancel)
        method, holder = req.method, req.held[0] if req.held else ""
        # online query resolution starts here: the search time includes the IK of the grasps
        # at the query's own start and goal poses (about 1 s for the shelves cell), which no
        # preprocessing or warm cache can do ahead of the query
        t_query, checks_query = time.monotonic(), self.wc.checks
        query = Query(req.start, req.goal, req.tolerance, held=req.held, start_rests=req.start_rests)
        ex = self.expander(query, method, req.seed, deadline)
        # the holding arm's set, else those that can grasp the resting object
        start_sets = [(holder,)] if holder else ex.grasps.reachable_sets(START_POSE)
        if not start_sets:
            return PlanResult(Status.UNREACHABLE, "object_start: no k-arm set has a collision-free grasp "
                                                  "(IK over the grasp family) at the start pose")
        goal_sets = ex.grasps.reachable_sets(GOAL_POSE)
        if not goal_sets:
            return PlanResult(Status.UNREACHABLE, "object_goal: no k-arm set has a collision-free grasp "
                                                  "(IK over the grasp family) at the goal pose")
        away = [a for a in away_from_home(req.configs, self.home) if a != holder]
        if away:
            homing = ex.find.homing(req.configs)
            if homing is None:
                return PlanResult(Status.UNREACHABLE, "start_state: no collision-free motion brings the arms "
                                                      f"{', '.join(away)} home, "
                                                      "one at a time with the others standing still")
            ex.find.prelude = [homing]
        if not holder and req.start.distance(req.goal) <= req.tolerance and \
                req.start.angle(req.goal) <= query.angle_tolerance:
            # every plan ends with the arms home: here that is all there is to do
            plan = assemble(ex, (ex.start_node(), [])).plan if away else \
                self._empty_plan(req.start, method, req.configs)
            plan.statistics.method = method
            plan.statistics.search_time = time.monotonic() - t_query
            return PlanResult(Status.SUCCESS, "the object already rests at the goal", plan)
        if method == "gmam":
            search = GmamSearch(ex, AutomatonHeuristic(ex, goal_sets, start_sets),
                                planning_time=req.planning_time,
                                lazy=self.cell.planner.lazy_search, progress=progress)
        else:
            search = RandomMMP(ex, goal_bias=self.goal_bias, method=method)
        result = search.run(t0=t_query, checks0=checks_query)
        return PlanResult(result.status, result.message, result.plan if result.status == Status.SUCCESS
                          else None,
                          result.statistics)

    def _empty_plan(self, pose: Pose, method: str, configs: dict[str, np.ndarray]) -> Plan:
        """Nothing to do: one trajectory point, the arms where they are."""
        arms = list(self.cell.arms)
        q = np.concatenate([configs[a] for a in arms])[None, :]
        traj = Trajectory(workcell_joint_names(self.wc, arms), np.zeros(1), q,
                          np.array([pose.as_list()]), [""])
        return Plan([], traj, PlanStatistics(method=method))


__all__ = ["METHODS", "PlanResult", "Planner"]
