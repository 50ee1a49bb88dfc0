"""gmam preprocess: run (or load from the cache) a cell's preprocessing, with progress bars."""
from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from ..cell.model import MAX_JOBS
from ..cell.params import ParameterError
from ..cell.parse import load_cell

if TYPE_CHECKING:
    from ..cell.model import Cell
    from ..preprocessing.pipeline import Report


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", required=True, metavar="FILE", help="cell parameters file")
    p.add_argument("--cache-dir", metavar="DIR", help="override preprocessing.cache_dir")
    p.add_argument("--jobs", type=int, help="worker processes for the roadmaps (default preprocessing.jobs)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="build the roadmaps on the workers of this Dask scheduler, one task per arm "
                        "(docs/benchmark.md); the rest runs, and the cache is written, here")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from ..preprocessing.pipeline import check_cache_dir, preprocess
    if args.scheduler is not None:
        from ..util.dask_client import check_address
        check_address(args.scheduler)  # a malformed one before any work
    if args.jobs is not None and args.scheduler is not None:
        raise ParameterError("--jobs", args.jobs, "with --scheduler the cluster's workers build the roadmaps")
    if args.jobs is not None and not 1 <= args.jobs <= MAX_JOBS:
        raise ParameterError("--jobs", args.jobs, f"must be in [1, {MAX_JOBS}] (as preprocessing.jobs)")
    cell = load_cell(args.params, require_geometry=True)
    # minutes of work a cache that cannot be written would lose
    check_cache_dir("--cache-dir" if args.cache_dir else "preprocessing.cache_dir", cell, args.cache_dir)
    if args.scheduler is None:
        _, report = preprocess(cell, cache_dir=args.cache_dir, progress=not args.no_progress, jobs=args.jobs)
    else:
        report = _on_cluster(args, cell)
        if report is None:
            return 1
    if args.json:
        print(json.dumps(report.as_dict()))
    else:
        print("\n".join(report.lines()))
    return 0


def _on_cluster(args: argparse.Namespace, cell: Cell) -> Report | None:
    """preprocess() with the roadmaps built on the cluster (None: it failed, said on stderr)."""
    from ..preprocessing.cluster import ClusterRoadmaps
    from ..preprocessing.pipeline import preprocess
    from ..util import dask_client
    client = None
    try:
        client = dask_client.connect(args.scheduler)  # ParameterError naming --scheduler
        builder = ClusterRoadmaps(client)
        _, report = preprocess(cell, cache_dir=args.cache_dir, progress=not args.no_progress,
                               roadmaps=builder)
    except dask_client.ClusterError as exc:
        print(f"gmam preprocess: --scheduler {args.scheduler}: {exc}", file=sys.stderr)
        return None
    finally:
        if client is not None:
            client.close()
    if builder.built:  # computed (not loaded): on how many workers, and which
        report.jobs = len({b["worker"] for b in builder.built.values()})
        for arm, b in builder.built.items():
            print(f"roadmap {arm}: built on Dask worker {b['worker']} in {b['time']:.2f} s", file=sys.stderr)
    return report
