"""The figures of gmam soak (gmam_planner.bench.soak_plan): the seeded requests, how answers are
judged, the targets and the table (ROS-free; the whole run is test/ros/test_soak.py)."""
from __future__ import annotations

import pytest

from gmam_planner.bench.soak_plan import (
    BAD_REQUESTS,
    SoakConfig,
    judge_soak,
    plan_tasks,
    refusal_problem,
    table,
    targets_met,
)
from gmam_planner.cell.params import ParameterError


def test_the_requests_are_seeded_and_cover_every_kind():
    a = plan_tasks(SoakConfig(params="x", requests=300, seed=4))
    assert a == plan_tasks(SoakConfig(params="x", requests=300, seed=4))
    assert a != plan_tasks(SoakConfig(params="x", requests=300, seed=5))
    assert [t["id"] for t in a] == list(range(300))
    assert {t["kind"] for t in a} == {"valid", "bad", "cancel"}
    assert {t["bad"] for t in a if t["kind"] == "bad"} == {name for name, _ in BAD_REQUESTS}
    assert all(0 <= t["query"] < 24 for t in a)
    assert all(0.1 <= t["delay"] <= 1.5 for t in a if t["kind"] == "cancel")


def test_a_refusal_must_name_the_field():
    assert refusal_problem("negative_timeout", "INVALID_REQUEST", "timeout: must be >= 0, got -1.0") is None
    assert "without naming timeout" in refusal_problem("negative_timeout", "INVALID_REQUEST",
                                                       "planning_time: must be >= 0")
    assert "answered SUCCESS" in refusal_problem("unknown_method", "SUCCESS", "plan found")


@pytest.mark.parametrize("name, value", [("requests", -1), ("clients", 0), ("queries", 0),
                                         ("warmup", -1), ("seed", -1), ("seed", 2 ** 32)])
def test_bad_settings_name_the_option(name, value):
    config = SoakConfig(params="x", **{name: value})
    with pytest.raises(ParameterError, match=f"--{name}"):
        config.check()


def rows() -> list[dict]:
    ok = {"answered": True, "search_time": 1.0, "round_trip": 1.5, "query": 0, "seed": 1}
    return [
        {**ok, "id": 0, "kind": "valid", "status": "SUCCESS", "message": "plan found"},
        {**ok, "id": 1, "kind": "valid", "status": "INTERNAL_ERROR", "message": "internal error: x"},
        {**ok, "id": 2, "kind": "bad", "bad": "unknown_method", "status": "INVALID_REQUEST",
         "message": "method: unknown method 'teleport'", "search_time": 0.0, "round_trip": 0.25},
        {**ok, "id": 3, "kind": "bad", "bad": "unknown_method", "status": "INVALID_REQUEST",
         "message": "timeout: must be >= 0", "search_time": 0.0, "round_trip": 0.25},
        {"id": 4, "kind": "cancel", "answered": True, "status": "CANCELED", "message": "", "goal_status": 5,
         "latency": 0.05, "result_first": False, "search_time": 0.0},
        {"id": 5, "kind": "cancel", "answered": True, "status": "SUCCESS", "message": "", "goal_status": 5,
         "latency": 2.5, "result_first": False, "search_time": 3.0},
        {"id": 6, "kind": "cancel", "answered": True, "status": "SUCCESS", "message": "", "goal_status": 4,
         "latency": 0.01, "result_first": True, "search_time": 1.0},
        {"id": 7, "kind": "valid", "answered": False},
    ]


def test_wrong_answers_are_counted_each_with_why():
    s = judge_soak(rows(), [], None, None, progress=False)  # no plan to re-check: no workcell needed
    assert s["requests"] == 8 and s["answered"] == 7
    assert s["bad_refused_naming_field"] == 1 and s["cancels_canceled_within_1s"] == 1
    assert s["cancels_finished_before_cancel"] == 1
    assert s["wrong_answers"] == 4, s["wrong"]
    joined = " | ".join(s["wrong"])
    for why in ("request 1 (valid): INTERNAL_ERROR", "request 3 (bad)", "request 5 (cancel)",
                "request 7 (valid): no answer"):
        assert why in joined
    assert s["overhead_p50"] == pytest.approx(0.375) and s["overhead_valid_p50"] == pytest.approx(0.5)
    doc = {"soak": {**s, "wall_s": 10.0, "clients": 2},
           "rss_mb": {"ready": 200.0, "after_warmup": 220.0, "end": 230.0, "max": 231.0,
                      "growth_after_warmup": 10.0}}
    assert not targets_met(doc)
    text = table(doc)
    assert "| wrong answers | 4 | 0 |" in text
    assert "| planner RSS growth after warm-up | 10.0 MB | < 50 MB |" in text


def test_the_targets():
    good = {"soak": {"answered": 5, "requests": 5, "wrong_answers": 0},
            "rss_mb": {"growth_after_warmup": 49.0},
            "kills": {"bags_unreadable": 0, "temporaries_left_after_next_recording": 0,
                      "next_recording_failed": 0},
            "corruption": {"wrongly_accepted": 0, "rebuilt": 2, "rebuild_tried": 2}}
    assert targets_met(good)
    for part, key, value in [("rss_mb", "growth_after_warmup", 51.0), ("kills", "bags_unreadable", 1),
                             ("kills", "temporaries_left_after_next_recording", 1),
                             ("corruption", "wrongly_accepted", 1), ("corruption", "rebuilt", 1),
                             ("soak", "answered", 4)]:
        bad = {k: dict(v) for k, v in good.items()}
        bad[part][key] = value
        assert not targets_met(bad), (part, key)
