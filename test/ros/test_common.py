"""The nodes refuse what they cannot start with in one line and exit 2, in their own processes
(gmam_planner.ros.common): a parameters file rcl cannot parse (issue 35, defect 1), a
planner.bag_dir where no bag can be written (defect 3); a SIGTERM while a node is being built
stops it without a traceback."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cell_fixtures import SHELVES, broken_files, cell_with_bag_dir, impossible_bag_dirs, shelves_for_two_arms
from conftest import CONFIG
from gmam_planner.ros.launcher import NODES, node_command

pytestmark = pytest.mark.ros


def run_node(node: str, params: Path, env: dict[str, str],
             timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(node_command(node, params), env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("case", ["missing_bracket", "tab_indent", "random_bytes", "alias", "missing_file"])
def test_a_params_file_rcl_cannot_parse_is_one_line_and_exit_2(case, tmp_path, ros_env):
    path, fragment = broken_files(tmp_path)[case]
    for node in NODES:
        proc = run_node(node, path, ros_env)
        lines = [line for line in (proc.stdout + proc.stderr).splitlines() if line.strip()]
        assert proc.returncode == 2, (node, proc.returncode, lines)
        assert len(lines) == 1, (node, lines)
        assert lines[0].startswith(f"[{node}] cannot read the parameters file '{path}': "), lines
        assert fragment in lines[0], lines
        assert "Traceback" not in proc.stderr and "RCLError" not in proc.stderr


def test_a_yaml_error_is_placed_by_line_and_column(tmp_path, ros_env):
    path, _ = broken_files(tmp_path)["missing_bracket"]
    (line,) = run_node("graph_node", path, ros_env).stderr.splitlines()
    assert line.endswith("expected ',' or ']', but got ':' (line 17, column 6)"), line


def test_other_arguments_rcl_refuses_are_one_line_too(ros_env):
    proc = subprocess.run(node_command("graph_node", SHELVES) + ["-p", "broken"], env=ros_env,
                          capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        "[graph_node] rcl refused the arguments: Couldn't parse parameter override rule: '-p broken'. "
        "Error: Expected lexeme type (22) not found, search ended at index 6"], proc.stderr


@pytest.mark.parametrize("case", ["under_a_file", "a_file", "under_proc"])
def test_planner_node_refuses_an_impossible_bag_dir_at_start_up(case, tmp_path, ros_env):
    bag_dir, fragment = impossible_bag_dirs(tmp_path)[case]
    proc = run_node("planner_node", cell_with_bag_dir(tmp_path, bag_dir), ros_env)
    lines = [line for line in (proc.stdout + proc.stderr).splitlines() if line.strip()]
    assert proc.returncode == 2, lines
    assert len(lines) == 1 and f"parameter 'planner.bag_dir' = '{bag_dir}'" in lines[0], lines
    assert fragment in lines[0], lines


@pytest.mark.parametrize("node", ["preprocessing_node", "planner_node"])
def test_the_planning_nodes_refuse_a_cell_of_two_arm_carries_naming_k(node, tmp_path, ros_env):
    """The planner node too, at once, rather than waiting for artifacts that never come."""
    proc = run_node(node, shelves_for_two_arms(tmp_path), ros_env)
    lines = [line for line in (proc.stdout + proc.stderr).splitlines() if line.strip()]
    assert proc.returncode == 2, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"[{node}] invalid cell parameters: parameter 'k' = 2: only k = 1 is planned")


def test_the_graph_node_does_not_judge_the_bag_dir(tmp_path, ros_env):
    """Only where bags are written is the directory probed (the graph node writes none): the
    same cell starts there and publishes the automaton."""
    bag_dir, _ = impossible_bag_dirs(tmp_path)["under_proc"]
    proc = subprocess.Popen(node_command("graph_node", cell_with_bag_dir(tmp_path, bag_dir)), env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        first = proc.stdout.readline()
    finally:
        proc.terminate()
        proc.wait(30)
    assert "G_MAM for cell 'shelves'" in first, first
    assert not os.path.exists(bag_dir)


def _reap(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_sigterm_while_a_node_is_being_built_stops_it_without_a_traceback(ros_env):
    # rclpy's handler shuts the context down, and the node's next create_subscription failed on
    # it ("context is invalid"): a traceback in `gmam launch`'s output (seen in a fresh clone)
    node = str(Path(sys.executable).parent / "planner_node")
    for delay in (0.4, 0.6, 0.8, 1.0, 1.3, 1.6):  # one of them falls inside the construction
        proc = subprocess.Popen([node, "--ros-args", "--params-file", str(CONFIG / "shelves.yaml")],
                                env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            time.sleep(delay)
            proc.send_signal(signal.SIGTERM)
            out, _ = proc.communicate(timeout=60.0)
        finally:
            _reap(proc)
        assert "Traceback" not in out, (delay, out[-2000:])
