"""A separate ROS process: goals to the planning action, with feedback, a queued goal and
cancels.

Usage: plan_action.py QUERY_JSON OUT_DIR BUDGET.  Prints one JSON line with what it saw; the
anytime goal's plan is saved to OUT_DIR/plan.npz for the test to check geometrically.
"""
import json
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node

from gmam_msgs.action import PlanManipulation as PlanAction
from gmam_msgs_py.plan_conv import plan_from_response
from gmam_planner.cell.geometry import Pose
from gmam_planner.ros.client import PlanActionClient, PlanClient, make_request


def feedback_recorder(log: list):
    def record(fb) -> None:
        log.append({"received": time.monotonic(), "elapsed": fb.elapsed, "expansions": fb.expansions,
                    "has_plan": fb.has_plan, "best_path_duration": fb.best_path_duration,
                    "best_transitions": fb.best_transitions, "improvements": fb.improvements})
    return record


def outcome(result, status: int, feedback: list, done: float) -> dict:
    return {"goal_status": status, "status": result.status, "success": result.success,
            "message": result.message, "path_duration": result.statistics.path_duration,
            "transitions": result.statistics.transitions, "points": len(result.trajectory.points),
            "bag_path": result.bag_path, "improvements": result.statistics.improvements,
            "feedback": feedback, "done": done}


def main() -> int:
    query = json.loads(Path(sys.argv[1]).read_text())
    out_dir, budget = Path(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    node = Node("test_plan_action_client")
    client = PlanActionClient(node)
    if not client.wait(240.0):
        print("action server not available", file=sys.stderr)
        return 1
    start = Pose(np.array(query["start"][:3]), np.array(query["start"][3:]))
    goal = Pose(np.array(query["goal"][:3]), np.array(query["goal"][3:]))

    def send(planning_time: float, log: list, seed: int = 3):
        g = make_request(start, goal, seed=seed, planning_time=planning_time, message_type=PlanAction.Goal)
        for _ in range(240):  # the planner may still be receiving its artifacts: NOT_READY
            handle = client.send(g, feedback_recorder(log))
            res, status = handle.result(600.0)
            if res.status != res.NOT_READY:
                return handle, res, status
            log.clear()
            time.sleep(1.0)
        raise RuntimeError("planner never ready")

    out: dict[str, object] = {}
    send(0.0, [])  # ready, and the task-invariant caches warm
    # an anytime goal, and a second goal sent while it runs: queued, answered after it
    log_a, log_b = [], []
    ga = make_request(start, goal, seed=3, planning_time=budget, message_type=PlanAction.Goal)
    gb = make_request(start, goal, seed=4, message_type=PlanAction.Goal)
    a = client.send(ga, feedback_recorder(log_a))
    b = client.send(gb, feedback_recorder(log_b))
    res_a, status_a = a.result(600.0)
    done_a = time.monotonic()
    res_b, status_b = b.result(600.0)
    out["anytime"] = outcome(res_a, status_a, log_a, done_a)
    out["queued"] = outcome(res_b, status_b, log_b, time.monotonic())
    traj = plan_from_response(res_a).trajectory
    np.savez(out_dir / "plan.npz", times=traj.times, positions=traj.positions, object_poses=traj.object_poses,
             joint_names=np.array(traj.joint_names), holding=np.array(traj.holding))
    # cancelled once it has a plan: the best plan so far comes back within a second
    log_c: list = []
    c = client.send(make_request(start, goal, seed=5, planning_time=60.0, message_type=PlanAction.Goal),
                    feedback_recorder(log_c))
    deadline = time.monotonic() + 300.0
    while not any(f["has_plan"] for f in log_c) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    asked = time.monotonic()
    c.cancel()
    res_c, status_c = c.result(60.0)
    out["cancel_with_plan"] = {**outcome(res_c, status_c, log_c, time.monotonic()), "asked": asked}
    # cancelled at once: no plan yet
    log_d: list = []
    d = client.send(make_request(start, goal, seed=6, planning_time=60.0, message_type=PlanAction.Goal),
                    feedback_recorder(log_d))
    asked = time.monotonic()
    d.cancel()
    res_d, status_d = d.result(60.0)
    out["cancel_at_once"] = {**outcome(res_d, status_d, log_d, time.monotonic()), "asked": asked}
    # cancelled while it waits behind another goal: CANCELED at once (it once waited for its
    # turn), the goal ahead of it planned on undisturbed
    log_r: list = []
    r = client.send(make_request(start, goal, seed=7, planning_time=budget, message_type=PlanAction.Goal),
                    feedback_recorder(log_r))

    def cancel_at_once(seed: int) -> dict:
        g = client.send(make_request(start, goal, seed=seed, message_type=PlanAction.Goal))
        asked = time.monotonic()
        g.cancel()
        res, status = g.result(60.0)
        return {**outcome(res, status, [], time.monotonic()), "asked": asked}

    out["cancel_queued"] = {**cancel_at_once(8), "ahead_done": r.done()}
    res_r, status_r = r.result(600.0)
    out["ahead_of_cancelled"] = outcome(res_r, status_r, log_r, time.monotonic())
    # cancelled while a service call is planned: the same (it once waited for that query)
    service = PlanClient(node)
    busy = service.client.call_async(make_request(start, goal, seed=9, planning_time=budget))
    deadline = time.monotonic() + 1.0  # the call reaches the node and its search starts
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    out["cancel_behind_service"] = {**cancel_at_once(10), "service_done": busy.done()}
    deadline = time.monotonic() + 600.0
    while not busy.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    out["service_ahead"] = {"success": busy.done() and busy.result().success}
    print(json.dumps(out))
    client.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
