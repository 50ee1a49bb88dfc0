"""``gmam soak``: reliability figures of the three nodes, a soak and fault injection.

What it does, in order (every random choice from ``--seed``):

1. **Set-up.** The cell's preprocessing (from the artifact cache, else computed, so the nodes
   start warm), a pool of random queries from the bench's sampler
   (:func:`~gmam_planner.bench.queries.random_queries`), and a copy of the cell file whose
   ``planner.bag_dir`` is a temporary directory.  The three nodes are launched from that copy
   in a ROS domain of their own (``ROS_DOMAIN_ID`` is kept when set).
2. **Warm-up**: the first ``--warmup`` queries of the pool, one at a time, and three
   recordings whose bag writing is timed (the first estimate of the window the kills are drawn
   in).  The planner node's resident memory (``VmRSS`` of ``/proc/PID/status``) is read after it.
3. **Soak**: ``--requests`` requests from ``--clients`` client processes, each its own rclpy
   node, all at once: valid queries of the pool (a random request seed each), every kind of bad
   request :mod:`gmam_planner.planner.request` refuses (``BAD_REQUESTS``, cycled), and
   action goals with a planning time that are cancelled after a random delay.  Every plan that
   comes back (cancelled goals' best plans too) is re-checked afterwards with
   :func:`~gmam_planner.trajectory.check.check_trajectory`, the check of ``gmam check``.  A
   wrong answer is: a plan failing that check; a valid query answered INVALID_REQUEST,
   INTERNAL_ERROR, NOT_READY or MISCONFIGURED; a bad request not refused INVALID_REQUEST with
   a message that starts with the field's name; a cancelled goal not ended CANCELED within
   1 s of the cancel (unless its result came first).  The service's round trip minus the
   response's own ``search_time`` is the overhead (with several clients it includes the time a
   call waits for the others' queries: the node plans one at a time).
4. **Kills**: ``--kills`` times, a recording request, SIGKILL of the planner node at a random
   moment of its bag writing: drawn uniformly over 1.25 write windows from the moment the
   staging directory appears (so some land after the bag is complete), the window being the
   median of the writes timed so far (the warm-up's but its first, a process's first write
   being slower, and those of the killed runs that ended before the kill).  Then
   a restart of the planner node alone, the time until it answers again, and a recording on
   the restarted node, after which temporaries left in ``bag_dir`` are counted.  Every bag
   directory in ``bag_dir`` must pass :func:`~gmam_planner.bags.verify_bag` (every CRC) and
   read back with :func:`~gmam_planner.bags.read_plan_bag`.
5. **Cache corruption**: the cell's artifact cache entry (manifest and payload) is copied to a
   temporary directory; ``--corruptions`` times one of its two files, chosen at random, gets 1 to
   3 random bytes changed at random offsets, is loaded through
   :class:`~gmam_planner.preprocessing.cache.ArtifactCache` (detected: it returns None;
   wrongly accepted: it returns artifacts) and is put back.  For the first ``--rebuilds`` of
   them the corrupted entry is also rebuilt by :func:`~gmam_planner.preprocessing.pipeline.preprocess`
   (a full preprocessing run) and the rebuilt entry must load equal to the original.

The figures are printed as a table and written to ``--out``/soak.json (and soak.md).
"""

from __future__ import annotations

import json
import os
import random
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from ..bench.cache_faults import run_corruptions
from ..bench.soak_plan import (
    CALL_TIMEOUT,
    KILL_SPAN,
    SoakConfig,
    json_default,
    judge_soak,
    meta,
    percentile,
    progress_bar,
    table,
)
from ..util.files import output_dir, write_bytes_atomically
from .soak_clients import run_soak_phase

if TYPE_CHECKING:
    from ..cell.geometry import Pose
    from ..cell.model import Cell
    from ..world.workcell import Workcell

LOG_NAME = "nodes.log"  # in the output directory: the nodes' output


def rss_mb(pid: int) -> float | None:
    """Resident memory of process ``pid`` in MB (VmRSS of /proc/PID/status), None when gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def soak_params(params: str | Path, bag_dir: Path, out: Path) -> Path:
    """A copy of the cell file ``params`` with ``planner.bag_dir`` set to ``bag_dir``
    (planner.* is outside the cell digest: the artifacts stay the cached ones)."""
    import yaml

    doc = yaml.safe_load(Path(params).read_text())
    for node_params in doc.values():
        if isinstance(node_params, dict) and isinstance(node_params.get("ros__parameters"), dict):
            p = node_params["ros__parameters"]
            planner = p.get("planner")
            if isinstance(planner, dict):
                planner["bag_dir"] = str(bag_dir)
            else:
                p["planner.bag_dir"] = str(bag_dir)
    path = out / "soak_cell.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


class Nodes:
    """The three nodes, a client node in this process, and the planner's restarts."""

    def __init__(self, params: Path, log):
        import rclpy
        from rclpy.node import Node

        from .client import PlanClient
        from .launcher import Launch

        self.launch = Launch(params, out=log).start()
        if not rclpy.ok():
            rclpy.init()
        self.node = Node("gmam_soak")
        self.client = PlanClient(self.node)

    @property
    def planner_pid(self) -> int:
        return self.launch.procs["planner_node"].pid

    def wait_ready(self, timeout: float) -> float | None:
        """Seconds until the planner answers a probe (an unknown method, refused at once
        once it is ready); None when it did not within ``timeout``."""
        import rclpy

        from ..cell.geometry import Pose
        from ..status import Status
        from .client import make_request

        t0 = time.monotonic()
        probe = make_request(Pose.identity(), Pose.identity(), "__soak_probe__", 1.0, 0)
        while time.monotonic() - t0 < timeout:
            if self.launch.failed():
                raise RuntimeError(f"node(s) exited: {self.launch.failed()}")
            if not self.client.client.service_is_ready():
                rclpy.spin_once(self.node, timeout_sec=0.05)
                continue
            res = self.client.call(probe, 2.0)
            if res is not None and res.status != Status.NOT_READY:
                return time.monotonic() - t0
            if res is not None:
                time.sleep(0.05)
        return None

    def close(self) -> None:
        import rclpy

        self.client.close()
        if rclpy.ok():
            rclpy.shutdown()
        self.launch.stop()


def bag_problem(path: Path) -> str | None:
    """Why the bag directory ``path`` is not a good bag: every CRC verified, then read back."""
    from ..bags import BagError, read_plan_bag, verify_bag

    try:
        verify_bag(path)
        read_plan_bag(path)
    except BagError as exc:
        return str(exc)
    except Exception as exc:  # noqa: BLE001 - anything else the reader raises is unreadable too
        return f"{path}: {type(exc).__name__}: {exc}"
    return None


def temporaries(bag_dir: Path) -> list[str]:
    from ..bags.names import TMP_PREFIX

    try:
        return sorted(e.name for e in os.scandir(bag_dir) if e.name.startswith(TMP_PREFIX))
    except FileNotFoundError:
        return []


def final_bags(bag_dir: Path) -> list[str]:
    """Every entry of ``bag_dir`` under a final name (not a temporary)."""
    try:
        return sorted(e.name for e in os.scandir(bag_dir) if not e.name.startswith("."))
    except FileNotFoundError:
        return []


def _record(
    nodes: Nodes,
    query,
    seed: int,
    bag_dir: Path,
    kill_after: Callable[[float | None], float] | None,
    timeout: float = 300.0,
) -> dict:
    """A recording request; with ``kill_after``, SIGKILL the planner ``kill_after(write window
    start)`` s after its staging directory appeared (or, when none appears, when it answers).
    What happened: answered, the staging directory's appearance and disappearance (the bag
    renamed into place: ``write`` s between them), the kill's moment."""
    import rclpy

    from .client import make_request

    start, goal = query
    future = nodes.client.client.call_async(make_request(start, goal, seed=seed, record=True))
    t0 = time.monotonic()
    staged = written = killed = None
    stale = set(temporaries(bag_dir))  # a killed writer's, until this write's clean-up removes it
    out: dict[str, Any] = {}
    deadline = t0 + timeout
    while time.monotonic() < deadline:
        rclpy.spin_once(nodes.node, timeout_sec=0.001)
        now = time.monotonic()
        ours = set(temporaries(bag_dir)) - stale
        if staged is None and ours:
            staged = now
        elif staged is not None and written is None and not ours:
            written = now
        if kill_after is not None:
            at = kill_after(None if staged is None else staged - t0)
            if (staged is not None and now - staged >= at) or (future.done() and staged is None):
                out["temporaries_at_kill"] = len(set(temporaries(bag_dir)) - stale)
                out["answered_before_kill"] = future.done()
                os.kill(nodes.planner_pid, signal.SIGKILL)
                killed = time.monotonic()
                nodes.launch.procs["planner_node"].wait()
                break
        elif future.done() and (staged is None or written is not None):
            break
    answered = time.monotonic()
    if not future.done():
        nodes.client.client.remove_pending_request(future)
    res = future.result() if future.done() else None
    out.update(
        answered=res is not None,
        staged=None if staged is None else staged - t0,
        killed=None if killed is None else killed - t0,
        total=answered - t0,
        write=None if staged is None or written is None else written - staged,
    )
    if res is not None:
        out.update(
            success=bool(res.success), bag_path=res.bag_path, bag_error=res.bag_error, message=res.message
        )
    return out


def run_kills(
    config: SoakConfig, nodes: Nodes, queries: Sequence[tuple[Pose, Pose]], bag_dir: Path,
    windows: list[float]
) -> dict:
    """SIGKILL the planner while it records, restart it, time it, count bad bags and leftovers."""
    rng = random.Random(config.seed + 1)
    checked: dict[str, str | None] = {}
    kills: list[dict] = []
    restart_s: list[float] = []
    leftovers = 0
    next_failed: list[str] = []

    def check_new() -> None:
        for name in final_bags(bag_dir):
            if name not in checked:
                checked[name] = bag_problem(bag_dir / name)

    with progress_bar(config.kills, config.progress, "kills") as bar:
        for i in range(config.kills):
            u = rng.uniform(0.0, KILL_SPAN)
            query = queries[rng.randrange(len(queries))]
            before = set(final_bags(bag_dir))
            window = float(np.median(windows)) if windows else 0.2
            k = _record(nodes, query, 10_000 + i, bag_dir, lambda staged: u * window)
            k["window"] = window
            k["u"] = u
            k["during_write"] = bool(k.get("temporaries_at_kill"))
            k["new_bags_at_kill"] = len(set(final_bags(bag_dir)) - before)
            check_new()
            t0 = time.monotonic()
            nodes.launch.restart("planner_node")
            ready = nodes.wait_ready(300.0)
            if ready is None:
                raise RuntimeError(f"the restarted planner node did not serve within 300 s (kill {i})")
            k["restart_to_serving"] = time.monotonic() - t0
            restart_s.append(k["restart_to_serving"])
            nxt = _record(nodes, query, 20_000 + i, bag_dir, None)
            if not (nxt.get("success") and nxt.get("bag_path") and not nxt.get("bag_error")):
                next_failed.append(f"kill {i}: the next recording: {nxt}")
            # the killed runs' own writes, where they ended before the kill (a restarted node's
            # first write, the next recording's, is slower: imports and type definitions)
            if k.get("write") is not None:
                windows.append(k["write"])
            k["temporaries_after_next_recording"] = len(temporaries(bag_dir))
            leftovers += k["temporaries_after_next_recording"]
            check_new()
            kills.append(k)
            bar.update(1)
    # every bag once more, as it is now: all its CRCs and a full read
    final = {name: bag_problem(bag_dir / name) for name in final_bags(bag_dir)}
    unreadable = {n: p for n, p in final.items() if p} | {n: p for n, p in checked.items() if p}
    return {
        "kills": len(kills),
        "during_write": sum(1 for k in kills if k["during_write"]),
        "write_not_seen": sum(1 for k in kills if k["staged"] is None),
        "after_bag_complete": sum(1 for k in kills if k["staged"] is not None and not k["during_write"]),
        "answered_before_kill": sum(1 for k in kills if k.get("answered_before_kill")),
        "bags": len(final),
        "bags_unreadable": len(unreadable),
        "unreadable": dict(list(unreadable.items())[:20]),
        "temporaries_left_after_next_recording": leftovers,
        "next_recording_failed": len(next_failed),
        "next_recording_failures": next_failed[:10],
        "restart_to_serving_p50": percentile(restart_s, 50),
        "restart_to_serving_max": max(restart_s) if restart_s else None,
        "write_window_median": float(np.median(windows)) if windows else None,
        "runs": kills,
    }


# ---- the whole run ------------------------------------------------------------------------


def run(config: SoakConfig) -> dict:
    """Every phase (see the module docstring); the document written to ``config.out``."""
    config.check()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(201, 232)))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from ..cell.model import check_planned_k
    from ..cell.parse import load_cell

    cell = load_cell(config.params, require_geometry=True)
    check_planned_k(cell)
    with output_dir("--out", config.out) as out:  # before minutes of work
        return _run(config, cell, out)


def _run(config: SoakConfig, cell: Cell, out: Path) -> dict:
    from ..bags.names import writable_bag_dir
    from ..bench.queries import random_queries
    from ..preprocessing.pipeline import preprocess
    from ..world.workcell import Workcell

    t_start = time.monotonic()
    preprocess(cell, progress=config.progress)  # the nodes then load it from the cache
    wc = Workcell(cell)
    doc: dict[str, Any] = {"meta": meta(config, cell)}
    try:
        queries = random_queries(cell, wc, config.queries, config.seed, progress=config.progress)
        ctx = {
            "queries": [(s.as_list(), g.as_list()) for s, g in queries],
            "arms": list(cell.arms),
            "joints": {a: list(wc.joint_names(a)) for a in cell.arms},
            "hi": {a: [float(v) for v in wc.limits(a)[1]] for a in cell.arms},
        }
        with tempfile.TemporaryDirectory(prefix="gmam-soak-") as tmp_name:
            tmp = Path(tmp_name)
            bag_dir = writable_bag_dir(str(tmp / "bags"))
            params = soak_params(config.params, bag_dir, tmp)
            with open(out / LOG_NAME, "w") as log:
                nodes = Nodes(params, log)
                try:
                    doc.update(run_nodes_phases(config, nodes, queries, ctx, wc, cell, bag_dir, tmp))
                finally:
                    nodes.close()
            if config.corruptions:
                doc["corruption"] = run_corruptions(config, cell, tmp)
    finally:
        wc.close()
    doc["meta"]["wall_s"] = round(time.monotonic() - t_start, 1)
    write_bytes_atomically(out / "soak.json", json.dumps(doc, indent=1, default=json_default))
    write_bytes_atomically(out / "soak.md", table(doc) + "\n")
    return doc


def run_nodes_phases(
    config: SoakConfig,
    nodes: Nodes,
    queries: Sequence[tuple[Pose, Pose]],
    ctx: dict,
    wc: Workcell,
    cell: Cell,
    bag_dir: Path,
    tmp: Path,
) -> dict:
    ready = nodes.wait_ready(600.0)
    if ready is None:
        raise RuntimeError("the planner node did not serve within 600 s")
    doc: dict[str, Any] = {"startup_to_serving_s": ready}
    rss = {"ready": rss_mb(nodes.planner_pid)}
    # warm-up: the first queries of the pool in turn, then three timed recordings
    from .client import make_request

    with progress_bar(config.warmup + 3, config.progress, "warm-up") as bar:
        overhead = []  # one client, one call at a time: the round trip without queueing
        for i in range(config.warmup):
            start, goal = queries[i % len(queries)]
            t0 = time.monotonic()
            res = nodes.client.call(make_request(start, goal, seed=i), CALL_TIMEOUT)
            if res is not None:
                overhead.append(time.monotonic() - t0 - res.statistics.search_time)
            bar.update(1)
        windows = []
        for i in range(3):
            r = _record(nodes, queries[i % len(queries)], 900 + i, bag_dir, None)
            if i > 0 and r.get("write") is not None:  # the first write of a process is slower
                windows.append(r["write"])
            bar.update(1)
    doc["warmup_overhead_p50"] = percentile(overhead, 50)
    doc["warmup_overhead_max"] = max(overhead, default=None)
    rss["after_warmup"] = rss_mb(nodes.planner_pid)
    samples: list[tuple[float, float]] = []
    stop = threading.Event()

    def sample() -> None:
        t0 = time.monotonic()
        while not stop.wait(1.0):
            v = rss_mb(nodes.planner_pid)
            if v is not None:
                samples.append((round(time.monotonic() - t0, 1), v))

    sampler = threading.Thread(target=sample, daemon=True)
    if config.requests:
        sampler.start()
        t0 = time.monotonic()
        rows = run_soak_phase(config, nodes, ctx, tmp)
        soak_wall = time.monotonic() - t0
        stop.set()
        sampler.join()
        rss["end"] = rss_mb(nodes.planner_pid)
        rss["max"] = max((v for _, v in samples), default=rss["end"])
        rss["growth_after_warmup"] = (
            (rss["end"] - rss["after_warmup"]) if rss["end"] and rss["after_warmup"] else None
        )
        rss["samples"] = samples
        soak = judge_soak(rows, queries, wc, cell, config.progress)
        soak["wall_s"] = soak_wall
        soak["clients"] = config.clients
        doc["soak"] = soak
        doc["rows"] = rows
    doc["rss_mb"] = rss
    if config.kills:
        doc["kills"] = run_kills(config, nodes, queries, bag_dir, windows)
    return doc
