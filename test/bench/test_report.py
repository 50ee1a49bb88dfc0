"""The bench's summary.md beside the paper's Fig. 12, and its plots
(gmam_planner.bench.report), for a small real bench and hand-made rows."""
from __future__ import annotations

import pytest

from bench_fixtures import HAND, row
from gmam_planner.bench import report as bench_report
from gmam_planner.bench import summarize


@pytest.mark.slow
def test_summary_md_and_plots(small_bench):
    _, out, doc = small_bench
    md = (out / "summary.md").read_text()
    for label in ("Search Time(s)", "Expansions", "Path Quality(s)", "Transitions", "Timeouts(%)"):
        assert f"| {label} |" in md
    assert "G_MAM search (paper, Shelves)" in md and "| Search Time(s) | " in md and "7.41s" in md
    assert "## Where the path time goes" in md and "| seconds per transition |" in md
    assert "| Solved plans failing `gmam check` (0.01 rad) |" in md
    for png in ("search_time.png", "path_duration.png", "success_over_time.png", "path_profile.png"):
        assert (out / png).stat().st_size > 1000
        assert f"]({png})" in md


@pytest.mark.slow
def test_the_summary_lists_the_unsolved_rows_with_the_planners_words(small_bench):
    _, _, doc = small_bench
    rows = [row(0, "gmam", "SUCCESS", 2.0, 10, 12.0, 4, message="plan found"),
            row(0, "random_mmp", "TIMEOUT", 60.0, message="timed out after 60.00 s (7 iterations, 8 nodes); "
                                                          "3 transitions tried, 1 failed"),
            row(1, "random_mmp", "UNREACHABLE", 0.5, message="no plan | a pipe\nand a newline"),
            row(1, "gmam", "UNREACHABLE", 0.4, message="search space exhausted")]
    md = bench_report.summary_markdown({**doc, "rows": rows})
    section = md.split("## Queries not solved", 1)[1].split("\n## ", 1)[0].strip().splitlines()
    assert section == ["| Query | Method | Status | Message |", "|---|---|---|---|",
                       "| 0 | Random-MMP | TIMEOUT | timed out after 60.00 s (7 iterations, 8 nodes); "
                       "3 transitions tried, 1 failed |",
                       # in the run's method order
                       "| 1 | G_MAM search | UNREACHABLE | search space exhausted |",
                       "| 1 | Random-MMP | UNREACHABLE | no plan \\| a pipe and a newline |"]
    solved = [r for r in rows if r["success"]]
    assert "Every method solved every query." in bench_report.summary_markdown({**doc, "rows": solved})


def test_success_curve():
    ts, frac = bench_report.success_curve(HAND, "gmam", 60.0, points=61)
    assert ts[0] == 0 and ts[-1] == 60.0
    assert frac[0] == 0 and frac[1] == pytest.approx(1 / 5) and frac[2] == pytest.approx(2 / 5)
    assert frac[-1] == pytest.approx(3 / 5)
    assert all(a <= b for a, b in zip(frac, frac[1:]))


def test_online_random_mmp_faces_the_papers_random_mmp_in_a_run_without_random_mmp(tmp_path):
    """The paper's Random-MMP column goes beside the online variant when it is the run's only
    Random-MMP (and beside ``random_mmp`` itself otherwise)."""
    rows = [dict(r, method="random_mmp_online") if r["method"] == "random_mmp" else r for r in HAND]
    methods = ["gmam", "random_mmp_online"]
    meta = {"cell": "table", "queries": 5, "seed": 0, "timeout": 60.0, "methods": methods, "jobs": 2,
            "via_service": False, "command": "gmam bench", "params_sha256": "x", "cell_digest": "y",
            "versions": {"python": "3"}, "machine": {"cpu_model": "cpu", "cores": 2, "platform": "linux"},
            "wall_time": 1.0, "started": "now"}
    md = bench_report.summary_markdown({"meta": meta, "rows": rows, "summary": summarize(rows, methods)})
    assert "| Random-MMP, transitions sampled online (ours) | Random-MMP (paper, Table) |" in md
    assert "| Search Time(s) | 3.00s | 321.45s | 4.50s | 379.44s |" in md
    both = {**meta, "methods": ["gmam", "random_mmp", "random_mmp_online"]}
    md = bench_report.summary_markdown({"meta": both, "rows": HAND + rows[1::2],
                                 "summary": summarize(HAND + rows[1::2], both["methods"])})
    assert md.count("Random-MMP (paper, Table)") == 1


def test_the_summary_says_when_gmam_kept_the_cheapest_of_several_candidate_children():
    methods = ["gmam", "random_mmp"]
    meta = {"cell": "eight_arms", "queries": 5, "seed": 0, "timeout": 60.0, "methods": methods, "jobs": 2,
            "via_service": False, "command": "gmam bench", "params_sha256": "x", "cell_digest": "y",
            "versions": {"python": "3"}, "machine": {"cpu_model": "cpu", "cores": 2, "platform": "linux"},
            "wall_time": 1.0, "started": "now"}
    doc = {"meta": meta, "rows": HAND, "summary": summarize(HAND, methods)}
    assert "child_candidates" not in bench_report.summary_markdown(doc)  # a run before the setting
    doc["meta"] = {**meta, "child_candidates": 3}
    assert ("G_MAM resolves 3 candidates and keeps the one of least lower-bound cost "
            "(`planner.child_candidates`") in bench_report.summary_markdown(doc)
