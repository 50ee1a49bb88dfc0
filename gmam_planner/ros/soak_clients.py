"""The soak's client processes (``gmam soak``, :mod:`gmam_planner.ros.soak`): each its own
rclpy node, sending its share of the requests of :func:`~gmam_planner.bench.soak_plan.plan_tasks`
in turn (service calls, and action goals it cancels) and keeping what came back."""

from __future__ import annotations

import pickle
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..bench.soak_plan import CALL_TIMEOUT, CANCEL_BUDGET, SoakConfig, plan_tasks, progress_bar

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from .soak import Nodes


def bad_request(name: str, start: Pose, goal: Pose, ctx: dict, message_type: type) -> Any:
    """The request (or goal) of bad kind ``name``: the query (start, goal) with one field made
    invalid.  ``ctx``: ``arms``, ``joints`` (arm -> joint names), ``hi`` (arm -> upper limits)."""
    from ..cell.geometry import Pose
    from .client import make_request

    def req(s: Pose = start, g: Pose = goal, **kw: Any) -> Any:
        return make_request(s, g, message_type=message_type, **kw)

    arm = ctx["arms"][0]
    names, hi = ctx["joints"][arm], ctx["hi"][arm]
    nan, inf = float("nan"), float("inf")
    if name == "unknown_method":
        return req(method="teleport")
    if name == "negative_timeout":
        return req(timeout=-1.0)
    if name == "infinite_timeout":
        return req(timeout=inf)
    if name == "nan_timeout":
        return req(timeout=nan)
    if name == "timeout_too_long":
        return req(timeout=1e9)
    if name == "negative_planning_time":
        return req(planning_time=-2.0)
    if name == "nan_planning_time":
        return req(planning_time=nan)
    if name == "negative_goal_tolerance":
        return req(goal_tolerance=-0.05)
    if name == "unknown_arm_in_start_holding":
        return req(start_holding="middle")
    if name == "start_holding_without_a_grasp":  # every arm at home, far from the object
        return req(start_holding=arm)
    if name == "nan_start_position":
        return req(s=Pose(np.array([nan, *start.position[1:]]), start.orientation))
    if name == "infinite_goal_position":
        return req(g=Pose(np.array([*goal.position[:2], inf]), goal.orientation))
    if name == "nan_goal_orientation":
        return req(g=Pose(goal.position, np.array([0.0, 0.0, nan, 1.0])))
    if name == "non_unit_quaternion":
        return req(g=Pose(goal.position, np.array([0.0, 0.0, 0.0, 2.0])))
    if name == "zero_quaternion":
        return req(s=Pose(start.position, np.zeros(4)))
    if name == "start_in_the_air":  # between two boards (0.3 m apart on shelves): resting on none
        return req(s=Pose(start.position + np.array([0.0, 0.0, 0.15]), start.orientation))
    if name == "unknown_joint":
        return req(start_state={names[0].rsplit("_", 1)[0] + "_s9": 0.1})
    if name == "arm_given_in_part":
        return req(start_state={names[0]: 0.0})
    if name == "joint_outside_its_limits":
        return req(start_state={n: float(h) + 0.5 for n, h in zip(names, hi)})
    if name == "nan_joint_position":
        return req(start_state={n: (nan if i == 1 else 0.0) for i, n in enumerate(names)})
    if name == "names_and_positions_differ_in_length":
        msg = req()
        msg.start_state.name = list(names[:2])
        msg.start_state.position = [0.0]
        return msg
    raise KeyError(name)


def _pose(values):
    from ..cell.geometry import Pose

    return Pose(np.array(values[:3], dtype=float), np.array(values[3:], dtype=float))


def _spin_for(node, seconds: float) -> None:
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=min(0.02, max(0.0, end - time.monotonic())))


def _traj_arrays(response) -> dict:
    from gmam_msgs_py.plan_conv import plan_from_response

    tr = plan_from_response(response).trajectory
    return {
        "joint_names": list(tr.joint_names),
        "times": np.asarray(tr.times),
        "positions": np.asarray(tr.positions),
        "object_poses": np.asarray(tr.object_poses),
        "holding": list(tr.holding),
    }


def _keep_answer(row: dict, res: Any) -> None:
    """What ``row`` keeps of an answer (a response or an action result; None: none came)."""
    from ..status import Status

    if res is None:
        row.pop("round_trip", None)
        return
    row.update(answered=True, status=Status.name_of(res.status), message=res.message,
               search_time=float(res.statistics.search_time), success=bool(res.success))
    if res.success and res.trajectory.points:
        row["traj"] = _traj_arrays(res)


def client_main(index: int, tasks: list[dict], ctx: dict, out: str, ticks: Any) -> None:
    """One soak client (a process of its own): its tasks in turn; results pickled to ``out``."""
    import rclpy
    from rclpy.node import Node

    from gmam_msgs.action import PlanManipulation as PlanAction
    from gmam_msgs.srv import PlanManipulation

    from .client import PlanActionClient, PlanClient, make_request

    rclpy.init()
    node = Node(f"gmam_soak_client_{index}")
    service, action = PlanClient(node), PlanActionClient(node)
    queries = [(_pose(s), _pose(g)) for s, g in ctx["queries"]]
    results = []
    try:
        service.wait(120.0)
        action.wait(120.0)
        for task in tasks:
            start, goal = queries[task["query"]]
            row: dict[str, Any] = {"id": task["id"], "kind": task["kind"], "client": index, "answered": False}
            if task["kind"] == "cancel":
                goal_msg = make_request(
                    start, goal, seed=task["seed"], planning_time=CANCEL_BUDGET, message_type=PlanAction.Goal
                )
                t0 = time.monotonic()
                handle = action.send(goal_msg, timeout=60.0)
                if handle is not None:
                    accepted = time.monotonic()
                    end = accepted + task["delay"]
                    while time.monotonic() < end and not handle.done():
                        rclpy.spin_once(node, timeout_sec=0.01)
                    asked = time.monotonic()
                    first = handle.done()
                    handle.cancel()
                    res, goal_status = handle.result(CALL_TIMEOUT)
                    done = time.monotonic()
                    row.update(
                        accepted=accepted - t0,
                        asked=asked - accepted,
                        latency=done - asked,
                        result_first=first,
                        goal_status=int(goal_status),
                    )
                    _keep_answer(row, res)
            else:
                if task["kind"] == "bad":
                    req = bad_request(task["bad"], start, goal, ctx, PlanManipulation.Request)
                    row["bad"] = task["bad"]
                else:
                    req = make_request(start, goal, seed=task["seed"])
                t0 = time.monotonic()
                res = service.call(req, CALL_TIMEOUT)
                row["round_trip"] = time.monotonic() - t0
                _keep_answer(row, res)
            row["query"], row["seed"] = task["query"], task["seed"]
            results.append(row)
            if ticks is not None:
                ticks.put(1)
    finally:
        with open(out, "wb") as f:
            pickle.dump(results, f)
        action.client.destroy()
        node.destroy_node()
        rclpy.shutdown()


def run_soak_phase(config: SoakConfig, nodes: Nodes, ctx: dict, tmp: Path) -> list[dict]:
    """The soak: the tasks over ``config.clients`` processes at once; their rows, in task order."""
    import multiprocessing as mp

    tasks = plan_tasks(config)
    spawn = mp.get_context("spawn")
    ticks = spawn.Queue()
    procs, files = [], []
    for c in range(config.clients):
        mine = [t for t in tasks if t["id"] % config.clients == c]
        path = tmp / f"client_{c}.pkl"
        files.append(path)
        p = spawn.Process(target=client_main, args=(c, mine, ctx, str(path), ticks), daemon=True)
        p.start()
        procs.append(p)
    done = 0
    with progress_bar(len(tasks), config.progress, "soak") as bar:
        while any(p.is_alive() for p in procs) or not ticks.empty():
            try:
                ticks.get(timeout=0.5)
            except Exception:  # noqa: BLE001 - queue.Empty
                continue
            done += 1
            bar.update(1)
            if nodes.launch.failed():
                break
    for p in procs:
        p.join(timeout=60.0)
        if p.is_alive():
            p.kill()
    rows = []
    for path in files:
        if path.exists():
            rows += pickle.loads(path.read_bytes())
    by_id = {r["id"]: r for r in rows}
    return [
        by_id.get(
            t["id"],
            {
                "id": t["id"],
                "kind": t["kind"],
                "answered": False,
                "bad": t.get("bad"),
                "query": t["query"],
                "seed": t["seed"],
            },
        )
        for t in tasks
    ]
