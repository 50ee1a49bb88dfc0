"""The `gmam` command (gmam_planner.cli.main): every subcommand answers bad arguments with the
argument's name (before any ROS call or computation), exit status 2 and no traceback, and so do
output paths that cannot be written; SIGTERM (a process manager, `docker stop`, `timeout`)
stops a command the way Ctrl-C does: nodes it started are stopped with it, and it exits with a
one-line message."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bag_fixtures import OLD_BAG
from cell_fixtures import cell_with_bag_dir, impossible_bag_dirs, shelves_for_two_arms
from conftest import CONFIG
from gmam_planner.cli.main import main

SHELVES = str(CONFIG / "shelves.yaml")
POSES = ["--start", "0.55,1.10,0.822", "--goal", "0.47,-0.96,0.772"]
GMAM = str(Path(sys.executable).parent / "gmam")


@pytest.mark.parametrize("argv,fragment", [
    (["render", "--params", SHELVES, "--out", "cell.txt"],
     "parameter '--out' = 'cell.txt': must name a .png file"),
    (["render", "--params", SHELVES, "--out", "cell.png", "--width", "0"], "parameter '--width' = 0"),
    (["render", "--params", SHELVES, "--out", "cell.png", "--height", "9000"], "parameter '--height' = 9000"),
    (["preprocess", "--params", SHELVES, "--jobs", "0"], "parameter '--jobs' = 0: must be in [1, 64]"),
    (["queries", "--params", SHELVES, "--seed", "-1"],
     "parameter '--seed' = -1: must be an integer in [0, 4294967295]"),
    (["queries", "--params", SHELVES, "--count", "0"], "parameter '--count' = 0"),
    (["automaton", "--arms", "3", "--k", "1", "--plot", "g.xyz"],
     "parameter '--plot' = 'g.xyz': must name a .png file"),
    (["automaton", "--fig7", "fig7"], "parameter '--fig7' = 'fig7': must name a .png file"),
    (["replay", str(OLD_BAG), "--rate", "nan"], "parameter '--rate' = nan: must be > 0"),
    (["replay", str(OLD_BAG), "--wait", "nan"],
     "parameter '--wait' = nan: must be a finite number of seconds >= 0"),
    (["replay", str(OLD_BAG), "--linger", "-1"],
     "parameter '--linger' = -1.0: must be a finite number of seconds"),
    (["replay", str(OLD_BAG), "--topics", "/joint_states", "/tf"],
     "parameter '--topics' = '/joint_states /tf': /tf not replayed from this bag (it replays "
     "/baxter_a/joint_states"),
    (["replay", str(OLD_BAG), "--wait-for", "/gmam/plan"],
     "parameter '--wait-for' = '/gmam/plan': /gmam/plan not replayed from this bag"),
    (["demo", "--params", SHELVES, "--seed", "-1"], "parameter '--seed' = -1"),  # before any node starts
    (["demo", "--params", SHELVES, "--timeout", "nan"], "parameter '--timeout' = nan"),
])
def test_bad_render_and_preprocess_arguments_are_named(capsys, argv, fragment):
    assert main(argv) == 2
    assert fragment in capsys.readouterr().err


@pytest.mark.parametrize("option,argv", [
    ("--out", ["render", "--params", SHELVES, "--out", "{bad}/cell.png"]),
    ("--plot", ["automaton", "--params", SHELVES, "--plot", "{bad}/g.png"]),
    ("--fig7", ["automaton", "--fig7", "{bad}/fig7.png"]),
    ("--render", ["replay", str(OLD_BAG), "--params", SHELVES, "--render", "{bad}/x.gif"]),
    ("--render", ["replay", str(OLD_BAG), "--params", SHELVES, "--render", "{bad}/frames"]),
    ("--out", ["demo", "--params", SHELVES, "--out", "{bad}/demo"]),
    ("--out", ["bench", "--params", SHELVES, "--queries", "1", "--methods", "gmam", "--out", "{bad}/run"]),
    ("--out", ["soak", "--params", SHELVES, "--out", "{bad}/soak"]),
    ("--cache-dir", ["preprocess", "--params", SHELVES, "--cache-dir", "{bad}/cache"]),
    ("--cache-dir", ["bench", "--params", SHELVES, "--queries", "1", "--methods", "gmam", "--cache-dir",
                     "{bad}/c"]),
])
def test_an_output_that_cannot_be_written_is_named_before_the_work(tmp_path, capsys, option, argv):
    blocker = tmp_path / "a_file"  # a path below a file cannot be created, not even by root
    blocker.write_text("")
    argv = [a.replace("{bad}", str(blocker)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"parameter '{option}' = '{blocker}/" in err
    assert f"cannot write there: {blocker} is a file, not a directory" in err and "Traceback" not in err


@pytest.mark.parametrize("argv", [["plan", *POSES, "--timeout", "3601", "--wait", "0"],
                                  ["bench", "--params", SHELVES, "--queries", "1", "--timeout", "1e9"]])
def test_a_timeout_above_an_hour_is_refused_as_the_service_refuses_it(capsys, argv):
    # the node plans one query at a time: a sampling method on an unsolvable query would hold it
    assert main(argv) == 2
    assert "parameter '--timeout'" in capsys.readouterr().err


@pytest.mark.parametrize("case", ["under_a_file", "under_proc"])  # refused reading the cell; probing it
@pytest.mark.parametrize("command", [["launch"], ["demo", "--out", "{tmp}/demo"],
                                     ["bench", "--via-service", "--queries", "1", "--out", "{tmp}/bench"]])
def test_the_commands_that_start_the_planner_refuse_it_too(command, case, tmp_path, capsys):
    """Before any node starts: one line naming planner.bag_dir, exit 2."""
    from gmam_planner.cli.main import main
    bag_dir, fragment = impossible_bag_dirs(tmp_path)[case]
    params = cell_with_bag_dir(tmp_path, bag_dir)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in command] + ["--params", str(params)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"parameter 'planner.bag_dir' = '{bag_dir}'" in err[0], err
    assert fragment in err[0], err
    assert not (tmp_path / "demo").exists() and not (tmp_path / "bench").exists()


@pytest.mark.parametrize("command", [["launch"], ["demo", "--out", "{tmp}/out"], ["queries", "--count", "1"],
                                     ["soak", "--out", "{tmp}/out"],
                                     ["bench", "--queries", "1", "--cache-dir", "{tmp}/cache",
                                      "--out", "{tmp}/out"]])
def test_a_cell_with_k_above_one_is_refused_naming_k_before_any_work(command, tmp_path, capsys):
    """Not as a node's exit status, nor as "no arm can grasp" on every surface; no output
    directory is left behind, even where the arguments were checked (and --out made) first."""
    from gmam_planner.cli.main import main
    params = str(shelves_for_two_arms(tmp_path))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in command] + ["--params", params]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "parameter 'k' = 2: only k = 1 is planned" in err[0], err
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _reap(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


@pytest.mark.ros
def test_sigterm_stops_gmam_launch_and_its_three_nodes(ros_env):
    proc = subprocess.Popen([GMAM, "launch", "--params", str(CONFIG / "shelves.yaml")], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    nodes: list[int] = []
    try:
        deadline = time.monotonic() + 60.0
        while len(_children(proc.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)
        nodes = _children(proc.pid)
        assert len(nodes) == 3, "the three nodes did not start"
        time.sleep(3.0)  # past their rclpy start-up
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60.0)
    finally:
        _reap(proc)
        leftover = [pid for pid in nodes if _alive(pid)]
        for pid in leftover:  # never leave nodes behind, whatever failed
            os.kill(pid, signal.SIGKILL)
    assert not leftover, "nodes outlived gmam launch"
    assert "stopping nodes" in out
    assert "Traceback" not in out


@pytest.mark.ros
def test_sigterm_while_waiting_for_the_service_exits_with_a_message(ros_env):
    env = dict(ros_env, ROS_DOMAIN_ID=str((int(ros_env["ROS_DOMAIN_ID"]) + 17) % 200
                                          + 10))  # no planner there
    proc = subprocess.Popen([GMAM, "plan", "--params", str(CONFIG / "shelves.yaml"), "--start",
                             "0.55,1.10,0.822",
                             "--goal", "0.47,-0.96,0.772", "--wait", "120"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(6.0)  # rclpy is up and the client waits for the service
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30.0)
    finally:
        _reap(proc)
    assert proc.returncode == 143
    assert "gmam plan: terminated" in err and "Traceback" not in err


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        kids = _children(todo.pop())
        out += kids
        todo += kids
    return out


@pytest.mark.slow
def test_sigterm_while_building_roadmaps_stops_the_workers_at_once_and_caches_nothing(tmp_path):
    cache = tmp_path / "cache"
    proc = subprocess.Popen([GMAM, "preprocess", "--params", str(CONFIG / "shelves.yaml"), "--cache-dir",
                             str(cache),
                             "--jobs", "2", "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    workers: list[int] = []
    try:
        deadline = time.monotonic() + 60.0  # the roadmaps are preprocessing's only worker processes
        while len(workers) < 2 and time.monotonic() < deadline:
            workers = [p for p in _descendants(proc.pid)
                       if "spawn_main" in Path(f"/proc/{p}/cmdline").read_text()]
            time.sleep(0.2)
        assert len(workers) == 2, "the roadmap workers did not start"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        out = proc.communicate(timeout=30.0)[0]
        took = time.monotonic() - t0
    finally:
        _reap(proc)
        leftover = [pid for pid in workers if _alive(pid)]
        for pid in leftover:
            os.kill(pid, signal.SIGKILL)
    assert proc.returncode == 143 and "gmam preprocess: terminated" in out and "Traceback" not in out
    assert took < 5.0, f"took {took:.1f} s: it waited for the roadmaps"  # each takes about 9 s
    assert not leftover, "roadmap workers outlived gmam preprocess"
    assert not list(cache.glob("*.json")), "a half-done preprocessing left a cache entry"


@pytest.mark.slow
def test_a_second_sigterm_during_the_clean_up_of_the_first_changes_nothing(tmp_path):
    # `timeout` signals the command, then its whole process group: the command sees two
    proc = subprocess.Popen([GMAM, "preprocess", "--params", str(CONFIG / "shelves.yaml"), "--cache-dir",
                             str(tmp_path / "cache"), "--no-progress", "--jobs", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(5.0)  # computing (the cache is empty)
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.01)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60.0)
    finally:
        _reap(proc)
    assert proc.returncode == 143, err
    assert "gmam preprocess: terminated" in err and "Traceback" not in err
    assert not list((tmp_path / "cache").glob("*.json"))  # nothing half-written is left as a result
