"""``gmam bench --via-service``: the bench's queries solved through the launched nodes.

:func:`solve_via_service` is a :data:`gmam_planner.bench.runner.Solver`: the CLI hands it to
:func:`~gmam_planner.bench.runner.run_bench`, which itself never imports ROS.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from ..bench.config import BenchConfig
from ..bench.summary import result_row
from ..bench.workers import bench_tasks, in_order, progress_bar
from ..status import Status
from ..trajectory.plan import duration_seconds
from ..trajectory.profile import stage_profile

if TYPE_CHECKING:
    from ..cell.geometry import Pose

LOG_NAME = "nodes.log"  # in the bench's output directory: the nodes' output


def solve_via_service(config: BenchConfig, queries: Sequence[tuple[Pose, Pose]], out: Path) -> list[dict]:
    """Launch the nodes and call /gmam/plan_manipulation for each (query, method), in turn;
    the nodes' output goes to ``out/nodes.log``."""
    from ..cell.geometry import Pose
    from .client import PlanClient, make_request
    from .launcher import Launch
    log_path = Path(out) / LOG_NAME
    tasks = bench_tasks(queries, config.methods, config.timeout, config.seed, config.anytime or 0.0)
    rows: list[dict] = []
    with open(log_path, "w") as log, Launch(config.params, out=log) as launch:
        client = PlanClient()
        try:
            if not client.wait(config.service_wait):
                raise RuntimeError(f"service not available after {config.service_wait:.0f} s (log "
                                   f"{log_path}); "
                                   f"node failures: {launch.failed()}")
            # Wait until the planner has its artifacts: an unknown method is rejected at once when ready.
            probe = make_request(Pose.identity(), Pose.identity(), "__bench_probe__", 1.0, 0)
            res = client.call_ready(probe, config.service_wait)
            if res is None or res.status == Status.NOT_READY:
                raise RuntimeError(f"planner not ready after {config.service_wait:.0f} s (log {log_path})")
            with progress_bar(len(tasks), config.progress, "bench (service)") as bar:
                for query, method, start, goal, timeout, seed, planning_time in tasks:
                    req = make_request(Pose.of(start[:3], start[3:]), Pose.of(goal[:3], goal[3:]), method,
                                       timeout, seed, planning_time=planning_time)
                    t0 = time.monotonic()
                    res = client.call(req, timeout + 120.0)
                    rt = time.monotonic() - t0
                    if res is None:
                        row = result_row(query, method, seed, Status.INTERNAL_ERROR,
                                         "no response from the service",
                                         None, rt)
                    else:
                        stages = stage_profile((t.kind,
                                                duration_seconds(t.end_time) - duration_seconds(t.start_time))
                                               for t in res.transitions)
                        row = result_row(query, method, seed, int(res.status), res.message, res.statistics,
                                         rt,
                                         stages)
                    row["service_time"] = rt
                    rows.append(row)
                    bar.update(1)
                    bar.set_postfix_str(f"q{query} {method}: {row['status']}")
                    failed = launch.failed()
                    if failed:
                        raise RuntimeError(f"node(s) exited during the bench: {failed} (log {log_path})")
        finally:
            client.close()
    return in_order(rows, config.methods)


__all__ = ["LOG_NAME", "solve_via_service"]
