"""gmam render: draw a cell (robots, obstacles, support surfaces, object) to a PNG, no display needed."""
from __future__ import annotations

import argparse

from ..cell.params import ParameterError
from ..cell.parse import load_cell
from ..util.files import writable_file

MAX_SIDE = 8192  # pixels


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", required=True, metavar="FILE", help="cell parameters file")
    p.add_argument("--out", required=True, metavar="FILE.png")
    p.add_argument("--width", type=int, default=960)
    p.add_argument("--height", type=int, default=720)


def run(args: argparse.Namespace) -> int:
    from ..world.workcell import Workcell
    for name, value in (("--width", args.width), ("--height", args.height)):
        if not 1 <= value <= MAX_SIDE:
            raise ParameterError(name, value, f"must be in [1, {MAX_SIDE}] pixels")
    cell = load_cell(args.params, require_geometry=True)
    writable_file("--out", args.out, suffixes=(".png",))
    Workcell(cell).renderer.render(args.out, width=args.width, height=args.height)
    print(f"wrote {args.out}")
    return 0
