"""`gmam plan`, `replay`, `render` and `preprocess` answer bad arguments with the argument's name
(before any ROS call or computation), exit status 2 and no traceback."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from conftest import CONFIG
from gmam_planner.cli import main

SHELVES = str(CONFIG / "shelves.yaml")
POSES = ["--start", "0.55,1.10,0.822", "--goal", "0.47,-0.96,0.772"]
OLD_BAG = Path(__file__).parent / "data" / "bag_2d246e0"  # joints of robots baxter_a and baxter_b


@pytest.mark.parametrize("argv,fragment", [
    (["--params", SHELVES, *POSES, "--seed", "-3"], "parameter '--seed' = -3: must be in [0, 4294967295]"),
    (["--params", SHELVES, *POSES, "--seed", "4294967296"], "parameter '--seed'"),
    (["--params", SHELVES, "--start", "1,2", "--goal", "0.47,-0.96,0.772"], "got 2"),
    (["--params", SHELVES, *POSES, "--start-arm", "left=1,2,3"], "expected 7 joint positions"),
    (["--params", SHELVES, *POSES, "--start-arm", "elbow=1,2,3,4,5,6,7"], "ARM one of left, right"),
    ([*POSES, "--start-arm", "left=1,2,3,4,5,6,7"], "needs --params"),
])
def test_bad_plan_arguments_are_named(capsys, argv, fragment):
    assert main(["plan", *argv, "--wait", "0"]) == 2
    assert fragment in capsys.readouterr().err


def test_a_bag_with_its_recording_missing_is_named(tmp_path, capsys):
    broken = tmp_path / "broken"
    broken.mkdir()
    shutil.copy(OLD_BAG / "metadata.yaml", broken)  # the .mcap it lists is not there
    assert main(["replay", str(broken)]) == 2
    err = capsys.readouterr().err
    assert f"parameter 'BAG' = '{broken}'" in err and "missing" in err and "Traceback" not in err


def test_rendering_a_bag_in_another_cell_names_the_cell_file(tmp_path, capsys):
    assert main(["replay", str(OLD_BAG), "--params", SHELVES, "--render", str(tmp_path / "x.gif")]) == 2
    assert f"parameter '--params' = '{SHELVES}': not the cell of this bag" in capsys.readouterr().err
    assert not (tmp_path / "x.gif").exists()
    table = str(CONFIG / "table.yaml")
    assert main(["replay", str(OLD_BAG), "--params", table, "--render", str(tmp_path / "x.gif"), "--fps", "0"]) == 2
    assert "parameter '--fps' = 0" in capsys.readouterr().err


@pytest.mark.parametrize("argv,fragment", [
    (["render", "--params", SHELVES, "--out", "cell.txt"], "parameter '--out' = 'cell.txt': must name a .png file"),
    (["render", "--params", SHELVES, "--out", "cell.png", "--width", "0"], "parameter '--width' = 0"),
    (["render", "--params", SHELVES, "--out", "cell.png", "--height", "9000"], "parameter '--height' = 9000"),
    (["preprocess", "--params", SHELVES, "--jobs", "0"], "parameter '--jobs' = 0: must be in [1, 64]"),
])
def test_bad_render_and_preprocess_arguments_are_named(capsys, argv, fragment):
    assert main(argv) == 2
    assert fragment in capsys.readouterr().err
