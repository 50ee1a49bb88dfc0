"""gmam check: re-check a recorded plan in its cell before it goes to real arms."""
from __future__ import annotations

import argparse

from ..params import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="a rosbag2 directory written by the planner")
    p.add_argument("--params", required=True, metavar="FILE", help="the cell parameters file it is to run in")
    p.add_argument("--resolution", type=float, default=None, metavar="RAD",
                   help="collision-check step in rad (default the cell's planner.check_resolution, where the "
                        "planner verified the plan)")


def run(args: argparse.Namespace) -> int:
    from .replay_cmd import bad_bag, require_bag
    bag = require_bag(args.bag)
    from ..plan_check import check_bag, check_resolution
    if args.resolution is not None:
        args.resolution = check_resolution("--resolution", args.resolution)
    from ..bag import BagError
    from ..cell import load_cell
    from ..replay import CellMismatchError
    from ..workcell import Workcell
    cell = load_cell(args.params, require_geometry=True)
    if args.resolution is None:
        args.resolution = cell.planner.check_resolution
    wc = Workcell(cell)
    try:
        problems, tr = check_bag(bag, wc, cell.planner.goal_tolerance, args.resolution)
    except CellMismatchError as exc:
        raise ParameterError("--params", args.params, f"not the cell of this bag: {exc}") from None
    except BagError as exc:
        raise bad_bag(bag, exc) from None
    finally:
        wc.close()
    if problems:
        print(f"FAILED: {bag}: {len(problems)} problem(s)")
        for p in problems:
            print(f"  - {p}")
        return 1
    print(f"OK: {bag}: {len(tr.times)} points, {tr.duration:.2f} s, within the joint and velocity limits, "
          f"collision-free at {args.resolution} rad in {cell.name}")
    return 0
