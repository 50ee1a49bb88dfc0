"""`gmam`: the command-line front end.  Each subcommand is a module of gmam_planner/cli/."""
from __future__ import annotations

import argparse
import importlib
import signal
import sys

from ..cell.params import ParameterError

# subcommand -> (module, one-line help); modules are imported only when used (rclpy is heavy).
COMMANDS = {
    "automaton": ("automaton", "build G_MAM for a cell (or n, k) and print/plot it"),
    "preprocess": ("preprocess", "run (or load from cache) the preprocessing of a cell"),
    "render": ("render", "render a cell to a PNG image"),
    "queries": ("queries", "print random valid queries for a cell"),
    "plan": ("plan", "call the planning service and print the plan"),
    "launch": ("launch", "start the three nodes for a cell"),
    "replay": ("replay", "republish or render a recorded solution bag"),
    "check": ("check", "re-check a recorded plan in its cell (limits, collisions) before executing it"),
    "bench": ("bench", "reproduce the paper's evaluation (Fig. 12)"),
    "soak": ("soak", "reliability figures: a soak of the nodes, SIGKILLs while recording, cache corruption"),
    "demo": ("demo", "launch the nodes, plan a query through the service, record and render it"),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="gmam",
                                     description="Prehensile multi-arm manipulation planning (G_MAM).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    modules, parsers = {}, {}
    for name, (module, help_text) in COMMANDS.items():
        try:
            mod = importlib.import_module(f".{module}", __package__)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.endswith(module):
                continue  # subcommand not shipped in this build
            raise
        parsers[name] = sub.add_parser(name, help=help_text, description=help_text)
        mod.add_arguments(parsers[name])
        modules[name] = mod
    args, extra = parser.parse_known_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    if extra:  # said by the subcommand, with its usage (argparse's top level shows only gmam's)
        parsers[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    # SIGTERM (a process manager, `timeout`) stops a command the way Ctrl-C does: installed
    # before rclpy's own handler, which chains to it, so nodes are cleaned up and no traceback
    # of the shut-down context is printed
    signal.signal(signal.SIGTERM, _terminate)
    try:
        return int(modules[args.command].run(args) or 0)
    except ParameterError as exc:
        if exc.name == "params":  # the file itself: unreadable, not YAML, no ros__parameters
            exc = ParameterError("--params", exc.value, exc.reason)
        print(f"gmam {args.command}: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print(f"gmam {args.command}: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        return 130


class Terminated(KeyboardInterrupt):
    """SIGTERM: a KeyboardInterrupt, so whatever cleans up after Ctrl-C cleans up after it too."""


def _terminate(signum, frame) -> None:
    # once: `timeout` signals the command and then its process group, and a second
    # Terminated raised inside the clean-up of the first would end it with a traceback
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated()


if __name__ == "__main__":
    sys.exit(main())
