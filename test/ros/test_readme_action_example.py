"""The README's action client runs as written against the three nodes: it prints the best plan
so far from the feedback, then the result."""
from __future__ import annotations

import re
import subprocess
import sys
import time

import pytest

from conftest import CONFIG, ROOT
from gmam_planner.cell.parse import load_cell
from gmam_planner.preprocessing.pipeline import preprocess
from gmam_planner.ros.launcher import Launch

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_the_readme_action_example_gets_feedback_and_a_plan(tmp_path, ros_env):
    readme = (ROOT / "README.md").read_text()
    code = re.search(r"<!-- action-example -->\n```python\n(.*?)\n```", readme, re.S).group(1)
    params = CONFIG / "shelves.yaml"
    preprocess(load_cell(params, require_geometry=True), progress=False)  # the cache the node loads
    log = tmp_path / "nodes.log"
    with open(log, "w") as out, Launch(params, out=out, env=ros_env):
        deadline = time.monotonic() + 300.0
        while "ready:" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.5)  # the example does not retry a NOT_READY answer
        run = subprocess.run([sys.executable, "-c", code], env=ros_env, capture_output=True, text=True,
                             timeout=300)
    assert run.returncode == 0, run.stderr[-3000:] + log.read_text()[-3000:]
    lines = run.stdout.splitlines()
    best = [float(m.group(1)) for m in (re.search(r"best ([\d.]+) s", ln) for ln in lines[:-1]) if m]
    assert best and best == sorted(best, reverse=True), run.stdout  # never worse
    assert lines[-1].startswith("0 plan found") and lines[-1].endswith("trajectory points"), run.stdout
    assert f"{best[-1]:.2f} s" in lines[-1]  # the result is the last feedback's best plan
