"""`gmam preprocess` (gmam_planner.cli.preprocess) with `--scheduler`: a malformed or
unreachable address, or `--jobs` beside it, is one line naming the option and exit status 2,
before any preprocessing."""
from __future__ import annotations

import time

import pytest

from cell_fixtures import shelves_for_two_arms
from cluster_fixtures import free_port
from conftest import CONFIG
from gmam_planner.cli.main import main as gmam_main
from gmam_planner.util import dask_client


@pytest.mark.parametrize("extra, flag", [(["--scheduler", "localhost:8786"], "--scheduler"),
                                         (["--scheduler", "tcp://127.0.0.1:8786", "--jobs", "2"], "--jobs")])
def test_a_bad_scheduler_option_is_refused(tmp_path, capsys, extra, flag):
    rc = gmam_main(["preprocess", "--params", str(CONFIG / "shelves.yaml"), "--cache-dir",
                    str(tmp_path / "c"), "--no-progress", *extra])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith(f"gmam preprocess: parameter '{flag}'") and "Traceback" not in err
    assert not (tmp_path / "c").exists()  # refused before the cache directory is made


def test_an_unreachable_scheduler_is_said_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(dask_client, "CONNECT_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    rc = gmam_main(["preprocess", "--params", str(CONFIG / "shelves.yaml"), "--cache-dir",
                    str(tmp_path / "c"), "--no-progress", "--scheduler", f"tcp://127.0.0.1:{free_port()}"])
    err = capsys.readouterr().err
    assert rc == 2 and time.monotonic() - t0 < 10
    assert "parameter '--scheduler'" in err and "no Dask scheduler answered within 1 s" in err
    assert not any((tmp_path / "c").glob("*.json"))  # nothing preprocessed


def test_a_cell_of_two_arm_carries_is_refused_naming_k_and_its_automaton_still_builds(tmp_path, capsys):
    params = str(shelves_for_two_arms(tmp_path))
    rc = gmam_main(["preprocess", "--params", params, "--cache-dir", str(tmp_path / "c"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("gmam preprocess: parameter 'k' = 2: only k = 1 is planned"), err
    assert not any((tmp_path / "c").glob("*.json"))
    assert gmam_main(["automaton", "--params", params, "--json"]) == 0
