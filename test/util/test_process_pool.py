"""process_pool.stop_now: an interrupted pool stops at once and leaves nothing running."""
from __future__ import annotations

import multiprocessing as mp
import os
import time
from concurrent.futures import CancelledError, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from gmam_planner.util.process_pool import stop_now


def _work(started: str, seconds: float) -> None:
    (Path(started) / str(os.getpid())).touch()
    time.sleep(seconds)


def test_stop_now_ends_running_work_and_the_pools_manager_without_waiting_for_it(tmp_path):
    pool = ProcessPoolExecutor(2, mp_context=mp.get_context("spawn"))
    running = [pool.submit(_work, str(tmp_path), 30.0) for _ in range(2)]
    queued = pool.submit(_work, str(tmp_path), 30.0)
    deadline = time.monotonic() + 60.0
    while len(list(tmp_path.iterdir())) < 2 and time.monotonic() < deadline:  # both workers busy
        time.sleep(0.05)
    assert len(list(tmp_path.iterdir())) == 2, "the workers did not start"
    # concurrent.futures has no public handle on a pool's worker processes or manager thread
    processes = list(pool._processes.values())  # noqa: SLF001 - concurrent.futures internals
    manager = pool._executor_manager_thread  # noqa: SLF001 - concurrent.futures internals
    t0 = time.monotonic()
    stop_now(pool)
    took = time.monotonic() - t0
    assert took < 5.0, f"stop_now took {took:.1f} s"
    assert not any(p.is_alive() for p in processes)
    # its manager thread has ended too: interpreter exit would otherwise race it (see stop_now)
    assert not manager.is_alive()
    for f in running + [queued]:  # the queued one too: it was in the pool's call queue
        with pytest.raises((BrokenProcessPool, CancelledError)):
            f.result(timeout=5.0)
    assert len(list(tmp_path.iterdir())) == 2  # the queued work never ran
