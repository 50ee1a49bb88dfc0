"""Algorithm 2: the A*-like online search of G_MAM with inflated heuristics (Section IV.B).

::

    v_s.expanded <- 0; v_s.cost <- 0; P <- {v_s}
    while not goal_found:
        u <- peek_min(P)                       # min of cost + (1 + expanded) * h
        for o in expand(u):                    # Expander.children: sampled, new ones only
            path <- Find_Path(u, o)            # FindPath.find_path: per-arm roadmap queries
            if path and u.cost + path.cost < o.cost:
                o.pred <- u; o.heuristic <- (1 + o.expanded) * h(o)
                if o = v_g: goal_found <- true
                update_cost(o)                 # the whole subtree of o
        u.expanded += 1; u.heuristic <- (1 + u.expanded) * h(u); reheap(P)
    return trace_path(v_g)

Nodes are never removed from the open set, except (a practical necessity the paper does not
discuss) a node none of whose children are left untried: expanding it again could never
produce anything, and with h = 0 it would be selected forever.  When every open node is
exhausted the search reports UNREACHABLE.  Priorities are recomputed at each selection (a
linear scan, the "reheap"); ties go to the older node, so the search is deterministic for a
seed.

h(node) is :class:`~.heuristic.AutomatonHeuristic`; the found path becomes a plan in
:mod:`.assembly`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

from ..status import Status
from ..trajectory.plan import PlanStatistics
from .assembly import FoundPlan, SearchResult, assemble, finish, found_cost, unsolved
from .expansion import Expander
from .heuristic import AutomatonHeuristic
from .nodes import Candidate, Node, Transition
from .query import SearchTimeout
from .tree import invalidate, reparent, steps_to, trace, update_cost


def verify_chain(ex: Expander, goal: Node) -> Node | None:
    """Verify the transitions on the path to ``goal`` (FindPath.verify, at
    planner.check_resolution); returns the first node whose transition fails, else None
    (costs updated)."""
    for node in trace(goal)[1:]:
        if not ex.find.verify(node):
            return node
        update_cost(node)
    return None


# h is not admissible: along the best plans of 40 Shelves queries it was 1.33x the cost to go
# at the median and up to 2.13x (c_{U,V} is a C-space path length over the slowest joint's
# limit, while a motion lasts as long as its slowest joint needs).  After the first plan the
# search orders by this share of it, so that it seldom passes a shorter plan by.
REFINE_HEURISTIC_WEIGHT = 0.5
COST_EPS = 1e-6  # s, a plan must be at least this much shorter to count as better
PROGRESS_PERIOD = 0.5  # s, the longest wait between two progress reports


@dataclass(frozen=True)
class Progress:
    """What the search has done so far (the action's feedback)."""

    elapsed: float  # s since the query's start
    expansions: int
    best: FoundPlan | None  # the best plan so far, as it would be returned
    improvements: int  # better plans found after the first

    @property
    def has_plan(self) -> bool:
        return self.best is not None


class GmamSearch:
    """Algorithm 2 on one query, anytime.  ``max_expansions`` (optional) bounds the loop.

    ``lazy`` (not in the paper; G_MAM's default): a child's transition is planned only when the
    child is chosen, not when it is generated, as lazy weighted A* and LazyPRM defer their
    edges.  A generated child enters the open set through a *pending* edge whose cost is a lower
    bound of the transition's (every moving arm's straight joint-space motion at its velocity
    limits, one arm after another).  When the node chosen next is best reached through a pending
    edge, that edge's motion is planned (Find_Path) and the node is reached for real, or the
    edge dropped; only a node reached for real is expanded.  Most generated children are never
    chosen, so most motions are never planned.  With ``lazy`` False every child's motion is
    planned when it is generated, as Alg. 2 does.

    ``planning_time`` (planner.planning_time; not in the paper): seconds from the query's
    start.  0 returns the first verified plan, as Alg. 2 does.  Otherwise the search goes on
    until that time, looking for cheaper plans: it takes the open node of least
    cost + (1 + expanded) * w * h (w = REFINE_HEURISTIC_WEIGHT), every cheaper plan it
    reaches is verified like the first, and the best plan is returned.  It stops early when no
    cheaper plan can exist over its graph: when every open node is exhausted or its cost, plus
    the least time its arms need to get home (a lower bound of what any plan from it still
    costs), is no less than the best plan's.  A search past its timeout, or cancelled
    (``Deadline.cancel``), returns its best plan too.  ``progress`` is called with a
    :class:`Progress` at every better plan and at least every PROGRESS_PERIOD s."""

    method = "gmam"

    def __init__(self, expander: Expander, heuristic: AutomatonHeuristic, max_expansions: int | None = None,
                 shortcut: bool = True, planning_time: float = 0.0, lazy: bool = True,
                 progress: Callable[[Progress], None] | None = None):
        self.ex, self.h, self.max_expansions = expander, heuristic, max_expansions
        self.shortcut = shortcut
        self.planning_time = float(planning_time)
        self.lazy = lazy
        self.progress = progress
        self.expansions = 0
        self.evaluations = 0  # pending edges planned (lazy)

    def _verify(self, goal: Node) -> Node | None:
        return verify_chain(self.ex, goal)

    def run(self, t0: float | None = None, checks0: int | None = None) -> SearchResult:
        """``t0`` / ``checks0``: when the query's online work began (time.monotonic()) and the
        workcell's check count then (default: now); search_time, the planning time and
        collision_checks count from there."""
        ex = self.ex
        t0 = time.monotonic() if t0 is None else t0
        checks0 = ex.ctx.wc.checks if checks0 is None else checks0
        budget_end = t0 + self.planning_time
        stats = PlanStatistics(method=self.method)
        start = ex.start_node()
        start.h = self.h(start)
        open_set: list[Node] = [start]
        exhausted: set[int] = set()
        goal: Node | None = None
        best: FoundPlan | None = None  # the best plan so far, as returned
        bound = math.inf  # the cost over the search's graph of the cheapest verified plan
        w = REFINE_HEURISTIC_WEIGHT
        # lazy: child serial -> its pending edges [(lower bound of the transition, parent, candidate)]
        pending: dict[int, list[tuple[float, Node, Candidate]]] = {}
        lower_bound, home_bound = ex.find.lower_bound, ex.find.home_bound
        last_report = [time.monotonic()]

        def report(now: float) -> None:
            last_report[0] = now
            if self.progress is not None:
                self.progress(Progress(now - t0, self.expansions, best, stats.improvements))

        def tentative(n: Node) -> tuple[float, tuple | None]:
            """n's least cost over its real edge and its pending ones, and the pending edge
            that gives it (None: the real one)."""
            cost, via = n.cost, None
            for edge in pending.get(n.serial, ()):
                c = edge[1].cost + edge[0]
                if c < cost:
                    cost, via = c, edge
            return cost, via

        def reach(u: Node, o: Node, tr: Transition) -> Node | None:
            """o reached from u by tr; returns a goal node this reaches (below o), if any."""
            reparent(o, u, tr)
            found = None
            # o may bring back a subtree cut off by a failed verification, and with it a goal
            # node reached before: that counts as found
            for m in update_cost(o):
                if ex.is_goal(m) and (found is None or m.cost < found.cost) and m.cost < bound - COST_EPS:
                    found = m
            return found

        def enter(o: Node) -> None:
            if o.serial not in in_open:
                in_open.add(o.serial)
                o.h = self.h(o)  # priority (1 + o.expanded) * h(o) is formed at selection
                open_set.append(o)

        def result() -> SearchResult:
            return finish(ex, best, stats, t0, checks0, self.expansions)

        in_open = {start.serial}
        rejected: set[tuple[int, int]] = set()  # (parent, child) whose motion failed verification

        try:
            while True:
                if goal is not None:
                    bad = self._verify(goal)
                    if bad is None:
                        bound = goal.cost
                        plan = assemble(ex, steps_to(goal), self.shortcut)
                        now = time.monotonic()
                        if best is None:
                            stats.first_plan_time = now - t0
                            stats.first_path_duration = found_cost(ex, steps_to(goal)[1])
                        if best is None or plan.path_duration < best.path_duration - COST_EPS:
                            if best is not None:
                                stats.improvements += 1
                            else:  # from now on the budget's end stops a motion query midway too
                                ex.ctx.deadline.shorten(budget_end)
                            best = plan
                            stats.improve(now - t0, plan.path_duration)
                            report(now)
                    else:
                        rejected.add((bad.parent.serial, bad.serial))
                        invalidate(bad)
                    goal = None
                now = time.monotonic()
                if best is not None and now >= budget_end:
                    return result()
                if now - last_report[0] >= PROGRESS_PERIOD:
                    report(now)
                ex.ctx.deadline.check()
                live = []
                for n in open_set:
                    cost, via = tentative(n)
                    if math.isinf(cost) or (n.serial in exhausted and via is None):
                        continue
                    if best is not None and cost + home_bound(n) >= bound - COST_EPS:
                        continue  # no plan through n can be cheaper: n is out for good
                    live.append((cost, via, n))
                if not live or (self.max_expansions is not None and self.expansions >= self.max_expansions):
                    if best is not None:
                        return result()
                    return unsolved(ex, stats, Status.UNREACHABLE,
                                    f"search space exhausted after {self.expansions} expansions "
                                    f"({len(open_set)} "
                                    f"nodes): no plan over the precomputed poses and grasps; "
                                    f"{ex.find.failure_summary()}", t0, checks0, self.expansions)
                hw = 1.0 if best is None else w  # Alg. 2's priority until the first plan
                cost, via, u = min(live, key=lambda t: (t[0] + (1 + t[2].expanded) * hw * t[2].h,
                                                        t[2].serial))
                if via is not None:  # u is best reached through a pending edge: plan its motion now
                    pending[u.serial].remove(via)
                    _, parent, cand = via
                    self.evaluations += 1
                    tr = ex.find.transition(parent, u, cand)
                    if tr is not None and parent.cost + tr.cost < u.cost:
                        goal = reach(parent, u, tr) or goal
                    continue
                kids = ex.children(u)
                if not kids:
                    exhausted.add(u.serial)
                for o, cand in kids:
                    if (u.serial, o.serial) in rejected:
                        continue
                    if self.lazy:
                        estimate = lower_bound(u, o)
                        if u.cost + estimate < tentative(o)[0]:
                            pending.setdefault(o.serial, []).append((estimate, u, cand))
                            enter(o)
                        continue
                    tr = ex.find.transition(u, o, cand)
                    if tr is None:
                        continue
                    if u.cost + tr.cost < o.cost:
                        enter(o)
                        found = reach(u, o, tr)
                        if found is not None and (goal is None or found.cost < goal.cost):
                            goal = found
                u.expanded += 1
                self.expansions += 1
        except SearchTimeout as exc:
            if best is not None:
                return result()
            status, what = (Status.CANCELED, "cancelled") if exc.cancelled else (Status.TIMEOUT, "timed out")
            return unsolved(ex, stats, status, f"{what} after {ex.ctx.deadline.elapsed():.2f} s "
                                               f"({self.expansions} expansions, {len(open_set)} nodes); "
                                               f"{ex.find.failure_summary(exhausted=False)}",
                            t0, checks0, self.expansions)


__all__ = ["COST_EPS", "GmamSearch", "PROGRESS_PERIOD", "Progress", "REFINE_HEURISTIC_WEIGHT", "verify_chain"]
