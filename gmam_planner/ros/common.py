"""What every gmam node shares: QoS for latched artifacts, start-up error handling."""
from __future__ import annotations

import os
import re
import sys
import tempfile
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..cell.params import ParameterError, load_params_file

PLAN_SERVICE = "/gmam/plan_manipulation"
PLAN_ACTION = "/gmam/plan_manipulation"  # the action beside the service, of the same name

# Published once, kept for late subscribers (like ROS 1 latched topics).
LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


# The planning and automaton services and their clients: every request is kept until it is
# served. rclpy's default keeps the last 10, so with the planner busy on one query an 11th
# call from other clients was dropped unanswered (the node plans one query at a time).
SERVICE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_ALL,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def run_node(factory: Callable[[], Node], name: str, args: list[str] | None = None, threads: int = 1) -> int:
    """Init rclpy, build the node, spin until shutdown; configuration errors exit with 2, said
    in one line (a parameters file rcl cannot read among them: :func:`init_rclpy`).  ``threads``
    > 1 spins a multi-threaded executor (a node whose callbacks must run while one works)."""
    problem = init_rclpy(list(args if args is not None else sys.argv))
    if problem:
        print(f"[{name}] {problem}", file=sys.stderr)
        return 2
    node = None
    try:
        node = factory()
        rclpy.spin(node, executor=MultiThreadedExecutor(threads) if threads > 1 else None)
    except ParameterError as exc:
        print(f"[{name}] invalid cell parameters: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGTERM while the node is being built: rclpy's handler shuts the context down and the
        # next create_subscription fails on it ("context is invalid"); that is a shutdown too
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


# rcl's message for a params file it cannot parse names the file this way
_RCL_PARAMS_FILE = re.compile(r"Couldn't parse params file: '--params-file (.*?)'")
# ", at /project/src/parse.c:782": where in rcl's C sources the error was raised
_RCL_SOURCE = re.compile(r",? at \S+\.c:\d+")


def params_files(args: list[str]) -> list[str]:
    """The files of ``--params-file FILE`` in the ``--ros-args`` sections of ``args``."""
    files, ros, i = [], False, 0
    while i < len(args):
        if args[i] == "--ros-args":
            ros = True
        elif args[i] == "--":
            ros = False
        elif ros and args[i] == "--params-file" and i + 1 < len(args):
            files.append(args[i + 1])
            i += 1
        i += 1
    return files


def unreadable_params_file(path: str) -> str | None:
    """Why ``path`` cannot be read as a parameters file (missing, not UTF-8, not YAML), in one
    line; None when it reads.  What the file then holds is the node's to judge, with the
    parameter named."""
    try:
        load_params_file(path)
    except ParameterError as exc:
        if exc.__cause__ is None:  # it reads; its content is refused later, naming the parameter
            return None
        return f"cannot read the parameters file '{path}': {exc.reason}"
    return None


def init_rclpy(args: list[str]) -> str | None:
    """``rclpy.init(args)``; when rcl refuses the arguments, why, in one line (else None).

    The parameters files are read first as the CLI reads them, so a file that cannot be read is
    named with the reason (the line and column of a YAML error); rcl's own error (its log line
    and a traceback) is then never printed.  Anything else rcl refuses is said with rcl's
    message, its log line on stderr kept out of the way."""
    for path in params_files(args):
        problem = unreadable_params_file(path)
        if problem:
            return problem
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)  # rcl logs its refusal on fd 2 as well as raising it
        try:
            rclpy.init(args=args)
            failure = None
        except rclpy_implementation.RCLError as exc:
            failure = str(exc)
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        logged = captured.read().decode(errors="replace")
    if failure is None:
        sys.stderr.write(logged)  # rcl's warnings of arguments it accepted
        return None
    return rcl_failure(failure)


def rcl_failure(text: str) -> str:
    """rcl's refusal of the arguments in one line, naming the parameters file it names."""
    reason = " ".join(_RCL_SOURCE.sub("", text).split())
    found = _RCL_PARAMS_FILE.search(text)
    if found:
        detail = reason.split(". Error: ", 1)[-1] if ". Error: " in reason else reason
        return f"cannot read the parameters file '{found.group(1)}': {detail}"
    return f"rcl refused the arguments: {reason.removeprefix('failed to initialize rcl: ')}"
