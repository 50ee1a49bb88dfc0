"""gmam check: re-check a recorded plan in its cell before it goes to real arms."""
from __future__ import annotations

import argparse
import json

from ..cell.params import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="a rosbag2 directory written by the planner")
    p.add_argument("--params", required=True, metavar="FILE", help="the cell parameters file it is to run in")
    p.add_argument("--resolution", type=float, default=None, metavar="RAD",
                   help="collision-check step in rad (default the cell's planner.check_resolution, where the "
                        "planner verified the plan)")
    p.add_argument("--min-clearance", type=float, default=None, metavar="M",
                   help="fail when an arm or the carried object comes closer than M metres to an obstacle "
                        "box, but for the object a top face it is above (the closest approach is always "
                        "printed; contacts count from 0.1 mm, as everywhere)")
    p.add_argument("--min-arm-clearance", type=float, default=None, metavar="M",
                   help="fail when two arms come closer than M metres to each other, but the hands of two "
                        "arms that hold the object together in a handoff, or an arm or the carried object "
                        "that close to a robot's body (torso, pedestal, head; both closest approaches are "
                        "always printed; the planner keeps a margin only with collision.arm_clearance)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (ok, problems, the closest approaches in metres and seconds, "
                        "max_grasp_deviation_m and _rad: 0 where no two arms hold the object at once) "
                        "instead of the text report; the exit status is the same")


def run(args: argparse.Namespace) -> int:
    from .replay import bad_bag, require_bag
    bag = require_bag(args.bag)
    from ..trajectory.check import (
        APPROACH_RANGE,
        check_resolution,
        closest_approach,
        closest_arm_approach,
        closest_body_approach,
        grasp_deviation,
    )
    if args.resolution is not None:
        args.resolution = check_resolution("--resolution", args.resolution)
    from ..bags import BagError, CellMismatchError, check_bag
    from ..cell.model import MAX_CLEARANCE
    from ..cell.params import get_float
    from ..cell.parse import load_cell
    from ..world.workcell import Workcell
    for name, value in (("--min-clearance", args.min_clearance), ("--min-arm-clearance",
                                                                  args.min_arm_clearance)):
        if value is not None:
            get_float({name: value}, name, lo=0.0, hi=MAX_CLEARANCE)
    cell = load_cell(args.params, require_geometry=True)
    if args.resolution is None:
        args.resolution = cell.planner.check_resolution
    wc = Workcell(cell)
    try:
        problems, tr = check_bag(bag, wc, cell.planner.goal_tolerance, args.resolution)
        approach = closest_approach(wc, tr, args.resolution)
        arms_approach = closest_arm_approach(wc, tr, args.resolution)
        body_approach = closest_body_approach(wc, tr, args.resolution)
        grasp_m, grasp_rad, holds = grasp_deviation(wc, tr)
    except CellMismatchError as exc:
        raise ParameterError("--params", args.params, f"not the cell of this bag: {exc}") from None
    except BagError as exc:
        raise bad_bag(bag, exc) from None
    finally:
        wc.close()
    clearance = _report(approach, "closest approach to an obstacle", "",
                        f"no arm and no carried object comes within {APPROACH_RANGE * 1000:.0f} mm of an "
                        f"obstacle",
                        "--min-clearance", args.min_clearance, problems)
    between = _report(arms_approach, "closest approach between arms", "; hands holding together excepted",
                      f"no two arms come within {APPROACH_RANGE * 1000:.0f} mm of each other",
                      "--min-arm-clearance", args.min_arm_clearance, problems)
    bodies = _report(body_approach, "closest approach to a robot's body", "",
                     f"no arm and no carried object comes within {APPROACH_RANGE * 1000:.0f} mm of a "
                     f"robot's body",
                     "--min-arm-clearance", args.min_arm_clearance, problems)
    if args.json:
        print(json.dumps({
            "bag": str(bag), "ok": not problems, "problems": problems, "points": len(tr.times),
            "duration": tr.duration, "resolution": args.resolution, "cell": cell.name,
            "closest_obstacle": _as_dict(approach, "what", "obstacle"),
            "closest_between_arms": _as_dict(arms_approach, "link_a", "link_b"),
            "closest_to_body": _as_dict(body_approach, "link", "body"),
            "max_grasp_deviation_m": grasp_m, "max_grasp_deviation_rad": grasp_rad}))
        return 1 if problems else 0
    if problems:
        print(f"FAILED: {bag}: {len(problems)} problem(s)")
        for p in problems:
            print(f"  - {p}")
        return 1
    print(f"OK: {bag}: {len(tr.times)} points, {tr.duration:.2f} s, within the joint and velocity limits, "
          f"collision-free at {args.resolution} rad in {cell.name}; {clearance}; {between}; {bodies}; "
          f"{_rigid(grasp_m, grasp_rad, holds)}")
    return 0


def _report(found, what: str, note: str, nothing: str, gate: str, minimum: float | None,
            problems: list[str]) -> str:
    """One closest-approach line of the report; a problem too when it is below ``gate``'s
    ``minimum`` (less the contact tolerance every check allows)."""
    from ..world.collision import CONTACT_TOLERANCE
    if found is None:
        return nothing
    d, a, b, t = found
    line = f"{what} {d * 1000:.1f} mm ({a} to {b} at {t:.2f} s{note})"
    if minimum is not None and d < minimum - CONTACT_TOLERANCE:
        problems.append(f"{line}, less than {gate} {minimum * 1000:.1f} mm")
    return line


def _rigid(metres: float, radians: float, holds: int) -> str:
    """The report's line on the grasps while two or more arms hold the object together."""
    if not holds:
        return "no two arms hold the object at once"
    return (f"grasps rigid over {holds} hold(s) by two or more arms (largest deviation "
            f"{metres * 1000:.3f} mm, {radians:.5f} rad)")


def _as_dict(found, first: str, second: str) -> dict | None:
    """A closest approach (distance m, name, name, time s) for --json; None when none was near."""
    if found is None:
        return None
    d, a, b, t = found
    return {"distance": d, first: a, second: b, "time": t}
