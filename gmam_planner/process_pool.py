"""Worker-process pools that stop at once when their caller is interrupted.

Why: ``ProcessPoolExecutor``'s context manager, and its shutdown, wait for the work already
running; after Ctrl-C or SIGTERM that is a benchmark's plans (up to its timeout each) or
preprocessing's roadmaps (seconds to minutes), while the user asked to stop now.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor


def stop_now(pool: ProcessPoolExecutor) -> None:
    """Terminate ``pool``'s processes and cancel its queued work, without waiting for either."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


__all__ = ["stop_now"]
