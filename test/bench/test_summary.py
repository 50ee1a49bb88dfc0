"""The bench's rows and Fig. 12 statistics (gmam_planner.bench.summary): recomputed
independently from the rows of a small real bench, and on hand-made rows."""
from __future__ import annotations

import json

import pytest

from bench_fixtures import HAND, METHODS, assert_summary_matches, recompute, row
from gmam_planner.bench import summarize


@pytest.mark.slow
def test_summary_recomputed_from_rows(small_bench):
    _, out, _ = small_bench
    doc = json.loads((out / "results.json").read_text())
    assert_summary_matches(doc["summary"], recompute(doc["rows"], METHODS))


def test_summary_counts_plans_that_fail_the_check():
    rows = [row(0, "gmam", "SUCCESS", 2.0, 10, 12.0, 4, check_problems=[]),
            row(1, "gmam", "SUCCESS", 2.0, 10, 12.0, 4, check_problems=["collision between points 3 and 4"]),
            row(2, "gmam", "TIMEOUT", 60.0)]
    s = summarize(rows, ["gmam"])["gmam"]
    assert (s["checked_plans"], s["check_failures"]) == (2, 1)
    assert "checked_plans" not in summarize(HAND, METHODS)["gmam"]  # a bench run without --check


def test_summary_hand_made():
    s = summarize(HAND, METHODS)
    g, r = s["gmam"], s["random_mmp"]
    # common solved queries: 0 and 3
    assert g["mean_search_time"] == pytest.approx(3.0) and g["median_search_time"] == pytest.approx(3.0)
    assert g["mean_expansions"] == pytest.approx(15.0)
    assert g["mean_path_duration"] == pytest.approx(13.0) and g["mean_transitions"] == pytest.approx(5.0)
    assert r["mean_search_time"] == pytest.approx(4.5) and r["mean_expansions"] == pytest.approx(21.0)
    assert r["mean_path_duration"] == pytest.approx(35.0) and r["mean_transitions"] == pytest.approx(8.0)
    # rates over all 5 queries
    assert g["timeout_rate"] == pytest.approx(1 / 5) and r["timeout_rate"] == pytest.approx(2 / 5)
    assert g["success_rate"] == pytest.approx(3 / 5) and r["success_rate"] == pytest.approx(3 / 5)
    assert g["solved_by_all"] == r["solved_by_all"] == 2
    assert "mean_service_overhead" not in g
    assert_summary_matches(s, recompute(HAND, METHODS))


def test_summary_one_method_and_none_solved():
    only = [x for x in HAND if x["method"] == "gmam"]
    s = summarize(only, ["gmam"])
    assert s["gmam"]["mean_search_time"] == pytest.approx((2 + 1 + 4) / 3)
    assert s["gmam"]["median_search_time"] == pytest.approx(2.0)
    none = summarize([row(0, "gmam", "TIMEOUT", 5.0), row(0, "random_mmp", "UNREACHABLE", 1.0)], METHODS)
    assert none["gmam"]["mean_search_time"] is None and none["gmam"]["median_search_time"] is None
    assert none["gmam"]["timeout_rate"] == 1.0 and none["random_mmp"]["timeout_rate"] == 0.0
    assert none["random_mmp"]["success_rate"] == 0.0


def test_summary_service_overhead():
    rows = [dict(x, service_time=x["search_time"] + 0.25 * (1 + x["query"])) for x in HAND]
    s = summarize(rows, METHODS)
    # queries 0 and 3: overheads 0.25 and 1.0
    assert s["gmam"]["mean_service_overhead"] == pytest.approx(0.625)
    assert_summary_matches(s, recompute(rows, METHODS))
