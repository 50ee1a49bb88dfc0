"""The cell model: the arms, k, the two SIGs, the workcell geometry and the run-time settings,
as :class:`Cell` and its parts, and the limits their parameters are checked against.

One cell is one parameters file; every node and the CLI build a :class:`Cell` from it with
:func:`gmam_planner.cell.parse.cell_from_params`.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from .params import ParameterError, Params

ArmSet = tuple[str, ...]  # k arm names, always in the order of ``Cell.arms``
SigEdge = tuple[ArmSet, ArmSet]

ROBOT_MODELS = ("baxter",)
RUNTIME_ONLY = ("preprocessing.jobs", "preprocessing.cache_dir")
MAX_JOBS = 64  # preprocessing.jobs and gmam preprocess --jobs
MAX_GRIPPER_TIME = 10.0  # s, planner.gripper_time: longer is surely a unit mistake
# below these a plan of seconds lasts days (its trajectory times overflow a Duration, its bag
# holds billions of joint states): surely a unit mistake
MIN_VELOCITY_SCALING = 0.01  # planner.velocity_scaling, of the URDF velocity limits
MIN_ACCELERATION = 0.01  # rad/s^2, planner.max_acceleration
# s, planner.timeout and a request's timeout: the node plans one query at a time, so one
# without a limit (a sampling method never exhausts an unsolvable query) holds every caller
MAX_TIMEOUT = 3600.0
# m, planner.goal_tolerance and a request's: more than an object's size away is not "at the
# goal" (a tolerance of metres answered a resting object "already at the goal", on its shelf)
MAX_GOAL_TOLERANCE = 0.25
MAX_CLEARANCE = 0.1  # m, collision.clearance: more would leave no room in a shelf
MAX_ARM_CLEARANCE = 0.05  # m, collision.arm_clearance: more would leave no room for a handoff
# rad per joint, planner.check_resolution: the step every returned plan is collision-checked at
# (gmam check's too); no coarser than the search's own 0.05, no finer than 0.1 mm of hand travel
CHECK_RESOLUTION = 0.01
CHECK_RESOLUTION_RANGE = (1e-4, 0.05)
# s, planner.planning_time: the search's budget from the query's start (0 = its first plan)
PLANNING_TIME = 0.0
# planner.child_candidates: more only costs IK at children the search never keeps
MAX_CHILD_CANDIDATES = 20
ARM_SIDES = ("left", "right")
ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")  # the Baxter arm's joints, in order
AT_HOME = 1e-6  # rad: an arm this close to home in every joint is at home
STABLE_CLEARANCE = 0.002  # m, stable poses hover this far above their surface, never touching it
# Set by rclpy itself on every node; they reach the cell's dictionary when given with -p.
ROS_OWNED = ("use_sim_time", "start_type_description_service")
ROS_OWNED_PREFIXES = ("qos_overrides.",)


@dataclass(frozen=True)
class Robot:
    name: str
    model: str
    base: tuple[float, float, float, float]  # x, y, z (m), yaw (rad)


@dataclass(frozen=True)
class ArmBinding:
    robot: str
    side: str  # "left" | "right"


@dataclass(frozen=True)
class Box:
    name: str
    size: tuple[float, float, float]
    position: tuple[float, float, float]  # centre
    yaw: float = 0.0
    color: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)

    @property
    def top(self) -> float:
        return self.position[2] + self.size[2] / 2


@dataclass(frozen=True)
class ObjectSpec:
    size: tuple[float, float, float]
    mass: float


@dataclass(frozen=True)
class PreprocessingParams:
    seed: int = 1
    stable_poses_per_surface: int = 6
    grasps_per_pose: int = 4  # per arm
    handoffs_per_edge: int = 4
    roadmap_milestones: int = 600
    ik_restarts: int = 8
    cache_dir: str = "~/.cache/gmam_planner"
    jobs: int = 2


@dataclass(frozen=True)
class PlannerParams:
    timeout: float = 60.0
    goal_tolerance: float = 0.05
    bag_dir: str = "~/.local/share/gmam_planner/bags"
    warm_up: bool = False  # planner node: load (else compute and save) the warm cache at start-up
    # execution timing of the returned trajectory (the search and its statistics keep the
    # paper's model: the URDF velocity limits, instant velocity changes)
    velocity_scaling: float = 1.0  # fraction of the URDF velocity limits, (0, 1]
    max_acceleration: tuple[float, ...] | None = None  # rad/s^2 per joint s0..w2; None = unlimited
    gripper_time: float = 0.0  # s the arms stand still at every grasp and release
    check_resolution: float = CHECK_RESOLUTION  # rad, the returned plan's collision-check step
    # gmam: s from the query's start to search for better plans in (0 = the first plan, Alg. 2)
    planning_time: float = PLANNING_TIME
    # gmam: plan a transition's motion when its node is chosen, not when it is generated
    # (false: every child's motion when generated, as Alg. 2)
    lazy_search: bool = True
    # gmam: candidates resolved for every child an expansion samples along an automaton edge;
    # the children kept are those of least lower-bound transition cost (1: at random, Alg. 2)
    child_candidates: int = 1
    # execution: the next arm starts moving during the one before where the check allows
    overlap_motions: bool = False


@dataclass(frozen=True)
class Cell:
    name: str
    arms: tuple[str, ...]
    k: int
    sig_s: tuple[SigEdge, ...] | None  # None = complete graph
    sig_h: tuple[SigEdge, ...] | None
    robots: tuple[Robot, ...] = ()
    arm_bindings: dict[str, ArmBinding] = field(default_factory=dict)
    obstacles: tuple[Box, ...] = ()
    obj: ObjectSpec | None = None
    start_surfaces: tuple[str, ...] = ()
    goal_surfaces: tuple[str, ...] = ()
    other_surfaces: tuple[str, ...] = ()
    preprocessing: PreprocessingParams = PreprocessingParams()
    planner: PlannerParams = PlannerParams()
    # m: every robot link keeps this distance from every obstacle box (0 = contact allowed)
    clearance: float = 0.0
    # m: links of two different arms keep this distance, but the hands of two arms that hold
    # the object together (0 = contact allowed)
    arm_clearance: float = 0.0
    params: Params = field(default_factory=dict, compare=False, repr=False)

    @property
    def has_geometry(self) -> bool:
        return bool(self.robots)

    @property
    def support_surfaces(self) -> tuple[str, ...]:
        seen: dict[str, None] = {}
        for name in self.start_surfaces + self.goal_surfaces + self.other_surfaces:
            seen[name] = None
        return tuple(seen)

    @property
    def arm_sets(self) -> list[ArmSet]:
        """Every set of k arms, in the order of ``arms``: G_MAM's stable states."""
        return list(itertools.combinations(self.arms, self.k))

    def sig_s_edges(self) -> list[SigEdge]:
        """SIG_s's edges (every pair of arm sets when the cell leaves it complete)."""
        return list(itertools.combinations(self.arm_sets, 2)) if self.sig_s is None else list(self.sig_s)

    def sig_h_edges(self) -> list[SigEdge]:
        """SIG_h's edges (every pair of arm sets when the cell leaves it complete)."""
        return list(itertools.combinations(self.arm_sets, 2)) if self.sig_h is None else list(self.sig_h)

    def joint_names(self, arm: str) -> list[str]:
        """``<robot>/<side>_<joint>`` of the arm's joints s0..w2, as in trajectories."""
        b = self.arm_bindings[arm]
        return [f"{b.robot}/{b.side}_{j}" for j in ARM_JOINTS]

    def obstacle(self, name: str) -> Box:
        for box in self.obstacles:
            if box.name == name:
                return box
        raise KeyError(name)

    def digest(self) -> str:
        """Stable hash of the parameters that determine the preprocessing artifacts.

        Run-time settings (``planner.*``, ``preprocessing.jobs``, ``preprocessing.cache_dir``)
        are left out: changing them must not invalidate the cache.
        """
        relevant = {k: v for k, v in self.params.items() if k not in RUNTIME_ONLY
                    and not k.startswith("planner.")}
        canonical = json.dumps(relevant, sort_keys=True, default=str).encode()
        return hashlib.sha256(canonical).hexdigest()


# A robot's name prefixes its joints and frames and names its /robot_description topic and
# bag connection, so it must be one ROS name token.
ROBOT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")



PLANNED_K = 1  # the size of the arm sets that preprocessing and the search plan transfers for


def check_planned_k(cell: Cell) -> None:
    """Refuse, naming ``k``, a cell whose transfers need more arms than are planned.  The
    automaton represents any k (``gmam automaton`` and graph_node take it), but stable poses,
    grasps, handoffs and the search are single-arm: with k = 2 preprocessing would find no
    pose any arm set can hold and every query would fail for want of one."""
    if cell.k != PLANNED_K:
        raise ParameterError("k", cell.k, f"only k = {PLANNED_K} is planned: carries by {cell.k} arms "
                             "together are not yet part of the preprocessing or the search "
                             "(gmam automaton and graph_node take any k)")


def format_arm_set(arm_set: ArmSet) -> str:
    return "+".join(arm_set)


def expand_path(text: str) -> Path:
    return Path(text).expanduser()


__all__ = [
    "ARM_JOINTS", "AT_HOME", "ArmBinding", "ArmSet", "Box", "Cell", "ObjectSpec", "PlannerParams",
           "PreprocessingParams",
    "PLANNED_K", "ROBOT_NAME", "Robot", "STABLE_CLEARANCE", "SigEdge", "check_planned_k", "expand_path",
    "format_arm_set",
]
