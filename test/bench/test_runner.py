"""`gmam bench` (gmam_planner.bench.runner): a small real bench (conftest's `small_bench`: the
shelves cell with small preprocessing counts, 2 queries, both methods, 1 job) writes its results
with the schema, the cell's settings and the machine, re-checks every solved plan, and skips the
warm cache when cold; the outputs are written atomically."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from bench_fixtures import HAND, METHODS, TIMEOUT, assert_stages_add_up
from gmam_planner.bench import runner as bench
from gmam_planner.bench import summarize
from gmam_planner.bench import summary as bench_summary
from gmam_planner.cli.main import main as gmam_main
from gmam_planner.status import Status


@pytest.mark.slow
def test_results_schema(small_bench):
    params, out, doc = small_bench
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk == json.loads(json.dumps(doc))
    assert {"rows", "summary", "meta", "queries"} <= set(on_disk)
    rows = on_disk["rows"]
    assert [(r["query"], r["method"]) for r in rows] == [(q, m) for q in range(2) for m in METHODS]
    for r in rows:
        assert set(bench_summary.ROW_FIELDS) <= set(r)
        assert isinstance(r["success"], bool) and isinstance(r["timed_out"], bool)
        assert r["status"] in {s.name for s in Status}
        assert r["success"] == (r["status"] == "SUCCESS")
        assert r["timed_out"] == (r["status"] == "TIMEOUT")
        assert isinstance(r["search_time"], float) and 0 <= r["search_time"] <= TIMEOUT + 5
        if r["success"]:
            assert isinstance(r["expansions"], int) and isinstance(r["transitions"], int)
            assert r["path_duration"] >= 0
            # mode-level shortcutting (G_MAM only) never lengthens the plan the search found
            assert r["found_transitions"] >= r["transitions"]
            assert r["found_path_duration"] >= r["path_duration"] - 1e-6
            assert r["shortcuts"] == 0 or r["method"] == "gmam"
            # a search on after the first plan (G_MAM only) never returns a costlier one
            assert 0 < r["first_plan_time"] <= r["search_time"]
            assert r["first_path_duration"] >= r["found_path_duration"] - 1e-6
            assert r["improvements"] == 0 or r["method"] == "gmam"
            # every better plan, in time order; the last is the row's
            times, paths = zip(*r["anytime"])
            assert list(times) == sorted(times) and list(paths) == sorted(paths, reverse=True)
            assert paths[-1] == pytest.approx(r["path_duration"]) and times[0] == r["first_plan_time"]
            assert_stages_add_up(r)
        else:
            assert r["path_duration"] is None and r["transitions"] is None and r["stages"] is None
            # a failed search records what it did (PlanResult.statistics); None: nothing searched
            assert r["expansions"] is None or (isinstance(r["expansions"], int) and r["expansions"] >= 0)
            if r["status"] == "TIMEOUT":
                assert isinstance(r["expansions"], int)
        assert "service_time" not in r
    assert set(on_disk["summary"]) == set(METHODS)
    for m in METHODS:
        assert set(bench_summary.SUMMARY_FIELDS) <= set(on_disk["summary"][m])
    meta = on_disk["meta"]
    assert meta["params_sha256"] == __import__("hashlib").sha256(params.read_bytes()).hexdigest()
    from gmam_planner.cell.parse import load_cell
    assert meta["cell_digest"] == load_cell(params).digest()
    assert (meta["seed"], meta["queries"], meta["timeout"], meta["methods"]) == (3, 2, TIMEOUT, list(METHODS))
    assert set(meta["versions"]) == {"gmam_planner", "pybullet", "ompl", "numpy", "python"}
    assert all(meta["versions"].values())
    assert {"platform", "cpu_model", "cores", "memory_bytes"} <= set(meta["machine"])
    assert meta["command"].startswith("gmam bench") and meta["wall_time"] > 0
    # the cell's planner settings
    assert meta["planning_time"] == 0.0 and meta["anytime"] is False and meta["overlap_motions"] is False
    assert meta["lazy_search"] is True and meta["child_candidates"] == 1
    assert meta["clearance"] == 0.0 and meta["arm_clearance"] == 0.0
    warm = meta["warm_cache"]  # filled once by the parent, loaded by the workers before timing
    assert warm["used"] is True and warm["time"] >= 0 and warm["counts"]["ik"] > 0
    assert Path(warm["manifest"]).is_file() and Path(warm["manifest"]).parent == params.parent / "cache"
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temp files left


@pytest.mark.slow
def test_check_re_checks_every_solved_plan(small_bench):
    _, _, doc = small_bench
    assert doc["meta"]["checked"] is True
    for r in doc["rows"]:
        # the planner's final verification samples where the check does: every plan passes
        assert r.get("check_problems") == ([] if r["success"] else None)
    for m in METHODS:
        s = doc["summary"][m]
        assert s["checked_plans"] == s["solved"] and s["check_failures"] == 0


@pytest.mark.slow
def test_cold_skips_the_warm_cache(small_bench, tmp_path):
    params, _, doc = small_bench
    out = tmp_path / "cold"
    rc = gmam_main(["bench", "--params", str(params), "--queries", "1", "--seed", "3", "--timeout",
                    str(TIMEOUT),
                    "--methods", "gmam", "--jobs", "1", "--cold", "--no-progress", "--out", str(out)])
    assert rc == 0
    cold = json.loads((out / "results.json").read_text())
    assert cold["meta"]["warm_cache"] == {"used": False}
    assert cold["queries"][0] == json.loads(json.dumps(doc["queries"][0]))
    assert [(r["query"], r["method"]) for r in cold["rows"]] == [(0, "gmam")]


def test_outputs_from_hand_made_doc(tmp_path, monkeypatch):
    meta = {"cell": "table", "queries": 5, "seed": 0, "timeout": 60.0, "methods": list(METHODS), "jobs": 2,
            "via_service": False, "command": "gmam bench", "params_sha256": "x", "cell_digest": "y",
            "versions": {"python": "3"}, "machine": {"cpu_model": "cpu", "cores": 2, "memory_bytes": 2 ** 30,
                                                     "platform": "linux"}, "wall_time": 1.0, "started": "now"}
    doc = {"meta": meta, "rows": HAND, "summary": summarize(HAND, METHODS), "queries": []}
    bench.write_outputs(doc, tmp_path)
    md = (tmp_path / "summary.md").read_text()
    assert "Random-MMP (paper, Table)" in md and "321.45s" in md and "9.82%" in md
    assert "| Timeouts(%) | 20.00% | 9.82% | 40.00% | 1.72% |" in md
    assert "| Search Time(s) | 3.00s | 321.45s | 4.50s | 379.44s |" in md
    # an interrupted write leaves the previous file whole and no temp file behind
    before = (tmp_path / "results.json").read_text()

    def boom(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(bench.os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        bench.atomic_write(tmp_path / "results.json", "{half")
    assert (tmp_path / "results.json").read_text() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert json.loads(before)["summary"]["gmam"]["timeout_rate"] == pytest.approx(0.2)
    assert math.isclose(json.loads(before)["summary"]["random_mmp"]["success_rate"], 0.6)
    assert os.path.exists(tmp_path / "success_over_time.png")
