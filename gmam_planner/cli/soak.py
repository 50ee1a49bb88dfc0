"""gmam soak: reliability figures of the three nodes (soak, kills, cache corruption); see
gmam_planner/ros/soak.py."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--params",
        default="config/shelves.yaml",
        metavar="FILE",
        help="cell parameters file (default config/shelves.yaml)",
    )
    p.add_argument(
        "--requests",
        type=int,
        default=300,
        metavar="N",
        help="soak requests: valid queries, bad requests and cancelled goals (default 300)",
    )
    p.add_argument(
        "--clients",
        type=int,
        default=4,
        metavar="C",
        help="concurrent client processes, each its own rclpy node (default 4)",
    )
    p.add_argument(
        "--kills",
        type=int,
        default=30,
        metavar="K",
        help="SIGKILLs of the planner node while it records, each followed by a restart (default 30)",
    )
    p.add_argument(
        "--corruptions",
        type=int,
        default=30,
        metavar="N",
        help="artifact cache files corrupted one at a time, each load checked (default 30)",
    )
    p.add_argument(
        "--rebuilds",
        type=int,
        default=3,
        metavar="R",
        help="of those, the first R also rebuilt by a full preprocessing run (default 3)",
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of every random choice (default 0)")
    p.add_argument(
        "--queries",
        type=int,
        default=24,
        metavar="Q",
        help="pool of random queries the valid requests draw from (default 24)",
    )
    p.add_argument(
        "--warmup",
        type=int,
        default=8,
        metavar="W",
        help="queries planned before the soak, before the memory baseline (default 8)",
    )
    p.add_argument(
        "--out",
        default="bench_out/soak",
        metavar="DIR",
        help="soak.json, soak.md and the nodes' log go here (default bench_out/soak)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from ..bench.soak_plan import SoakConfig, table, targets_met
    from ..ros.soak import run as run_soak

    config = SoakConfig(
        params=args.params,
        requests=args.requests,
        clients=args.clients,
        kills=args.kills,
        corruptions=args.corruptions,
        rebuilds=args.rebuilds,
        seed=args.seed,
        queries=args.queries,
        warmup=args.warmup,
        out=args.out,
        progress=not args.no_progress,
        argv=["gmam", "soak", *sys.argv[2:]] if len(sys.argv) > 1 and sys.argv[1] == "soak" else [],
    )
    doc = run_soak(config)
    print(table(doc))
    out = Path(args.out)
    print(f"wrote {out / 'soak.json'} and {out / 'soak.md'} (the nodes' output: {out / 'nodes.log'})")
    return 0 if targets_met(doc) else 1
