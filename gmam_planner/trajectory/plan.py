"""A manipulation plan: typed mode transitions, each with its part of one multi-arm trajectory.

Like MoveIt Task Constructor's stages: every :class:`ModeTransition` names its kind, the arms
acting, the automaton states it connects, its cost and a comment.  The whole plan shares one
time-parameterised :class:`Trajectory` over the joints of every arm.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields
from typing import Any, Sequence

import numpy as np

from ..cell.geometry import Pose

TRANSITION_KINDS = ("move", "transfer", "regrasp", "handoff")
# the planning methods a request may name: G_MAM search; Random-MMP with a sampling-based
# single-mode planner (RRT-Connect); Random-MMP over G_MAM's PRM* roadmaps (an ablation);
# Random-MMP with RRT-Connect and its transition configurations sampled online, as published
METHODS = ("gmam", "random_mmp", "random_mmp_roadmap", "random_mmp_online")


@dataclass
class Trajectory:
    """Joint positions (T, J) at ``times`` (T,), seconds from the start; ``joint_names`` (J,).

    ``object_poses`` (T, 7) gives the object pose (x y z qx qy qz qw) at each point, and
    ``holding`` (T,) which arms hold it ("" when it rests), so the bag can record /tf.
    """

    joint_names: list[str]
    times: np.ndarray
    positions: np.ndarray
    object_poses: np.ndarray
    holding: list[str] = field(default_factory=list)
    # (T, J) when the trajectory is timed with acceleration limits; None otherwise (velocity
    # changes at every point are instant in the paper's model, so there is none to give)
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def object_pose(self, i: int) -> Pose:
        return Pose.of(self.object_poses[i, :3], self.object_poses[i, 3:])


def point_rows(rows: Sequence, joints: int) -> np.ndarray | None:
    """(N, J) from the N points' velocities or accelerations; None unless every point has J
    values (a trajectory in the paper's timing has none)."""
    if not len(rows) or any(len(r) != joints for r in rows):
        return None
    return np.array([np.asarray(r, dtype=float) for r in rows], dtype=float).reshape(len(rows), joints)


@dataclass
class ModeTransition:
    kind: str  # one of TRANSITION_KINDS
    arms: list[str]
    from_state: str
    to_state: str
    start_time: float
    end_time: float
    cost: float
    comment: str = ""

    def __post_init__(self) -> None:
        if self.kind not in TRANSITION_KINDS:
            raise ValueError(f"unknown transition kind {self.kind!r}")


@dataclass
class PlanStatistics:
    # s, online query resolution: from the IK of the grasps at the query's own start and goal
    # poses, through the search, its verification and shortcutting, to the plan
    search_time: float = 0.0
    expansions: int = 0
    transitions: int = 0
    path_duration: float = 0.0
    collision_checks: int = 0
    method: str = "gmam"
    # the plan as the search found it, before mode-level shortcutting (gmam_planner.shortcut)
    found_transitions: int = 0
    found_path_duration: float = 0.0
    shortcuts: int = 0
    # the first verified plan (s from the query's start, and its path as found) and the
    # better plans found after it within the planning time (planner.planning_time)
    first_plan_time: float = 0.0
    first_path_duration: float = 0.0
    improvements: int = 0
    # every better plan as it was found: s from the query's start, and its path_duration (the
    # plan as returned then); times increase, paths decrease, the last is the plan's
    improvement_times: list[float] = field(default_factory=list)
    improvement_path_durations: list[float] = field(default_factory=list)

    def improve(self, at: float, path_duration: float) -> None:
        """Record a better plan found ``at`` s from the query's start."""
        self.improvement_times.append(float(at))
        self.improvement_path_durations.append(float(path_duration))

    @property
    def anytime(self) -> list[tuple[float, float]]:
        """(seconds, path_duration) of every better plan, in the order found."""
        return list(zip(self.improvement_times, self.improvement_path_durations))


def _converter(f) -> Any:
    """How a PlanStatistics field's value is made from a message's (or the dataclass's) one."""
    if f.default_factory is not MISSING:  # the float64[] fields
        return lambda v: [float(x) for x in v]
    return type(f.default)


def statistics_fields(s: PlanStatistics) -> dict:
    """``s`` as the fields of the ``gmam_msgs/PlanStatistics`` message (the live service's
    message class and the bags' typestore class take the same keywords)."""
    return {f.name: _converter(f)(getattr(s, f.name)) for f in fields(PlanStatistics)}


def statistics_from(msg: Any) -> PlanStatistics:
    """The inverse, from either message class; a field that an older bag's message lacks
    keeps its default."""
    return PlanStatistics(**{f.name: _converter(f)(getattr(msg, f.name))
                             for f in fields(PlanStatistics) if hasattr(msg, f.name)})


def duration_seconds(d: Any) -> float:
    """A ``builtin_interfaces/Duration`` (either message class) in seconds."""
    return d.sec + d.nanosec * 1e-9


@dataclass
class Plan:
    transitions: list[ModeTransition]
    trajectory: Trajectory
    statistics: PlanStatistics
