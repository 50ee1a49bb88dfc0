#!/usr/bin/env python3
"""Online search figures per query: search time, expansions, transitions, path duration.

    python benchmarks/search_queries.py --params config/shelves.yaml --methods gmam,random_mmp \
        --n 5 --seed 3 --timeout 60 [--check] [--warm-up] [--jobs 1]

One Planner per method (so each method starts with cold task-invariant caches, see
``Planner.shared``), the same ``random_queries(cell, wc, n, seed)`` queries in order, request
seed ``--request-seed``.  ``--warm-up`` runs ``Planner.warm_up()`` first (all task-invariant
IK and Cartesian lines; its time is printed and not part of any query).  ``--check`` re-checks
each plan with the independent checker of test/planning_fixtures.py (0.01 rad).  Search time is
``PlanStatistics.search_time`` (Algorithm 2 / Random-MMP loop, plan assembly included); wall
is the whole ``Planner.plan`` call (request validation and the reachability IK included).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from gmam_planner import Planner, PlanningRequest
from gmam_planner.automaton import build_automaton
from gmam_planner.bench.queries import random_queries
from gmam_planner.cell.parse import load_cell
from gmam_planner.preprocessing.pipeline import preprocess
from gmam_planner.world.workcell import Workcell

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=str(ROOT / "config" / "shelves.yaml"))
    ap.add_argument("--methods", default="gmam,random_mmp")
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--seed", type=int, default=3, help="random_queries seed")
    ap.add_argument("--request-seed", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--jobs", type=int, default=1, help="preprocessing processes (cache miss only)")
    ap.add_argument("--per-edge", type=int, default=2,
                    help="Planner(per_edge=...): children sampled per edge")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--warm-up", action="store_true")
    args = ap.parse_args(argv)
    cell = load_cell(args.params, require_geometry=True)
    t0 = time.monotonic()
    artifacts, _ = preprocess(cell, progress=False, jobs=args.jobs)
    print(f"{args.params}: preprocessing (cache) {time.monotonic() - t0:.1f} s", flush=True)
    wc = Workcell(cell)
    automaton = build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h)
    queries = random_queries(cell, wc, args.n, args.seed)
    check = None
    if args.check:
        sys.path.insert(0, str(ROOT / "test"))
        from planning_fixtures import check_plan as check
    for method in args.methods.split(","):
        planner = Planner(cell, wc, automaton, artifacts, per_edge=args.per_edge)
        if args.warm_up:
            print(f"{method}: warm-up {planner.warm_up():.1f} s", flush=True)
        times, ok = [], 0
        for i, (start, goal) in enumerate(queries):
            t = time.monotonic()
            r = planner.plan(PlanningRequest(start, goal, 0.0, method, args.timeout, args.request_seed))
            wall = time.monotonic() - t
            if r.plan is None:
                times.append(float("inf"))
                print(f"  {method} q{i}: {r.status.name} wall {wall:.2f} s  {r.message[:100]}", flush=True)
                continue
            ok += 1
            st = r.plan.statistics
            times.append(st.search_time)
            verdict = ""
            if check is not None:
                problems = check(cell, wc, planner.home, r.plan, start, goal, cell.planner.goal_tolerance)
                verdict = "  check: " + ("ok" if not problems else "; ".join(problems))
            print(f"  {method} q{i}: search {st.search_time:.2f} s wall {wall:.2f} s expansions "
                  f"{st.expansions} "
                  f"transitions {st.transitions} duration {st.path_duration:.2f} s{verdict}", flush=True)
        print(f"{method}: solved {ok}/{len(queries)}, median search {statistics.median(times):.2f} s",
              flush=True)
    wc.close()


if __name__ == "__main__":
    main()
