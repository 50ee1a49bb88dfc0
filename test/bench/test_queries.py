"""The bench's random valid queries (gmam_planner.bench.queries) are reproducible
from their seed."""
from __future__ import annotations

import pytest


@pytest.mark.slow
def test_same_seed_same_queries(small_bench):
    from gmam_planner.bench.queries import random_queries
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.world.workcell import Workcell
    params, _, doc = small_bench
    cell = load_cell(params, require_geometry=True)
    wc = Workcell(cell)
    try:
        again = [[s.as_list(), g.as_list()] for s, g in random_queries(cell, wc, 2, 3)]
        other = [[s.as_list(), g.as_list()] for s, g in random_queries(cell, wc, 2, 4)]
    finally:
        wc.close()
    recorded = [[q["start"], q["goal"]] for q in doc["queries"]]
    assert again == recorded
    assert recorded != other
