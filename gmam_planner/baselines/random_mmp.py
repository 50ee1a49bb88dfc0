"""Random-MMP (Hauser & Ng-Thow-Hing, IJRR 2011), the comparator of Section V.

What follows the original
-------------------------
* A tree of (mode, configuration) nodes rooted at the start.  Each iteration picks a tree
  node at random with a weight that favours nodes expanded fewer times
  (w = 1 / (1 + expansions)), picks a random adjacent mode (an automaton edge of the node's
  state), samples a transition configuration into that mode, plans the single-mode path to
  it, and adds the new node to the tree when the path exists.
* Goal bias: with probability ``goal_bias`` the iteration instead tries a goal-directed
  transition (carry the object to the goal pose, or release it there) from a random tree node
  that offers one.
* No heuristic, no cost-based rewiring: the first path that reaches the goal is returned.
* Method ``random_mmp``: every single-mode motion is planned from scratch by a sampling-based
  planner (:class:`~gmam_planner.rrt.RRTConnect`, seeded by the request's seed), with no
  precomputed roadmap, and the motions of the returned path are shortcut
  (:func:`gmam_planner.routes.shortcut`), as the original post-processes its paths.

What differs (so that the comparison isolates the search, as in the paper's evaluation)
---------------------------------------------------------------------------------------
* Modes: the complete manipulation graph for the cell's k, i.e. G_MAM built with complete
  SIGs (no SIG_s / SIG_h pruning).  Mode transitions that the SIGs would have pruned are all
  offered; the exhaustive "any subset grasps" graph is not used because with a fixed k the
  other subsets cannot carry the object anyway.
* Methods ``random_mmp`` and ``random_mmp_roadmap``: transition configurations come from
  the SAME precomputed stable poses, handoffs and grasps as G_MAM (plus online IK for the
  query's poses and held grasps), with the SAME online collision checks and straight
  approach / retreat / lift lines (:mod:`expansion`).  Consequence: handoff states whose
  SIG_h edge is absent have no precomputed handoff poses, so those modes offer no
  transitions there.
* Method ``random_mmp_online`` follows the original here too: no preprocessing at all; every
  expansion that moves the object samples its new stable pose or handoff pose, and every
  regrasp or move its new grasp, online (:class:`~gmam_planner.online_transitions.OnlineExpander`,
  motions by RRT-Connect as for ``random_mmp``).  Every handoff state of the complete graph
  is then open.  Its sampling edges never run out, so a query without a solution runs to
  its timeout.
* Method ``random_mmp_roadmap`` (an ablation): the same tree, with single-mode paths from
  G_MAM's own per-arm PRM* roadmaps (and its RRT-Connect fallback at the query's poses)
  instead of RRT-Connect, as G_MAM plans them.  It shows how much
  of G_MAM's advantage comes from its search rather than from its roadmaps.
* As for G_MAM, the transitions of a path that reaches the goal are re-planned with their
  routes checked at planner.check_resolution and shortcut (:meth:`FindPath.verify`) before
  it is returned; every method's routes get the same shortcut, roadmap routes included.
"""
from __future__ import annotations

import time

import numpy as np

from ..search.assembly import SearchResult, solved, unsolved
from ..search.expansion import Expander
from ..search.gmam import verify_chain
from ..search.nodes import Node
from ..search.query import SearchTimeout
from ..search.tree import invalidate
from ..status import Status
from ..trajectory.plan import PlanStatistics
from .online_transitions import OnlineExpander


class RandomMMP:
    def __init__(self, expander: Expander, goal_bias: float = 0.1, max_iterations: int | None = None,
                 method: str = "random_mmp"):
        self.ex, self.goal_bias, self.max_iterations = expander, goal_bias, max_iterations
        self.method = method
        self.iterations = 0

    def _goal_candidates(self, n: Node):
        out = []
        for edge_type, edge in self.ex.edges_for(n):
            if edge_type not in ("release", "transfer", "handoff_transfer"):
                continue
            for c in self.ex.candidates(n, edge_type, edge):
                if self.ex.goal_directed(c) and c.descriptor not in n.tried:
                    out.append(c)
        return out

    def run(self, t0: float | None = None, checks0: int | None = None) -> SearchResult:
        """``t0`` / ``checks0`` as for :meth:`GmamSearch.run`."""
        ex, rng = self.ex, self.ex.ctx.rng
        t0 = time.monotonic() if t0 is None else t0
        checks0 = ex.ctx.wc.checks if checks0 is None else checks0
        stats = PlanStatistics(method=self.method)
        online = isinstance(ex, OnlineExpander)
        root = ex.start_node()
        tree: list[Node] = [root]
        in_tree = {root.key}
        dead: set[int] = set()  # nodes with no untried transition left

        try:
            while True:
                ex.ctx.deadline.check()
                if self.max_iterations is not None and self.iterations >= self.max_iterations:
                    return unsolved(ex, stats, Status.UNREACHABLE,
                                    f"no plan after {self.iterations} iterations",
                                    t0, checks0, self.iterations)
                live = [n for n in tree if n.serial not in dead]
                if not live:
                    where = "no transition out of the tree succeeds" if online else \
                        "no plan over the precomputed poses and grasps"
                    return unsolved(ex, stats, Status.UNREACHABLE, f"tree exhausted after {self.iterations} "
                                    f"iterations ({len(tree)} nodes): {where}; {ex.find.failure_summary()}",
                                    t0, checks0, self.iterations)
                self.iterations += 1
                pick = None
                if rng.random() < self.goal_bias:
                    offers = [(n, c) for n in live for c in self._goal_candidates(n)]
                    if offers:
                        n, c = offers[int(rng.integers(len(offers)))]
                        pick = (n, [c])
                if pick is None:
                    w = np.array([1.0 / (1.0 + n.expanded) for n in live])
                    n = live[int(rng.choice(len(live), p=w / w.sum()))]
                    edges = [e for e in ex.edges_for(n)
                             if (online and ex.samples_online(n, *e))
                             or any(c.descriptor not in n.tried for c in ex.candidates(n, *e))]
                    if not edges:
                        dead.add(n.serial)
                        continue
                    edge_type, edge = edges[int(rng.integers(len(edges)))]
                    ordered = ex.ordered_candidates(n, edge_type, edge)
                    if online:
                        ordered = ex.online_candidates(n, edge_type, edge, ordered)
                    pick = (n, ordered)
                n, ordered = pick
                n.expanded += 1
                got = ex.sample(n, ordered, 1)
                if not got:
                    continue
                child, cand = got[0]
                if child.key in in_tree:
                    continue  # a tree: configurations already reached are not re-parented
                tr = ex.find.transition(n, child, cand)
                if tr is None:
                    continue
                child.parent, child.transition, child.cost = n, tr, n.cost + tr.cost
                n.children.append(child)
                tree.append(child)
                in_tree.add(child.key)
                if ex.is_goal(child):
                    bad = verify_chain(ex, child)
                    if bad is not None:
                        # the motion into ``bad`` grazes something at the fine step: drop it and its
                        # subtree from the tree (they may be reached again later)
                        sub = invalidate(bad, forget=True)
                        gone = {m.serial for m in sub}
                        tree[:] = [m for m in tree if m.serial not in gone]
                        for m in sub:
                            in_tree.discard(m.key)
                        continue
                    return solved(ex, child, stats, t0, checks0, self.iterations)
        except SearchTimeout as exc:
            status, what = (Status.CANCELED, "cancelled") if exc.cancelled else (Status.TIMEOUT, "timed out")
            return unsolved(ex, stats, status, f"{what} after {ex.ctx.deadline.elapsed():.2f} s "
                                               f"({self.iterations} iterations, {len(tree)} nodes); "
                                               f"{ex.find.failure_summary(exhausted=False)}",
                            t0, checks0, self.iterations)


__all__ = ["RandomMMP"]
