"""The three nodes across real processes: latched artifacts, the planning service, bags.

A client in another process is a late subscriber to the preprocessing artifacts, sends bad
requests of every kind (each must fail with a message naming the problem while the node keeps
serving), several concurrent calls, and one real query whose plan is re-checked here; a
planner started beside the graph node of another cell says so (gmam_planner.ros.planner_node).
"""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIG, ROOT
from gmam_planner.bags import read_plan_bag
from gmam_planner.bench.queries import random_queries
from gmam_planner.cell.parse import load_cell
from gmam_planner.preprocessing.pipeline import preprocess
from gmam_planner.ros.launcher import Launch
from gmam_planner.trajectory.plan import Plan, PlanStatistics, Trajectory
from gmam_planner.world.workcell import Workcell
from planning_fixtures import check_plan

BIN = Path(sys.executable).parent
PARAMS = CONFIG / "shelves.yaml"
AMAX = (3.0, 3.0, 4.0, 4.0, 6.0, 6.0, 6.0)  # rad/s^2, joints s0..w2
GRIPPER_TIME = 0.3  # s

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.fixture(scope="module")
def session(tmp_path_factory, ros_env):
    cell = load_cell(PARAMS, require_geometry=True)
    artifacts, _ = preprocess(cell, progress=False)  # warm the cache the node will load
    wc = Workcell(cell)
    start, goal = random_queries(cell, wc, 1, seed=3)[0]
    tmp = tmp_path_factory.mktemp("nodes")
    query = tmp / "query.json"
    away = artifacts.home["left"] + np.array([-0.4, 0.2, 0.3, 0.5, 0.2, 0.1, 0.0])
    query.write_text(json.dumps({"start": start.as_list(), "goal": goal.as_list(),
                                 "start_state": dict(zip(wc.joint_names("left"), away.tolist()))}))
    # the shipped cell, bags redirected into the test's folder, the trajectory timed for a real
    # arm (acceleration limits per joint, as rcl passes a double array; time for the grippers)
    bag_cell = tmp / "cell.yaml"
    doc = yaml.safe_load(PARAMS.read_text())
    doc["/**"]["ros__parameters"].setdefault("planner", {}).update(
        bag_dir=str(tmp / "bags"), max_acceleration=list(AMAX), gripper_time=GRIPPER_TIME)
    bag_cell.write_text(yaml.safe_dump(doc))
    log = tmp / "nodes.log"
    with open(log, "w") as out, Launch(bag_cell, out=out, env=ros_env) as launch:
        client = subprocess.run([sys.executable, str(ROOT / "test" / "clients" / "plan_requests.py"),
                                 str(query), str(tmp)],
                                env=ros_env, capture_output=True, text=True, timeout=600)
        # the README's example of a user's own client node
        xyz_yaw = [str(v) for p in (start, goal) for v in (*p.position, 2 * math.atan2(p.orientation[2],
                                                                                       p.orientation[3]))]
        example = subprocess.run([sys.executable, str(ROOT / "docs" / "examples" / "plan_client.py"),
                                  *xyz_yaw],
                                 env=ros_env, capture_output=True, text=True, timeout=300)
        alive = {n: p.poll() is None for n, p in launch.procs.items()}
    assert client.returncode == 0, client.stderr[-3000:] + log.read_text()[-3000:]
    results = json.loads(client.stdout.strip().splitlines()[-1])
    results["example"] = {"rc": example.returncode, "out": example.stdout, "err": example.stderr}
    yield cell, wc, artifacts, start, goal, results, tmp, alive, log.read_text()
    wc.close()


def test_nodes_stay_up(session):
    *_, alive, log = session
    assert all(alive.values()), log[-3000:]
    assert "ready:" in log


def test_late_subscriber_in_another_process_receives_artifacts(session):
    cell, _, artifacts, *_rest = session
    results = _rest[2]
    assert set(results["latched"]) == {"/gmam/artifacts", "/gmam/roadmaps", "/gmam/heuristic"}
    assert set(results["latched"].values()) == {cell.digest()}
    assert results["roadmap_sizes"] == {a: len(r.vertices) for a, r in artifacts.roadmaps.items()}


@pytest.mark.parametrize("name,fragment", [
    ("nan", "object_start"), ("non_unit_quaternion", "object_goal"), ("not_on_surface", "object_start"),
    ("unknown_method", "method"), ("negative_timeout", "timeout"), ("bad_start_state", "start_state"),
])
def test_bad_requests_get_clear_errors(session, name, fragment):
    r = session[5][name]
    assert not r["success"] and r["status"] == 1, r
    assert fragment in r["message"]


def test_timeout_returns_promptly_with_timeout_status(session):
    r = session[5]["tiny_timeout"]
    assert r["status"] == 3 and r["elapsed"] < 10.0, r


def test_a_malformed_automaton_message_is_ignored_and_planning_goes_on(session):
    *_, alive, log = session
    assert session[5]["after_rogue"]["success"], session[5]["after_rogue"]
    assert "ignoring /gmam/automaton: malformed G_MAM message: states[0].kind = 7" in log
    assert all(alive.values())


def test_artifacts_whose_contents_do_not_fit_the_cell_are_ignored_and_planning_goes_on(session):
    """The right cell hash, a home configuration of 3 joints: built on it, every query failed
    in pybullet; now the message is named, ignored, and the earlier planner answers."""
    *_, alive, log = session
    assert session[5]["after_bad_artifacts"]["success"], session[5]["after_bad_artifacts"]
    assert "ignoring /gmam/artifacts: its contents do not fit this cell: home of left: 3 joint positions, " \
           "expected 7" in log
    assert all(alive.values())


def test_concurrent_calls_all_answered_and_node_still_serves(session):
    results = session[5]
    assert results["concurrent_answered"] == 25 and results["concurrent_busy_success"]
    assert results["still_serving"]


def test_service_plan_is_valid_and_bag_reads_back(session):
    cell, wc, artifacts, start, goal, results, tmp, *_ = session
    solve = results["solve"]
    assert solve["success"], solve
    z = np.load(tmp / "plan.npz")
    traj = Trajectory(list(z["joint_names"]), z["times"], z["positions"], z["object_poses"],
                      list(z["holding"]))
    plan = Plan([], traj, PlanStatistics())
    problems = check_plan(cell, wc, artifacts.home, plan, start, goal, cell.planner.goal_tolerance)
    assert not problems, problems[:10]
    request, recorded = read_plan_bag(solve["bag_path"])
    assert str(tmp / "bags") in solve["bag_path"] and solve["bag_error"] == ""
    np.testing.assert_allclose(recorded.trajectory.positions, traj.positions)
    np.testing.assert_allclose(recorded.trajectory.times, traj.times, atol=1e-9)
    assert [t.kind for t in recorded.transitions] == solve["transitions"]
    np.testing.assert_allclose(recorded.trajectory.velocities, z["velocities"])
    np.testing.assert_allclose(recorded.trajectory.accelerations, z["accelerations"])


def test_service_trajectory_is_timed_within_the_cells_acceleration_limits(session):
    from gmam_planner.trajectory.accel_timing import point_accelerations
    cell, wc, artifacts, start, goal, results, tmp, *_ = session
    assert results["solve"]["success"]
    z = np.load(tmp / "plan.npz")
    assert z["velocities"].shape == z["accelerations"].shape == z["positions"].shape
    limit = np.tile(AMAX, len(cell.arms)) * (1 + 1e-5)  # times travel as integer nanoseconds
    assert np.all(np.abs(point_accelerations(z["positions"], z["times"])) <= limit)
    assert np.all(np.abs(z["accelerations"]) <= limit)
    assert not z["velocities"][0].any() and not z["velocities"][-1].any()
    assert z["times"][-1] > results["solve"]["path_duration"]  # ramps: longer than the paper's timing
    # the arms wait for the gripper wherever the holders change
    holding = list(z["holding"])
    changes = [i for i in range(1, len(holding)) if holding[i] != holding[i - 1]]
    assert changes and holding[-1] == ""
    for i in changes:
        assert z["times"][i] - z["times"][i - 1] == pytest.approx(GRIPPER_TIME, abs=1e-6)
        np.testing.assert_array_equal(z["positions"][i], z["positions"][i - 1])


def test_service_bag_reads_back_with_mcap_too(session):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    tmp, results = session[6], session[5]
    solve = results["solve"]
    assert solve["success"], solve
    z = np.load(tmp / "plan.npz")
    (mcap_file,) = list(Path(solve["bag_path"]).glob("*.mcap"))
    with mcap_file.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        trajs = [m for _, _, _, m in reader.iter_decoded_messages(topics=["/gmam/trajectory"])]
    (traj,) = trajs
    np.testing.assert_allclose(np.array([p.positions for p in traj.points]), z["positions"])
    assert list(traj.joint_names) == list(z["joint_names"])


def test_service_plans_from_the_arms_start_state(session):
    """The request's start_state travels to the planner: the plan starts there and brings the
    arm home first."""
    cell, wc, artifacts, start, goal, results, *_ = session
    r = results["solve_from_state"]
    assert r["success"], r
    assert r["first"] == ["move", "start", "start"]
    q = dict(zip(r["joint_names"], r["first_point"]))
    given = json.loads((session[6] / "query.json").read_text())["start_state"]
    assert all(abs(q[n] - v) < 1e-9 for n, v in given.items())


def test_the_example_client_node_plans_and_prints_the_stages(session):
    results, tmp = session[5], session[6]
    example = results["example"]
    assert example["rc"] == 0, example["out"] + example["err"][-3000:]
    lines = example["out"].splitlines()
    kinds = [line.split(" s  ")[1].split()[0] for line in lines if " s  " in line]
    assert len(kinds) >= 2 and set(kinds) <= {"move", "transfer", "regrasp", "handoff"}
    assert kinds[0] == kinds[-1] == "move"  # approach first, release and retreat last
    assert "baxter/left_s0" in example["out"] and f"recorded to {tmp / 'bags'}" in example["out"]
    # one trajectory per arm, in the robot's own joint names, and the grasps and releases
    assert [line.split(":")[0] for line in lines if line.startswith("arm ")] == ["arm left", "arm right"]
    assert "left_s0, left_s1" in example["out"] and "right_w2" in example["out"]
    grippers = [line.split(":")[1].split()[0] for line in lines if line.startswith("gripper ")]
    assert grippers[0] == "close" and grippers[-1] == "open"
    assert grippers.count("close") == grippers.count("open")


def test_an_arm_holding_the_object_at_the_start_goes_on_with_it(session):
    """start_holding through the service (from the middle of the first plan's carry), and
    recorded in the bag's request."""
    held = session[5]["solve_held"]
    assert held["success"], held
    assert held["first_holding"] == held["holder"]
    request, _ = read_plan_bag(held["bag_path"])
    assert request["start_holding"] == held["holder"]


def test_the_service_bags_pass_gmam_check(session):
    """Both recorded plans (from home; from an arm holding the object, in the execution timing
    with gripper waits) pass the independent check against the cell."""
    from gmam_planner.bags import check_bag
    cell, wc, *_ = session
    results = session[5]
    for name in ("solve", "solve_held"):
        problems, trajectory = check_bag(results[name]["bag_path"], wc, cell.planner.goal_tolerance)
        assert problems == [] and len(trajectory.times) > 1, (name, problems)


def test_run_time_parameters_change_the_next_plan_and_bad_ones_are_refused(session):
    """`ros2 param set` on the running nodes: planner.gripper_time takes effect at the next
    query; an invalid value, a start-up parameter of the planner and one of the preprocessing
    node, one the cell file leaves out and a misspelt or unlisted one are refused with a reason
    naming the parameter."""
    results = session[5]
    params = results["params"]
    assert params["gripper"] == {"ok": True, "reason": ""}, params
    assert params["bad_timeout"]["ok"] is False
    assert "parameter 'planner.timeout' = -1.0: must be > 0.0" in params["bad_timeout"]["reason"]
    for key, fragment in (("bad_bag_dir",
                           "parameter 'planner.bag_dir' = '~nosuchuser/bags': cannot expand '~'"),
                          ("empty_bag_dir", "parameter 'planner.bag_dir' = '': must name a directory"),
                          ("tiny_scaling", "parameter 'planner.velocity_scaling' = 1e-09: must be >= 0.01"),
                          ("no_candidates", "parameter 'planner.child_candidates' = 0: must be >= 1")):
        assert params[key]["ok"] is False and fragment in params[key]["reason"], params[key]
    for key, name in (("fixed", "object.size"), ("preprocessing", "preprocessing.seed")):
        assert params[key]["ok"] is False
        assert params[key]["reason"].startswith(f"{name}: read from the cell file at start-up"), params[key]
    for key, fragment in (
            ("left_out",
             "planner.check_resolution: not in the cell file, so the node has its default since start-up"),
            ("misspelt",
             "parameter 'planner.timeot' = 5.0: unknown parameter (did you mean 'planner.timeout'?)"),
            ("not_listed",
             "parameter 'obstacle.crate.size' = [0.1, 0.1, 0.1]: unknown parameter: 'crate' is not "
                           "listed in 'obstacles'")):
        assert params[key]["ok"] is False and fragment in params[key]["reason"], params[key]
    after = results["after_params"]
    assert after["success"] and after["waits"]
    assert after["waits"] == pytest.approx([0.6] * len(after["waits"]), abs=1e-6)
    # planner.planning_time set at run time: the same first plan, then never a longer one
    assert params["budget"] == params["budget_off"] == {"ok": True, "reason": ""}, params
    first, anytime = results["first_only"], results["anytime"]
    assert first["success"] and first["improvements"] == 0
    assert first["found_path_duration"] == pytest.approx(results["solve"]["found_path_duration"])
    assert anytime["success"]
    assert anytime["first_path_duration"] == pytest.approx(first["found_path_duration"])
    assert anytime["path_duration"] <= first["path_duration"] + 1e-9
    assert len(anytime["anytime"]) == anytime["improvements"] + 1
    assert anytime["anytime"][-1][1] == pytest.approx(anytime["path_duration"])
    # planner.overlap_motions true: the same plan, executed with overlapping arm motions
    assert params["overlap"] == {"ok": True, "reason": ""}, params
    overlapped = results["overlapped"]
    assert overlapped["success"] and overlapped["transitions"] == first["transitions"]
    assert overlapped["found_path_duration"] == pytest.approx(first["found_path_duration"])
    assert overlapped["duration"] < first["duration"] - 0.1
    assert any("sets off" in c for c in overlapped["comments"]), overlapped["comments"]


def test_a_bag_dir_where_no_bag_can_be_written_is_refused_at_run_time(session):
    """`ros2 param set /planner_node planner.bag_dir` to a path under a regular file or in /proc:
    refused with the reason naming planner.bag_dir (it was accepted, and each recording lost)."""
    params, tmp = session[5]["params"], session[6]
    under = params["bag_dir_under_file"]
    assert under["ok"] is False, under
    assert under["reason"] == (f"parameter 'planner.bag_dir' = '{tmp / 'a_file' / 'bags'}': cannot write "
                               f"there: "
                               f"{tmp / 'a_file'} is a file, not a directory"), under
    proc = params["bag_dir_in_proc"]
    assert proc["ok"] is False and proc["reason"].startswith(
        "parameter 'planner.bag_dir' = '/proc/gmam_bags': cannot write there: "), proc
    assert params["bag_dir_doomed"] == {"ok": True, "reason": ""} and session[5]["doomed_made"]
    assert params["bag_dir_restored"] == {"ok": True, "reason": ""}


def test_a_recording_that_fails_after_start_up_is_said_in_bag_error(session):
    """The bag directory replaced by a file after it was set: the plan is still answered
    (success, SUCCESS, the trajectory), bag_path is empty and bag_error says why."""
    lost = session[5]["lost_bag"]
    assert lost["success"] and lost["status"] == 0 and lost["points"] > 1, lost
    assert lost["bag_path"] == ""
    assert lost["bag_error"] == f"{lost['doomed']} is not a directory", lost
    assert f"bag not written: {lost['bag_error']}" in lost["message"]
    *_, alive, log = session
    assert all(alive.values()), log[-3000:]


def test_the_planner_ignores_an_automaton_of_another_cell_and_says_so(ros_env, tmp_path):
    """graph_node started with the table file, the other two with the shelves file: the planner
    does not serve on that automaton (every query would fail on its arms): it answers
    MISCONFIGURED, naming the topic and what differs, and `gmam plan` does not retry."""
    import time
    env = dict(ros_env, ROS_DOMAIN_ID=str((int(ros_env["ROS_DOMAIN_ID"]) + 31) % 200 + 10))
    shelves = CONFIG / "shelves.yaml"
    runs = [("graph_node", CONFIG / "table.yaml"), ("preprocessing_node", shelves), ("planner_node", shelves)]
    logs = {name: tmp_path / f"{name}.log" for name, _ in runs}  # files: a full pipe would block a node
    nodes = [subprocess.Popen([str(BIN / name), "--ros-args", "--params-file", str(params)], env=env,
                              stdout=logs[name].open("w"), stderr=subprocess.STDOUT) for name, params in runs]
    answer = ""
    try:
        deadline = time.monotonic() + 150.0
        while "ignored" not in answer and time.monotonic() < deadline:
            answer = subprocess.run([str(BIN / "gmam"), "plan", "--params", str(shelves), "--start",
                                     "0.55,1.10,0.822",
                                     "--goal", "0.47,-0.96,0.772", "--wait", "60"],
                                    env=env, capture_output=True, text=True, timeout=120).stdout
            time.sleep(1.0)
    finally:
        for p in nodes:
            p.send_signal(signal.SIGINT)
        for p in nodes:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    planner_log = logs["planner_node"].read_text()
    assert "FAILED (status 6): planner misconfigured: ignored /gmam/automaton: its G_MAM has arms " \
           "a_left, a_right, b_left, b_right instead of left, right" in answer, answer + planner_log[-2000:]
    assert "ignoring /gmam/automaton" in planner_log and "Traceback" not in planner_log
