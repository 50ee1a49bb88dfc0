"""A found path as a plan: its typed stages, one multi-arm trajectory, and the search's result.

Shared by G_MAM's search and Random-MMP: :func:`solved` completes the statistics, applies
mode-level shortcutting where asked (:mod:`.shortcut`, G_MAM only) and builds the
:class:`~gmam_planner.trajectory.plan.Plan`; :func:`unsolved` is the result of a search that
ran out of time or of nodes.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..status import Status
from ..trajectory.plan import ModeTransition, Plan, PlanStatistics
from ..trajectory.timing import MotionSegment, cell_timing, paper_duration, time_segments
from .expansion import Expander
from .nodes import Node
from .shortcut import shortcut_plan
from .tree import steps_to


@dataclass
class SearchResult:
    status: Status  # SUCCESS, TIMEOUT or UNREACHABLE (the search ran out of nodes)
    message: str
    plan: Plan | None
    statistics: PlanStatistics


def unsolved(ex: Expander, stats: PlanStatistics, status: Status, message: str, t0: float, checks0: int,
             expansions: int) -> SearchResult:
    """The result of a search that found no plan: what it did (its time from ``t0``, its
    expansions, the collision checks since ``checks0``) and why it stopped."""
    stats.search_time = time.monotonic() - t0
    stats.expansions = expansions
    stats.collision_checks = ex.ctx.wc.checks - checks0
    return SearchResult(status, message, None, stats)


def kept_grasp(expander: Expander, state: Node, last: MotionSegment, following: MotionSegment
                ) -> MotionSegment | None:
    """A one-point segment that holds with every arm of ``state``, where one of them grasped
    at the end of the transition into it and lets go at the start of the next (a regrasp or a
    release right after a handoff's grasp).  A segment holds with the arms that hold while it
    runs, so a grasp shows as the next segment's holding it; here neither neighbour does, and
    without this point the trajectory's ``holding`` would never name that arm: no gripper
    close, and the two hands of the handoff not spared by ``collision.arm_clearance``."""
    if not (set(state.holding) - set(last.holding) - set(following.holding)):
        return None
    hold = {a: expander.ctx.grasp_pose[g] for a, g in state.holding.items()}
    return MotionSegment(last.positions[-1:], hold, last.object_pose)


def build_plan(expander: Expander, steps: list, statistics: PlanStatistics) -> Plan:
    """The plan of ``steps`` ((node, transition) pairs from the start, see :func:`steps_to`)."""
    lead: list[MotionSegment] = []
    ctx = expander.ctx
    held = ctx.query.held
    if held is not None and steps:
        # the first point as it is: that arm holds the object (a first release keeps it so)
        first = steps[0][1].segments[0].positions[:1]
        lead.append(MotionSegment(first, {held[0]: ctx.grasp_pose[held[1]]}, ctx.query.start))
    pieces: list[list[MotionSegment]] = []  # each transition's segments
    transitions: list[ModeTransition] = []
    t = 0.0
    for k, (_, tr) in enumerate(steps):
        assert tr is not None
        if k and tr.segments:
            kept = kept_grasp(expander, steps[k - 1][0], pieces[-1][-1], tr.segments[0])
            if kept is not None:
                pieces[-1].append(kept)  # the grasp ends the transition that made it
        pieces.append(list(tr.segments))
        transitions.append(ModeTransition(tr.kind, list(tr.arms), tr.from_state, tr.to_state, t, t + tr.cost,
                                          tr.cost, tr.comment))
        t += tr.cost
    segments = lead + [seg for piece in pieces for seg in piece]
    counts = [len(piece) for piece in pieces]
    lead_count = len(lead)
    statistics.transitions = len(transitions)
    timing = cell_timing(ctx.wc)
    if ctx.cell.planner.overlap_motions:
        return _overlapped_plan(expander, counts, segments, lead_count, transitions, statistics, timing)
    if timing.is_paper_model:
        trajectory = time_segments(ctx.wc, segments)
    else:
        # the stages take the trajectory's own times; their costs stay the search's
        ends: list[float] = []
        trajectory = time_segments(ctx.wc, segments, timing=timing, segment_ends=ends)
        i, start = lead_count, 0.0
        for count, stage in zip(counts, transitions):
            i += count
            end = ends[i - 1] if i else 0.0
            stage.start_time, stage.end_time = start, end
            start = end
    statistics.path_duration = _path_duration(expander, trajectory, segments, timing)
    return Plan(transitions, trajectory, statistics)


def _path_duration(ex: Expander, trajectory, segments: list, timing) -> float:
    """A plan's ``path_duration``: the paper's path quality, which the search's costs add up
    to, whatever timing the trajectory has (the trajectory's own duration in the paper's
    timing, else the paper's timing of the same segments)."""
    return trajectory.duration if timing.is_paper_model else paper_duration(segments, ex.ctx.vmax_all)


def _overlapped_plan(ex: Expander, counts: list[int], segments: list, lead: int,
                     transitions: list[ModeTransition],
                     statistics: PlanStatistics, timing) -> Plan:
    """build_plan with planner.overlap_motions: each arm's motion starts as early during the one
    before as the check allows (:mod:`gmam_planner.overlap`).  A stage runs from its first
    motion's start to its last motion's end, so stages can overlap; their costs stay the
    search's."""
    from ..trajectory.overlap import overlap_segments
    wc = ex.ctx.wc
    joined = overlap_segments(wc, segments, ex.ctx.cell.planner.check_resolution)
    ends: list[float] = []
    times: list[np.ndarray] = []
    trajectory = time_segments(wc, joined.segments, timing=timing, segment_ends=ends, point_times=times)
    statistics.path_duration = _path_duration(ex, trajectory, joined.segments, timing)

    def at(i: int, first: bool) -> float:
        a, lo, b, hi = joined.spans[i]
        if first:
            return (ends[a - 1] if a else 0.0) if lo == 0 else float(times[a][lo])
        return ends[b] if hi == len(times[b]) - 1 else float(times[b][hi])

    i = lead
    for count, stage in zip(counts, transitions):
        first, i = i, i + count
        # its motions can end out of order: one that set off early may finish before the last
        stage.start_time = min(at(j, True) for j in range(first, i))
        stage.end_time = max(at(j, False) for j in range(first, i))
        early = max(joined.leads[first:i], default=0.0)
        if early > 0.0:
            note = f"an arm sets off {early:.2f} s before the motion before it ends"
            stage.comment = f"{stage.comment}; {note}".lstrip("; ")
    return Plan(transitions, trajectory, statistics)


def found_cost(ex: Expander, steps: list) -> float:
    """Seconds of the plan of ``steps`` as found: the arms' way home first, if any, then
    every transition's cost."""
    return sum(tr.cost for tr in [*ex.find.prelude, *(tr for _, tr in steps)])


@dataclass
class FoundPlan:
    """A plan the search found, as it will be returned (shortcut, timed), and how it was found."""

    plan: Plan
    found_transitions: int
    found_path_duration: float
    shortcuts: int = 0

    @property
    def path_duration(self) -> float:
        return self.plan.statistics.path_duration


def assemble(ex: Expander, found: Node | tuple[Node, list], shortcut: bool = False) -> FoundPlan:
    """The plan of ``found``, a goal node or the :func:`steps_to` of one: traced (and, with
    ``shortcut``, shortcut at the level of modes, :mod:`shortcut`) and timed."""
    start, steps = steps_to(found) if isinstance(found, Node) else found
    # the arms' way home from the request's start_state, if any, comes first (not shortcut)
    prelude = [(start, tr) for tr in ex.find.prelude]
    found_transitions, found_path = len(prelude) + len(steps), found_cost(ex, steps)
    shortcuts = 0
    if shortcut:
        steps, shortcuts = shortcut_plan(ex, start, steps)
    plan = build_plan(ex, prelude + steps, PlanStatistics())
    return FoundPlan(plan, found_transitions, found_path, shortcuts)


def finish(ex: Expander, best: FoundPlan, stats: PlanStatistics, t0: float, checks0: int,
           expansions: int) -> SearchResult:
    """The SUCCESS result with ``best``, ``stats`` completed (what the search did, and the
    returned plan's figures)."""
    stats.expansions = expansions
    stats.found_transitions, stats.found_path_duration = best.found_transitions, best.found_path_duration
    stats.shortcuts = best.shortcuts
    stats.transitions = best.plan.statistics.transitions
    stats.path_duration = best.plan.statistics.path_duration
    stats.collision_checks = ex.ctx.wc.checks - checks0
    stats.search_time = time.monotonic() - t0
    best.plan.statistics = stats
    return SearchResult(Status.SUCCESS, f"plan found: {stats.transitions} transitions, "
                                        f"{best.plan.trajectory.duration:.2f} s", best.plan, stats)


def solved(ex: Expander, found: Node | tuple[Node, list], stats: PlanStatistics, t0: float, checks0: int,
           expansions: int, shortcut: bool = False) -> SearchResult:
    """The SUCCESS result of a search whose first plan is its plan (Random-MMP's)."""
    best = assemble(ex, found, shortcut)
    stats.first_plan_time = time.monotonic() - t0
    stats.first_path_duration = best.found_path_duration
    stats.improve(stats.first_plan_time, best.path_duration)
    return finish(ex, best, stats, t0, checks0, expansions)


__all__ = ["FoundPlan", "SearchResult", "assemble", "build_plan", "finish", "found_cost", "kept_grasp",
           "solved",
           "unsolved"]
