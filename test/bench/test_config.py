"""A bench run's options (gmam_planner.bench.config) are checked before any work:
every error names the flag and exits 2."""
from __future__ import annotations

import pytest

from conftest import CONFIG
from gmam_planner.cli.main import main as gmam_main


@pytest.mark.parametrize("args, flag", [
    (["--queries", "0"], "--queries"), (["--timeout", "0"], "--timeout"), (["--timeout", "-1"], "--timeout"),
    (["--methods", "gmam,astar"], "--methods"), (["--jobs", "0"], "--jobs"), (["--jobs", "65"], "--jobs"),
    (["--seed", "-1"], "--seed"), (["--seed", "4294967296"], "--seed"),
    (["--via-service", "--cold"], "--cold"), (["--via-service", "--check"], "--check"),
    (["--check-resolution", "0.002"], "--check-resolution"),  # without --check
    (["--check", "--check-resolution", "0"], "--check-resolution"),
    (["--check", "--check-resolution", "0.5"], "--check-resolution"),
    (["--check", "--check-resolution", "nan"], "--check-resolution"),
])
def test_bad_arguments_exit_2(args, flag, tmp_path, capsys):
    rc = gmam_main(["bench", "--params", str(CONFIG / "shelves.yaml"), "--out", str(tmp_path / "o"), *args])
    assert rc == 2
    assert f"'{flag}'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_unreadable_params_exit_2(tmp_path, capsys):
    assert gmam_main(["bench", "--params", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "'--params'" in capsys.readouterr().err
