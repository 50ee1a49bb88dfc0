"""What a benchmark run is asked to do (``gmam bench``'s options), checked before any work:
every error a ParameterError naming the flag."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Sequence

from ..cell.model import MAX_JOBS, MAX_TIMEOUT
from ..cell.params import ParameterError, check_seed
from ..trajectory.plan import METHODS

if TYPE_CHECKING:
    from ..cell.model import Cell

DEFAULT_METHODS = ("gmam", "random_mmp")


@dataclass
class BenchConfig:
    params: str
    queries: int = 100
    seed: int = 0
    timeout: float = 60.0
    methods: tuple[str, ...] = DEFAULT_METHODS
    jobs: int | None = None  # None = os.cpu_count()
    out: str = "bench_results"
    via_service: bool = False
    cache_dir: str | None = None  # None = the cell's preprocessing.cache_dir
    progress: bool = True
    argv: Sequence[str] | None = None  # recorded in meta (default sys.argv)
    service_wait: float = 900.0  # s to wait for the service (preprocessing may run first)
    cold: bool = False  # no warm cache: search times include the lazy task-invariant IK
    check: bool = False  # re-check every solved plan with gmam_planner.plan_check (after its timing)
    # rad, its collision-check step; None = the cell's planner.check_resolution
    check_resolution: float | None = None
    # s, every request's planning_time (gmam bench --anytime T); None = the cell's
    # planner.planning_time
    anytime: float | None = None
    # tcp://HOST:PORT of a Dask scheduler whose workers solve the tasks (gmam bench --scheduler)
    scheduler: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def parse_methods(text: str | Iterable[str]) -> tuple[str, ...]:
    items = [m.strip() for m in (text.split(",") if isinstance(text, str) else text)]
    if not items or any(not m for m in items):
        raise ParameterError("--methods", text, f"expected a comma-separated list of {', '.join(METHODS)}")
    for m in items:
        if m not in METHODS:
            raise ParameterError("--methods", text,
                                 f"unknown method '{m}' (methods are {', '.join(METHODS)})")
    if len(set(items)) != len(items):
        raise ParameterError("--methods", text, "a method is listed twice")
    return tuple(items)


def validate(config: BenchConfig) -> Cell:
    """Check the arguments; returns the Cell.  Every error is a ParameterError naming the flag."""
    if not isinstance(config.queries, int) or config.queries < 1:
        raise ParameterError("--queries", config.queries, "must be an integer >= 1")
    try:
        timeout = float(config.timeout)
    except (TypeError, ValueError):
        raise ParameterError("--timeout", config.timeout, "must be a number of seconds") from None
    if not math.isfinite(timeout) or timeout <= 0:
        raise ParameterError("--timeout", config.timeout, "must be a finite number of seconds > 0")
    if timeout > MAX_TIMEOUT:  # the planner refuses it, so every row would fail
        raise ParameterError("--timeout", config.timeout, f"must be <= {MAX_TIMEOUT:g} s, as a request's")
    check_seed("--seed", config.seed)
    if config.anytime is not None:
        try:
            anytime = float(config.anytime)
        except (TypeError, ValueError):
            raise ParameterError("--anytime", config.anytime, "must be a number of seconds") from None
        if not math.isfinite(anytime) or not 0 < anytime <= timeout:
            raise ParameterError("--anytime", config.anytime,
                                 f"must be a number of seconds > 0 and at most --timeout ({timeout:g} s)")
        config.anytime = anytime
    if config.check and config.via_service:
        raise ParameterError("--check", True,
                             "re-checks plans in the bench's worker processes, not with --via-service")
    if config.check_resolution is not None:
        from ..trajectory.check import check_resolution
        config.check_resolution = check_resolution("--check-resolution", config.check_resolution)
    if config.scheduler is not None:
        from ..util.dask_client import check_address
        if config.via_service:
            raise ParameterError("--scheduler", config.scheduler, "the cluster's workers plan, not the ROS "
                                                                  "service: not with --via-service")
        config.scheduler = check_address(config.scheduler)
    config.methods = parse_methods(config.methods)
    if config.jobs is None:
        config.jobs = min(os.cpu_count() or 1, MAX_JOBS)
    if isinstance(config.jobs, bool) or not isinstance(config.jobs, int) or not 1 <= config.jobs <= MAX_JOBS:
        raise ParameterError("--jobs", config.jobs, f"must be an integer in [1, {MAX_JOBS}]")
    out = Path(config.out)
    from ..cell.model import check_planned_k
    from ..cell.parse import load_cell
    from ..util.files import writable_dir
    try:
        cell = load_cell(config.params, require_geometry=True)
    except ParameterError as exc:
        if exc.name == "params":  # the file itself: unreadable, not YAML, no ros__parameters
            raise ParameterError("--params", config.params, exc.reason) from None
        raise
    check_planned_k(cell)  # before the cache directory is made, as every row would fail
    if config.check_resolution is None:
        config.check_resolution = cell.planner.check_resolution
    if not config.via_service and config.scheduler is None:
        # the workers load (or save) the artifacts and the warm cache there (a cluster's, on
        # their own machines)
        from ..preprocessing.pipeline import check_cache_dir
        check_cache_dir("--cache-dir" if config.cache_dir else "preprocessing.cache_dir", cell,
                        config.cache_dir)
    writable_dir("--out", out)  # last, so a bad argument leaves no directory behind
    return cell


__all__ = ["BenchConfig", "DEFAULT_METHODS", "parse_methods", "validate"]
