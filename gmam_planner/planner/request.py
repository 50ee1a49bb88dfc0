"""A planning request and its validation: every check of a request's fields is here.

:class:`RequestValidator` turns a :class:`PlanningRequest` into a :class:`ValidatedRequest`
(the planner receives only that), or raises :class:`RequestError` naming the field.  In order:

* ``method``: "" (= gmam), "gmam", "random_mmp" (Random-MMP, single-mode motions by
  RRT-Connect), "random_mmp_roadmap" (Random-MMP's tree over G_MAM's roadmaps, an ablation) or
  "random_mmp_online" (Random-MMP with RRT-Connect and no preprocessing: transition
  configurations sampled online);
* ``timeout``: finite and >= 0 (0 = the cell's ``planner.timeout``), at most MAX_TIMEOUT;
* ``planning_time``: the same, 0 = the cell's ``planner.planning_time``;
* ``goal_tolerance``: finite, >= 0 and at most MAX_GOAL_TOLERANCE (0 = the cell's
  ``planner.goal_tolerance``);
* ``seed``: a uint32;
* ``start_holding``: "" or the arm holding the object now (cells with k = 1);
* ``object_start`` / ``object_goal``: finite numbers, a unit quaternion (|1 - |q|| <= 1e-3),
  the object resting on a support surface of the cell (upright, its bottom face at the
  surface's top within :data:`REST_HEIGHT_TOLERANCE`, its footprint inside the top face) and
  free of the static scene there (``object_start`` may be in the air when an arm holds it);
* ``start_state``: the arms' joint positions now (:func:`start_configurations`), free of each
  other, the cell and the object at its start pose;
* with ``start_holding``: that arm's gripper at a grasp of the cell's grasp family on the
  object at ``object_start`` (within :data:`HELD_POSITION_TOLERANCE` and
  :data:`HELD_ANGLE_TOLERANCE`).

The service's ``start_state`` is a ``sensor_msgs/JointState``: joint names as in the
trajectory (``<robot>/<side>_<joint>``) and positions.  Every plan of the search starts with
every arm at home (the invariant of :mod:`gmam_planner.search.expansion`); an arm given away
from home is first moved there, so its configuration must be a valid one to move from.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..cell.geometry import Pose, quat_to_matrix
from ..cell.model import AT_HOME, MAX_GOAL_TOLERANCE, MAX_TIMEOUT, STABLE_CLEARANCE
from ..cell.params import ParameterError, check_seed
from ..trajectory.plan import METHODS

if TYPE_CHECKING:
    from ..cell.model import Cell
    from ..preprocessing.artifacts import Artifacts
    from ..world.workcell import Workcell

# start_holding: how far the holding arm's gripper may be from a grasp of the family on the
# object at object_start (a pose estimate of the object in the hand is this good)
HELD_POSITION_TOLERANCE = 0.02  # m
HELD_ANGLE_TOLERANCE = 0.2  # rad
QUATERNION_TOLERANCE = 1e-3  # how far from 1 a pose's orientation norm may be
REST_HEIGHT_TOLERANCE = 0.01  # m, bottom face vs (surface top + STABLE_CLEARANCE)
UPRIGHT_TOLERANCE = 0.05  # rad, object z axis vs vertical


@dataclass
class PlanningRequest:
    object_start: Pose
    object_goal: Pose
    goal_tolerance: float = 0.0  # m; 0 = cell default
    method: str = "gmam"
    timeout: float = 0.0  # s; 0 = cell default
    seed: int = 0
    # the arms' joint positions now (sensor_msgs/JointState name and position); empty = home
    start_joint_names: Sequence[str] = ()
    start_joint_positions: Sequence[float] = ()
    # the arm holding the object now ("" = none: it rests at object_start); see Planner
    start_holding: str = ""
    # s from the request to search for better plans in; 0 = the cell's planner.planning_time
    planning_time: float = 0.0


class RequestError(ValueError):
    def __init__(self, field: str, reason: str):
        self.field, self.reason = field, reason
        super().__init__(f"{field}: {reason}")


def checked_pose(field: str, position: ArrayLike, orientation: ArrayLike) -> Pose:
    """A pose from a position (3,) and an xyzw orientation (4,), the orientation normalised.

    Raises :class:`RequestError` (``field``) for other shapes, non-finite values or an
    orientation whose norm is not 1 within :data:`QUATERNION_TOLERANCE`.
    """
    try:
        p = np.asarray(position, dtype=float).reshape(-1)
        q = np.asarray(orientation, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise RequestError(field, "not a pose (position (3,), orientation xyzw (4,))")
    if p.shape != (3,) or q.shape != (4,):
        raise RequestError(field, f"expected position (3,) and orientation (4,), got {p.shape} and {q.shape}")
    if not np.all(np.isfinite(p)):
        raise RequestError(field, f"position has non-finite values {p.tolist()}")
    if not np.all(np.isfinite(q)):
        raise RequestError(field, f"orientation has non-finite values {q.tolist()}")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise RequestError(field, f"orientation is not a unit quaternion (norm {norm:.6g}, "
                                  f"tolerance {QUATERNION_TOLERANCE})")
    return Pose(p.copy(), q / norm)


def limit_or_default(field: str, value: Any, default: float, hi: float | None = None) -> float:
    """A request's time limit or tolerance: ``value`` when > 0, ``default`` when 0.

    Raises :class:`RequestError` (``field``) for a value that is not a finite number >= 0, or
    is above ``hi``.
    """
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
        # float() would take True as 1 s and "5" as 5 s
        raise RequestError(field, f"expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise RequestError(field, f"must be finite, got {v}")
    if v < 0:
        raise RequestError(field, f"must be >= 0 (0 = default), got {v}")
    if hi is not None and v > hi:
        raise RequestError(field, f"must be <= {hi:g}, got {v:g}")
    return v if v > 0 else default


def request_timeout(field: str, value: Any, default: float) -> float:
    """A request's search time limit: as :func:`limit_or_default`, at most ``MAX_TIMEOUT``."""
    return limit_or_default(field, value, default, hi=MAX_TIMEOUT)


def start_configurations(workcell: Workcell, arms: Sequence[str], home: dict[str, np.ndarray],
                         names: Sequence[str], positions: Sequence[float]) -> dict[str, np.ndarray]:
    """Every arm's configuration at the start: the given joints, home for arms not named.

    Raises :class:`RequestError` (field ``start_state``) for names and positions of different
    lengths, an unknown or repeated joint, a non-finite position, an arm given in part, or a
    position outside the joint's limits.
    """
    names, positions = list(names), list(positions)
    if len(names) != len(positions):
        raise RequestError("start_state", f"{len(names)} names but {len(positions)} positions")
    column = {n: (a, j) for a in arms for j, n in enumerate(workcell.joint_names(a))}
    given: dict[str, dict[int, float]] = {}
    for name, value in zip(names, positions):
        if not isinstance(name, str):
            raise RequestError("start_state", f"joint name {name!r} is not a string")
        if name not in column:
            example = workcell.joint_names(arms[0])[0]
            raise RequestError("start_state", f"unknown joint {name!r} (joints are named like {example!r})")
        arm, j = column[name]
        if j in given.setdefault(arm, {}):
            raise RequestError("start_state", f"joint {name!r} is given twice")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise RequestError("start_state", f"{name} = {value!r} is not a number")
        if not math.isfinite(v):
            raise RequestError("start_state", f"{name} = {v} is not finite")
        given[arm][j] = v
    configs = {a: np.asarray(home[a], dtype=float).copy() for a in arms}
    for arm, joints in given.items():
        all_names = workcell.joint_names(arm)
        if len(joints) != len(all_names):
            missing = [n for j, n in enumerate(all_names) if j not in joints]
            raise RequestError("start_state", f"arm {arm!r} is given {len(joints)} of its {len(all_names)} "
                                              f"joints (missing {', '.join(missing)}): give all or none "
                                              f"(none = at home)")
        q = np.array([joints[j] for j in range(len(all_names))])
        lo, hi = workcell.limits(arm)
        for j in np.flatnonzero((q < lo - AT_HOME) | (q > hi + AT_HOME)):
            raise RequestError("start_state", f"{all_names[j]} = {q[j]:.6g} is outside its limits "
                                              f"[{lo[j]:.4f}, {hi[j]:.4f}]")
        configs[arm] = np.clip(q, lo, hi)
    return configs


@dataclass(frozen=True)
class ValidatedRequest:
    """A request whose every field passed :class:`RequestValidator`, in the planner's terms."""

    method: str
    timeout: float  # s
    tolerance: float  # m
    seed: int
    start: Pose  # the object's start (as the holding arm's grasp puts it, with start_holding)
    goal: Pose
    configs: dict[str, np.ndarray]  # every arm's configuration now
    # (arm, grasp index, its configuration) of an arm holding the object at the start
    held: tuple[str, int, np.ndarray] | None = None
    start_rests: bool = True  # whether the object rests on a surface at the start
    planning_time: float = 0.0  # s, the budget for better plans (0: the first plan)


class RequestValidator:
    """The checks of a request against one cell (see the module docstring)."""

    def __init__(self, cell: Cell, workcell: Workcell, artifacts: Artifacts, home: dict[str, np.ndarray]):
        self.cell, self.wc, self.artifacts, self.home = cell, workcell, artifacts, home

    def validate(self, req: PlanningRequest) -> ValidatedRequest:
        """The validated request; :class:`RequestError` naming the first bad field."""
        cell = self.cell
        method = getattr(req, "method", "gmam")
        method = "gmam" if method in ("", None) else method
        if method not in METHODS:
            raise RequestError("method", f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
        timeout = request_timeout("timeout", getattr(req, "timeout", 0.0), cell.planner.timeout)
        planning_time = request_timeout("planning_time", getattr(req, "planning_time", 0.0),
                                        cell.planner.planning_time)
        tolerance = limit_or_default("goal_tolerance", getattr(req, "goal_tolerance", 0.0),
                                     cell.planner.goal_tolerance, hi=MAX_GOAL_TOLERANCE)
        seed = getattr(req, "seed", 0)
        try:  # as the service's uint32: others would alias a seed in range (2**64 planned as 0)
            seed = check_seed("seed", int(seed) if isinstance(seed, np.integer) else seed)
        except ParameterError as exc:
            raise RequestError("seed", f"{exc.reason}, got {seed!r}") from None
        holder = self._start_holder(req)
        start = self._check_pose("object_start", req.object_start, resting=not holder)
        goal = self._check_pose("object_goal", req.object_goal)
        configs = self._check_start_state(req, start, holder)
        held, start_rests = None, True
        if holder:
            start, grasp, start_rests = self._held_start(holder, start, configs)
            held = (holder, grasp, configs[holder])
        return ValidatedRequest(method, timeout, tolerance, seed, start, goal, configs, held, start_rests,
                                planning_time)

    def _check_pose(self, field: str, pose, resting: bool = True) -> Pose:
        try:
            pose = checked_pose(field, pose.position, pose.orientation)
        except AttributeError:
            raise RequestError(field, "not a pose (position (3,), orientation xyzw (4,))")
        if resting:
            self._check_resting(field, pose)
        return pose

    def resting_surface(self, pose: Pose) -> tuple[str | None, str]:
        """The support surface the object rests on at ``pose``, or (None, why not)."""
        obj = self.cell.obj
        assert obj is not None
        sx, sy, sz = obj.size
        r = quat_to_matrix(pose.orientation)
        tilt = math.acos(min(1.0, abs(float(r[2, 2]))))
        if tilt > UPRIGHT_TOLERANCE:
            return None, f"the object is not upright (tilted {math.degrees(tilt):.1f} deg)"
        bottom = float(pose.position[2]) - sz / 2
        corners = np.array([[x, y, -np.sign(r[2, 2]) * sz / 2] for x in (-sx / 2, sx / 2) for y in (-sy / 2,
                                                                                                    sy / 2)])
        world = corners @ r.T + pose.position
        reasons = []
        for name in self.cell.support_surfaces:
            box = self.cell.obstacle(name)
            gap = bottom - (box.top + STABLE_CLEARANCE)
            if abs(gap) > REST_HEIGHT_TOLERANCE:
                reasons.append(f"{name}: bottom {bottom:.4g} m vs top {box.top:.4g} m")
                continue
            c, s = math.cos(-box.yaw), math.sin(-box.yaw)
            local = world[:, :2] - np.asarray(box.position[:2])
            local = local @ np.array([[c, s], [-s, c]])
            half = np.asarray(box.size[:2]) / 2
            if np.any(np.abs(local) > half + 1e-9):
                reasons.append(f"{name}: footprint not inside the top face")
                continue
            return name, ""
        return None, "not resting on a support surface (" + "; ".join(reasons) + ")"

    def _check_resting(self, field: str, pose: Pose) -> None:
        surface, why = self.resting_surface(pose)
        if surface is None:
            raise RequestError(field, why)
        if not self.wc.state_valid(self.home, pose, None):
            pairs = [p for p in self.wc.colliding_pairs() if "object" in p[:2]]
            what = ", ".join(sorted({b if a == "object" else a for a, b, _ in pairs})) or "the workcell"
            raise RequestError(field, f"the object at this pose on '{surface}' collides with {what}")

    def _start_holder(self, req) -> str:
        holder = getattr(req, "start_holding", "") or ""
        if not isinstance(holder, str):
            raise RequestError("start_holding", f"expected an arm name, got {holder!r}")
        if holder and holder not in self.cell.arms:
            raise RequestError("start_holding",
                               f"unknown arm {holder!r} (arms are {', '.join(self.cell.arms)})")
        if holder and self.cell.k != 1:
            raise RequestError("start_holding",
                               f"only cells with k = 1 (this one carries with {self.cell.k} arms)")
        return holder

    def _held_start(self, holder: str, start: Pose, configs: dict[str, np.ndarray]) -> tuple[Pose, int, bool]:
        """(the object's pose as ``holder``'s grasp puts it, that grasp's index, whether the
        object rests on a surface there) for an arm holding the object at the start."""
        grip = self.wc.kinematics.fk(holder, configs[holder])
        rel = start.inverse() * grip  # the gripper in the object's frame
        best = min(self.artifacts.grasps, key=lambda g: (rel.distance(g.gripper_in_object),
                                                         rel.angle(g.gripper_in_object)))
        d, a = rel.distance(best.gripper_in_object), rel.angle(best.gripper_in_object)
        if d > HELD_POSITION_TOLERANCE or a > HELD_ANGLE_TOLERANCE:
            raise RequestError("start_holding",
                               f"{holder}'s gripper (from start_state) is not at a grasp of the "
                                                f"object at object_start: the nearest grasp of the family is "
                                                f"{d * 1000:.0f} mm and {a:.2f} rad away (tolerance "
                                                f"{HELD_POSITION_TOLERANCE * 1000:.0f} mm, "
                                                f"{HELD_ANGLE_TOLERANCE} rad)")
        pose = grip * best.gripper_in_object.inverse()
        if not self.wc.state_valid(configs, pose, {holder: best.gripper_in_object}):
            raise RequestError("start_state", f"the arms or the held object are in collision there "
                                              f"({self._colliding()})")
        return pose, best.index, self.resting_surface(pose)[0] is not None

    def _check_start_state(self, req, start: Pose, holder: str = "") -> dict[str, np.ndarray]:
        """Every arm's start configuration (home unless the request gives it), checked (with an
        arm holding the object: by :meth:`_held_start`)."""
        from ..world.workcell import away_from_home
        names, positions = getattr(req, "start_joint_names", None), getattr(req, "start_joint_positions",
                                                                            None)
        configs = start_configurations(self.wc, list(self.cell.arms), self.home,
                                       () if names is None else names, () if positions is None else positions)
        if not holder and away_from_home(configs, self.home) and not self.wc.state_valid(configs, start,
                                                                                         None):
            raise RequestError("start_state",
                               f"the arms are in collision there ({self._colliding()}); they must "
                                              f"be free of each other, the cell and the object")
        return configs

    def _colliding(self) -> str:
        """The colliding pairs of the workcell's last checked state, for a message."""
        return "; ".join(sorted({" with ".join(sorted(p[:2]))
                                 for p in self.wc.colliding_pairs()})) or "contact"


__all__ = ["HELD_ANGLE_TOLERANCE", "HELD_POSITION_TOLERANCE", "QUATERNION_TOLERANCE", "PlanningRequest",
           "RequestError", "RequestValidator", "ValidatedRequest", "checked_pose", "limit_or_default",
           "request_timeout", "start_configurations"]
