"""``gmam bench --scheduler tcp://HOST:PORT``: the bench's tasks on a Dask distributed cluster.

The same tasks and the same :meth:`~.workers.BenchWorker.solve` as in worker processes here
(:mod:`.workers`), behind :class:`DaskExecutor`.  What travels: to each worker, the
:class:`~.workers.WorkerSetup` (the parsed cell, a few KB, so no worker reads a cell file;
the cache directory, a path on the worker's machine; the client's cache key) and the tasks
(query index, method, start and goal poses, timeout, seed); back, one row per task.  The
artifacts and the warm cache never travel: every worker loads them from its own machine's
cache, where one set-up task per host (:meth:`DaskExecutor.prepare`, before the queries are
drawn) computes and saves them once if they are missing, with the cache key and checks of
:mod:`~gmam_planner.preprocessing.cache`.  A worker whose cache key is not the client's (other
code or library versions) fails that set-up, and the run stops there with a
:class:`~gmam_planner.util.dask_client.ClusterError`.

Faults: a worker that dies mid-run loses its tasks to the others (the scheduler resubmits
what was running or queued on it; a task whose workers died under it more than
``distributed.scheduler.allowed-failures`` times is given up); a task that raised is retried
:data:`RETRIES` times; a task that failed for good, or had no worker for :data:`NO_WORKER_S`,
becomes an INTERNAL_ERROR row with its message, and the results are written as usual.
Search times are measured on the workers.
"""
from __future__ import annotations

import socket
import sys
import uuid
from typing import TYPE_CHECKING, Any, Iterator, Sequence

from ..status import Status
from ..util import dask_client
from ..util.dask_client import ClusterError, failure, one_at_a_time, short_name, this_worker, workers_of
from ..util.stdio import quiet_stdout
from .summary import result_row
from .workers import WorkerSetup, bench_setup, bench_tasks, solve_tasks, worker_for

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from ..cell.model import Cell
    from .config import BenchConfig

RETRIES = 2  # a task that raised is tried again this many times, on any worker
NO_WORKER_S = 60.0  # s without any worker: the tasks still to run become error rows
POLL_S = 1.0  # s between looks at the cluster while no task completes


def _prepare_on_worker(setup: WorkerSetup) -> dict:
    """A worker's set-up (artifacts and warm cache loaded, or computed and saved into this
    machine's cache), and how it went."""
    with one_at_a_time(), quiet_stdout():
        worker = worker_for(setup)
    return {"worker": short_name(this_worker()), "host": socket.gethostname(), "error": worker.error,
            **worker.info}


def _solve_on_worker(setup: WorkerSetup, task: tuple) -> tuple[dict, str]:
    """One task's row, as a local worker process gives it, and the worker's name."""
    with one_at_a_time():
        with quiet_stdout():  # pybullet's URDF chatter, on a first task
            worker = worker_for(setup)
        return worker.solve(task), short_name(this_worker())


def error_row(task: tuple, message: str) -> dict:
    """The row of a task that failed for good."""
    return result_row(task[0], task[1], task[5], Status.INTERNAL_ERROR, message, None, 0.0)


def _failure(fut: Any, retries: int) -> str:
    """Why a task's future did not finish, as its error row says."""
    if fut.status == "error":
        return f"task failed on the Dask cluster (tried {1 + retries} times): {failure(fut)}"
    return f"{failure(fut)} on the Dask cluster"


class DaskExecutor:
    """The bench's :class:`~.workers.Executor` on the cluster of ``client``."""

    def __init__(self, client: Any, setup: WorkerSetup, retries: int = RETRIES):
        self.client, self.setup, self.retries = client, setup, retries
        self.futures: dict[Any, tuple] = {}
        self.run_id = uuid.uuid4().hex[:8]
        self.workers = len(workers_of(client))
        self.description = f"Dask, {self.workers} workers"

    def prepare(self, warn: Any = None) -> list[dict]:
        """One set-up task per host (on one of its workers), so each machine's cache is
        filled once; their reports.  ClusterError where a worker cannot set up."""
        hosts: dict[str, str] = {}
        for addr, info in sorted(workers_of(self.client).items()):
            hosts.setdefault(str(info.get("host")), addr)
            if int(info.get("nthreads", 1)) > 1 and warn is not None:
                warn(f"warning: Dask worker {addr} has {info['nthreads']} threads; its tasks run one at a "
                     f"time (start workers with --nthreads 1, one per core)")
        futs = [self.client.submit(_prepare_on_worker, self.setup, workers=[addr], allow_other_workers=True,
                                   pure=False, retries=self.retries, key=f"gmam-setup-{self.run_id}-{i}")
                for i, addr in enumerate(hosts.values())]
        try:
            reports = self.client.gather(futs)
        except Exception as exc:  # noqa: BLE001 - said as one ClusterError
            raise ClusterError(f"a Dask worker's set-up failed: {type(exc).__name__}: {exc}") from None
        for r in reports:
            if r["error"]:
                raise ClusterError(f"Dask worker {r['worker']} on {r['host']} could not set up: {r['error']}")
        return reports

    def results(self, tasks: list[tuple]) -> Iterator[tuple[dict, str]]:
        from distributed import wait
        for i, t in enumerate(tasks):
            fut = self.client.submit(_solve_on_worker, self.setup, t, pure=False, retries=self.retries,
                                     key=f"gmam-bench-{self.run_id}-{i}-q{t[0]}-{t[1]}")
            self.futures[fut] = t
        pending, idle = set(self.futures), 0.0
        while pending:
            try:
                with self.client.as_current():  # wait() asks for the current client
                    done, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for fut in done:
                if fut.status == "finished":
                    yield fut.result()
                else:
                    yield error_row(self.futures[fut], _failure(fut, self.retries)), "failed"
            idle = 0.0 if done or self._has_workers() else idle + POLL_S
            if idle >= NO_WORKER_S:
                self.client.cancel(list(pending))
                for fut in pending:
                    yield error_row(self.futures[fut], f"no Dask worker for {NO_WORKER_S:g} s"), "failed"
                pending = set()

    def _has_workers(self) -> bool:
        try:
            return bool(workers_of(self.client))
        except Exception:  # noqa: BLE001 - no scheduler to ask: as good as no worker
            return False

    def stop(self) -> None:
        try:
            self.client.cancel(list(self.futures))
        finally:
            self.client.close()

    def close(self) -> None:
        self.client.close()


class ClusterBench:
    """A bench run's cluster: connected (and checked) by :func:`open_cluster` before any
    work, set up per host, then the tasks; ``meta`` is what results.json records of it."""

    def __init__(self, address: str, executor: DaskExecutor):
        self.address, self.executor = address, executor
        self.reports: list[dict] = []
        self.rows_per_worker: dict[str, int] = {}

    def prepare(self, progress: bool) -> tuple[dict, dict]:
        """Set the workers up; what meta records of the preprocessing and the warm cache."""
        if progress:
            print(f"bench: setting up {self.executor.workers} Dask worker(s) at {self.address} "
                  f"(preprocessing and warm cache, computed once per host where missing)", file=sys.stderr)
        self.reports = self.executor.prepare(warn=lambda line: print(line, file=sys.stderr))
        pre = {"on": "dask workers", "hosts": {r["host"]: r["preprocessing"] for r in self.reports}}
        warm = {"used": self.executor.setup.warm, "by": "dask workers",
                "hosts": {r["host"]: r["warm_cache"] for r in self.reports}}
        return pre, warm

    def solve(self, config: BenchConfig, queries: Sequence[tuple[Pose, Pose]]) -> list[dict]:
        tasks = bench_tasks(queries, config.methods, config.timeout, config.seed, config.anytime or 0.0)
        rows, self.rows_per_worker = solve_tasks(self.executor, tasks, config.methods, config.progress)
        return rows

    @property
    def meta(self) -> dict:
        return {"scheduler": self.address, "workers": self.executor.workers,
                "rows_per_worker": self.rows_per_worker, "retries": self.executor.retries}


def open_cluster(config: BenchConfig, cell: Cell) -> ClusterBench:
    """Connect to ``config.scheduler`` (ParameterError naming --scheduler when it does not
    answer) with the workers' set-up of this run."""
    from ..preprocessing.cache import cache_key
    client = dask_client.connect(config.scheduler)
    try:
        setup = bench_setup(config, key=cache_key(cell), cell=cell)
        return ClusterBench(config.scheduler, DaskExecutor(client, setup))
    except BaseException:
        client.close()
        raise


__all__ = ["ClusterBench", "DaskExecutor", "NO_WORKER_S", "RETRIES", "error_row", "open_cluster"]
