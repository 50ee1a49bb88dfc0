"""Helpers of the bench tests: the small shelves cell a real bench runs on, the Fig. 12
statistics recomputed independently from the rows, and hand-made rows."""
from __future__ import annotations

import statistics as pystats
from pathlib import Path

import pytest
import yaml

from conftest import CONFIG

SMALL = {"stable_poses_per_surface": 2, "grasps_per_pose": 2, "handoffs_per_edge": 1,
         "roadmap_milestones": 40, "ik_restarts": 3, "jobs": 1}


METHODS = ("gmam", "random_mmp")


TIMEOUT = 10.0


def small_shelves(tmp: Path) -> Path:
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    pre = doc["/**"]["ros__parameters"]["preprocessing"]
    pre.update(SMALL, cache_dir=str(tmp / "cache"))
    path = tmp / "shelves_small.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def recompute(rows: list[dict], methods) -> dict:
    table = {}
    for r in rows:
        table.setdefault(r["query"], {})[r["method"]] = r
    common = [q for q in sorted(table) if all(m in table[q] and table[q][m]["success"] is True
                                              for m in methods)]
    expected = {}
    for m in methods:
        solved = [table[q][m] for q in common]

        def mean(key):
            return sum(r[key] for r in solved) / len(solved) if solved else None

        everything = [table[q][m] for q in table if m in table[q]]
        expected[m] = {
            "median_search_time": pystats.median([r["search_time"] for r in solved]) if solved else None,
            "mean_search_time": mean("search_time"),
            "mean_expansions": mean("expansions"),
            "mean_path_duration": mean("path_duration"),
            "mean_transitions": mean("transitions"),
            "min_path_duration": min(r["path_duration"] for r in solved) if solved else None,
            "timeout_rate": len([r for r in everything if r["timed_out"]]) / len(everything),
            "success_rate": len([r for r in everything if r["success"]]) / len(everything),
        }
        if solved and all(r.get("found_path_duration") is not None for r in solved):
            expected[m]["mean_found_path_duration"] = mean("found_path_duration")
            expected[m]["mean_found_transitions"] = mean("found_transitions")
        if solved and all(r.get("first_plan_time") is not None for r in solved):
            expected[m]["median_first_plan_time"] = pystats.median([r["first_plan_time"] for r in solved])
            expected[m]["mean_first_path_duration"] = mean("first_path_duration")
            expected[m]["mean_improvements"] = mean("improvements")
        if solved and all(r.get("stages") is not None for r in solved):
            kinds = {k for r in solved for k in r["stages"]}
            expected[m]["mean_stages"] = {
                k: {f: sum(r["stages"].get(k, {f: 0})[f] for r in solved) / len(solved) for f in ("count",
                                                                                                  "seconds")}
                for k in kinds}
        if any("service_time" in r for r in everything):
            expected[m]["mean_service_overhead"] = (
                sum(r["service_time"] - r["search_time"] for r in solved) / len(solved) if solved else None)
    return expected


def assert_summary_matches(summary: dict, expected: dict) -> None:
    assert set(summary) == set(expected)
    for m, values in expected.items():
        for key, v in values.items():
            if v is None:
                assert summary[m][key] is None, (m, key)
            elif isinstance(v, dict):  # mean_stages
                assert set(summary[m][key]) == set(v), (m, key)
                for kind, e in v.items():
                    assert summary[m][key][kind] == pytest.approx(e, rel=1e-12, abs=1e-12), (m, key, kind)
            else:
                assert summary[m][key] == pytest.approx(v, rel=1e-12, abs=1e-12), (m, key)


def assert_stages_add_up(r: dict) -> None:
    """A solved row's transitions by kind add up to its transitions and path duration."""
    from gmam_planner.trajectory.plan import TRANSITION_KINDS
    assert set(r["stages"]) <= set(TRANSITION_KINDS)
    assert sum(e["count"] for e in r["stages"].values()) == r["transitions"]
    assert sum(e["seconds"] for e in r["stages"].values()) == pytest.approx(r["path_duration"], abs=1e-6)


def row(q, m, status, t, exp=None, dur=None, tr=None, **extra):
    ok = status == "SUCCESS"
    return {"query": q, "method": m, "status": status, "success": ok, "timed_out": status == "TIMEOUT",
            "search_time": t, "expansions": exp, "path_duration": dur, "transitions": tr, **extra}


HAND = [
    row(0, "gmam", "SUCCESS", 2.0, 10, 12.0, 4),
    row(0, "random_mmp", "SUCCESS", 6.0, 30, 40.0, 9),
    row(1, "gmam", "SUCCESS", 1.0, 5, 8.0, 3),     # solved by gmam only: not in the means
    row(1, "random_mmp", "TIMEOUT", 60.0),
    row(2, "gmam", "TIMEOUT", 60.0),
    row(2, "random_mmp", "TIMEOUT", 60.0),
    row(3, "gmam", "SUCCESS", 4.0, 20, 14.0, 6),
    row(3, "random_mmp", "SUCCESS", 3.0, 12, 30.0, 7),
    row(4, "gmam", "UNREACHABLE", 0.5),
    row(4, "random_mmp", "SUCCESS", 9.0, 50, 70.0, 11),  # solved by random_mmp only
]
