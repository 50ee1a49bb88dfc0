"""gmam launch: start graph, preprocessing and planner nodes for a cell; Ctrl-C stops them."""
from __future__ import annotations

import argparse

from ..bags.names import writable_bag_dir
from ..cell.model import check_planned_k
from ..cell.parse import load_cell
from ..ros.launcher import Launch, wait_forever


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", required=True, metavar="FILE", help="cell parameters file")


def run(args: argparse.Namespace) -> int:
    cell = load_cell(args.params, require_geometry=True)  # fail here, clearly, before any node starts
    check_planned_k(cell)  # the preprocessing and planner nodes would stop on it
    writable_bag_dir(cell.planner.bag_dir)  # the planner node would stop on it
    return wait_forever(Launch(args.params).start())
