"""Converters between the ROS-free plan types and the live rclpy messages.

* :class:`gmam_planner.geometry.Pose` <-> ``geometry_msgs/Pose``
* :class:`gmam_planner.plan.Plan` <-> (``gmam_msgs/ModeTransition[]``,
  ``trajectory_msgs/JointTrajectory``, ``gmam_msgs/PlanStatistics``), the plan part of a
  ``PlanManipulation`` response.

The ``JointTrajectory`` carries the joints only: the object's poses and ``holding`` of a
:class:`~gmam_planner.plan.Trajectory` have no field in the response.  ``plan_from_msgs`` takes
them as optional arguments; without them ``object_poses`` is all NaN (T, 7) and ``holding``
empty.  Bags keep them (see :mod:`gmam_planner.bags`).

Numeric arrays go through ``array.array`` built from the numpy buffer (the generated setters
accept an ``array.array`` of the right type code without per-element checks), and come back with
``numpy.frombuffer``; every array returned is a copy that does not alias the message.
"""
from __future__ import annotations

import array
from typing import TYPE_CHECKING, Any, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from gmam_planner.cell.geometry import Pose
from gmam_planner.status import Status
from gmam_planner.trajectory.plan import (
    ModeTransition,
    Plan,
    PlanStatistics,
    Trajectory,
    point_rows,
    statistics_fields,
    statistics_from,
)

if TYPE_CHECKING:
    from gmam_planner.planner import PlanningRequest, PlanResult

NS = 1_000_000_000


# ---- arrays --------------------------------------------------------------------------------

def float64_array(values: ArrayLike) -> array.array:
    """``array.array('d')`` from anything numpy turns into a float64 array (flattened)."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def uint32_array(values: ArrayLike) -> array.array:
    """``array.array('I')`` (uint32) from an integer array (flattened); checks the range."""
    a = np.asarray(values)
    if a.size and (a.min() < 0 or a.max() > 0xFFFFFFFF):
        raise ValueError("value out of uint32 range")
    out = array.array("I")
    if out.itemsize != 4:  # pragma: no cover - every Linux/x86_64 and arm64 platform has 4
        return array.array("I", (int(v) for v in a.ravel()))
    out.frombytes(np.ascontiguousarray(a, dtype=np.uint32).tobytes())
    return out


def to_numpy(values: array.array | ArrayLike, dtype: DTypeLike = np.float64) -> np.ndarray:
    """A numpy copy of an ``array.array``/sequence message field."""
    if isinstance(values, array.array):
        return np.frombuffer(values, dtype=dtype).copy() if len(values) else np.zeros(0, dtype)
    return np.asarray(values, dtype=dtype).copy()


# ---- time and poses ------------------------------------------------------------------------

def seconds_to_sec_nsec(t: float) -> tuple[int, int]:
    """(sec, nanosec) with 0 <= nanosec < 1e9, rounded to the nearest nanosecond."""
    sec, nsec = divmod(int(round(float(t) * NS)), NS)
    return int(sec), int(nsec)


def duration_to_msg(t: float) -> Any:
    from builtin_interfaces.msg import Duration
    sec, nsec = seconds_to_sec_nsec(t)
    return Duration(sec=sec, nanosec=nsec)


def duration_from_msg(msg: Any) -> float:
    return msg.sec + msg.nanosec * 1e-9


def pose_to_msg(pose: Pose) -> Any:
    from geometry_msgs.msg import Point, Quaternion
    from geometry_msgs.msg import Pose as PoseMsg
    p, q = pose.position, pose.orientation
    return PoseMsg(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                   orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def raw_pose_from_msg(msg: Any) -> Pose:
    """Core Pose from a ``geometry_msgs/Pose`` exactly as sent, not normalised: a request's
    pose, so the planner can reject a bad quaternion, and the artifacts' poses, whose unit
    quaternions a second normalisation could move by a last bit (and with it a plan)."""
    p, o = msg.position, msg.orientation
    return Pose(np.array([p.x, p.y, p.z], dtype=float), np.array([o.x, o.y, o.z, o.w], dtype=float))


def pose_from_msg(msg: Any) -> Pose:
    """Core Pose from a ``geometry_msgs/Pose`` (the quaternion is normalised; a zero quaternion,
    the ROS default, becomes the identity rotation)."""
    p, o = msg.position, msg.orientation
    q = np.array([o.x, o.y, o.z, o.w], dtype=float)
    if not np.any(q):
        q = np.array([0.0, 0.0, 0.0, 1.0])
    return Pose.of((p.x, p.y, p.z), q)


# ---- plan ----------------------------------------------------------------------------------

def transition_to_msg(t: ModeTransition) -> Any:
    from gmam_msgs.msg import ModeTransition as Msg
    return Msg(kind=t.kind, arms=list(t.arms), from_state=t.from_state, to_state=t.to_state,
               start_time=duration_to_msg(t.start_time), end_time=duration_to_msg(t.end_time),
               cost=float(t.cost), comment=t.comment)


def transition_from_msg(msg: Any) -> ModeTransition:
    return ModeTransition(msg.kind, list(msg.arms), msg.from_state, msg.to_state,
                          duration_from_msg(msg.start_time), duration_from_msg(msg.end_time),
                          float(msg.cost), msg.comment)


def trajectory_to_msg(traj: Trajectory, frame_id: str = "world", stamp: Any | None = None) -> Any:
    """``trajectory_msgs/JointTrajectory``; ``stamp`` an optional ``builtin_interfaces/Time``
    (zero = start now, the ROS convention)."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    msg = JointTrajectory()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.joint_names = list(traj.joint_names)
    positions = np.asarray(traj.positions, dtype=np.float64)
    times = np.asarray(traj.times, dtype=np.float64)
    if positions.ndim != 2 or positions.shape != (len(times), len(traj.joint_names)):
        raise ValueError(f"positions {positions.shape} do not match {len(times)} times x "
                         f"{len(traj.joint_names)} joints")
    ns = np.rint(times * NS).astype(np.int64)
    secs, nsecs = np.divmod(ns, NS)
    points = []
    for i, (row, s, n) in enumerate(zip(positions, secs.tolist(), nsecs.tolist())):
        pt = JointTrajectoryPoint()
        pt.positions = float64_array(row)
        if traj.velocities is not None:
            pt.velocities = float64_array(traj.velocities[i])
        if traj.accelerations is not None:
            pt.accelerations = float64_array(traj.accelerations[i])
        pt.time_from_start = Duration(sec=s, nanosec=n)
        points.append(pt)
    msg.points = points
    return msg


def trajectory_from_msg(msg: Any, object_poses: ArrayLike | None = None,
                        holding: Sequence[str] | None = None) -> Trajectory:
    names = list(msg.joint_names)
    n = len(msg.points)
    positions = np.empty((n, len(names)))
    times = np.empty(n)
    for i, pt in enumerate(msg.points):
        if len(pt.positions) != len(names):
            raise ValueError(f"trajectory point {i} has {len(pt.positions)} positions for "
                             f"{len(names)} joints")
        positions[i] = np.frombuffer(pt.positions, dtype=np.float64) if isinstance(pt.positions,
                                                                                   array.array) \
            else pt.positions
        times[i] = pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9
    if object_poses is None:
        object_poses = np.full((n, 7), np.nan)
    object_poses = np.asarray(object_poses, dtype=float).reshape(-1, 7)
    if len(object_poses) != n:
        raise ValueError(f"{len(object_poses)} object poses for {n} trajectory points")
    return Trajectory(names, times, positions, object_poses, list(holding or []),
                      point_rows([to_numpy(r) for r in (pt.velocities for pt in msg.points)], len(names)),
                      point_rows([to_numpy(r) for r in (pt.accelerations for pt in msg.points)], len(names)))


def statistics_to_msg(s: PlanStatistics) -> Any:
    from gmam_msgs.msg import PlanStatistics as Msg
    return Msg(**statistics_fields(s))


def statistics_from_msg(msg: Any) -> PlanStatistics:
    return statistics_from(msg)


def plan_to_msgs(plan: Plan, frame_id: str = "world") -> tuple[list[Any], Any, Any]:
    """(list of ``ModeTransition``, ``JointTrajectory``, ``PlanStatistics``) messages."""
    return ([transition_to_msg(t) for t in plan.transitions],
            trajectory_to_msg(plan.trajectory, frame_id), statistics_to_msg(plan.statistics))


def plan_from_msgs(transitions: Iterable, trajectory: Any, statistics: Any,
                   object_poses: ArrayLike | None = None,
                   holding: Sequence[str] | None = None) -> Plan:
    return Plan([transition_from_msg(t) for t in transitions],
                trajectory_from_msg(trajectory, object_poses, holding), statistics_from_msg(statistics))


def fill_response(response: Any, plan: Plan, frame_id: str = "world") -> Any:
    """Set ``transitions``, ``trajectory``, ``statistics``, ``object_poses`` and ``holding`` of a
    ``PlanManipulation`` response."""
    response.transitions, response.trajectory, response.statistics = plan_to_msgs(plan, frame_id)
    traj = plan.trajectory
    response.object_poses = [pose_to_msg(traj.object_pose(i)) for i in range(len(traj.times))]
    response.holding = list(traj.holding)
    return response


def request_from_msg(msg: Any) -> PlanningRequest:
    """The :class:`~gmam_planner.planner.PlanningRequest` of a ``PlanManipulation`` service
    request or action goal (the same fields)."""
    # here, not at the top: the bag readers use this module and need none of the planner
    from gmam_planner.planner.request import PlanningRequest
    return PlanningRequest(
        object_start=raw_pose_from_msg(msg.object_start), object_goal=raw_pose_from_msg(msg.object_goal),
        goal_tolerance=msg.goal_tolerance, method=msg.method or "gmam", timeout=msg.timeout, seed=msg.seed,
        start_joint_names=list(msg.start_state.name), start_joint_positions=list(msg.start_state.position),
        start_holding=msg.start_holding, planning_time=msg.planning_time)


def fill_answer(out: Any, result: PlanResult) -> Any:
    """Set a ``PlanManipulation`` response's (or action result's) fields from a planner's
    :class:`~gmam_planner.planner.PlanResult`: the outcome, and the plan or what the failed
    search did."""
    out.status, out.message = int(result.status), result.message
    out.success = result.status == Status.SUCCESS
    if result.plan is not None:
        fill_response(out, result.plan)
    elif result.statistics is not None:
        out.statistics = statistics_to_msg(result.statistics)
    return out


def plan_from_response(response: Any) -> Plan:
    """The :class:`Plan` a ``PlanManipulation`` response carries (object poses included)."""
    poses = [[p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
              p.orientation.z, p.orientation.w] for p in response.object_poses]
    return plan_from_msgs(response.transitions, response.trajectory, response.statistics,
                          poses if poses else None, list(response.holding))


__all__ = [
    "duration_from_msg", "duration_to_msg", "fill_answer", "fill_response", "float64_array", "plan_from_msgs",
    "plan_from_response", "plan_to_msgs", "pose_from_msg", "pose_to_msg", "raw_pose_from_msg",
           "request_from_msg",
    "seconds_to_sec_nsec", "statistics_from_msg", "statistics_to_msg", "to_numpy", "trajectory_from_msg",
    "trajectory_to_msg", "transition_from_msg", "transition_to_msg", "uint32_array",
]
