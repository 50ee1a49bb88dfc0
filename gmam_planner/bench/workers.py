"""The benchmark's queries solved in worker processes on this machine.

The workers are started with the 'spawn' context (pybullet clients do not survive ``fork``);
each builds its own Workcell and loads the artifacts from the preprocessing cache once (the
parent runs the preprocessing first, so the cache is filled exactly once), and, unless the run
is ``cold``, the warm cache the parent filled, so search times do not include that
query-independent work.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ..status import Status
from ..trajectory.profile import stage_profile
from ..util.process_pool import stop_now
from .config import BenchConfig
from .summary import plan_seed, result_row

if TYPE_CHECKING:
    from ..cell.geometry import Pose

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
    from the parameters file (the artifacts from the preprocessing cache; the warm cache too
    unless the run is cold).  A set-up that fails is answered per task, as INTERNAL_ERROR rows.
    ``check``: re-check solved plans at this resolution (rad), or not at all (None)."""

    def __init__(self, params: str, cache_dir: str | None, warm: bool = False, check: float | None = None):
        self.check = check
        self.planner: Any = None
        self.error = "worker not set up"
        try:
            self.planner = _make_planner(params, cache_dir, warm)
        except Exception as exc:  # noqa: BLE001 - reported per task as INTERNAL_ERROR rows
            import traceback
            self.error = f"worker set-up failed: {exc!r}\n{traceback.format_exc(limit=4)}"

    def solve(self, task: tuple) -> dict:
        """The result row of one task, (query, method, start, goal, timeout, plan seed,
        planning time)."""
        from ..cell.geometry import Pose
        from ..planner import PlanningRequest
        query, method, start, goal, timeout, seed, planning_time = task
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


def _make_planner(params: str, cache_dir: str | None, warm: bool = False) -> Any:
    from ..automaton import build_automaton
    from ..cell.parse import load_cell
    from ..planner import Planner
    from ..preprocessing.pipeline import preprocess
    from ..world.workcell import Workcell
    cell = load_cell(params, require_geometry=True)
    artifacts, _ = preprocess(cell, cache_dir=cache_dir, progress=False, jobs=1)
    wc = Workcell(cell)
    planner = Planner(cell, wc, build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h), artifacts)
    if warm:
        # the parent filled the warm cache: this loads it (computes it only if it is unusable)
        planner.warm_up(cache_dir=cache_dir)
    return planner


# the worker process's BenchWorker, made by the pool's initializer
_WORKER: dict[str, BenchWorker] = {}


def _worker_init(params: str, cache_dir: str | None, quiet: bool = True, warm: bool = False,
                 check: float | None = None) -> None:
    if quiet:
        _silence_stdout()
    _WORKER["worker"] = BenchWorker(params, cache_dir, warm, check)


def _worker_solve(task: tuple) -> dict:
    worker = _WORKER.get("worker")
    if worker is None:
        return result_row(task[0], task[1], task[5], Status.INTERNAL_ERROR, "worker not set up", None, 0.0)
    return worker.solve(task)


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


def solve_in_process(config: BenchConfig, queries: Sequence[tuple[Pose, Pose]],
                     out: Path | None = None) -> list[dict]:
    """The rows of every (query, method), solved by ``config.jobs`` worker processes; ``out``
    (the output directory, as a :data:`Solver` gets it) is not used."""
    tasks = bench_tasks(queries, config.methods, config.timeout, config.seed, config.anytime or 0.0)
    rows: list[dict] = []
    jobs = min(config.jobs or 1, len(tasks))
    # ProcessPoolExecutor (not multiprocessing.Pool): a worker that dies raises BrokenProcessPool
    # instead of hanging the bench.
    pool = ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn"), initializer=_worker_init,
                               initargs=(str(config.params), config.cache_dir, True, not config.cold,
                                         config.check_resolution if config.check else None))
    try:
        with progress_bar(len(tasks), config.progress, f"bench ({jobs} jobs)") as bar:
            futures = [pool.submit(_worker_solve, t) for t in tasks]
            for fut in as_completed(futures):
                try:
                    row = fut.result()
                except BrokenProcessPool as exc:
                    raise RuntimeError(f"a bench worker process died ({exc}); no results written") from None
                rows.append(row)
                bar.update(1)
                bar.set_postfix_str(f"q{row['query']} {row['method']}: {row['status']}")
    except BaseException:
        stop_now(pool)  # do not wait out running plans
        raise
    pool.shutdown(wait=True)
    return in_order(rows, config.methods)


__all__ = ["BenchWorker", "bench_tasks", "in_order", "progress_bar", "solve_in_process"]
