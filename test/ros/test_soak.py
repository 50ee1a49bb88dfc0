"""`gmam soak` end to end (gmam_planner.ros.soak), small: the three nodes, two clients, eight
valid and bad requests and cancelled goals, two SIGKILLs of the planner while it records, and
three cache corruptions; every target met, and the figures in soak.json agree with what was
sent."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import CONFIG

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_a_small_soak_meets_every_target(ros_env, tmp_path):
    out = tmp_path / "soak"
    args = ["--params", str(CONFIG / "shelves.yaml"), "--requests", "8", "--clients", "2", "--kills", "2",
            "--corruptions", "3", "--rebuilds", "0", "--queries", "2", "--warmup", "1", "--seed", "3",
            "--no-progress", "--out", str(out)]
    proc = subprocess.run([sys.executable, "-m", "gmam_planner.cli", "soak", *args], env=ros_env,
                          capture_output=True, text=True, timeout=400)
    log = (out / "nodes.log").read_text() if (out / "nodes.log").exists() else ""
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:] + log[-2000:]
    doc = json.loads((out / "soak.json").read_text())
    s, k, c = doc["soak"], doc["kills"], doc["corruption"]
    assert s["requests"] == s["answered"] == 8 and s["wrong_answers"] == 0, s["wrong"]
    assert sum(s["by_kind"].values()) == 8 and min(s["by_kind"].values()) >= 1
    assert s["plans_returned"] >= s["by_kind"]["valid"]
    assert s["bad_refused_naming_field"] == s["by_kind"]["bad"]
    assert doc["rss_mb"]["after_warmup"] > 50 and doc["rss_mb"]["growth_after_warmup"] < 50
    assert k["kills"] == 2 and k["bags_unreadable"] == 0 and k["temporaries_left_after_next_recording"] == 0
    assert k["bags"] >= 5 and k["restart_to_serving_max"] > 0  # three warm-up recordings, one per restart
    assert c["corruptions"] == c["detected"] == 3 and c["wrongly_accepted"] == 0
    assert "| wrong answers | 0 | 0 |" in proc.stdout and (out / "soak.md").read_text() in proc.stdout
    assert doc["meta"]["command"].startswith("gmam soak --params")
