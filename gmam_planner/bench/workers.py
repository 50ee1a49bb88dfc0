"""The benchmark's tasks, one per (query, method), and the executors that run them.

What a task does has one source: :meth:`BenchWorker.solve`, in a worker process set up once
by :func:`worker_for` (its Workcell and planner, the artifacts loaded from the preprocessing
cache and, unless the run is ``cold``, the warm cache, so search times do not include that
query-independent work).  Where it runs is an :class:`Executor`, which :func:`solve_tasks`
drives with one progress bar (rows done per worker): :class:`LocalPool`, worker processes on
this machine (the default, :func:`solve_in_process`), or :class:`~.cluster.DaskExecutor`, the
workers of a Dask cluster (``gmam bench --scheduler``, :mod:`.cluster`).

The local workers are started with the 'spawn' context (pybullet clients do not survive
``fork``); the parent runs the preprocessing first, so they only load the caches.
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Protocol, Sequence

from ..status import Status
from ..trajectory.profile import stage_profile
from ..util.process_pool import stop_now
from .config import BenchConfig
from .summary import plan_seed, result_row

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from ..cell.model import Cell

def _silence_stdout() -> None:
    """pybullet prints URDF parsing to fd 1 from C; keep the parent's terminal readable."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.close(devnull)
    except OSError:
        pass


class BenchWorker:
    """What one worker process solves the bench's tasks with: the cell's planner, built once
    from the cell (a parameters file, or the parsed :class:`Cell` a cluster's client sends),
    the artifacts from the preprocessing cache, computed and saved there where missing; the
    warm cache too unless the run is cold.  A set-up that fails is answered per task, as
    INTERNAL_ERROR rows, and said by :attr:`error`.  ``check``: re-check solved plans at this
    resolution (rad), or not at all (None).  ``key``: the cache key the client computed; a
    worker whose own differs (other code or library versions, so other artifacts) fails its
    set-up rather than answer with other rows."""

    def __init__(self, params: str | Cell, cache_dir: str | None, warm: bool = False,
                 check: float | None = None, key: str | None = None):
        self.check = check
        self.planner: Any = None
        self.error: str | None = "worker not set up"
        self.info: dict = {}  # how the set-up went: preprocessing and warm cache, loaded or computed
        try:
            self.planner, self.info = _make_planner(params, cache_dir, warm, key)
            self.error = None
        except Exception as exc:  # noqa: BLE001 - reported per task as INTERNAL_ERROR rows
            import traceback
            self.error = f"worker set-up failed: {exc!r}\n{traceback.format_exc(limit=4)}"

    def close(self) -> None:
        """Close the planner's Workcell (its pybullet client)."""
        if self.planner is not None:
            self.planner.wc.close()
            self.planner, self.error = None, "worker closed"

    def solve(self, task: tuple) -> dict:
        """The result row of one task, (query, method, start, goal, timeout, plan seed,
        planning time); without the planning time, the cell's."""
        from ..cell.geometry import Pose
        from ..planner import PlanningRequest
        query, method, start, goal, timeout, seed, *rest = task
        planning_time = rest[0] if rest else 0.0
        if self.planner is None:
            return result_row(query, method, seed, Status.INTERNAL_ERROR, self.error, None, 0.0)
        req = PlanningRequest(object_start=Pose.of(start[:3], start[3:]),
                              object_goal=Pose.of(goal[:3], goal[3:]), goal_tolerance=0.0, method=method,
                              timeout=timeout, seed=seed, planning_time=planning_time)
        t0 = time.monotonic()
        result = self.planner.plan(req)
        wall = time.monotonic() - t0
        if result.plan is None:
            return result_row(query, method, seed, int(result.status), result.message, result.statistics,
                              wall)
        stages = stage_profile((t.kind, t.end_time - t.start_time) for t in result.plan.transitions)
        row = result_row(query, method, seed, int(result.status), result.message, result.plan.statistics,
                         wall, stages)
        if self.check is not None and row["success"]:
            row["check_problems"] = _check(self.planner, result.plan, req, self.check)
        return row


def _make_planner(params: str | Cell, cache_dir: str | None, warm: bool = False,
                  key: str | None = None) -> tuple[Any, dict]:
    from ..automaton import build_automaton
    from ..cell.parse import load_cell
    from ..planner import Planner
    from ..preprocessing.cache import cache_key
    from ..preprocessing.pipeline import preprocess
    from ..world.workcell import Workcell
    cell = load_cell(params, require_geometry=True) if isinstance(params, (str, Path)) else params
    if key is not None and cache_key(cell) != key:
        raise RuntimeError(f"this worker's cache key {cache_key(cell)[:12]} is not the client's {key[:12]}: "
                           f"it runs other preprocessing code or library versions (see "
                           f"gmam_planner.preprocessing.cache.versions); install the client's")
    artifacts, report = preprocess(cell, cache_dir=cache_dir, progress=False, jobs=1)
    info = {"preprocessing": {"loaded_from_cache": report.loaded_from_cache, "time": report.total_time,
                              "key": report.key}}
    wc = Workcell(cell)
    planner = Planner(cell, wc, build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h), artifacts)
    if warm:
        # the parent (or, on a cluster, this host's first worker) filled the warm cache: this
        # loads it (computes and saves it only where it is missing or unusable)
        seconds = planner.warm_up(cache_dir=cache_dir)
        info["warm_cache"] = {"used": True, "loaded_from_cache": planner.warm_source == "loaded",
                              "time": seconds}
    else:
        info["warm_cache"] = {"used": False}
    return planner, info


@dataclass
class WorkerSetup:
    """What a worker process builds its :class:`BenchWorker` from: the cell (a file here, the
    parsed Cell on a cluster), the cache directory, the warm cache or not, the re-check
    resolution, the client's cache key (None: not compared)."""
    params: Any  # str | Cell
    cache_dir: str | None
    warm: bool
    check: float | None
    key: str | None = None

    @property
    def token(self) -> str:
        """Names this set-up in a worker process (one BenchWorker per set-up)."""
        cell = self.params if isinstance(self.params, str) else self.params.digest()
        doc = json.dumps([cell, self.cache_dir, self.warm, self.check, self.key])
        return hashlib.sha256(doc.encode()).hexdigest()[:16]


def bench_setup(config: BenchConfig, key: str | None = None, cell: Cell | None = None) -> WorkerSetup:
    """The workers' set-up of a bench run: the cell file here, ``cell`` where it travels."""
    return WorkerSetup(cell if cell is not None else str(config.params), config.cache_dir, not config.cold,
                       config.check_resolution if config.check else None, key)


# the worker process's BenchWorkers, by set-up token (one in a bench's local worker)
_WORKER: dict[str, BenchWorker] = {}


def worker_for(setup: WorkerSetup) -> BenchWorker:
    """This process's BenchWorker of ``setup``, built on first use.  A long-lived (Dask)
    worker keeps only the latest run's: a new set-up closes the one before."""
    token = setup.token
    worker = _WORKER.get(token)
    if worker is None:
        for old in {id(w): w for w in _WORKER.values()}.values():
            old.close()
        _WORKER.clear()
        worker = BenchWorker(setup.params, setup.cache_dir, setup.warm, setup.check, setup.key)
        _WORKER[token] = worker
    return worker


def _worker_init(setup: WorkerSetup, quiet: bool = True) -> None:
    if quiet:
        _silence_stdout()
    _WORKER["local"] = worker_for(setup)


def _worker_solve(task: tuple) -> tuple[dict, str]:
    worker = _WORKER.get("local")
    label = f"pid {os.getpid()}"
    if worker is None:
        return result_row(task[0], task[1], task[5], Status.INTERNAL_ERROR, "worker not set up", None,
                          0.0), label
    return worker.solve(task), label


def _check(planner, plan, req, resolution: float) -> list[str]:
    """What :func:`~gmam_planner.plan_check.check_trajectory` finds in a solved plan (outside the
    search time)."""
    from ..trajectory.check import check_trajectory
    return check_trajectory(planner.wc, plan.trajectory, planner.home, req.object_start, req.object_goal,
                            planner.cell.planner.goal_tolerance, resolution)[:3]


def bench_tasks(queries: Sequence[tuple[Pose, Pose]], methods: Sequence[str], timeout: float, seed: int,
                planning_time: float = 0.0) -> list[tuple]:
    """(query, method, start, goal, timeout, plan seed, planning time) of every row, query by
    query; a planning time of 0 is the cell's."""
    return [(i, m, s.as_list(), g.as_list(), float(timeout), plan_seed(seed, i), float(planning_time))
            for i, (s, g) in enumerate(queries) for m in methods]


def progress_bar(total: int, enabled: bool, desc: str) -> Any:
    """A tqdm bar on stderr (disabled: no output)."""
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="plan", disable=not enabled, dynamic_ncols=True, file=sys.stderr)


def in_order(rows: list[dict], methods: Sequence[str]) -> list[dict]:
    """``rows`` by query, then in the order of ``methods``."""
    rank = {m: i for i, m in enumerate(methods)}
    return sorted(rows, key=lambda r: (r["query"], rank[r["method"]]))


class Executor(Protocol):
    """Where the bench's tasks run.  :meth:`results` yields (row, worker name) for every task
    as it completes, in any order, each row what :meth:`BenchWorker.solve` returned (or an
    error row standing for a task that failed for good); :meth:`stop` ends the work at once
    (an error, Ctrl-C); :meth:`close` after the last row."""

    description: str  # for the progress bar, e.g. "2 jobs"

    def results(self, tasks: list[tuple]) -> Iterator[tuple[dict, str]]: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...


class LocalPool:
    """``jobs`` worker processes on this machine ('spawn'), each with the BenchWorker of
    ``setup`` built by the pool's initializer, before any task is timed.  A worker that dies
    ends the bench (RuntimeError, no results written)."""

    def __init__(self, setup: WorkerSetup, jobs: int):
        self.jobs = jobs
        self.description = f"{jobs} jobs"
        # ProcessPoolExecutor (not multiprocessing.Pool): a worker that dies raises
        # BrokenProcessPool instead of hanging the bench.
        self.pool = ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn"), initializer=_worker_init,
                                        initargs=(setup, True))

    def results(self, tasks: list[tuple]) -> Iterator[tuple[dict, str]]:
        futures = [self.pool.submit(_worker_solve, t) for t in tasks]
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except BrokenProcessPool as exc:
                raise RuntimeError(f"a bench worker process died ({exc}); no results written") from None

    def stop(self) -> None:
        stop_now(self.pool)  # do not wait out running plans

    def close(self) -> None:
        self.pool.shutdown(wait=True)


def per_worker_text(counts: Counter[str], most: int = 8) -> str:
    """Rows done per worker, ``name:rows``; past ``most`` workers, the busiest and a count."""
    items = sorted(counts.items())
    if len(items) > most:
        items = sorted(counts.items(), key=lambda kv: -kv[1])[:most]
        return " ".join(f"{w}:{n}" for w, n in items) + f" (+{len(counts) - most} workers)"
    return " ".join(f"{w}:{n}" for w, n in items)


def solve_tasks(executor: Executor, tasks: list[tuple], methods: Sequence[str], progress: bool) -> tuple[
        list[dict], dict[str, int]]:
    """Every task's row through ``executor``, in :func:`in_order`, and the rows each worker
    gave; one progress bar, its postfix the rows done per worker and the last row."""
    rows: list[dict] = []
    per_worker: Counter[str] = Counter()
    try:
        with progress_bar(len(tasks), progress, f"bench ({executor.description})") as bar:
            for row, worker in executor.results(tasks):
                rows.append(row)
                per_worker[worker] += 1
                bar.update(1)
                bar.set_postfix_str(f"{per_worker_text(per_worker)} | q{row['query']} {row['method']}: "
                                    f"{row['status']}")
    except BaseException:
        executor.stop()
        raise
    executor.close()
    return in_order(rows, methods), dict(per_worker)


def solve_in_process(config: BenchConfig, queries: Sequence[tuple[Pose, Pose]],
                     out: Path | None = None) -> list[dict]:
    """The rows of every (query, method), solved by ``config.jobs`` worker processes; ``out``
    (the output directory, as a :data:`Solver` gets it) is not used."""
    tasks = bench_tasks(queries, config.methods, config.timeout, config.seed, config.anytime or 0.0)
    pool = LocalPool(bench_setup(config), min(config.jobs or 1, len(tasks)))
    return solve_tasks(pool, tasks, config.methods, config.progress)[0]


__all__ = ["BenchWorker", "Executor", "LocalPool", "WorkerSetup", "bench_setup", "bench_tasks", "in_order",
           "progress_bar", "solve_in_process", "solve_tasks", "worker_for"]
