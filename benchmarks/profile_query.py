#!/usr/bin/env python3
"""Where one query's search time goes: G_MAM eager (Alg. 2 as published), G_MAM lazy (the
default) and Random-MMP on the same query, each under cProfile, in one process.

    python benchmarks/profile_query.py --params config/table.yaml --seed 9101 --query 0
    python benchmarks/profile_query.py --params config/shelves.yaml --seed 777 --query 0 --count 12

For each method: the status, the search's wall time under the profiler, the collision checks
and expansions it reports, and the calls and cumulative seconds of the functions the time goes
to (motion queries, roadmap edge checks, collision checks, setting the arms, grasp IK at the
query's poses, child generation).  Times under cProfile are about 1.5-2x the unprofiled ones;
compare the methods with each other, not with bench figures.
"""
from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import time

from gmam_planner import Planner, PlanningRequest, Workcell, build_automaton, load_cell, preprocess
from gmam_planner.bench.queries import random_queries

# (what it is, function name): the places the search time goes to
WATCH = (
    ("motion queries (FindPath.find_path)", "find_path"),
    ("arm motions (roadmap or RRT query)", "arm_motion"),
    ("roadmap edge checks", "edge_valid"),
    ("arm configurations set in Bullet", "set_config"),
    ("collision checks (contacts)", "_contacts"),
    ("grasp IK at the query's poses (reachable_sets)", "reachable_sets"),
    ("  of it, again with 4x the restarts where none", "_retry_unreached"),
    ("child generation (Expander.children)", "children"),
    ("plan verification at the check resolution", "verify"),
)
METHODS = (("G_MAM eager (Alg. 2)", "gmam", False), ("G_MAM lazy (default)", "gmam", True),
           ("Random-MMP", "random_mmp", True))


def profile_methods(params: str, seed: int, query: int, timeout: float, count: int = 1) -> None:
    cell = load_cell(params, require_geometry=True)
    artifacts, _ = preprocess(cell, progress=False)
    wc = Workcell(cell)
    try:
        automaton = build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h)
        queries = random_queries(cell, wc, query + count, seed)[query:]
        for label, method, lazy in METHODS:
            # a fresh planner for each method: what one method's search left in the planner's
            # caches (IK, Cartesian lines) would otherwise speed up the next
            settings = dataclasses.replace(cell.planner, lazy_search=lazy)
            planner = Planner(dataclasses.replace(cell, planner=settings), wc, automaton, artifacts)
            planner.warm_up()
            prof = cProfile.Profile()
            wall, results = 0.0, []
            for start, goal in queries:
                request = PlanningRequest(object_start=start, object_goal=goal, method=method,
                                          timeout=timeout, seed=0)
                t0 = time.perf_counter()
                prof.enable()
                results.append(planner.plan(request))
                prof.disable()
                wall += time.perf_counter() - t0
            stats_of = [r.statistics for r in results if r.statistics]
            checks = sum(s.collision_checks for s in stats_of)
            expansions = sum(s.expansions for s in stats_of)
            statuses = ", ".join(sorted({r.status.name for r in results}))
            print(f"\n{label}: {statuses}, {wall:.2f} s under cProfile, "
                  f"{checks} collision checks, {expansions} expansions ({len(queries)} queries)")
            if len(results) == 1:
                print(f"  {results[0].message}")
            stats = pstats.Stats(prof).stats
            for what, name in WATCH:
                calls = [(nc, ct) for (_, _, fn), (_, nc, _, ct, _) in stats.items() if fn == name]
                if calls:
                    nc, ct = max(calls, key=lambda c: c[1])
                    print(f"  {what:48s} {nc:9d} calls {ct:8.2f} s")
    finally:
        wc.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="config/table.yaml")
    ap.add_argument("--seed", type=int, default=9101, help="query seed (default 9101)")
    ap.add_argument("--query", type=int, default=0, help="which query of the seed (default 0)")
    ap.add_argument("--count", type=int, default=1, help="profile this many queries from --query on")
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args()
    profile_methods(args.params, args.seed, args.query, args.timeout, args.count)


if __name__ == "__main__":
    main()
