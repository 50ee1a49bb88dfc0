"""G_MAM as an anytime planner (GmamSearch's planning_time, the planner's cancel): with a budget
it returns better plans than its first, never a worse one for more budget, the same first plan
as with none, and it stops early when no cheaper plan can exist.

Query 15 of the shelves bench (seed 0): the first plan takes 10.24 s as found; searching on
finds one of 8.48 s and then proves that no cheaper one exists over its graph.
"""
from __future__ import annotations

import threading

import pytest

from gmam_planner.bench import plan_seed
from gmam_planner.bench.queries import random_queries
from gmam_planner.planner import PlanningRequest
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, check_plan

pytestmark = pytest.mark.slow

LONG = 120.0  # s: more than any machine needs to reach the proof on this query


@pytest.fixture(scope="module")
def query(setup):
    cell, wc, *_ = setup
    return random_queries(cell, wc, 16, seed=0)[15]


def plan(setup, query, budget: float, **kwargs):
    *_, planner, _ = setup
    start, goal = query
    request = PlanningRequest(start, goal, 0.0, "gmam", max(TIMEOUT, budget + 10.0), plan_seed(0, 15),
                              planning_time=budget)
    return planner.plan(request, **kwargs)


@pytest.fixture(scope="module")
def first_only(setup, query):
    return plan(setup, query, 0.0)


@pytest.fixture(scope="module")
def anytime(setup, query):
    seen = []
    return plan(setup, query, LONG, progress=seen.append), seen


def test_without_a_budget_the_first_plan_is_returned_as_alg2_does(first_only):
    s = first_only.plan.statistics
    assert first_only.status == Status.SUCCESS
    assert s.improvements == 0 and s.first_path_duration == pytest.approx(s.found_path_duration)
    assert s.anytime == [(s.first_plan_time, s.path_duration)]


def test_a_budget_returns_a_cheaper_verified_plan_and_stops_when_none_cheaper_can_exist(setup, query,
                                                                                        anytime):
    cell, wc, _, planner, _ = setup
    result, _ = anytime
    s = result.plan.statistics
    assert result.status == Status.SUCCESS, result.message
    assert s.improvements >= 1 and s.found_path_duration < s.first_path_duration - 1.0
    assert s.search_time < LONG / 2  # the proof, not the budget, ended it
    assert not check_plan(cell, wc, planner.home, result.plan, *query, cell.planner.goal_tolerance)


def test_every_better_plan_is_listed_in_the_order_found(anytime):
    result, _ = anytime
    s = result.plan.statistics
    times, paths = zip(*s.anytime)
    assert list(times) == sorted(times) and times[0] == pytest.approx(s.first_plan_time)
    assert all(b < a for a, b in zip(paths, paths[1:]))
    assert paths[-1] == s.path_duration and len(paths) == s.improvements + 1


def test_the_first_plan_is_the_same_whatever_the_budget(first_only, anytime):
    _, seen = anytime
    at_first = next(p for p in seen if p.has_plan)
    base = first_only.plan.statistics
    assert at_first.expansions == base.expansions  # found at the same step of the search
    assert at_first.best.path_duration == pytest.approx(base.path_duration)
    assert anytime[0].plan.statistics.first_path_duration == pytest.approx(base.first_path_duration)


def test_more_budget_never_gives_a_longer_plan(setup, query, first_only, anytime):
    paths = [first_only.plan.statistics.path_duration]
    for budget in (0.5, 1.5):
        result = plan(setup, query, budget)
        assert result.status == Status.SUCCESS
        paths.append(result.plan.statistics.path_duration)
    paths.append(anytime[0].plan.statistics.path_duration)
    assert all(b <= a + 1e-9 for a, b in zip(paths, paths[1:])), paths


def test_progress_reports_the_best_plan_so_far_never_worse(anytime):
    result, seen = anytime
    best = [p.best.path_duration for p in seen if p.has_plan]
    assert best and all(b <= a for a, b in zip(best, best[1:]))
    assert best[-1] == result.plan.statistics.path_duration
    assert [p.elapsed for p in seen] == sorted(p.elapsed for p in seen)


def test_a_cancel_after_the_first_plan_returns_it(setup, query, first_only):
    cancel = threading.Event()

    def on_progress(p) -> None:
        if p.has_plan:
            cancel.set()

    result = plan(setup, query, LONG, progress=on_progress, cancel=cancel)
    assert result.status == Status.SUCCESS
    assert result.plan.statistics.path_duration == pytest.approx(first_only.plan.statistics.path_duration)
    assert result.plan.statistics.search_time < LONG / 2


def test_a_cancel_before_any_plan_answers_canceled(setup, query):
    cancel = threading.Event()
    cancel.set()
    result = plan(setup, query, LONG, cancel=cancel)
    assert result.status == Status.CANCELED and result.plan is None
    assert "cancelled" in result.message
