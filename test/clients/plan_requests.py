"""A separate ROS process: late subscriber to the artifacts, then a battery of plan requests.

Usage: plan_requests.py QUERIES_JSON OUT_DIR.  Prints one JSON line with what it saw; a solved
plan is saved to OUT_DIR/plan.npz for the test to check geometrically.
"""
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node

from gmam_msgs.msg import Artifacts, Heuristic, RoadmapArray
from gmam_msgs.srv import PlanManipulation
from gmam_msgs_py.plan_conv import plan_from_response
from gmam_planner.cell.geometry import Pose
from gmam_planner.ros.client import PlanClient, make_request
from gmam_planner.ros.common import LATCHED


def set_parameter(node: Node, target: str, name: str, value) -> dict:
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    remote = AsyncParameterClient(node, target)
    if not remote.wait_for_services(timeout_sec=30.0):
        return {"ok": None, "reason": f"no parameter services of {target}"}
    future = remote.set_parameters([Parameter(name, value=value)])
    rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
    if not future.done():
        return {"ok": None, "reason": "no answer"}
    result = future.result().results[0]
    return {"ok": result.successful, "reason": result.reason}


def main() -> int:
    query = json.loads(Path(sys.argv[1]).read_text())
    out_dir = Path(sys.argv[2])
    rclpy.init()
    node = Node("test_plan_client")
    seen: dict[str, object] = {}
    for topic, msg_type in (("/gmam/artifacts", Artifacts), ("/gmam/roadmaps", RoadmapArray),
                            ("/gmam/heuristic", Heuristic)):
        node.create_subscription(msg_type, topic, lambda m, t=topic: seen.setdefault(t, m), LATCHED)
    client = PlanClient(node)
    if not client.wait(240.0):
        print("service not available", file=sys.stderr)
        return 1
    deadline = time.monotonic() + 120.0
    while len(seen) < 3 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.2)
    start = Pose(np.array(query["start"][:3]), np.array(query["start"][3:]))
    goal = Pose(np.array(query["goal"][:3]), np.array(query["goal"][3:]))
    air = Pose(start.position + np.array([0.0, 0.0, 0.3]), start.orientation)
    bad_quat = Pose(start.position, np.array([0.0, 0.0, 0.0, 2.0]))
    nan_pose = Pose(np.array([np.nan, 0.0, 1.0]), start.orientation)
    requests = {
        "nan": make_request(nan_pose, goal),
        "non_unit_quaternion": make_request(start, bad_quat),
        "not_on_surface": make_request(air, goal),
        "unknown_method": make_request(start, goal, method="teleport"),
        "negative_timeout": make_request(start, goal, timeout=-1.0),
        "tiny_timeout": make_request(start, goal, timeout=0.05),
        "bad_start_state": make_request(start, goal, start_state={"baxter/left_s9": 0.1}),
    }
    results = {}
    for name, req in requests.items():
        t0 = time.monotonic()
        res = client.call_ready(req, 120.0)
        results[name] = {"success": res.success, "status": res.status, "message": res.message,
                         "elapsed": time.monotonic() - t0}
    # Many calls at once, while the node plans a real query: all answered (queued by the node;
    # rclpy's default service QoS kept the last 10 and dropped the others unanswered).
    busy = client.client.call_async(make_request(start, goal, timeout=60.0, seed=3))
    futures = [busy] + [client.client.call_async(make_request(start, goal, method="bogus"))
                        for _ in range(24)]
    deadline = time.monotonic() + 120.0
    while not all(f.done() for f in futures) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    results["concurrent_answered"] = sum(1 for f in futures if f.done())
    results["concurrent_busy_success"] = busy.done() and busy.result().success
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3, record=True), 200.0)
    results["solve"] = {"success": res.success, "status": res.status, "message": res.message,
                        "bag_path": res.bag_path, "bag_error": res.bag_error,
                        "points": len(res.trajectory.points),
                        "transitions": [t.kind for t in res.transitions],
                        "path_duration": res.statistics.path_duration,
                        "first_path_duration": res.statistics.first_path_duration,
                        "found_path_duration": res.statistics.found_path_duration,
                        "improvements": res.statistics.improvements}
    if res.success:
        plan = plan_from_response(res)
        np.savez(out_dir / "plan.npz", times=plan.trajectory.times, positions=plan.trajectory.positions,
                 object_poses=plan.trajectory.object_poses, joint_names=np.array(plan.trajectory.joint_names),
                 holding=np.array(plan.trajectory.holding), velocities=plan.trajectory.velocities,
                 accelerations=plan.trajectory.accelerations)
    # from arms away from home (the test gives their joint positions)
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3,
                                         start_state=query["start_state"]), 200.0)
    results["solve_from_state"] = {
        "success": res.success, "message": res.message,
        "first": [res.transitions[0].kind, res.transitions[0].from_state, res.transitions[0].to_state]
        if res.transitions else [],
        "first_point": list(res.trajectory.points[0].positions) if res.trajectory.points else [],
        "joint_names": list(res.trajectory.joint_names)}
    if results["solve"]["success"]:
        # from the middle of the first plan's carry: the arm holding the object goes on with it
        tr = plan.trajectory
        held = [i for i, h in enumerate(tr.holding) if h and "+" not in h]
        i = held[len(held) // 2]
        state = dict(zip(tr.joint_names, (float(v) for v in tr.positions[i])))
        res = client.call_ready(make_request(tr.object_pose(i), goal, timeout=60.0, seed=3, record=True,
                                             start_state=state, start_holding=tr.holding[i]), 200.0)
        results["solve_held"] = {"success": res.success, "message": res.message, "holder": tr.holding[i],
                                 "first_holding": res.holding[0] if res.holding else None,
                                 "bag_path": res.bag_path}
    # run-time parameters: the planner takes gripper_time at once, refuses a bad timeout and
    # any start-up parameter; the preprocessing node refuses its own
    results["params"] = {"gripper": set_parameter(node, "planner_node", "planner.gripper_time", 0.6),
                         "bad_timeout": set_parameter(node, "planner_node", "planner.timeout", -1.0),
                         "fixed": set_parameter(node, "planner_node", "object.size", [0.04, 0.04, 0.2]),
                         "preprocessing": set_parameter(node, "preprocessing_node", "preprocessing.seed", 7),
                         # each once crashed the node: a home pathlib cannot find, a plan of days
                         "bad_bag_dir": set_parameter(node, "planner_node", "planner.bag_dir",
                                                      "~nosuchuser/bags"),
                         "empty_bag_dir": set_parameter(node, "planner_node", "planner.bag_dir", ""),
                         "tiny_scaling": set_parameter(node, "planner_node", "planner.velocity_scaling",
                                                       1e-9),
                         "no_candidates": set_parameter(node, "planner_node", "planner.child_candidates", 0),
                         # names the node never declared: rclpy's own refusal named none
                         "left_out": set_parameter(node, "planner_node", "planner.check_resolution", 0.002),
                         "misspelt": set_parameter(node, "planner_node", "planner.timeot", 5.0),
                         "not_listed": set_parameter(node, "graph_node", "obstacle.crate.size", [0.1, 0.1,
                                                                                                 0.1])}
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3), 200.0)
    tr = plan_from_response(res).trajectory if res.success else None
    results["after_params"] = {"success": res.success, "waits": [] if tr is None else [
        float(tr.times[i] - tr.times[i - 1]) for i in range(1, len(tr.times))
                if tr.holding[i] != tr.holding[i - 1]]}
    # planner.planning_time set at run time: the same query searched on after its first plan
    results["params"]["budget"] = set_parameter(node, "planner_node", "planner.planning_time", 10.0)
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3), 200.0)
    results["anytime"] = {"success": res.success, "improvements": res.statistics.improvements,
                          "first_path_duration": res.statistics.first_path_duration,
                          "path_duration": res.statistics.path_duration,
                          "anytime": list(zip(res.statistics.improvement_times,
                                              res.statistics.improvement_path_durations))}
    # and back to 0: the first plan, as the paper's Alg. 2 returns it
    results["params"]["budget_off"] = set_parameter(node, "planner_node", "planner.planning_time", 0.0)
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3), 200.0)
    results["first_only"] = {"success": res.success, "improvements": res.statistics.improvements,
                             "path_duration": res.statistics.path_duration,
                             "found_path_duration": res.statistics.found_path_duration,
                             "first_path_duration": res.statistics.first_path_duration,
                             "transitions": [(t.kind, list(t.arms)) for t in res.transitions],
                             "duration": plan_from_response(res).trajectory.duration if res.success else 0.0}
    # overlap_motions: the same plan, the next arm setting off before the last one stops
    results["params"]["overlap"] = set_parameter(node, "planner_node", "planner.overlap_motions", True)
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3), 200.0)
    results["overlapped"] = {"success": res.success,
                             "found_path_duration": res.statistics.found_path_duration,
                             "transitions": [(t.kind, list(t.arms)) for t in res.transitions],
                             "comments": [t.comment for t in res.transitions],
                             "duration": plan_from_response(res).trajectory.duration if res.success else 0.0}
    # planner.bag_dir at run time: where no bag can be written, refused with the reason; a
    # directory that goes away after it was set (replaced by a file: chmod does not stop root)
    # leaves the plan answered, the reason in bag_error
    blocker = out_dir / "a_file"
    blocker.write_text("not a directory")
    doomed = out_dir / "doomed_bags"
    results["params"]["bag_dir_under_file"] = set_parameter(node, "planner_node", "planner.bag_dir",
                                                            str(blocker / "bags"))
    results["params"]["bag_dir_in_proc"] = set_parameter(node, "planner_node", "planner.bag_dir",
                                                         "/proc/gmam_bags")
    results["params"]["bag_dir_doomed"] = set_parameter(node, "planner_node", "planner.bag_dir", str(doomed))
    results["doomed_made"] = doomed.is_dir()
    if doomed.is_dir():
        doomed.rmdir()
        doomed.write_text("now a file")
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3, record=True), 200.0)
    results["lost_bag"] = {"success": res.success, "status": res.status, "message": res.message,
                           "bag_path": res.bag_path, "bag_error": res.bag_error,
                           "points": len(res.trajectory.points),
                           "doomed": str(doomed)}
    # back where the test looks for bags (the README's example client records after this one)
    results["params"]["bag_dir_restored"] = set_parameter(node, "planner_node", "planner.bag_dir",
                                                          str(out_dir / "bags"))
    # a malformed G_MAM from some other publisher is ignored, logged, and planning goes on
    from gmam_msgs.msg import Automaton, AutomatonState
    rogue = node.create_publisher(Automaton, "/gmam/automaton", LATCHED)
    rogue.publish(Automaton(arms=["left", "right"], k=1, states=[AutomatonState(name="left", kind=7)]))
    time.sleep(2.0)
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3), 200.0)
    results["after_rogue"] = {"success": res.success, "message": res.message}
    # artifacts of the right cell whose contents do not fit it: ignored, the planner kept
    bad = copy.deepcopy(seen["/gmam/artifacts"])
    bad.home[0].positions = [0.0, 0.0, 0.0]
    node.create_publisher(Artifacts, "/gmam/artifacts", LATCHED).publish(bad)
    time.sleep(2.0)
    res = client.call_ready(make_request(start, goal, timeout=60.0, seed=3), 200.0)
    results["after_bad_artifacts"] = {"success": res.success, "message": res.message}
    after = client.call_ready(make_request(start, goal, method="teleport"), 60.0)
    results["still_serving"] = after is not None and after.status == PlanManipulation.Response.INVALID_REQUEST
    results["latched"] = {t: getattr(m, "cell_hash", "") for t, m in seen.items()}
    results["roadmap_sizes"] = {r.arm: len(r.vertices) // max(1, r.dof)
                                for r in seen["/gmam/roadmaps"].roadmaps} \
        if "/gmam/roadmaps" in seen else {}
    print(json.dumps(results))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
