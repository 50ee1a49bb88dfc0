"""The paper's evaluation (Section V, Fig. 12): every method on the same random queries.

:func:`run_bench` generates ``queries`` random queries from ``seed`` with
:func:`~gmam_planner.bench.queries.random_queries`, runs every method on every query with the same
time limit, and returns the results document that :func:`write_outputs` stores as
``results.json`` (atomically), ``summary.md`` and plots.

In process (the default) the queries are solved by ``jobs`` worker processes
(:mod:`.workers`).  The parent runs the preprocessing first, so the cache is filled exactly
once, then fills the warm
cache (:mod:`~gmam_planner.search.warm_cache`: the planner's task-invariant IK and Cartesian lines)
once, and every worker loads it before it times any query, so search times do not include
that query-independent work; with ``cold`` neither happens and the first queries of each
worker pay for it lazily.  With ``via_service`` the three nodes are launched and every query
goes, sequentially, through ``/gmam/plan_manipulation`` (the planner node warms up only when
the cell's ``planner.warm_up`` says so): that solver is
:func:`gmam_planner.ros.service_bench.solve_via_service`, given to :func:`run_bench` by the
CLI, so that this module never imports ROS.  The rows and statistics are :mod:`.summary`'s.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from ..util.files import missing_dirs, output_dir
from ..util.files import write_bytes_atomically as atomic_write  # results.json, summary.md
from ..util.stdio import quiet_stdout
from .config import BenchConfig, validate
from .report import summary_markdown, write_plots
from .summary import summarize
from .workers import solve_in_process

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from ..cell.model import Cell
    from ..preprocessing.artifacts import Artifacts
    from .cluster import ClusterBench

# (config, queries, output directory) -> one row per (query, method), in order
Solver = Callable[["BenchConfig", Sequence[tuple["Pose", "Pose"]], Path], list[dict]]


def _version(dist: str) -> str | None:
    from importlib import metadata
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def machine_info() -> dict:
    cpu, mem = platform.processor() or None, None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem = int(line.split()[1]) * 1024
                break
    except (OSError, ValueError, IndexError):
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = None
    return {"platform": platform.platform(), "machine": platform.machine(), "cpu_model": cpu,
            "cores": os.cpu_count(), "usable_cores": usable, "memory_bytes": mem,
            "hostname": platform.node()}


def meta(config: BenchConfig, cell: Cell, wall_time: float, started: float, preprocessing: dict | None,
         warm: dict | None = None, cluster: dict | None = None) -> dict:
    jobs = 1 if config.via_service else cluster["workers"] if cluster else config.jobs
    return {
        "cell": cell.name, "params_file": str(config.params),
        "params_sha256": hashlib.sha256(Path(config.params).read_bytes()).hexdigest(),
        "cell_digest": cell.digest(),
        "seed": config.seed, "queries": config.queries, "timeout": float(config.timeout),
        "methods": list(config.methods), "jobs": jobs,
        "via_service": config.via_service,
        # gmam bench --scheduler: the cluster's address, workers, rows per worker (else None)
        "dask": cluster, "checked": config.check,
        **({"check_resolution": config.check_resolution} if config.check else {}),
        # s each request searched for better plans in (0: the first plan, as Alg. 2)
        "planning_time": config.anytime if config.anytime is not None else cell.planner.planning_time,
        "anytime": config.anytime is not None,
        "overlap_motions": cell.planner.overlap_motions,
        "lazy_search": cell.planner.lazy_search,
        "child_candidates": cell.planner.child_candidates,
        "clearance": cell.clearance,
        "arm_clearance": cell.arm_clearance,
        "versions": {"gmam_planner": _version("gmam_planner") or _version("gmam-planner"),
                     "pybullet": _version("pybullet"), "ompl": _version("ompl"), "numpy": _version("numpy"),
                     "python": platform.python_version()},
        "machine": machine_info(),
        "command": shlex.join(list(config.argv if config.argv is not None else sys.argv)),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "wall_time": wall_time,
        "preprocessing": preprocessing,
        "warm_cache": warm,
        "statistics": "means and median over queries solved by all methods; rates over all queries",
        **config.extra,
    }


def fill_warm_cache(cell: Cell, artifacts: Artifacts, config: BenchConfig) -> dict:
    """Load or compute (and save) the warm cache once, in the parent, with a progress bar;
    returns what meta records about it."""
    from ..automaton import build_automaton
    from ..planner import Planner
    from ..search import warm_cache
    from ..world.workcell import Workcell
    wc = Workcell(cell)
    try:
        planner = Planner(cell, wc, build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h), artifacts)
        from tqdm import tqdm
        with tqdm(desc="warm-up (task-invariant IK)", unit="job", disable=not config.progress,
                  dynamic_ncols=True, file=sys.stderr) as bar:
            def progress(done: int, total: int) -> None:
                bar.total = total
                bar.n = done
                bar.refresh()
            seconds = planner.warm_up(progress, cache_dir=config.cache_dir)
        path = planner.warm_cache_path(config.cache_dir)
        counts = {k: len(planner.shared.get(k, {})) for k in warm_cache.STORED}
    finally:
        wc.close()
    return {"used": True, "loaded_from_cache": planner.warm_source == "loaded", "time": seconds,
            "manifest": str(path), "counts": counts}


def run_bench(config: BenchConfig, write: bool = True, solver: Solver | None = None) -> dict:
    """Validate, generate the queries, solve them, summarise; writes the outputs when ``write``.

    With ``config.scheduler`` the workers of that Dask cluster solve them (:mod:`.cluster`),
    each machine's cache filled by its workers.  Else ``solver`` solves the queries:
    :func:`solve_in_process` by default.  With
    ``config.via_service`` it must be given, :func:`gmam_planner.ros.service_bench.solve_via_service`
    (the CLI passes it): the bench itself never imports ROS.
    """
    if config.via_service and solver is None:
        raise ValueError("via_service: pass solver=gmam_planner.ros.service_bench.solve_via_service")
    missing = missing_dirs(config.out)  # validate makes them
    cell = validate(config)
    started, t0 = time.time(), time.monotonic()
    cluster = None
    # a cell refused later (by preprocessing, say), like a bad argument, leaves no empty
    # output directory behind
    with output_dir("--out", config.out, missing) as out:
        if config.scheduler is not None:  # connect first: a bad address fails in seconds
            from .cluster import open_cluster
            cluster = open_cluster(config, cell)
        try:
            return _run(config, cell, out, started, t0, write, solver, cluster)
        finally:
            if cluster is not None:
                cluster.executor.close()


def _run(config: BenchConfig, cell: Cell, out: Path, started: float, t0: float, write: bool,
         solver: Solver | None, cluster: ClusterBench | None) -> dict:
    from ..preprocessing.pipeline import preprocess
    from ..world.workcell import Workcell
    from .queries import random_queries
    pre, warm = None, None
    if cluster is not None:  # the workers fill their own machines' caches
        pre, warm = cluster.prepare(config.progress)
    with quiet_stdout():
        if cluster is None and not config.via_service:
            # Fill the caches once here; the workers only load them.
            artifacts, report = preprocess(cell, cache_dir=config.cache_dir, progress=config.progress)
            pre = {"loaded_from_cache": report.loaded_from_cache, "time": report.total_time,
                   "key": report.key}
            warm = {"used": False} if config.cold else fill_warm_cache(cell, artifacts, config)
        elif cluster is None:
            warm = {"used": bool(cell.planner.warm_up), "by": "planner node (planner.warm_up)"}
        wc = Workcell(cell)
        try:
            queries = random_queries(cell, wc, config.queries, config.seed, progress=config.progress)
        finally:
            wc.close()
    rows = cluster.solve(config, queries) if cluster is not None else (solver or solve_in_process)(config,
                                                                                                 queries, out)
    doc = {
        "meta": meta(config, cell, time.monotonic() - t0, started, pre, warm,
                     cluster.meta if cluster is not None else None),
        "queries": [{"index": i, "start": s.as_list(), "goal": g.as_list()} for i, (s,
                g) in enumerate(queries)],
        "rows": rows,
        "summary": summarize(rows, config.methods),
    }
    if write:
        write_outputs(doc, out)
    return doc


def write_outputs(doc: dict, out: Path) -> list[Path]:
    """results.json, the plots, then summary.md; each written atomically."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plots = write_plots(doc, out)
    atomic_write(out / "summary.md", summary_markdown(doc, [p.name for p in plots]))
    atomic_write(out / "results.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")
    return [out / "results.json", out / "summary.md", *plots]


__all__ = ["atomic_write", "machine_info", "run_bench", "write_outputs"]
