"""The bench's worker processes (gmam_planner.bench.workers): a worker solves a task in
process, re-checking its plan at the asked resolution, and one whose set-up failed answers
INTERNAL_ERROR rows; a process keeps one worker, its latest set-up's; the progress bar's rows
per worker stay short."""
from __future__ import annotations

import pytest

from bench_fixtures import TIMEOUT
from gmam_planner.bench import report as bench_report
from gmam_planner.bench import workers


@pytest.mark.slow
def test_check_resolution_reaches_the_check_and_the_summary(small_bench, monkeypatch):
    from gmam_planner.trajectory import check as plan_check
    params, _, doc = small_bench
    seen = []
    real = plan_check.check_trajectory
    monkeypatch.setattr(plan_check, "check_trajectory", lambda *a: seen.append(a[6]) or real(*a))
    solved = next(r for r in doc["rows"] if r["success"])
    q = doc["queries"][solved["query"]]
    worker = workers.BenchWorker(str(params), None, warm=False, check=0.004)
    row = worker.solve((solved["query"], solved["method"], q["start"], q["goal"], TIMEOUT,
                        solved["plan_seed"]))
    assert row["success"] and seen == [0.004] and isinstance(row["check_problems"], list)
    md = bench_report.summary_markdown({**doc, "meta": {**doc["meta"], "check_resolution": 0.004}})
    assert "| Solved plans failing `gmam check` (0.004 rad) |" in md
    assert doc["meta"]["check_resolution"] == 0.01  # the default, the planner's own samples
    assert "collision.clearance" not in md
    padded = bench_report.summary_markdown({**doc, "meta": {**doc["meta"], "clearance": 0.01}})
    assert "keep 10 mm from every obstacle box (`collision.clearance`" in padded
    assert "collision.arm_clearance" not in padded
    apart = bench_report.summary_markdown({**doc, "meta": {**doc["meta"], "arm_clearance": 0.01}})
    assert "The arms keep 10 mm from each other" in apart and "and from the robots' bodies" in apart
    assert "collision.clearance" not in apart


def test_worker_setup_failure_gives_internal_error_rows(tmp_path):
    worker = workers.BenchWorker(str(tmp_path / "missing.yaml"), None)
    r = worker.solve((0, "gmam", [0.5, 1.1, 0.82, 0, 0, 0, 1], [0.45, -1.05, 0.772, 0, 0, 0, 1], 1.0, 7))
    assert r["status"] == "INTERNAL_ERROR" and not r["success"] and "set-up failed" in r["message"]


def test_a_process_keeps_the_worker_of_its_latest_setup_only(tmp_path):
    first = workers.WorkerSetup(str(tmp_path / "a.yaml"), None, False, None)
    second = workers.WorkerSetup(str(tmp_path / "b.yaml"), None, False, None)
    try:
        w1 = workers.worker_for(first)
        assert workers.worker_for(first) is w1  # built once per set-up
        w2 = workers.worker_for(second)
        assert w2 is not w1 and list(workers._WORKER.values()) == [w2]  # noqa: SLF001
        assert "set-up failed" in w2.error and "b.yaml" in w2.error
    finally:
        workers._WORKER.clear()  # noqa: SLF001


def test_rows_per_worker_stay_short_with_many_workers():
    from collections import Counter
    assert workers.per_worker_text(Counter({"w2": 1, "w1": 3})) == "w1:3 w2:1"
    many = Counter({f"w{i}": i for i in range(1, 13)})
    assert workers.per_worker_text(many) == "w12:12 w11:11 w10:10 w9:9 w8:8 w7:7 w6:6 w5:5 (+4 workers)"
