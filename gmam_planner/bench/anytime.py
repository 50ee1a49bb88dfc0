"""Anytime curves of a benchmark run (``gmam bench --anytime T``): for each method, the
fraction of queries solved and the mean best path against time, from every row's ``anytime``
list of ``[seconds, path_duration]`` pairs (one per better plan found)."""
from __future__ import annotations

import bisect
import statistics
from dataclasses import dataclass
from typing import Sequence


def improvements(row: dict) -> list[tuple[float, float]]:
    """A row's better plans in time order; a solved row of a run before anytime lists: its plan."""
    steps = [(float(t), float(d)) for t, d in row.get("anytime") or []]
    if not steps and row.get("success"):
        steps = [(float(row["search_time"]), float(row["path_duration"]))]
    return steps


def best_at(steps: list[tuple[float, float]], t: float) -> float | None:
    """The best path found by time ``t`` (None: no plan yet)."""
    i = bisect.bisect_right([s for s, _ in steps], t)
    return steps[i - 1][1] if i else None


@dataclass
class Curves:
    times: list[float]
    solved: dict[str, list[float]]  # method -> fraction of its queries with a plan by t
    # method -> mean best path by t over the queries every method has solved by t (None: none)
    mean_best: dict[str, list[float | None]]


def _by_method(rows: list[dict], methods: Sequence[str]) -> dict[str, dict[int, list]]:
    return {m: {r["query"]: improvements(r) for r in rows if r["method"] == m} for m in methods}


def curves(rows: list[dict], methods: Sequence[str], horizon: float, points: int = 300) -> Curves:
    steps = _by_method(rows, methods)
    queries = sorted({r["query"] for r in rows})
    times = [horizon * i / (points - 1) for i in range(points)]
    solved: dict[str, list[float]] = {m: [] for m in methods}
    mean_best: dict[str, list[float | None]] = {m: [] for m in methods}
    for t in times:
        best = {m: {q: best_at(steps[m].get(q, []), t) for q in queries} for m in methods}
        common = [q for q in queries if all(best[m][q] is not None for m in methods)]
        for m in methods:
            solved[m].append(sum(v is not None for v in best[m].values()) / max(1, len(steps[m])))
            mean_best[m].append(statistics.fmean(best[m][q] for q in common) if common else None)
    return Curves(times, solved, mean_best)


def dominance(rows: list[dict], a: str, b: str, start: float, horizon: float) -> dict:
    """Whether method ``a``'s curve dominates ``b``'s at every time in [start, horizon]: at
    least as many queries solved, and a mean best path no longer over the queries both have
    solved.  Checked at ``start`` and at every time either curve steps (they are constant in
    between).  Returns ``{"holds", "first_violation" (s or None), "reason"}``."""
    steps = _by_method(rows, (a, b))
    queries = sorted(set(steps[a]) & set(steps[b]))
    events = sorted({start, horizon} | {t for m in (a, b) for q in queries for t, _ in steps[m][q]
                                        if start <= t <= horizon})
    for t in events:
        best = {m: {q: best_at(steps[m][q], t) for q in queries} for m in (a, b)}
        n = {m: sum(v is not None for v in best[m].values()) for m in (a, b)}
        if n[a] < n[b]:
            return {"holds": False, "first_violation": t, "reason": f"{n[a]} solved by {a}, {n[b]} by {b}"}
        both = [q for q in queries if best[a][q] is not None and best[b][q] is not None]
        if both:
            ma, mb = (statistics.fmean(best[m][q] for q in both) for m in (a, b))
            if ma > mb + 1e-9:
                return {"holds": False, "first_violation": t,
                        "reason": f"mean best path {ma:.2f} s ({a}) > {mb:.2f} s ({b}) over {len(both)} "
                                  f"queries"}
    return {"holds": True, "first_violation": None, "reason": ""}


__all__ = ["Curves", "best_at", "curves", "dominance", "improvements"]
