"""`gmam queries` (gmam_planner.cli.queries): the benchmark's queries, and their errors by name."""

from __future__ import annotations

import pytest

from cell_fixtures import shelves_edited
from conftest import CONFIG
from gmam_planner.cli.main import main

SHELVES = str(CONFIG / "shelves.yaml")
POSES = ["--start", "0.55,1.10,0.822", "--goal", "0.47,-0.96,0.772"]


@pytest.mark.slow
def test_queries_prints_the_benchmarks_queries_with_a_bar_on_stderr(capsys):
    import json

    from gmam_planner.bench.queries import random_queries
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.world.workcell import Workcell
    assert main(["queries", "--params", SHELVES, "--count", "2", "--seed", "5"]) == 0
    out = capsys.readouterr()
    cell = load_cell(SHELVES, require_geometry=True)
    wc = Workcell(cell)
    try:
        expected = [{"start": s.as_list(), "goal": g.as_list()} for s, g in random_queries(cell, wc, 2, 5)]
    finally:
        wc.close()
    assert json.loads(out.out) == json.loads(json.dumps(expected))
    assert "2/2" in out.err
    assert main(["queries", "--params", SHELVES, "--count", "1", "--seed", "5", "--no-progress"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out) == json.loads(json.dumps(expected[:1])) and out.err == ""


def test_an_unknown_option_is_named_with_its_commands_usage(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["queries", "--params", SHELVES, "-n", "3"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "gmam queries: error: unrecognized arguments: -n 3" in err
    assert "usage: gmam queries" in err and "--count" in err  # the options it does take


def test_start_surfaces_no_arm_reaches_are_named_by_queries(tmp_path, capsys):
    far = shelves_edited(tmp_path, lambda p: p["robot"]["baxter"].update(base=[50.0, 0.0, 0.93, 0.0]))
    assert main(["queries", "--params", far, "--count", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "parameter 'surfaces.start' = ['shelf_low', 'shelf_high']: no stable pose" in err
