"""gmam bench: reproduce the paper's evaluation (Fig. 12) on a cell; see gmam_planner/bench/runner.py."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..cell.params import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", required=True, metavar="FILE", help="cell parameters file")
    p.add_argument("--queries", type=int, default=100, metavar="N", help="random queries (default 100)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="query seed (default 0)")
    p.add_argument("--timeout", type=float, default=60.0, metavar="T",
                   help="time limit per plan in s (default 60)")
    p.add_argument("--methods", default="gmam,random_mmp",
                   help="comma-separated, of: gmam, random_mmp, random_mmp_roadmap, random_mmp_online "
                        "(default gmam,random_mmp)")
    p.add_argument("--jobs", type=int, default=None, metavar="J",
                   help=f"worker processes (default os.cpu_count() = {os.cpu_count()}); ignored with "
                        f"--via-service")
    p.add_argument("--out", default="bench_results", metavar="DIR",
                   help="results.json, summary.md and plots go here (default bench_results)")
    p.add_argument("--via-service", action="store_true",
                   help="launch the nodes and plan through /gmam/plan_manipulation, sequentially")
    p.add_argument("--cache-dir", metavar="DIR",
                   help="preprocessing cache (default the cell's preprocessing.cache_dir)")
    p.add_argument("--cold", action="store_true",
                   help="skip the warm cache (task-invariant IK computed once, before timing, and loaded by "
                        "every worker): search times then include that work, done lazily by the first "
                        "queries")
    p.add_argument("--check", action="store_true",
                   help="re-check every solved plan as `gmam check` does (outside the search time) and count "
                        "those that fail, per method")
    p.add_argument("--check-resolution", type=float, default=None, metavar="RAD",
                   help="with --check: its collision-check step in rad (default the cell's "
                        "planner.check_resolution, where the planner verified its plans; finer looks between "
                        "those samples)")
    p.add_argument("--anytime", type=float, default=None, metavar="T",
                   help="search T s for better plans on every query (each request's planning_time; default "
                        "the cell's planner.planning_time); rows record every better plan found, and "
                        "summary.md plots the mean best path and the fraction solved against time")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="solve every (query, method) on the workers of this Dask scheduler instead of local "
                        "worker processes (docs/benchmark.md: `dask scheduler`, then `dask worker "
                        "tcp://HOST:8786 --nthreads 1` on each machine); search times are the workers'")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from ..bench import BenchConfig, run_bench
    if args.via_service and args.cold:
        raise ParameterError("--cold", True,
                             "with --via-service the cell's planner.warm_up decides; set it there")
    if args.check_resolution is not None and not args.check:
        raise ParameterError("--check-resolution", args.check_resolution, "only with --check")
    if args.via_service and args.cache_dir:
        raise ParameterError("--cache-dir", args.cache_dir,
                             "the nodes use the cell's preprocessing.cache_dir; set it in the cell file")
    if args.scheduler is not None and args.via_service:
        raise ParameterError("--scheduler", args.scheduler,
                             "the cluster's workers plan, not the ROS service: not with --via-service")
    if args.scheduler is not None and args.jobs is not None:
        raise ParameterError("--jobs", args.jobs, "with --scheduler the cluster's workers run the tasks "
                                                  "(`dask worker --nworkers N`)")
    config = BenchConfig(params=args.params, queries=args.queries, seed=args.seed, timeout=args.timeout,
                         methods=args.methods, jobs=args.jobs, out=args.out, via_service=args.via_service,
                         cache_dir=args.cache_dir, progress=not args.no_progress, cold=args.cold,
                         check=args.check, check_resolution=args.check_resolution, anytime=args.anytime,
                         scheduler=args.scheduler)
    solver = None
    if args.via_service:
        from ..bags.names import writable_bag_dir
        from ..cell.parse import load_cell
        from ..ros.service_bench import solve_via_service as solver
        # the planner node it launches would stop on it, after the queries were drawn
        writable_bag_dir(load_cell(args.params, require_geometry=True).planner.bag_dir)
    from ..util.dask_client import ClusterError  # imports no dask
    try:
        run_bench(config, solver=solver)
    except ClusterError as exc:
        print(f"gmam bench: --scheduler {args.scheduler}: {exc}", file=sys.stderr)
        return 1
    out = Path(args.out)
    print((out / "summary.md").read_text().split("\n## Plots")[0])
    print(f"wrote {out / 'results.json'}, {out / 'summary.md'} and plots")
    return 0
