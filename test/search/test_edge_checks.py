"""The online edge checks of Find_Path (gmam_planner.search.edge_checks) and their memo.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.
"""
from __future__ import annotations

import pytest

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_an_edge_checked_again_in_the_same_context_is_not_checked_again(setup, monkeypatch):
    """Find_Path calls of one query and verify() check the same roadmap edges with the other
    arms and the object where they were: the second answer comes from the query's memo, and
    a context that differs in anything (here the object's pose) is checked for real."""
    from gmam_planner.search.query import Deadline, Query

    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    ex = planner.expander(Query(start, goal), "gmam", 3, Deadline(60.0))
    edges = ex.find.edges
    arm, other = cell.arms
    graph = planner.graphs[arm]
    qa, qb = graph.vertices[0], graph.vertices[int(graph.adj[0][0][0])]
    fixed = {other: ex.ctx.home[other]}
    calls = []
    real = type(wc).state_valid
    monkeypatch.setattr(type(wc), "state_valid", lambda self, *a, **k: calls.append(1) or real(self, *a, **k))

    first = edges.checker(arm, fixed, start, {}, None, [])(qa, qb)
    checked = len(calls)
    assert checked >= 1
    again = edges.checker(arm, dict(fixed), start, {}, None, [])(qa.copy(), qb.copy())
    assert again == first and len(calls) == checked and edges.memo_hits == 1
    edges.checker(arm, fixed, goal, {}, None, [])(qa, qb)
    assert len(calls) > checked
