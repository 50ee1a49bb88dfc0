"""The messages of a plan bag, built as rosbags messages: what :mod:`.writer` records.

:func:`plan_messages` turns a request and its plan into (stamp, topic, type, latched, message)
in write order (the topics of :mod:`.layout`); :class:`MessageBuilder` holds the rosbags
constructors of the types they use and serialises them as CDR.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..cell.geometry import Pose
from ..cell.model import ROBOT_NAME
from ..trajectory.plan import ModeTransition, Plan, PlanStatistics, Trajectory, statistics_fields
from .layout import (
    BASE_TIME_NS,
    NS,
    OBJECT_FRAME,
    TOPIC_JOINT_STATES,
    TOPIC_OBJECT_TRAJECTORY,
    TOPIC_REQUEST,
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_STATISTICS,
    TOPIC_TF,
    TOPIC_TRAJECTORY,
    TOPIC_TRANSITIONS,
    WORLD_FRAME,
)
from .reader import BagError
from .sampling import interpolate_object_poses, interpolate_positions, robots_of, sample_times


def _field(request: Any, name: str, default=None):
    if isinstance(request, Mapping):
        return request.get(name, default)
    return getattr(request, name, default)


def pose_from_any(p: Any) -> Pose:
    """Core :class:`Pose` from a Pose, 7 numbers (x y z qx qy qz qw), a ``{"position",
    "orientation"}`` mapping or anything shaped like ``geometry_msgs/Pose``."""
    if p is None:
        return Pose.identity()
    if isinstance(p, Pose):
        return p
    if isinstance(p, Mapping):
        return Pose.of(p["position"], p.get("orientation", (0, 0, 0, 1)))
    if hasattr(p, "position") and hasattr(p.position, "x"):
        o = p.orientation
        q = np.array([o.x, o.y, o.z, o.w], dtype=float)
        return Pose.of((p.position.x, p.position.y, p.position.z), q if np.any(q) else (0, 0, 0, 1))
    v = np.asarray(p, dtype=float).ravel()
    if v.shape != (7,):
        raise ValueError(f"cannot read a pose from {p!r}")
    return Pose.of(v[:3], v[3:])


class MessageBuilder:
    """rosbags message constructors for the types the bag uses."""

    def __init__(self):
        from gmam_msgs_py.typestore import typestore
        self.ts = typestore()
        T = self.ts.types
        self.Time = T["builtin_interfaces/msg/Time"]
        self.Duration = T["builtin_interfaces/msg/Duration"]
        self.Header = T["std_msgs/msg/Header"]
        self.String = T["std_msgs/msg/String"]
        self.Point = T["geometry_msgs/msg/Point"]
        self.Quaternion = T["geometry_msgs/msg/Quaternion"]
        self.Pose = T["geometry_msgs/msg/Pose"]
        self.PoseArray = T["geometry_msgs/msg/PoseArray"]
        self.Vector3 = T["geometry_msgs/msg/Vector3"]
        self.Transform = T["geometry_msgs/msg/Transform"]
        self.TransformStamped = T["geometry_msgs/msg/TransformStamped"]
        self.TFMessage = T["tf2_msgs/msg/TFMessage"]
        self.JointState = T["sensor_msgs/msg/JointState"]
        self.JointTrajectory = T["trajectory_msgs/msg/JointTrajectory"]
        self.JointTrajectoryPoint = T["trajectory_msgs/msg/JointTrajectoryPoint"]
        self.ModeTransition = T["gmam_msgs/msg/ModeTransition"]
        self.PlanRequest = T["gmam_msgs/msg/PlanRequest"]
        self.PlanStatistics = T["gmam_msgs/msg/PlanStatistics"]
        self.empty = np.zeros(0, dtype=np.float64)

    def serialize(self, msg: Any) -> bytes:
        return self.ts.serialize_cdr(msg, msg.__msgtype__)

    def time(self, ns: int) -> Any:
        return self.Time(sec=int(ns // NS), nanosec=int(ns % NS))

    def duration(self, t: float) -> Any:
        sec, nsec = divmod(int(round(float(t) * NS)), NS)
        return self.Duration(sec=int(sec), nanosec=int(nsec))

    def header(self, ns: int, frame: str = "") -> Any:
        return self.Header(stamp=self.time(ns), frame_id=frame)

    def pose(self, p: Pose) -> Any:
        x, y, z = (float(v) for v in p.position)
        qx, qy, qz, qw = (float(v) for v in p.orientation)
        return self.Pose(position=self.Point(x=x, y=y, z=z), orientation=self.Quaternion(x=qx, y=qy, z=qz,
                                                                                         w=qw))

    def pose7(self, v: np.ndarray) -> Any:
        return self.Pose(position=self.Point(x=float(v[0]), y=float(v[1]), z=float(v[2])),
                         orientation=self.Quaternion(x=float(v[3]), y=float(v[4]), z=float(v[5]),
                                                     w=float(v[6])))

    def request(self, request: Any) -> Any:
        return self.PlanRequest(
            object_start=self.pose(pose_from_any(_field(request, "object_start"))),
            object_goal=self.pose(pose_from_any(_field(request, "object_goal"))),
            goal_tolerance=float(_field(request, "goal_tolerance", 0.0) or 0.0),
            method=str(_field(request, "method", "") or ""),
            timeout=float(_field(request, "timeout", 0.0) or 0.0),
            seed=int(_field(request, "seed", 0) or 0),
            start_state=self.JointState(
                header=self.header(0), name=[str(n) for n in _field(request, "start_joint_names", ()) or ()],
                position=np.asarray(list(_field(request, "start_joint_positions", ()) or ()),
                                    dtype=np.float64),
                velocity=self.empty, effort=self.empty),
            start_holding=str(_field(request, "start_holding", "") or ""),
            planning_time=float(_field(request, "planning_time", 0.0) or 0.0))

    def statistics(self, s: PlanStatistics) -> Any:
        # rosbags serialises a float64[] from a numpy array (rclpy takes the list as it is)
        return self.PlanStatistics(**{k: np.asarray(v, dtype=np.float64) if isinstance(v, list) else v
                                      for k, v in statistics_fields(s).items()})

    def transition(self, t: ModeTransition) -> Any:
        return self.ModeTransition(kind=t.kind, arms=list(t.arms), from_state=t.from_state,
                                   to_state=t.to_state,
                                   start_time=self.duration(t.start_time), end_time=self.duration(t.end_time),
                                   cost=float(t.cost), comment=t.comment)

    def trajectory(self, traj: Trajectory, stamp_ns: int) -> Any:
        n = len(traj.times)
        vel = self._rows(traj.velocities, n)
        acc = self._rows(traj.accelerations, n)
        pts = [self.JointTrajectoryPoint(positions=np.ascontiguousarray(row, dtype=np.float64),
                                         velocities=v, accelerations=a, effort=self.empty,
                                         time_from_start=self.duration(t))
               for row, t, v, a in zip(np.asarray(traj.positions, dtype=float), np.asarray(traj.times,
                                                                                           dtype=float),
                                       vel, acc)]
        return self.JointTrajectory(header=self.header(stamp_ns, WORLD_FRAME),
                                    joint_names=list(traj.joint_names),
                                    points=pts)

    def _rows(self, values: np.ndarray | None, n: int) -> list[np.ndarray]:
        if values is None:
            return [self.empty] * n
        return [np.ascontiguousarray(row, dtype=np.float64) for row in np.asarray(values, dtype=float)]

    def joint_state(self, ns: int, names: list[str], pos: np.ndarray, vel: np.ndarray) -> Any:
        return self.JointState(header=self.header(ns), name=names, position=np.ascontiguousarray(pos),
                               velocity=np.ascontiguousarray(vel), effort=self.empty)

    def tf(self, ns: int, v: np.ndarray) -> Any:
        tr = self.Transform(translation=self.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2])),
                            rotation=self.Quaternion(x=float(v[3]), y=float(v[4]), z=float(v[5]),
                                                     w=float(v[6])))
        return self.TFMessage(transforms=[self.TransformStamped(header=self.header(ns, WORLD_FRAME),
                                                                child_frame_id=OBJECT_FRAME, transform=tr)])


def offered_qos(transient_local: bool) -> list:
    """The QoS a topic was offered with, as rosbag2 records it: latched topics (the robot
    descriptions) transient local with depth 1, the others volatile."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    infinite = QosTime(sec=9223372036, nsec=854775807)  # rmw's "infinite" duration, as rosbag2 writes it
    return [Qos(history=QosHistory.KEEP_LAST, depth=1 if transient_local else 10,
                reliability=QosReliability.RELIABLE,
                durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
                deadline=infinite, lifespan=infinite, liveliness=QosLiveliness.AUTOMATIC,
                liveliness_lease_duration=infinite, avoid_ros_namespace_conventions=False)]


def plan_messages(request: Any, plan: Plan, robot_descriptions: Mapping[str, str], rate: float
                  ) -> tuple[MessageBuilder, list[tuple[int, str, str, bool, Any]]]:
    """(timestamp ns, topic, msgtype, transient_local, rosbags message) in write order."""
    b = MessageBuilder()
    traj = plan.trajectory
    names = list(traj.joint_names)
    positions = np.asarray(traj.positions, dtype=float)
    if positions.ndim != 2 or positions.shape != (len(traj.times), len(names)) or not len(names):
        raise BagError(f"trajectory positions {positions.shape} do not match {len(traj.times)} times x "
                       f"{len(names)} joints")
    if len(traj.times) == 0:
        raise BagError("empty trajectory")
    if not np.all(np.isfinite(positions)) or not np.all(np.isfinite(np.asarray(traj.times, dtype=float))):
        raise BagError("trajectory positions or times are not all finite")
    if np.any(np.diff(np.asarray(traj.times, dtype=float)) < 0):
        raise BagError("trajectory times are not non-decreasing")
    object_poses = np.asarray(traj.object_poses, dtype=float).reshape(-1, 7)
    if len(object_poses) != len(traj.times):
        raise BagError(f"{len(object_poses)} object poses for {len(traj.times)} trajectory points")
    robots = robots_of(names)
    for r in list(robots) + list(robot_descriptions):
        if not ROBOT_NAME.match(r):
            raise BagError(f"robot name {r!r} is not a valid ROS name token")

    t0 = BASE_TIME_NS
    out = [(t0, TOPIC_REQUEST, "gmam_msgs/msg/PlanRequest", False, b.request(request)),
           (t0, TOPIC_STATISTICS, "gmam_msgs/msg/PlanStatistics", False, b.statistics(plan.statistics))]
    for i, (robot, urdf) in enumerate(robot_descriptions.items()):
        msg = b.String(data=str(urdf))
        if i == 0:
            out.append((t0, TOPIC_ROBOT_DESCRIPTION, "std_msgs/msg/String", True, msg))
        out.append((t0, f"/{robot}/robot_description", "std_msgs/msg/String", True, msg))
    out.append((t0, TOPIC_TRAJECTORY, "trajectory_msgs/msg/JointTrajectory", False, b.trajectory(traj, t0)))
    out.append((t0, TOPIC_OBJECT_TRAJECTORY, "geometry_msgs/msg/PoseArray", False,
                b.PoseArray(header=b.header(t0, WORLD_FRAME), poses=[b.pose7(v) for v in object_poses])))
    for tr in plan.transitions:
        out.append((t0 + int(round(tr.start_time * NS)), TOPIC_TRANSITIONS, "gmam_msgs/msg/ModeTransition",
                    False,
                    b.transition(tr)))

    s = sample_times(traj.duration, rate)
    pos, vel = interpolate_positions(traj, s)
    obj = interpolate_object_poses(traj, s)
    per_robot = {r: ([n.split("/", 1)[1] for n in names if n.startswith(r + "/")],
                     np.array([i for i, n in enumerate(names) if n.startswith(r + "/")])) for r in robots}
    stamps = t0 + np.rint(s * NS).astype(np.int64)
    for k, ns in enumerate(stamps.tolist()):
        out.append((ns, TOPIC_JOINT_STATES, "sensor_msgs/msg/JointState", False,
                    b.joint_state(ns, names, pos[k], vel[k])))
        for r, (short, idx) in per_robot.items():
            out.append((ns, f"/{r}/joint_states", "sensor_msgs/msg/JointState", False,
                        b.joint_state(ns, short, pos[k, idx], vel[k, idx])))
        if np.all(np.isfinite(obj[k])):
            out.append((ns, TOPIC_TF, "tf2_msgs/msg/TFMessage", False, b.tf(ns, obj[k])))
    out.sort(key=lambda m: m[0])  # stable: same-stamp messages keep the order above
    return b, out


__all__ = ["MessageBuilder", "offered_qos", "plan_messages", "pose_from_any"]
