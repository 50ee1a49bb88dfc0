"""gmam plan: a ROS client of /gmam/plan_manipulation (the service, or with --action the action
and its live feedback) that prints the plan summary."""
from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING, Any, Sequence

from ..cell.params import ParameterError, check_seed
from ..trajectory.plan import duration_seconds, statistics_fields, statistics_from

if TYPE_CHECKING:
    from ..cell.model import Cell


def _values(text: str, name: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise ParameterError(name, text, "expected comma-separated numbers, e.g. 0.7,0.3,0.95") from None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", metavar="FILE", help="cell parameters file (checked before calling)")
    p.add_argument("--start", required=True, help="object start: x,y,z | x,y,z,yaw | x,y,z,qx,qy,qz,qw")
    p.add_argument("--goal", required=True, help="object goal, same forms as --start")
    p.add_argument("--method", default="gmam",
                   help="gmam (default), random_mmp, random_mmp_roadmap or random_mmp_online")
    p.add_argument("--timeout", type=float, default=0.0, help="search time limit in s (0 = node default)")
    p.add_argument("--planning-time", type=float, default=0.0, metavar="S",
                   help="anytime budget: search S s for better plans (0 = node default, "
                        "planner.planning_time; "
                        "the shipped cells return the first plan)")
    p.add_argument("--action", action="store_true",
                   help="call the action instead of the service: show the search's progress live; Ctrl-C "
                        "cancels it and prints the best plan found so far")
    p.add_argument("--tolerance", type=float, default=0.0, help="goal tolerance in m (0 = node default)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--record", action="store_true",
                   help="write the solution to an MCAP bag under the node's planner.bag_dir (exit status 1 "
                        "when "
                        "the plan is found but the bag cannot be written; the reason is printed)")
    p.add_argument("--start-arm", action="append", default=[], metavar="ARM=Q1,...,Q7",
                   help="an arm's joint positions now (s0 s1 e0 e1 w0 w1 w2, rad; needs --params); "
                        "repeatable; arms not given are at home")
    p.add_argument("--holding", default="", metavar="ARM",
                   help="the arm holding the object now (its --start-arm configuration at a grasp of the "
                        "object at --start, which may then be in the air)")
    p.add_argument("--wait", type=float, default=120.0, help="seconds to wait for the service")
    p.add_argument("--json", action="store_true", help="print the response summary as JSON")


def summary(res: Any, arms: Sequence[str] | None = None) -> dict:
    """The response as a dict; with the cell's ``arms``, also its gripper events (grasps and
    releases, in time order)."""
    s = res.statistics
    out = {
        "success": res.success, "status": res.status, "message": res.message, "bag_path": res.bag_path,
        "bag_error": res.bag_error,
        "statistics": statistics_fields(statistics_from(s)),
        "transitions": [{"kind": t.kind, "arms": list(t.arms), "from": t.from_state, "to": t.to_state,
                         "start": duration_seconds(t.start_time), "end": duration_seconds(t.end_time),
                         "comment": t.comment}
                        for t in res.transitions],
        "trajectory_points": len(res.trajectory.points),
        # the execution timing; the paper's path_duration unless the cell sets
        # planner.velocity_scaling, planner.max_acceleration or planner.gripper_time
        "trajectory_duration": (duration_seconds(res.trajectory.points[-1].time_from_start)
                                if res.trajectory.points else 0.0),
    }
    if arms and res.success:
        from gmam_msgs_py.execution_conv import response_gripper_events
        out["gripper_events"] = [{"arm": e.arm, "action": e.action, "start": e.start, "end": e.end}
                                 for e in response_gripper_events(res, arms)]
    return out


def print_summary(out: dict) -> None:
    print(f"{'OK' if out['success'] else 'FAILED'} (status {out['status']}): {out['message']}")
    for i, t in enumerate(out["transitions"], 1):
        print(f"  {i:2d}. {t['kind']:<8} {'+'.join(t['arms']):<16} {t['from']:>14} -> {t['to']:<14} "
              f"{t['start']:7.2f}-{t['end']:7.2f} s  {t['comment']}")
    s = out["statistics"]
    if out["success"]:
        print(f"  search {s['search_time']:.2f} s, {s['expansions']} expansions, {s['transitions']} "
              f"transitions, "
              f"path duration {s['path_duration']:.2f} s, {out['trajectory_points']} trajectory points")
        if abs(out["trajectory_duration"] - s["path_duration"]) > 5e-3:
            print(f"  trajectory timed for execution: {out['trajectory_duration']:.2f} s "
                  f"(planner.velocity_scaling / max_acceleration / gripper_time)")
        if s["shortcuts"]:
            print(f"  as found: {s['found_transitions']} transitions, {s['found_path_duration']:.2f} s; "
                  f"{s['shortcuts']} mode-level shortcut(s)")
        if s.get("improvements"):
            print(f"  first plan after {s['first_plan_time']:.2f} s ({s['first_path_duration']:.2f} s as "
                  f"found); {s['improvements']} better plan(s) found after it (planner.planning_time)")
    if out.get("gripper_events"):
        print("  grippers: " + ", ".join(f"{e['arm']} {e['action']} at {e['start']:.2f} s"
                                         + (f"-{e['end']:.2f} s" if e["end"] > e["start"] else "")
                                         for e in out["gripper_events"]))
    if out["bag_path"]:
        print(f"  bag: {out['bag_path']}")
    if out["bag_error"]:
        print(f"  bag NOT written: {out['bag_error']}")


def start_state(cell: Cell, items: list[str]) -> dict[str, float]:
    """Joint name -> position from ``--start-arm ARM=Q1,...,Q7`` items."""
    from ..cell.model import ARM_JOINTS
    out: dict[str, float] = {}
    for item in items:
        arm, sep, text = item.partition("=")
        if not sep or arm not in cell.arm_bindings:
            raise ParameterError("--start-arm", item,
                                 f"expected ARM=Q1,...,Q7 with ARM one of {', '.join(cell.arms)}")
        values = _values(text, "--start-arm")
        if len(values) != len(ARM_JOINTS):
            raise ParameterError("--start-arm", item, f"expected {len(ARM_JOINTS)} joint positions "
                                                      f"({' '.join(ARM_JOINTS)}), got {len(values)}")
        out.update(zip(cell.joint_names(arm), values))
    return out


def _pose(text: str, name: str):
    """The pose ``--start`` or ``--goal`` gives, checked as the service checks it (finite values,
    a unit quaternion), so a bad one is named before waiting for the service."""
    from ..planner.request import RequestError, checked_pose
    from ..ros.client import pose_from_values
    try:
        pose = pose_from_values(_values(text, name))
        return checked_pose(name, pose.position, pose.orientation)
    except ParameterError:
        raise
    except RequestError as exc:
        raise ParameterError(name, text, exc.reason) from None
    except ValueError as exc:  # the wrong count of numbers
        raise ParameterError(name, text, str(exc)) from None


def _checked_arguments(args: argparse.Namespace) -> None:
    from ..planner.request import RequestError, limit_or_default, request_timeout
    from ..trajectory.plan import METHODS
    if args.method not in METHODS:
        raise ParameterError("--method", args.method, f"expected one of {', '.join(METHODS)}")
    for name, value, check in (("--timeout", args.timeout, request_timeout),
                               ("--planning-time", args.planning_time, request_timeout),
                               ("--tolerance", args.tolerance, limit_or_default)):
        try:
            check(name, value, 0.0)
        except RequestError as exc:
            raise ParameterError(name, value, exc.reason) from None
    if not math.isfinite(args.wait) or args.wait < 0:
        raise ParameterError("--wait", args.wait, "must be a finite number of seconds >= 0")
    check_seed("--seed", args.seed)


def run(args: argparse.Namespace) -> int:
    _checked_arguments(args)
    start, goal = _pose(args.start, "--start"), _pose(args.goal, "--goal")
    cell = None
    if args.params:
        from ..cell.parse import load_cell
        cell = load_cell(args.params, require_geometry=True)
    if args.start_arm and cell is None:
        raise ParameterError("--start-arm", args.start_arm,
                             "needs --params (the cell names the arms' joints)")
    state = start_state(cell, args.start_arm) if args.start_arm else None
    fields = dict(method=args.method, timeout=args.timeout, seed=args.seed, record=args.record,
                  goal_tolerance=args.tolerance, start_state=state, start_holding=args.holding,
                  planning_time=args.planning_time)
    res = _call_action(args, cell, start, goal, fields) if args.action else _call_service(args, start, goal,
                                                                                          fields)
    if res is None:
        return 1
    mismatch = _other_cell(res, cell) if cell is not None else None
    out = summary(res, cell.arms if cell is not None and mismatch is None else None)
    print(json.dumps(out)) if args.json else print_summary(out)
    if mismatch is not None:  # the plan stands (and its bag); what --params says of it does not
        raise ParameterError("--params", args.params, f"not the cell the planner serves: {mismatch}")
    return 0 if res.success and not res.bag_error else 1  # --record and no bag: not done


def _other_cell(res: Any, cell: Cell) -> str | None:
    """Why the response is not a plan of ``cell`` (its joints or its arms), or None."""
    from ..trajectory.timing import holder_arms
    names = list(res.trajectory.joint_names)
    if names and set(names) != {j for a in cell.arms for j in cell.joint_names(a)}:
        return f"the plan moves {', '.join(names[:3])}{', ...' if len(names) > 3 else ''} " \
               f"({len(names)} joints)"
    other = sorted({a for label in res.holding for a in holder_arms(label)} - set(cell.arms))
    return f"the plan's arms include {', '.join(other)}" if other else None


def _call_service(args: argparse.Namespace, start, goal, fields: dict) -> Any:
    from ..ros.client import PlanClient, make_request
    client = PlanClient()
    try:
        if not client.wait(args.wait):
            print(f"gmam plan: service {client.client.srv_name} not available after {args.wait:.0f} s",
                  file=sys.stderr)
            return None
        res = client.call_ready(make_request(start, goal, **fields),
                                args.wait + max(args.timeout, args.planning_time, 60.0))
        if res is None:
            print("gmam plan: no response", file=sys.stderr)
        return res
    finally:
        client.close()


def _call_action(args: argparse.Namespace, cell: Cell | None, start, goal, fields: dict) -> Any:
    """The action's result (the service's response fields), its feedback shown meanwhile; a
    goal answered NOT_READY (the planner still receiving its artifacts) is sent again."""
    import time

    from action_msgs.msg import GoalStatus

    from gmam_msgs.action import PlanManipulation as PlanAction

    from ..ros.client import PlanActionClient, make_request
    from ..ros.common import PLAN_ACTION
    from ..status import Status
    from .feedback import FeedbackLine
    budget = args.planning_time or (cell.planner.planning_time if cell is not None else 0.0)
    client = PlanActionClient()
    try:
        if not client.wait(args.wait):
            print(f"gmam plan: action {PLAN_ACTION} not available after {args.wait:.0f} s", file=sys.stderr)
            return None
        deadline = time.monotonic() + args.wait
        while True:
            line = FeedbackLine(budget or args.timeout)
            handle = client.send(make_request(start, goal, message_type=PlanAction.Goal, **fields), line,
                                 timeout=args.wait)
            if handle is None:
                print("gmam plan: the goal was not accepted", file=sys.stderr)
                return None
            res, goal_status = handle.result(args.wait + max(args.timeout, budget, 60.0))
            line.close()
            if res is None:
                print("gmam plan: no result", file=sys.stderr)
                return None
            if res.status != Status.NOT_READY or time.monotonic() > deadline:
                break
            time.sleep(1.0)
        if goal_status == GoalStatus.STATUS_ABORTED:
            print("gmam plan: the planner aborted the goal (its log says why)", file=sys.stderr)
            return None
        if goal_status == GoalStatus.STATUS_CANCELED:
            print("gmam plan: cancelled; " + ("the best plan found so far:" if res.success
                                              else "no plan yet"), file=sys.stderr)
        return res
    finally:
        client.close()
