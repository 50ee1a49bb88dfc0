"""gmam demo: the main job end to end on one cell.

Launches the three nodes, calls the planning service from a separate client process for a
shelf-to-bin query, prints the transitions and statistics, records the bag, re-checks it as
``gmam check`` does, renders a GIF of the solution, and stops everything.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from typing import TYPE_CHECKING

from ..bags.names import writable_bag_dir
from ..cell.model import check_planned_k
from ..cell.params import ParameterError, check_seed
from ..cell.parse import load_cell
from ..planner.request import RequestError, request_timeout
from ..ros.launcher import Launch
from ..util.files import output_dir

if TYPE_CHECKING:
    from pathlib import Path

    from ..cell.geometry import Pose
    from ..cell.model import Cell


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", default="config/shelves.yaml", metavar="FILE")
    p.add_argument("--out", default="out", metavar="DIR", help="where the log and the GIF go")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timeout", type=float, default=60.0)


def run(args: argparse.Namespace) -> int:
    from ..bench.queries import random_queries
    from ..world.workcell import Workcell
    check_seed("--seed", args.seed)  # before the nodes start, as `gmam plan` would refuse them
    try:
        request_timeout("--timeout", args.timeout, 0.0)
    except RequestError as exc:
        raise ParameterError("--timeout", args.timeout, exc.reason) from None
    cell = load_cell(args.params, require_geometry=True)
    check_planned_k(cell)
    writable_bag_dir(cell.planner.bag_dir)  # the demo records its plan there (and the node stops on it)
    with output_dir("--out", args.out) as out:
        start, goal = random_queries(cell, Workcell(cell), 1, args.seed)[0]
    return _demo(args, cell, out, start, goal)


def _demo(args: argparse.Namespace, cell: Cell, out: Path, start: Pose, goal: Pose) -> int:
    gmam = [sys.executable, "-m", "gmam_planner.cli"]
    log_path = out / "demo_nodes.log"
    print(f"demo: cell '{cell.name}', query {args.seed}: start {fmt(start)} -> goal {fmt(goal)}")
    print(f"demo: starting graph_node, preprocessing_node, planner_node (log: {log_path})")
    with open(log_path, "w") as log, Launch(args.params, out=log) as launch:
        client = subprocess.run(gmam + [
            "plan", "--params", args.params, "--start", ",".join(map(str, start.as_list())),
            "--goal", ",".join(map(str, goal.as_list())), "--seed", str(args.seed),
            "--timeout", str(args.timeout), "--record", "--json", "--wait", "300"],
            capture_output=True, text=True)
        failed = launch.failed()
    if client.returncode not in (0, 1) or not client.stdout.strip():
        print(f"demo: client failed ({client.returncode}): {client.stderr[-2000:]}", file=sys.stderr)
        print(f"demo: node failures: {failed}; see {log_path}", file=sys.stderr)
        return 1
    result = json.loads(client.stdout.strip().splitlines()[-1])
    from .plan import print_summary
    print_summary(result)
    if not result["success"] or result["bag_error"]:  # no bag: nothing to check and render
        return 1
    # what to run before a recorded plan goes to real arms
    check = subprocess.run(gmam + ["check", result["bag_path"], "--params", args.params],
                           capture_output=True, text=True)
    print("demo: gmam check: " + (check.stdout.strip() or check.stderr.strip()[-2000:]))
    if check.returncode != 0:
        return 1
    gif = out / f"{cell.name}_demo.gif"
    render = subprocess.run(gmam + ["replay", result["bag_path"], "--params", args.params, "--render",
                                    str(gif), "--fps", "5"],
                            capture_output=True, text=True)
    if render.returncode != 0:
        print(f"demo: rendering failed: {render.stderr[-2000:]}", file=sys.stderr)
        return 1
    print(f"demo: bag {result['bag_path']}\ndemo: animation {gif}")
    return 0


def fmt(pose: Pose) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in pose.position) + ")"
