"""Read a plan bag back: its messages, its request and plan, its custom_data; what a bag
that cannot be read raises.

Every failure to read a bag is a :class:`BagError` whose text starts with the bag's path, so a
command can name the bag; a damaged file's reader errors (rosbags', the deserializers') are
caught as :data:`DAMAGE_ERRORS` and given that form by :func:`damaged`.
"""
from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any, Container, Iterator

import numpy as np

from ..cell.geometry import Pose
from ..cell.params import yaml_problem
from ..trajectory.plan import (
    ModeTransition,
    Plan,
    PlanStatistics,
    Trajectory,
    duration_seconds,
    point_rows,
    statistics_from,
)
from .layout import (
    TOPIC_OBJECT_TRAJECTORY,
    TOPIC_REQUEST,
    TOPIC_STATISTICS,
    TOPIC_TRAJECTORY,
    TOPIC_TRANSITIONS,
    from_run_lengths,
)


class BagError(RuntimeError):
    """A bag that cannot be written (an inconsistent plan) or read (missing, damaged)."""


class CellMismatchError(BagError):
    """The bag was planned in another cell: its joints are not this cell's."""


# What a damaged bag raises inside rosbags and the deserializers (a flipped length field
# overflows, a flipped name fails to decode or to look up), next to the readers' own errors
DAMAGE_ERRORS = (OverflowError, MemoryError, UnicodeDecodeError, KeyError, IndexError, ValueError,
                 struct.error, EOFError, OSError)


def damaged(path: Path, exc: BaseException | str) -> BagError:
    """The error for a bag that cannot be read: which bag, and what the reader met (or why)."""
    why = exc if isinstance(exc, str) else f"{type(exc).__name__}: {yaml_problem(exc)}"
    return BagError(f"{path}: damaged or unreadable bag ({why})")


def _pose_of(msg) -> Pose:
    q = np.array([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
    return Pose.of((msg.position.x, msg.position.y, msg.position.z), q if np.any(q) else (0, 0, 0, 1))


def read_custom_data(path: Path) -> dict[str, str]:
    """The bag's ``custom_data`` from metadata.yaml."""
    from ruamel.yaml import YAML
    meta = YAML(typ="safe").load((Path(path) / "metadata.yaml").read_text())
    return dict(meta.get("rosbag2_bagfile_information", {}).get("custom_data") or {})


def read_messages(path: Path, topics: Container[str] | None = None) -> Iterator[tuple[str, int, str, Any]]:
    """Yield (topic, timestamp ns, msgtype, rosbags message) in time order.

    Messages are read with the definitions the bag itself carries, so a bag recorded before a
    gmam_msgs type gained a field (PlanRequest.start_state, PlanStatistics' found_* fields)
    still reads: the field is then absent from its messages.  Our own definitions are used
    only for a bag without any.  Every checksum the bag carries is verified first
    (:func:`~.integrity.verify_bag`): a damaged bag is a :class:`BagError` before any message.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2.errors import ReaderError

    from gmam_msgs_py.typestore import typestore

    from .integrity import verify_bag
    verify_bag(path)
    try:
        with AnyReader([Path(path)], default_typestore=typestore()) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            for conn, ns, raw in reader.messages(connections=conns):
                yield conn.topic, ns, conn.msgtype, reader.deserialize(raw, conn.msgtype)
    except (AnyReaderError, ReaderError) as exc:  # missing or damaged files: say which bag
        raise damaged(path, exc) from exc
    except DAMAGE_ERRORS as exc:
        raise damaged(path, exc) from exc


def read_plan_bag(path: Path) -> tuple[dict, Plan]:
    """(request dict, :class:`Plan`) from a bag written by :func:`write_plan_bag`.

    The request dict has ``object_start``/``object_goal`` as :class:`Pose` and
    ``goal_tolerance``, ``method``, ``timeout``, ``seed``.
    """
    path = Path(path)
    if not (path / "metadata.yaml").is_file():
        raise BagError(f"{path} is not a complete rosbag2 directory")
    request = statistics = trajectory = object_poses = None
    transitions: list[ModeTransition] = []
    wanted = {TOPIC_REQUEST, TOPIC_STATISTICS, TOPIC_TRAJECTORY, TOPIC_OBJECT_TRAJECTORY, TOPIC_TRANSITIONS}
    for topic, _, _, msg in read_messages(path, wanted):
        if topic == TOPIC_REQUEST:
            request = {"object_start": _pose_of(msg.object_start), "object_goal": _pose_of(msg.object_goal),
                       "goal_tolerance": float(msg.goal_tolerance), "method": msg.method,
                       "timeout": float(msg.timeout), "seed": int(msg.seed),
                       "start_joint_names": [], "start_joint_positions": [],
                       "start_holding": str(getattr(msg, "start_holding", ""))}  # absent before it existed
            state = getattr(msg, "start_state", None)  # absent from bags recorded before it existed
            if state is not None:
                request["start_joint_names"] = list(state.name)
                request["start_joint_positions"] = [float(v) for v in state.position]
        elif topic == TOPIC_STATISTICS:
            statistics = statistics_from(msg)
        elif topic == TOPIC_TRAJECTORY:
            trajectory = msg
        elif topic == TOPIC_OBJECT_TRAJECTORY:
            object_poses = np.array([[p.position.x, p.position.y, p.position.z, p.orientation.x,
                                      p.orientation.y,
                                      p.orientation.z, p.orientation.w] for p in msg.poses], dtype=float)
        elif topic == TOPIC_TRANSITIONS:
            transitions.append(ModeTransition(msg.kind, list(msg.arms), msg.from_state, msg.to_state,
                                              duration_seconds(msg.start_time),
                                              duration_seconds(msg.end_time),
                                              float(msg.cost), msg.comment))
    if request is None or trajectory is None:
        raise BagError(f"{path} has no {TOPIC_REQUEST if request is None else TOPIC_TRAJECTORY}")
    n = len(trajectory.points)
    times = np.array([duration_seconds(p.time_from_start) for p in trajectory.points], dtype=float)
    joints = len(trajectory.joint_names)
    short = [i for i, p in enumerate(trajectory.points) if len(p.positions) != joints]
    if short:
        raise BagError(f"{path}: trajectory point {short[0]} has "
                       f"{len(trajectory.points[short[0]].positions)} "
                       f"positions for {joints} joints")
    positions = np.array([p.positions for p in trajectory.points], dtype=float).reshape(n, joints)
    if object_poses is None or len(object_poses) != n:
        object_poses = np.full((n, 7), np.nan)
    try:
        holding = from_run_lengths(json.loads(read_custom_data(path).get("gmam.holding", "[]")))
    except (ValueError, TypeError) as exc:
        raise BagError(f"{path}: metadata.yaml's custom_data 'gmam.holding' is not the run-length list "
                       f"this bag writer stores ({exc})") from exc
    if holding and len(holding) != n:  # none in a bag from before the labels
        raise BagError(f"{path}: metadata.yaml's custom_data 'gmam.holding' has {len(holding)} entries "
                       f"for {n} trajectory points")
    traj = Trajectory(list(trajectory.joint_names), times, positions, object_poses.reshape(n, 7), holding,
                      point_rows([p.velocities for p in trajectory.points], joints),
                      point_rows([p.accelerations for p in trajectory.points], joints))
    return request, Plan(transitions, traj, statistics or PlanStatistics())


__all__ = ["DAMAGE_ERRORS", "BagError", "CellMismatchError", "damaged", "read_custom_data", "read_messages",
           "read_plan_bag"]
