"""Cold and warm preprocessing times of a cell, roadmap sizes, peak memory, and when each arm's
roadmap was built.

    python benchmarks/preprocess_times.py [config/table.yaml] [--jobs N] [--set name=value ...]

Cold = empty cache directory (a fresh temp dir); warm = the same call again (cache hit).
Peak memory: the largest sum of the resident set sizes of this process and every process under
it (the roadmap workers), sampled every 0.2 s during the cold run; pages the processes share
count once per process, so it is an upper bound.  Timeline: each arm's roadmap from its first
progress report to its last, as its worker sends them; "concurrency" is the sum of the arms'
build times over the roadmap phase's wall time (about ``jobs`` when the pool runs them in
parallel, 1 when one at a time); the phase's wall time includes the workers' start-up (spawn,
imports, each worker's own Workcell) before the first build.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from gmam_planner.cell.params import load_params_file
from gmam_planner.cell.parse import cell_from_params
from gmam_planner.preprocessing import pipeline
from gmam_planner.preprocessing.pipeline import preprocess

SAMPLE_S = 0.2


def _tree_rss_bytes(root: int) -> int:
    """Sum of VmRSS over ``root`` and its descendants (Linux /proc)."""
    parent: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    # the command name (field 2) may hold spaces; ppid follows its ')'
                    parent[int(entry)] = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    tree, frontier = {root}, [root]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parent.items() if pp == p and c not in tree]
        tree.update(kids)
        frontier += kids
    total = 0
    for pid in tree:
        try:
            with open(f"/proc/{pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) * 1024
        except OSError:
            continue
    return total


class PeakRss:
    """Samples :func:`_tree_rss_bytes` of this process in a thread while in the ``with``."""

    def __init__(self) -> None:
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak = max(self.peak, _tree_rss_bytes(os.getpid()))
            self._stop.wait(SAMPLE_S)

    def __enter__(self) -> "PeakRss":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


class TimedBars(pipeline.ProgressBars):
    """The pipeline's progress bars (drawn only with --progress), recording when each bar
    first and last moved; the roadmap workers report through them."""

    spans: dict[str, list[float]] = {}
    finished: set[str] = set()

    def update(self, name: str, done: int, total: int, position: int = 0) -> None:
        # a bar's first report of done == total is its worker's last; the pool reports every
        # bar complete once more when the whole phase is over
        if name not in self.finished:
            now = time.monotonic()
            self.spans.setdefault(name, [now, now])[1] = now
            if done >= total:
                self.finished.add(name)
        super().update(name, done, total, position)


def timeline(spans: dict[str, list[float]], phase_s: float) -> dict:
    """Each arm's build [from, to] in s from the roadmap phase's start (the handoffs' last
    report), the workers' start-up before the first build, and the concurrency."""
    arms = {name.removeprefix("roadmap "): s for name, s in spans.items() if name.startswith("roadmap ")}
    if not arms:
        return {}
    first = min(s[0] for s in arms.values())
    t0 = spans.get("handoff edges", [first, first])[1]
    busy = sum(s[1] - s[0] for s in arms.values())
    return {"arms": {a: [round(s[0] - t0, 2), round(s[1] - t0, 2)] for a, s in arms.items()},
            "start_up_s": round(first - t0, 2), "busy_s": round(busy, 2), "phase_s": round(phase_s, 2),
            "concurrency": round(busy / phase_s, 2) if phase_s > 0 else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cell", nargs="?",
                    default=str(Path(__file__).resolve().parent.parent / "config" / "table.yaml"))
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="override a parameter, e.g. preprocessing.roadmap_milestones=300")
    ap.add_argument("--progress", action="store_true")
    args = ap.parse_args(argv)
    params = load_params_file(args.cell)
    for item in args.set:
        name, _, value = item.partition("=")
        params[name] = yaml.safe_load(value)
    cell = cell_from_params(params, require_geometry=True)
    pipeline.ProgressBars = TimedBars  # what preprocess() reports progress through
    with tempfile.TemporaryDirectory(prefix="gmam_bench_") as cache:
        with PeakRss() as rss:
            t = time.monotonic()
            _, cold = preprocess(cell, cache_dir=cache, progress=args.progress, jobs=args.jobs)
            cold_s = time.monotonic() - t
        t = time.monotonic()
        _, warm = preprocess(cell, cache_dir=cache, progress=False, jobs=args.jobs)
        warm_s = time.monotonic() - t
    spans = timeline(TimedBars.spans, cold.times.get("roadmaps", 0.0))
    print("\n".join(cold.lines()))
    for arm, (a, b) in spans.get("arms", {}).items():
        print(f"roadmap {arm}: built from {a:.1f} s to {b:.1f} s")
    if spans:
        print(f"roadmaps: {spans['busy_s']:.1f} s of builds in a {spans['phase_s']:.1f} s phase "
              f"({cold.jobs} jobs, the first after {spans['start_up_s']:.1f} s of start-up): "
              f"concurrency {spans['concurrency']}")
    print(f"cold {cold_s:.2f} s (computed: {not cold.loaded_from_cache}), peak memory "
          f"{rss.peak / 2**30:.2f} GiB, warm {warm_s:.2f} s (from cache: {warm.loaded_from_cache})")
    print(json.dumps({"cell": cell.name, "cold_s": round(cold_s, 2), "warm_s": round(warm_s, 2),
                      "peak_rss_gib": round(rss.peak / 2**30, 3), "jobs": cold.jobs,
                      "phases": {k: round(v, 2) for k, v in cold.times.items()},
                      "roadmaps": cold.roadmaps, "roadmap_timeline": spans, "counts": cold.counts}))
    return 0 if warm.loaded_from_cache else 1


if __name__ == "__main__":
    sys.exit(main())
