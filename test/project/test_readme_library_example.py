"""The README's in-process example (no ROS) runs as written: it plans the shelves query, prints
the typed stages and records a bag that `gmam check` passes."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import CONFIG, ROOT


@pytest.mark.slow
def test_the_readme_library_example_plans_and_records(tmp_path):
    readme = (ROOT / "README.md").read_text()
    code = re.search(r"<!-- library-example -->\n```python\n(.*?)\n```", readme, re.S).group(1)
    (tmp_path / "config").symlink_to(CONFIG)  # the example names config/shelves.yaml
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    said = re.search(r"It prints `(SUCCESS plan found: [^`]*)`", readme).group(1)
    assert lines[0] == said, out.stdout  # the plan the README describes
    assert [ln.split()[0] for ln in lines[1:-1]][0] == "move" and len(lines) >= 4
    bag = Path(lines[-1])
    assert bag == tmp_path / "bags" / "my_plan" and (bag / "metadata.yaml").is_file()
    check = subprocess.run([sys.executable, "-m", "gmam_planner.cli", "check", str(bag), "--params",
                            str(CONFIG / "shelves.yaml")], env=env, capture_output=True, text=True,
                           timeout=300)
    assert check.returncode == 0 and check.stdout.startswith("OK: "), check.stdout + check.stderr
