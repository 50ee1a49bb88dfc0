"""gmam replay: republish a recorded solution with its timing, or render it to a GIF/PNG frames."""
from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from ..cell.params import ParameterError
from ..util.files import output_dir, writable_file

MAX_FPS = 50


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="a rosbag2 directory written by the planner")
    p.add_argument("--render", metavar="OUT",
                   help="animate in the simulated cell: OUT.gif, or a folder for PNG frames")
    p.add_argument("--params", metavar="FILE",
                   help="the cell parameters file the bag was planned in (needed for --render)")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    p.add_argument("--fps", type=int, default=10, help="frames per second of the animation")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="republish only these topics")
    p.add_argument("--wait", type=float, default=2.0, metavar="SECONDS",
                   help="wait up to SECONDS for a subscriber on each --wait-for topic, then replay anyway "
                        "(default 2)")
    p.add_argument("--wait-for", nargs="+", metavar="TOPIC",
                   help="the topics --wait waits for (default /joint_states, or every replayed topic "
                        "without it)")
    p.add_argument("--linger", type=float, default=1.0, metavar="SECONDS",
                   help="keep publishing the transient-local robot descriptions SECONDS after the last "
                        "message (default 1)")
    p.add_argument("--no-restamp", action="store_true",
                   help="publish the recorded header stamps, not the replaying clock's")


def bad_bag(bag: Path, exc: Exception) -> ParameterError:
    # the error names the bag; the parameter error shows it already
    return ParameterError("BAG", str(bag), str(exc).removeprefix(f"{bag}: "))


def require_bag(text: str) -> Path:
    bag = Path(text)
    if not (bag / "metadata.yaml").is_file():
        raise ParameterError("BAG", str(bag), "not a rosbag2 directory (no metadata.yaml)")
    return bag


def run(args: argparse.Namespace) -> int:
    bag = require_bag(args.bag)
    if not args.rate > 0:  # NaN too; inf publishes as fast as possible
        raise ParameterError("--rate", args.rate, "must be > 0")
    if not 1 <= args.fps <= MAX_FPS:
        raise ParameterError("--fps", args.fps, f"must be in [1, {MAX_FPS}] (a GIF frame lasts at least "
                                                "2/100 s; each frame takes about 0.5 s to render)")
    for option, seconds in (("--wait", args.wait), ("--linger", args.linger)):
        if not 0 <= seconds < float("inf"):
            raise ParameterError(option, seconds, "must be a finite number of seconds >= 0")
    from ..bags import BagError
    if args.render:
        from ..bags import CellMismatchError, render_bag
        from ..cell.parse import load_cell
        if not args.params:
            raise ParameterError("--params", None, "--render needs the cell file the bag was planned in")
        cell = load_cell(args.params, require_geometry=True)
        # OUT.gif is one file, anything else a folder of frames (as render_bag writes them)
        gif = Path(args.render).suffix.lower() == ".gif"
        if gif:
            writable_file("--render", args.render)
        try:
            with contextlib.nullcontext() if gif else output_dir("--render", args.render):
                render_bag(bag, Path(args.render), cell, fps=args.fps)
        except CellMismatchError as exc:
            raise ParameterError("--params", args.params, f"not the cell of this bag: {exc}") from None
        except BagError as exc:
            raise bad_bag(bag, exc) from None
        print(f"wrote {args.render}")
        return 0
    from ..ros.replay import UnknownTopicError, replay_bag
    try:
        counts = replay_bag(bag, rate=args.rate, restamp=not args.no_restamp, topics=args.topics,
                            wait_for_subscribers=args.wait, wait_topics=args.wait_for, linger=args.linger)
    except BagError as exc:
        raise bad_bag(bag, exc) from None
    except UnknownTopicError as exc:
        option, given = ("--topics", args.topics) if exc.argument == "topics" else ("--wait-for",
                                                                                    args.wait_for)
        raise ParameterError(option, " ".join(given), exc.reason) from None
    print("replayed " + ", ".join(f"{topic}: {n}" for topic, n in sorted(counts.items())))
    return 0
