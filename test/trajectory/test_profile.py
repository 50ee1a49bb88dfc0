"""Where the path time goes: transitions by kind per plan, their means over the commonly solved
queries, and the split of a path ratio into more transitions and longer ones."""
from __future__ import annotations

import pytest

from gmam_planner.bench import summarize
from gmam_planner.bench.report import METHOD_LABELS
from gmam_planner.trajectory.profile import mean_stages, profile_markdown, ratio_parts, stage_profile


def test_a_plan_profile_counts_and_sums_each_kind():
    got = stage_profile([("move", 0.5), ("handoff", 2.0), ("transfer", 1.5), ("move", 1.0)])
    assert got == {"move": {"count": 2, "seconds": 1.5}, "handoff": {"count": 1, "seconds": 2.0},
                   "transfer": {"count": 1, "seconds": 1.5}}
    assert stage_profile([]) == {}


def test_a_kind_a_plan_lacks_counts_zero_in_the_mean():
    rows = [{"stages": stage_profile([("move", 1.0), ("regrasp", 3.0)])},
            {"stages": stage_profile([("move", 2.0), ("move", 1.0)])}]
    got = mean_stages(rows)
    assert list(got) == ["move", "regrasp"]  # in TRANSITION_KINDS order
    assert got["move"] == {"count": 1.5, "seconds": 2.0}
    assert got["regrasp"] == {"count": 0.5, "seconds": 1.5}
    assert mean_stages([]) is None
    assert mean_stages(rows + [{"stages": None}]) is None  # an old row without stages


def _row(q, m, kinds):
    stages = stage_profile(kinds)
    return {"query": q, "method": m, "status": "SUCCESS", "success": True, "timed_out": False,
            "search_time": 1.0, "expansions": 1, "stages": stages,
            "path_duration": sum(d for _, d in kinds), "transitions": len(kinds)}


ROWS = [_row(0, "gmam", [("move", 1.0), ("transfer", 2.0), ("move", 1.0)]),
        _row(0, "random_mmp", [("move", 1.0), ("transfer", 3.0), ("regrasp", 2.0), ("transfer", 3.0),
                               ("move", 1.0)]),
        _row(1, "gmam", [("move", 1.0), ("handoff", 3.0), ("transfer", 2.0), ("move", 2.0)]),
        _row(1, "random_mmp", [("move", 1.0), ("handoff", 4.0), ("transfer", 4.0), ("move", 1.0)])]


def test_a_path_ratio_splits_into_more_transitions_and_longer_ones():
    s = summarize(ROWS, ["gmam", "random_mmp"])
    g, r = s["gmam"], s["random_mmp"]
    assert (g["mean_path_duration"], g["mean_transitions"], g["min_path_duration"]) == (6.0, 3.5, 4.0)
    assert (r["mean_path_duration"], r["mean_transitions"], r["min_path_duration"]) == (10.0, 4.5, 10.0)
    parts = ratio_parts(g, r)
    assert parts["ratio"] == pytest.approx(10 / 6)
    assert parts["ratio"] == pytest.approx(parts["transitions"] * parts["per_transition"])
    assert parts["transitions"] == pytest.approx(4.5 / 3.5)
    assert parts["bound"] == pytest.approx(10 / 4) and parts["shortest"] == 4.0
    assert ratio_parts(g, dict(r, mean_transitions=None)) is None


def test_the_summary_section_shows_every_kind_and_the_split():
    s = summarize(ROWS, ["gmam", "random_mmp"])
    md = "\n".join(profile_markdown(s, ["gmam", "random_mmp"], METHOD_LABELS))
    assert "| Transition kind | G_MAM search | Random-MMP |" in md
    assert "| move | 2.00 x, 2.50 s | 2.00 x, 2.00 s |" in md
    assert "| regrasp | 0.00 x, 0.00 s | 0.50 x, 1.00 s |" in md
    assert "| shortest plan | 4.00 s | 10.00 s |" in md
    assert "Random-MMP over G_MAM search: mean path 1.67x = 1.29x the transitions x 1.30x" in md
    assert "as short as its shortest (4.00 s), the ratio would be 2.50x" in md
    assert "stages overlap" not in md
    overlapped = "\n".join(profile_markdown(s, ["gmam", "random_mmp"], METHOD_LABELS, overlapped=True))
    assert "The stages overlap in time (`planner.overlap_motions`)" in overlapped
    no_stages = summarize([{k: v for k, v in r.items() if k != "stages"} for r in ROWS], ["gmam"])
    assert profile_markdown(no_stages, ["gmam"], METHOD_LABELS) == []
