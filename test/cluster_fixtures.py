"""A Dask cluster of separate local processes for the ``--scheduler`` tests: a scheduler and
workers started as a user would (``python -m distributed.cli.dask_scheduler`` / ``dask_worker``,
one thread each, no nanny, so a worker's pid is the process to kill), on free ports (the
scheduler picks its own and writes it to a scheduler file).  The workers import this
checkout's gmam_planner (PYTHONPATH)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import ROOT

START_S = 60.0  # s for the scheduler and the workers to come up
STOP_S = 3.0  # s they get to stop on SIGTERM
# a LocalCluster of threads in this process (conftest's `in_process`), its HTTP server on a free port
IN_PROCESS = {"processes": False, "dashboard_address": ":0"}


class DaskProcesses:
    """``workers`` dask workers named w1.. and their scheduler, as child processes; logs in
    ``tmp``.  :meth:`close` ends them (by pid)."""

    def __init__(self, tmp: Path, workers: int = 2):
        self.tmp = Path(tmp)
        self.tmp.mkdir(parents=True, exist_ok=True)
        path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
        self.env = {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"}
        self.file = self.tmp / "scheduler.json"
        self.scheduler = self._start("scheduler", ["distributed.cli.dask_scheduler", "--port", "0",
                                                   "--no-dashboard", "--scheduler-file", str(self.file)])
        deadline = time.monotonic() + START_S
        while not self.file.is_file() or not self.file.read_text().strip():
            if time.monotonic() > deadline or self.scheduler.poll() is not None:
                self.close()
                raise RuntimeError(f"dask scheduler did not start: {self.log('scheduler')}")
            time.sleep(0.1)
        self.address = json.loads(self.file.read_text())["address"]
        self.workers = {f"w{i}": self.start_worker(f"w{i}") for i in range(1, workers + 1)}
        self.wait_for(workers, deadline)

    def _start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = open(self.tmp / f"{name}.log", "w")  # noqa: SIM115 - kept open for the process's life
        return subprocess.Popen([sys.executable, "-m", *argv], stdout=log, stderr=subprocess.STDOUT,
                                env=self.env, cwd=self.tmp)

    def start_worker(self, name: str) -> subprocess.Popen:
        return self._start(name, ["distributed.cli.dask_worker", self.address, "--nthreads", "1",
                                  "--no-nanny", "--name", name, "--no-dashboard"])

    def wait_for(self, n: int, deadline: float) -> None:
        from distributed import Client
        with Client(self.address, timeout=10, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))

    def log(self, name: str) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text()[-3000:] if path.is_file() else ""

    def kill(self, name: str) -> int:
        """SIGKILL worker ``name``; its exit status."""
        proc = self.workers[name]
        os.kill(proc.pid, signal.SIGKILL)
        return proc.wait(10)

    def close(self) -> None:
        """SIGTERM, then SIGKILL what is left after STOP_S (a dask process can take many
        seconds to close gracefully, and nothing here needs it to)."""
        procs = [*getattr(self, "workers", {}).values(), self.scheduler]
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + STOP_S
        for proc in procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)


def free_port() -> int:
    """A TCP port nothing listens on now."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


ROW_KEYS = ("query", "method", "status", "expansions", "transitions", "path_duration")


def same_rows(rows: list[dict]) -> list[tuple]:
    """What must agree between two runs of the same queries (not the search times)."""
    return [tuple(r[k] for k in ROW_KEYS) for r in rows]
