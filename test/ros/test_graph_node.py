"""graph_node across real processes: a client process gets the automaton of a params file."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import CONFIG, ROOT, write_params
from gmam_planner.automaton import build_automaton
from gmam_planner.cell.parse import load_cell

BIN = Path(sys.executable).parent

pytestmark = pytest.mark.ros


def start_graph_node(params: Path, env) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "graph_node"), "--ros-args", "--params-file", str(params)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


@pytest.mark.parametrize("cell_name", ["table", "shelves"])
def test_client_process_gets_automaton_matching_core(cell_name, ros_env):
    params = CONFIG / f"{cell_name}.yaml"
    node = start_graph_node(params, ros_env)
    try:
        client = subprocess.run([sys.executable, str(ROOT / "test" / "clients" / "get_automaton.py")],
                                env=ros_env, capture_output=True, text=True, timeout=90)
    finally:
        log = stop(node)
    assert client.returncode == 0, client.stderr + log
    got = json.loads(client.stdout.strip().splitlines()[-1])
    cell = load_cell(params)
    expected = build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h)
    assert got["service"] == expected.summary()
    assert got["topic"] == expected.summary()
    assert got["state_names"] == [s.name for s in expected.states]
    assert "G_MAM for cell" in log


@pytest.mark.parametrize("body,fragment", [
    ('arms: [a, b]\nk: 3', "'k'"),
    ('arms: [a, b]\nk: 1\nsig_s: []', '[""]'),
    ('arms: [a, b]\nk: 1\nsig_h: ["a:c"]', "unknown arm 'c'"),
    ('arms: [a, b]\nk: 1\nsig_hh: ["a:b"]', "did you mean 'sig_h'?"),
])
def test_bad_parameters_fail_at_startup_naming_the_parameter(tmp_path, ros_env, body, fragment):
    node = start_graph_node(write_params(tmp_path, body), ros_env)
    out, _ = node.communicate(timeout=60)
    assert node.returncode == 2
    assert fragment in out
