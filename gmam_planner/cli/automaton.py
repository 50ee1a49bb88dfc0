"""gmam automaton: build G_MAM for a cell (or generic n, k) and print, plot or compare it."""
from __future__ import annotations

import argparse
import json
from math import comb

from ..automaton import (
    BUILD_LIMIT,
    Automaton,
    build_automaton,
    build_exhaustive,
    closed_form_counts,
    edge_bound,
    generic_arms,
    mode_count,
)
from ..cell.params import ParameterError
from ..cell.parse import load_cell
from ..util.files import writable_file


def add_arguments(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--params", metavar="FILE", help="cell parameters file (ROS 2 params YAML)")
    src.add_argument("--arms", type=int, metavar="N", help="n generic arms, complete SIGs (use with --k)")
    p.add_argument("--k", type=int, default=None, help="arms needed to transfer the object (with --arms)")
    p.add_argument("--full", action="store_true",
                   help="the exhaustive representation (every arm subset grasps)")
    p.add_argument("--json", action="store_true", help="print the counts as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="draw the automaton")
    p.add_argument("--fig7", metavar="FILE.png", help="reproduce Fig. 7 (reduced vs exhaustive mode counts)")


MAX_ARMS = 64
PLOT_LIMIT = 10_000  # edges: a drawing beyond it is a solid disc (and takes minutes)


def _closed_form(args: argparse.Namespace) -> dict | None:
    """The counts of the complete-SIG graph asked for (``--arms N``, or ``--full``), when it
    is too large to build.  (A cell's own graph is bounded by build_automaton.)"""
    if args.params:
        if not args.full:
            return None
        _no_k_with_params(args)
        arms = load_cell(args.params).arms
    elif args.arms is None:
        return None
    else:
        arms = generic_arms(args.arms)
    if not args.full and (args.k is None or not 1 <= args.k <= len(arms)):
        return None
    h = 2 ** len(arms) - 1 if args.full else comb(len(arms), args.k)
    if edge_bound(h) <= BUILD_LIMIT:
        return None
    return {"arms": list(arms), "k": 0 if args.full else args.k, **closed_form_counts(h)}


def _no_k_with_params(args: argparse.Namespace) -> None:
    if args.k is not None:
        raise ParameterError("--k", args.k, "--k goes with --arms; the cell file sets k")


def _too_many_to_draw(plot: str, summary: dict) -> None:
    if summary["total_edges"] > PLOT_LIMIT:
        raise ParameterError("--plot", plot, f"this G_MAM has {summary['total_edges']:,} edges, too many to "
                                             f"draw legibly (at most {PLOT_LIMIT:,})")


def _automaton(args: argparse.Namespace) -> Automaton:
    if args.params:
        _no_k_with_params(args)
        cell = load_cell(args.params)
        return build_exhaustive(cell.arms) if args.full else build_automaton(cell.arms, cell.k, cell.sig_s,
                                                                             cell.sig_h)
    if args.arms is None:
        raise ParameterError("--params", None, "give a cell file (--params FILE) or --arms N --k K")
    if args.full:
        return build_exhaustive(generic_arms(args.arms))
    if args.k is None or not 1 <= args.k <= args.arms:
        raise ParameterError("--k", args.k, f"must be in [1, {args.arms}]")
    return build_automaton(generic_arms(args.arms), args.k)


def _text(s: dict, exhaustive: bool, closed_form: bool) -> str:
    states, modes = mode_count(s)
    kind = "exhaustive" if exhaustive else f"k={s['k']}"
    arms = s["arms"] if len(s["arms"]) <= 12 else [*s["arms"][:3], "...", s["arms"][-1]]
    lines = [
        f"G_MAM over {len(s['arms'])} arms ({', '.join(arms)}), {kind}"
        + (f" (closed-form counts: more than {BUILD_LIMIT:,} edges, not built)" if closed_form else ""),
        f"  states: {s['stable_states']} stable + {s['handoff_states']} handoff = {states}",
        f"  edges:  {s['total_edges']} in all; {modes} as the paper counts (without handoff_regrasp)",
    ]
    lines += [f"    {t:<17} {n}" for t, n in s["edges"].items()]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    for name, path in (("--plot", args.plot), ("--fig7", args.fig7)):
        if path:
            writable_file(name, path, suffixes=(".png",))
    if args.fig7:
        from ..bench.plots import plot_fig7
        plot_fig7(args.fig7)
        print(f"wrote {args.fig7}")
        if args.params is None and args.arms is None:
            return 0
    if args.arms is not None and not 1 <= args.arms <= MAX_ARMS:
        raise ParameterError("--arms", args.arms, f"must be in [1, {MAX_ARMS}]")
    closed = _closed_form(args)
    automaton = None if closed else _automaton(args)  # (a closed-form graph is not built)
    summary = closed or automaton.summary()
    if args.plot:
        _too_many_to_draw(args.plot, summary)
    exhaustive = bool(args.full) if closed else automaton.exhaustive
    if args.json:
        summary["paper_edges"] = mode_count(summary)[1]  # every type but handoff_regrasp
        if exhaustive:
            # k does not restrict the exhaustive graph; report the cell's (or --k) for reference.
            summary["k"] = load_cell(args.params).k if args.params else args.k
            summary["exhaustive"] = True
        if closed:
            summary["closed_form"] = True
        print(json.dumps(summary))
    else:
        print(_text(summary, exhaustive, closed is not None))
    if args.plot:
        from ..bench.plots import plot_automaton
        plot_automaton(automaton, args.plot)
        print(f"wrote {args.plot}")
    return 0
