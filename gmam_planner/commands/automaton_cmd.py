"""gmam automaton: build G_MAM for a cell (or generic n, k) and print, plot or compare it."""
from __future__ import annotations

import argparse
import json

from ..automaton import Automaton, build_automaton, build_exhaustive, generic_arms, mode_count
from ..cell import load_cell
from ..params import ParameterError


def add_arguments(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--params", metavar="FILE", help="cell parameters file (ROS 2 params YAML)")
    src.add_argument("--arms", type=int, metavar="N", help="n generic arms, complete SIGs (use with --k)")
    p.add_argument("--k", type=int, default=None, help="arms needed to transfer the object (with --arms)")
    p.add_argument("--full", action="store_true", help="the exhaustive representation (every arm subset grasps)")
    p.add_argument("--json", action="store_true", help="print the counts as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="draw the automaton")
    p.add_argument("--fig7", metavar="FILE.png", help="reproduce Fig. 7 (reduced vs exhaustive mode counts)")


def _automaton(args: argparse.Namespace) -> Automaton:
    if args.params:
        if args.k is not None:
            raise ParameterError("--k", args.k, "--k goes with --arms; the cell file sets k")
        cell = load_cell(args.params)
        return build_exhaustive(cell.arms) if args.full else build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h)
    if args.arms is None:
        raise ParameterError("--params", None, "give a cell file (--params FILE) or --arms N --k K")
    if args.arms < 1:
        raise ParameterError("--arms", args.arms, "must be >= 1")
    if args.full:
        return build_exhaustive(generic_arms(args.arms))
    if args.k is None or not 1 <= args.k <= args.arms:
        raise ParameterError("--k", args.k, f"must be in [1, {args.arms}]")
    return build_automaton(generic_arms(args.arms), args.k)


def _text(automaton: Automaton) -> str:
    s = automaton.summary()
    states, modes = mode_count(s)
    kind = "exhaustive" if automaton.exhaustive else f"k={automaton.k}"
    lines = [
        f"G_MAM over {len(automaton.arms)} arms ({', '.join(automaton.arms)}), {kind}",
        f"  states: {s['stable_states']} stable + {s['handoff_states']} handoff = {states}",
        f"  edges:  {s['total_edges']} in all; {modes} as the paper counts (without handoff_regrasp)",
    ]
    lines += [f"    {t:<17} {n}" for t, n in s["edges"].items()]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if args.fig7:
        from ..plots import plot_fig7
        plot_fig7(args.fig7)
        print(f"wrote {args.fig7}")
        if args.params is None and args.arms is None:
            return 0
    automaton = _automaton(args)
    if args.json:
        summary = automaton.summary()
        if automaton.exhaustive:
            # k does not restrict the exhaustive graph; report the cell's (or --k) for reference.
            summary["k"] = load_cell(args.params).k if args.params else args.k
            summary["exhaustive"] = True
        print(json.dumps(summary))
    else:
        print(_text(automaton))
    if args.plot:
        from ..plots import plot_automaton
        plot_automaton(automaton, args.plot)
        print(f"wrote {args.plot}")
    return 0
