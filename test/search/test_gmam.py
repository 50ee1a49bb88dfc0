"""G_MAM's search (gmam_planner.search.gmam, the paper's Alg. 2) on the shelves cell: it solves
a query that needs a handoff, deterministically, and its refinement returns a cheaper plan.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.bench.queries import random_queries
from gmam_planner.planner import Planner, PlanningRequest
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, check_plan

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_gmam_solves_a_shelves_query(setup, gmam_result):
    cell, wc, artifacts, planner, queries = setup
    result, elapsed = gmam_result
    assert result.status == Status.SUCCESS, result.message
    plan = result.plan
    start, goal = queries[0]
    assert not check_plan(cell, wc, planner.home, plan, start, goal, cell.planner.goal_tolerance)
    kinds = [t.kind for t in plan.transitions]
    assert "handoff" in kinds  # shelves: the object must change hands in the air
    assert plan.statistics.transitions == len(plan.transitions)
    assert plan.statistics.path_duration == pytest.approx(plan.trajectory.duration)
    assert plan.statistics.expansions >= 1 and plan.statistics.collision_checks > 0
    assert plan.transitions[-1].end_time == pytest.approx(plan.trajectory.duration, rel=1e-6, abs=1e-6)
    for a, b in zip(plan.transitions[:-1], plan.transitions[1:]):
        assert a.to_state == b.from_state and a.end_time == pytest.approx(b.start_time)


def test_same_seed_same_plan(setup, gmam_result):
    cell, wc, artifacts, planner, queries = setup
    first, _ = gmam_result
    start, goal = queries[0]
    again = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    assert again.status == first.status == Status.SUCCESS
    assert [(t.kind, t.from_state, t.to_state) for t in again.plan.transitions] == \
        [(t.kind, t.from_state, t.to_state) for t in first.plan.transitions]
    assert np.array_equal(again.plan.trajectory.positions, first.plan.trajectory.positions)


def test_refinement_returns_a_cheaper_verified_plan_than_the_first(setup):
    """planner.refine_factor: after its first plan (the paper's Alg. 2 result, which
    refine_factor 0 returns) the search goes on and returns a cheaper one. Query 15 of the
    shelves bench (seed 0): the first plan takes 10.24 s as found, the refined one 8.48 s."""
    import dataclasses

    from gmam_planner.bench import plan_seed
    cell, wc, artifacts, planner, _ = setup
    assert cell.planner.refine_factor == 3.0
    start, goal = random_queries(cell, wc, 16, seed=0)[15]
    request = PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, plan_seed(0, 15))
    first_only = dataclasses.replace(cell, planner=dataclasses.replace(cell.planner, refine_factor=0.0))
    alg2 = Planner(first_only, wc, planner.automaton, artifacts).plan(request).plan.statistics
    assert alg2.refinements == 0 and alg2.first_path_duration == pytest.approx(alg2.found_path_duration)
    refined = planner.plan(request).plan
    s = refined.statistics
    assert s.first_path_duration == pytest.approx(alg2.found_path_duration)  # the same first plan
    assert s.refinements >= 1 and s.found_path_duration < s.first_path_duration - 1.0
    assert s.expansions > alg2.expansions and 0 < s.first_plan_time < s.search_time
    assert not check_plan(cell, wc, planner.home, refined, start, goal, cell.planner.goal_tolerance)
    again = planner.plan(request).plan  # deterministic: counted in expansions, not seconds
    np.testing.assert_array_equal(again.trajectory.positions, refined.trajectory.positions)
