"""Sampling a node's children (gmam_planner.search.expansion): ``planner.child_candidates``.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing and planner are conftest.py's session fixtures.
"""
from __future__ import annotations

from dataclasses import replace

import pytest

pytestmark = pytest.mark.slow


def _expander(planner, queries, method: str = "gmam"):
    from gmam_planner.search.query import Deadline, Query
    start, goal = queries[0]
    return planner.expander(Query(start, goal), method, 3, Deadline(60.0))


def _children(ex, edge_type, edge, count: int, pool: int = 1):
    """The start node and ``count`` children sampled along one edge of its state."""
    n = ex.start_node()
    return n, ex.sample(n, ex.ordered_candidates(n, edge_type, edge), count, pool)


def _edge_with_children(planner, queries, at_least: int):
    """An edge of the start state along which at least ``at_least`` children resolve."""
    ex = _expander(planner, queries)
    for edge_type, edge in ex.edges_for(ex.start_node()):
        if len(_children(_expander(planner, queries), edge_type, edge, at_least)[1]) >= at_least:
            return edge_type, edge
    pytest.skip("no edge of the start state has enough children")


def test_a_pool_keeps_the_children_of_least_lower_bound_and_leaves_the_rest_untried(setup):
    """With a pool of 2, two children are kept out of up to four resolved: the two whose
    transition from the node has the least lower bound; the other two can still be drawn."""
    cell, wc, artifacts, planner, queries = setup
    edge_type, edge = _edge_with_children(planner, queries, 4)
    every = _expander(planner, queries)  # the same seed: the same candidates in the same order
    n_every, four = _children(every, edge_type, edge, 4)
    bounds = sorted(every.find.lower_bound(n_every, child) for child, _ in four)

    pooled = _expander(planner, queries)
    n, kept = _children(pooled, edge_type, edge, 2, pool=2)
    assert len(kept) == 2
    assert sorted(pooled.find.lower_bound(n, child) for child, _ in kept) == pytest.approx(bounds[:2])
    kept_descriptors = {c.descriptor for _, c in kept}
    others = {c.descriptor for _, c in four} - kept_descriptors
    assert kept_descriptors <= n.tried and not others & n.tried


def test_only_gmam_takes_the_cells_child_candidates(setup):
    """planner.child_candidates is a G_MAM setting: Random-MMP draws its transitions as before."""
    from gmam_planner.planner import Planner
    cell, wc, artifacts, planner, queries = setup
    assert cell.planner.child_candidates == 1  # the shipped shelves cell: at random, as Alg. 2
    pooled = Planner(replace(cell, planner=replace(cell.planner, child_candidates=3)), wc, planner.automaton,
                     artifacts)
    assert _expander(pooled, queries).ctx.settings.child_candidates == 3
    assert _expander(pooled, queries, "random_mmp").ctx.settings.child_candidates == 1
