"""The connection to a Dask distributed cluster (``--scheduler tcp://HOST:PORT``) that
``gmam bench`` and ``gmam preprocess`` send their work to, and what its tasks share.

``dask`` and ``distributed`` are imported only here and only when a scheduler is given, so
every other run works (and starts as fast) without them.  A bad address is refused before any
work: one :class:`~gmam_planner.cell.params.ParameterError` naming ``--scheduler`` (the CLI
prints it and exits 2) for a malformed one, and the same, after :data:`CONNECT_TIMEOUT_S`, for
one where no scheduler answers.

The tasks run in ``dask worker`` processes, whose threads (``--nthreads``) would otherwise run
several at once on one pybullet client: :func:`one_at_a_time` keeps a process's tasks
sequential (start the workers with ``--nthreads 1`` and one process per core, so none waits).
"""
from __future__ import annotations

import re
import threading
from typing import Any

from ..cell.params import ParameterError

CONNECT_TIMEOUT_S = 5.0  # s: the scheduler must answer within this
WORKER_WAIT_S = 60.0  # s: a scheduler without workers is an error after this
FLAG = "--scheduler"
_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})$")


class ClusterError(RuntimeError):
    """The cluster could not do what was asked (no workers, a worker that cannot set up, a
    task that failed for good where no error row can stand for it); the CLI prints it."""


def check_address(address: Any) -> str:
    """``address`` if it reads ``tcp://HOST:PORT`` (or ``tls://``), else ParameterError."""
    text = str(address).strip() if address is not None else ""
    m = _ADDRESS.match(text)
    if not m or not 1 <= int(m.group(3)) <= 65535:
        raise ParameterError(FLAG, address, "expected a Dask scheduler address tcp://HOST:PORT "
                                            "(e.g. tcp://10.0.0.5:8786, what `dask scheduler` prints)")
    return text


def connect(address: str, timeout: float | None = None, workers: int = 1,
            worker_wait: float | None = None) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` with at least ``workers``
    workers; ParameterError naming ``--scheduler`` when the address is malformed or nothing
    answers within ``timeout`` s, ClusterError when no worker joins within ``worker_wait`` s."""
    address = check_address(address)
    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - a set-up without requirements.txt's dask
        raise ParameterError(FLAG, address, f"needs the dask and distributed packages ({exc})") from None
    try:
        client = Client(address, timeout=timeout, set_as_default=False, name="gmam")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ParameterError(FLAG, address, f"no Dask scheduler answered within {timeout:g} s ({exc})") \
            from None
    wait = WORKER_WAIT_S if worker_wait is None else worker_wait
    try:
        client.wait_for_workers(workers, timeout=wait)
    except (TimeoutError, OSError):
        client.close()
        raise ClusterError(f"the Dask scheduler at {address} has no worker after {wait:g} s: start "
                           f"`dask worker {address} --nthreads 1` on each machine") from None
    return client


def workers_of(client: Any) -> dict[str, dict]:
    """The scheduler's workers now: address -> its info (host, name, nthreads, ...)."""
    return dict(client.scheduler_info(n_workers=-1).get("workers", {}))


def short_name(worker: str) -> str:
    """A worker's name for a progress bar: its ``--name``, else host:port without the scheme."""
    return str(worker).split("://", 1)[-1]


def this_worker() -> str:
    """The name of the Dask worker running the calling task (its address when unnamed)."""
    from distributed import get_worker
    w = get_worker()
    name = w.name
    return str(w.address if name is None or str(name) == str(w.address) else name)


def failure(fut: Any) -> str:
    """Why a future that did not finish failed: its exception, or its state."""
    if fut.status == "error":
        try:
            exc = fut.exception()
        except Exception as err:  # noqa: BLE001 - the exception could not be fetched
            exc = err
        return f"{type(exc).__name__}: {exc}"
    return f"task {fut.status} (scheduler gone or task cancelled)"


_ONE = threading.Lock()


def one_at_a_time() -> threading.Lock:
    """The process's lock around a task's use of its pybullet client and planner."""
    return _ONE


__all__ = ["CONNECT_TIMEOUT_S", "ClusterError", "WORKER_WAIT_S", "check_address", "connect", "failure",
           "one_at_a_time", "short_name", "this_worker", "workers_of"]
