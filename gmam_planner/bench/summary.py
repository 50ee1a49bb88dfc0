"""The results of a benchmark run: one row per (query, method), and the statistics as the
paper computes them (Fig. 12 caption): means -- and the median search time -- over the queries
solved by *all* methods run; timeout and success rates over all queries."""
from __future__ import annotations

import statistics
from typing import Any, Sequence

from ..status import Status
from ..trajectory.profile import mean_stages

ROW_FIELDS = ("query", "method", "status", "status_code", "message", "success", "timed_out", "search_time",
              "expansions", "path_duration", "transitions", "collision_checks", "wall_time", "plan_seed")
SUMMARY_FIELDS = ("median_search_time", "mean_search_time", "mean_expansions", "mean_path_duration",
                  "mean_transitions", "timeout_rate", "success_rate")
MESSAGE_LIMIT = 500


def _mean(values: list[float]) -> float | None:
    return float(statistics.fmean(values)) if values else None


def _median(values: list[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def summarize(rows: list[dict], methods: Sequence[str] | None = None) -> dict:
    """Per-method statistics, as in Fig. 12.

    Means and the median search time are over the queries solved by every method in
    ``methods`` (default: the methods present in ``rows``); ``timeout_rate`` and
    ``success_rate`` are fractions (0..1) of all queries.  Means over an empty set are None.
    ``mean_service_overhead`` (rows with ``service_time``) is the mean of service_time minus
    search_time over the same commonly solved queries.
    """
    if methods is None:
        methods = list(dict.fromkeys(r["method"] for r in rows))
    by = {(r["query"], r["method"]): r for r in rows}
    queries = sorted({r["query"] for r in rows})
    solved_by_all = [q for q in queries if all(by.get((q, m), {}).get("success") for m in methods)]
    out: dict[str, dict] = {}
    for m in methods:
        mine = [r for r in rows if r["method"] == m]
        common = [by[(q, m)] for q in solved_by_all]
        n = len(mine)
        s = {
            "median_search_time": _median([r["search_time"] for r in common]),
            "mean_search_time": _mean([r["search_time"] for r in common]),
            "mean_expansions": _mean([r["expansions"] for r in common]),
            "mean_path_duration": _mean([r["path_duration"] for r in common]),
            "mean_transitions": _mean([r["transitions"] for r in common]),
            "min_path_duration": min((r["path_duration"] for r in common), default=None),
            "timeout_rate": sum(bool(r["timed_out"]) for r in mine) / n if n else None,
            "success_rate": sum(bool(r["success"]) for r in mine) / n if n else None,
            "queries": n,
            "solved": sum(bool(r["success"]) for r in mine),
            "timeouts": sum(bool(r["timed_out"]) for r in mine),
            "solved_by_all": len(solved_by_all),
        }
        if all(r.get("found_path_duration") is not None for r in common) and common:
            s["mean_found_path_duration"] = _mean([r["found_path_duration"] for r in common])
            s["mean_found_transitions"] = _mean([r["found_transitions"] for r in common])
        if all(r.get("first_plan_time") is not None for r in common) and common:
            s["median_first_plan_time"] = _median([r["first_plan_time"] for r in common])
            s["mean_first_path_duration"] = _mean([r["first_path_duration"] for r in common])
            s["mean_improvements"] = _mean([r["improvements"] for r in common])
        stages = mean_stages(common)
        if stages is not None:
            s["mean_stages"] = stages
        checked = [r for r in mine if r.get("check_problems") is not None]
        if checked:
            s["checked_plans"] = len(checked)
            s["check_failures"] = sum(bool(r["check_problems"]) for r in checked)
        if any("service_time" in r for r in mine):
            s["mean_service_overhead"] = _mean([r["service_time"] - r["search_time"] for r in common])
        out[m] = s
    return out


def plan_seed(seed: int, query: int) -> int:
    """The planner seed of query ``query`` (the same for every method; fits the srv's uint32)."""
    return (int(seed) * 1_000_003 + int(query)) % (2 ** 32)


def result_row(query: int, method: str, seed: int, code: int, message: str, stats: Any, wall: float,
               stages: dict | None = None) -> dict:
    """One results row.  ``stats``: the plan's statistics, or for a failed search what it did
    (expansions, collision checks), or None (nothing searched: bad request, set-up failure);
    ``stages``: the plan's :func:`~gmam_planner.path_profile.stage_profile`."""
    success = code == Status.SUCCESS
    done = stats is not None
    row = {"query": query, "method": method, "status": Status.name_of(code), "status_code": int(code),
           "message": message[:MESSAGE_LIMIT], "success": success, "timed_out": code == Status.TIMEOUT,
           # a solved query reports its search time; otherwise the time the call took
           "search_time": float(stats.search_time) if success else wall,
           "expansions": int(stats.expansions) if done else None,
           "path_duration": float(stats.path_duration) if success else None,
           "transitions": int(stats.transitions) if success else None,
           "collision_checks": int(stats.collision_checks) if done else None,
           "wall_time": wall, "plan_seed": seed}
    # the plan as the search found it, before mode-level shortcutting
    found = success and getattr(stats, "found_transitions", 0) > 0
    row["found_path_duration"] = float(stats.found_path_duration) if found else None
    row["found_transitions"] = int(stats.found_transitions) if found else None
    row["shortcuts"] = int(stats.shortcuts) if found else None
    # the first verified plan and the better ones found after it (planner.planning_time)
    first = found and getattr(stats, "first_plan_time", 0.0) > 0
    row["first_plan_time"] = float(stats.first_plan_time) if first else None
    row["first_path_duration"] = float(stats.first_path_duration) if first else None
    row["improvements"] = int(stats.improvements) if first else None
    # every better plan: [s from the query's start, its path_duration]; the last is the plan's.
    # The fields, not PlanStatistics.anytime: stats may be the service's message.
    pairs = zip(stats.improvement_times, stats.improvement_path_durations) if success else ()
    row["anytime"] = [[float(t), float(d)] for t, d in pairs]
    row["stages"] = stages if success else None
    return row


__all__ = ["MESSAGE_LIMIT", "ROW_FIELDS", "SUMMARY_FIELDS", "plan_seed", "result_row", "summarize"]
