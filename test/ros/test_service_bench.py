"""The bench's solver through the service (gmam_planner.ros.service_bench): `gmam bench
--via-service` answers the same queries as the in-process bench, through the launched nodes."""
from __future__ import annotations

import json

import pytest

from bench_fixtures import METHODS, TIMEOUT, assert_stages_add_up, assert_summary_matches, recompute

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_the_same_queries_run_through_the_service(small_bench, ros_env, tmp_path):
    """The same queries through the launched nodes and /gmam/plan_manipulation (child process)."""
    import subprocess
    import sys
    params, _, doc = small_bench
    out = tmp_path / "svc"
    proc = subprocess.run([sys.executable, "-m", "gmam_planner.cli", "bench", "--params", str(params),
                           "--queries", "2", "--seed", "3", "--timeout", str(TIMEOUT), "--via-service",
                           "--no-progress", "--out", str(out)], env=ros_env, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    svc = json.loads((out / "results.json").read_text())
    assert svc["meta"]["via_service"] is True
    assert svc["meta"]["warm_cache"]["used"] is False  # the cell's planner.warm_up (default false)
    assert svc["queries"] == json.loads(json.dumps(doc["queries"]))
    assert [(r["query"], r["method"]) for r in svc["rows"]] == [(q, m) for q in range(2) for m in METHODS]
    for r in svc["rows"]:
        assert r["service_time"] >= (r["search_time"] if r["success"] else 0) >= 0
        assert r["status"] not in ("NOT_READY", "INTERNAL_ERROR"), r
        if r["success"]:  # the service's PlanStatistics carries the plan as found, too
            assert r["found_transitions"] >= r["transitions"] and r["shortcuts"] >= 0
            assert_stages_add_up(r)
            assert r["anytime"][-1][1] == pytest.approx(r["path_duration"])  # the message's curve
    for m in METHODS:
        assert "mean_service_overhead" in svc["summary"][m]
    assert_summary_matches(svc["summary"], recompute(svc["rows"], METHODS))
    assert "Mean service overhead" in (out / "summary.md").read_text()
