"""The planning action across real processes: feedback while the search runs, a goal queued
behind another, and cancels (gmam_planner.ros.planner_node, gmam_planner.ros.client)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import CONFIG, ROOT
from gmam_planner.bench.queries import random_queries
from gmam_planner.cell.parse import load_cell
from gmam_planner.preprocessing.pipeline import preprocess
from gmam_planner.ros.launcher import Launch
from gmam_planner.status import Status
from gmam_planner.trajectory.plan import Plan, PlanStatistics, Trajectory
from gmam_planner.world.workcell import Workcell
from planning_fixtures import check_plan

PARAMS = CONFIG / "shelves.yaml"
BUDGET = 4.0  # s, the anytime goal's planning_time
STATUS_SUCCEEDED, STATUS_CANCELED = 4, 5  # action_msgs/GoalStatus

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope="module")
def session(tmp_path_factory, ros_env):
    cell = load_cell(PARAMS, require_geometry=True)
    artifacts, _ = preprocess(cell, progress=False)  # warm the cache the node will load
    wc = Workcell(cell)
    start, goal = random_queries(cell, wc, 1, seed=3)[0]
    tmp = tmp_path_factory.mktemp("action")
    query = tmp / "query.json"
    query.write_text(json.dumps({"start": start.as_list(), "goal": goal.as_list()}))
    log = tmp / "nodes.log"
    with open(log, "w") as out, Launch(PARAMS, out=out, env=ros_env) as launch:
        client = subprocess.run([sys.executable, str(ROOT / "test" / "clients" / "plan_action.py"),
                                 str(query),
                                 str(tmp), str(BUDGET)], env=ros_env, capture_output=True, text=True,
                                timeout=900)
        alive = all(p.poll() is None for p in launch.procs.values())
    assert client.returncode == 0, client.stderr[-3000:] + log.read_text()[-3000:]
    seen = json.loads(client.stdout.strip().splitlines()[-1])
    yield cell, wc, artifacts, start, goal, seen, tmp, alive, log.read_text()
    wc.close()


def test_the_anytime_goal_reports_its_best_plan_never_worse_at_least_every_half_second(session):
    *_, seen, _, alive, log = session
    a = seen["anytime"]
    assert alive, log[-3000:]
    assert a["goal_status"] == STATUS_SUCCEEDED and a["status"] == Status.SUCCESS, a["message"]
    fb = a["feedback"]
    assert fb, "no feedback"
    best = [f["best_path_duration"] for f in fb if f["has_plan"]]
    assert best and all(later <= earlier + 1e-9 for earlier, later in zip(best, best[1:]))
    elapsed = [f["elapsed"] for f in fb]
    assert elapsed == sorted(elapsed)
    # periodic: the planner sends one at least every 0.5 s (slack for the transport)
    gaps = np.diff([f["received"] for f in fb] + [a["done"]])
    assert gaps.max() < 1.0, gaps
    assert len(fb) >= 2  # the first plan, then the search went on within the budget


def test_the_result_is_the_last_feedbacks_best_plan_and_passes_the_plan_check(session):
    cell, wc, artifacts, start, goal, seen, tmp, *_ = session
    a = seen["anytime"]
    last = [f for f in a["feedback"] if f["has_plan"]][-1]
    assert a["path_duration"] == pytest.approx(last["best_path_duration"], abs=1e-9)
    assert a["transitions"] == last["best_transitions"]
    assert a["improvements"] == last["improvements"]
    z = np.load(tmp / "plan.npz")
    traj = Trajectory(list(z["joint_names"]), z["times"], z["positions"], z["object_poses"],
                      list(z["holding"]))
    problems = check_plan(cell, wc, artifacts.home, Plan([], traj, PlanStatistics()), start, goal,
                          cell.planner.goal_tolerance)
    assert not problems, problems[:10]


def test_a_goal_sent_while_another_runs_is_queued_and_answered_after_it(session):
    *_, seen, _, _, _ = session
    a, b = seen["anytime"], seen["queued"]
    assert b["goal_status"] == STATUS_SUCCEEDED and b["success"], b["message"]
    assert b["done"] > a["done"]
    # its search started when the first ended: its first feedback came after the first's result
    assert b["feedback"] and b["feedback"][0]["received"] >= a["done"] - 0.05


def test_a_cancel_returns_the_best_plan_so_far_within_a_second(session):
    *_, seen, _, _, _ = session
    c = seen["cancel_with_plan"]
    assert c["goal_status"] == STATUS_CANCELED
    assert c["success"] and c["status"] == Status.SUCCESS and c["points"] > 0, c["message"]
    assert c["done"] - c["asked"] < 1.0
    assert not c["bag_path"]  # no bag: record was not asked


def test_a_goal_cancelled_before_any_plan_ends_canceled_within_a_second(session):
    *_, seen, _, alive, log = session
    d = seen["cancel_at_once"]
    assert d["goal_status"] == STATUS_CANCELED
    assert d["status"] == Status.CANCELED and not d["success"] and d["points"] == 0, d["message"]
    assert d["done"] - d["asked"] < 1.0
    assert alive, log[-3000:]


@pytest.mark.parametrize("case", ["cancel_queued", "cancel_behind_service"])
def test_a_goal_cancelled_while_it_waits_ends_canceled_within_a_second(session, case):
    """Found by gmam soak: a goal cancelled while it waited (queued behind another goal, or for a
    service call being planned) ended only when its turn came, seconds later."""
    *_, seen, _, alive, log = session
    c = seen[case]
    assert c["goal_status"] == STATUS_CANCELED and c["status"] == Status.CANCELED, c["message"]
    assert not c["success"] and c["points"] == 0
    assert c["done"] - c["asked"] < 1.0
    # ... before the query ahead of it was done, and that one was not disturbed
    assert not c.get("ahead_done", c.get("service_done"))
    if case == "cancel_queued":
        a = seen["ahead_of_cancelled"]
        assert a["goal_status"] == STATUS_SUCCEEDED and a["success"], a["message"]
    else:
        assert seen["service_ahead"]["success"]
    assert alive, log[-3000:]

