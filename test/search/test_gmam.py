"""G_MAM's search (gmam_planner.search.gmam, the paper's Alg. 2) on the shelves cell: it solves
a query that needs a handoff, deterministically (its search with a planning time:
test_anytime.py).

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.planner import PlanningRequest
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
