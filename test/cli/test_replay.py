"""`gmam replay` (gmam_planner.cli.replay): waits for the subscriber and misses nothing; a bag it
cannot replay, a damaged one included, and bad arguments are named before anything is published."""


import shutil

import pytest

from bag_fixtures import OLD_BAG, damage, replay_to_subscriber
from conftest import CONFIG
from gmam_planner.cli.main import main

SHELVES = str(CONFIG / "shelves.yaml")


@pytest.mark.ros
def test_gmam_replay_waits_for_the_subscriber_and_misses_nothing(written, monkeypatch, capsys):
    from gmam_planner.cli.main import main

    _, path, _ = written
    argv = ["replay", str(path), "--wait", "10", "--wait-for", "/joint_states", "/gmam/transitions",
            "--linger", "0.3", "--topics", "/joint_states", "/gmam/transitions"]
    got, _ = replay_to_subscriber(lambda: main(argv), monkeypatch)
    assert len(got["js"]) == 27 and [k for _, k in got["transitions"]] == ["move", "transfer"]
    assert got["pose"] == 0 and got["desc"] == []  # not in --topics
    assert capsys.readouterr().out.strip() == "replayed /gmam/transitions: 2, /joint_states: 27"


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
    assert main(["replay", str(OLD_BAG), "--params", table, "--render", str(tmp_path / "x.gif"), "--fps",
                 "0"]) == 2
    assert "parameter '--fps' = 0" in capsys.readouterr().err
    assert main(["replay", str(OLD_BAG), "--params", table, "--render", str(tmp_path / "x.gif"), "--fps",
                 "100000"]) == 2  # half a second a frame: days of rendering
    assert "parameter '--fps' = 100000: must be in [1, 50]" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["message", "summary"])
def test_gmam_replay_refuses_a_damaged_bag_before_publishing(new_bag, where, capsys, monkeypatch):
    pytest.importorskip("rclpy")
    import rclpy

    from gmam_planner.cli.main import main
    fragment = damage(new_bag, where)
    # the replay must never start a node on it (nothing could then be published)
    monkeypatch.setattr(rclpy, "create_node", lambda *a, **k: pytest.fail("a node was started"))
    assert main(["replay", str(new_bag), "--wait", "0", "--linger", "0"]) == 2
    err = capsys.readouterr().err
    assert f"parameter 'BAG' = '{new_bag}': damaged bag: plan.mcap: " in err and fragment in err, err
