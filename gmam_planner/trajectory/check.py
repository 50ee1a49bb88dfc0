"""An independent check of a plan's trajectory in its cell: what to run before a recorded plan
goes to real arms (``gmam check``), and what the tests hold every plan to.

It trusts nothing the planner computed but the trajectory itself (joint positions and times,
the object's pose and the holding arms at every point) and re-checks, with the workcell:

* the joint names are the cell's, consecutive points at most ``MAX_STEP`` apart, times never
  decreasing, every joint within its limits and every interval within the URDF velocities;
* the plan starts at the given configurations with the object at the start pose, held by the
  given arm (or resting), and ends with every arm home and the object released within the
  tolerance of the goal;
* the object never moves while nobody holds it, and only with an arm that holds it across the
  interval;
* while two or more arms hold the object together, every grasp stays rigid: within
  ``GRASP_TOLERANCE_M`` and ``GRASP_TOLERANCE_RAD`` of where it was when they took hold;
* every interval is collision-free at ``resolution`` rad: the arms with each other and the
  cell, the object with both, only the holding hands touching it (each with the grasp it has
  at the interval's start).  At the cell's ``planner.check_resolution`` these are the samples
  the planner's final verification checked (:mod:`gmam_planner.trajectory.samples`), so a plan that the
  planner returned passes; a finer ``resolution`` can still find a contact between them.

A recorded plan is checked against its own request by :func:`gmam_planner.bags.check_bag`
(this module reads no bags).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from ..cell.geometry import Pose
from ..cell.model import CHECK_RESOLUTION, CHECK_RESOLUTION_RANGE
from ..motion.closed_chain import GRASP_TOLERANCE_M, GRASP_TOLERANCE_RAD
from .plan import Trajectory
from .samples import interval_samples
from .timing import MAX_STEP, holder_arms, workcell_joint_names

if TYPE_CHECKING:
    from ..world.workcell import Workcell

# rad: the default of planner.check_resolution, the step of the planner's own final verification
# (at the same points: gmam_planner.trajectory.samples)
RESOLUTION = CHECK_RESOLUTION


def check_resolution(name: str, value: Any) -> float:
    """``value`` as a collision-check step in rad, or a ParameterError naming ``name``: the
    range and checks of ``planner.check_resolution`` (the CLI flags that override it)."""
    from ..cell.params import get_float
    lo, hi = CHECK_RESOLUTION_RANGE
    return get_float({name: value}, name, lo=lo, hi=hi)


def check_trajectory(workcell: Workcell, trajectory: Trajectory, start_configs: Mapping[str, np.ndarray],
                     start: Pose,
                     goal: Pose, tolerance: float, resolution: float = RESOLUTION,
                     start_holding: str = "", start_tolerance: float = 1e-6) -> list[str]:
    """Every problem found, in order (empty: the trajectory is valid); collision checking
    stops at the first colliding interval.  ``start_tolerance`` (m): how far the object's first
    pose may be from ``start`` (an arm holding it there holds it as its grasp does)."""
    wc, tr = workcell, trajectory
    arms = list(wc.arms)
    problems: list[str] = []
    if len(tr.times) == 0:
        return ["the trajectory has no points"]
    cols = _arm_columns(wc)
    names = workcell_joint_names(wc, arms)
    if list(tr.joint_names) != names:
        return [f"its joints are not the cell's: {mismatch(list(tr.joint_names), names)}"]
    P = np.asarray(tr.positions, dtype=float)
    times = np.asarray(tr.times, dtype=float)
    if not np.all(np.isfinite(P)) or not np.all(np.isfinite(times)):  # nothing else can be measured
        bad = int(np.argmax(~np.all(np.isfinite(P), axis=1) | ~np.isfinite(times)))
        return [f"a non-finite joint position or time at point {bad}"]
    if len(P) > 1 and np.max(np.abs(np.diff(P, axis=0))) > MAX_STEP + 1e-9:
        problems.append(f"a step of {np.max(np.abs(np.diff(P, axis=0))):.3f} rad between points "
                        f"(at most {MAX_STEP})")
    dt = np.diff(tr.times)
    if np.any(dt < -1e-12):
        problems.append(f"times decrease at point {int(np.argmax(dt < -1e-12)) + 1}")
    moving = dt > 0
    for a in arms:
        lo, hi = wc.limits(a)
        if np.any(P[:, cols[a]] < lo - 1e-6) or np.any(P[:, cols[a]] > hi + 1e-6):
            problems.append(f"{a} outside its joint limits")
        v = np.abs(np.diff(P[:, cols[a]], axis=0))[moving] / dt[moving, None]
        if v.size and np.any(v > wc.velocity_limits(a) * (1 + 1e-6)):
            problems.append(f"{a} exceeds its velocity limits")
        if not np.allclose(P[0, cols[a]], start_configs[a], atol=1e-6):
            problems.append(f"{a} does not start at its start configuration")
        if not np.allclose(P[-1, cols[a]], wc.home(a), atol=1e-6):
            problems.append(f"{a} does not end at home")
    if tr.object_pose(0).distance(start) > start_tolerance or tr.holding[0] != start_holding:
        problems.append(f"does not start with the object at the start pose, "
                        f"{'held by ' + start_holding if start_holding else 'resting'}")
    end = tr.object_pose(len(tr.times) - 1)
    if end.distance(goal) > tolerance or tr.holding[-1] != "":
        problems.append(f"does not leave the object released at the goal ({end.distance(goal):.3f} m away)")
    for i in range(1, len(tr.times)):
        if tr.holding[i] == "" and tr.holding[i - 1] == "" and \
                tr.object_pose(i).distance(tr.object_pose(i - 1)) > 1e-6:
            problems.append(f"the object moves while resting at point {i}")
            break
    dm, da, _ = grasp_deviation(wc, tr)
    if dm > GRASP_TOLERANCE_M or da > GRASP_TOLERANCE_RAD:
        problems.append(f"a grasp strays {dm * 1000:.2f} mm / {da:.4f} rad while arms hold the object "
                        f"together (at most {GRASP_TOLERANCE_M * 1000:.0f} mm / {GRASP_TOLERANCE_RAD} rad)")
    problems += _collisions(wc, tr, arms, cols, resolution)
    return problems


def grasp_deviation(workcell: Workcell, trajectory: Trajectory) -> tuple[float, float, int]:
    """How far (m, rad) a grasp strays while two or more arms hold the object together (a
    multi-arm carry, or the hold of a handoff): over each run of points with the same holders,
    the largest difference between an arm's grasp frame in the object's frame and that arm's
    at the run's first point, by forward kinematics of the trajectory's joints; and how many
    such runs there are. (0, 0, 0) where no two arms hold it at once."""
    wc, tr = workcell, trajectory
    cols = _arm_columns(wc)
    P = np.asarray(tr.positions, dtype=float)
    dm = da = 0.0
    runs, first = 0, {}
    try:
        for i, label in enumerate(tr.holding):
            holders = holder_arms(label)
            if len(holders) < 2:
                continue
            here = _grasps_at(wc, tr, P, cols, i, holders)
            if i == 0 or tr.holding[i - 1] != label:
                runs, first = runs + 1, here
                continue
            for a in holders:
                dm, da = max(dm, here[a].distance(first[a])), max(da, here[a].angle(first[a]))
    finally:
        wc.set_configs({a: wc.home(a) for a in wc.arms})
    return dm, da, runs


def trajectory_collisions(workcell: Workcell, trajectory: Trajectory,
                          resolution: float = RESOLUTION) -> list[str]:
    """The collision part of :func:`check_trajectory` alone (its first colliding interval, or
    nothing), for a piece of a trajectory: :mod:`gmam_planner.trajectory.overlap` checks its candidates
    with it."""
    return _collisions(workcell, trajectory, list(workcell.arms), _arm_columns(workcell), resolution)


APPROACH_RANGE = 0.1  # m: closest_approach looks this far; an arm farther from every box is clear


@dataclass(frozen=True)
class _Sample:
    """One state :func:`_each_sample` visits: its time, the interval it lies in (i between
    points i-1 and i, 0 for the first point), the trajectory point it is (else None), the arms
    holding the object there, and whether the object moves there (in its interval; at a
    point, in either interval next to it)."""

    t: float
    interval: int
    point: int | None
    held: tuple[str, ...]
    moving: bool


def _each_sample(workcell, trajectory: Trajectory, resolution: float, look) -> None:
    """Set the workcell to the trajectory's first point and, per interval, to the samples the
    collision check looks at, then ``look(sample)`` (a :class:`_Sample`).  The object is placed
    where an arm holds it, hidden elsewhere: at a point where the trajectory has it, between
    points where the hand holding it across the interval has it (that hand's grasp at the
    interval's start, as the collision check has it).  Leaves the arms at home and the object
    hidden."""
    wc, tr = workcell, trajectory
    cols = _arm_columns(wc)
    P = np.asarray(tr.positions, dtype=float)
    holding = list(tr.holding) if tr.holding else [""] * len(P)
    # whether the object moves into point i (only a held object can: none is placed otherwise)
    moves = [False] + [bool(tr.holding) and _object_moves(tr, i) for i in range(1, len(P))] + [False]

    def at_point(i: int, t: float) -> None:
        wc.set_configs({a: P[i][cols[a]] for a in wc.arms})
        held = tuple(holder_arms(holding[i]))
        wc.set_object_pose(tr.object_pose(i) if held else None)
        look(_Sample(t, i, i, held, moves[i] or moves[i + 1]))

    try:
        if len(P):
            at_point(0, float(tr.times[0]))
        for i in range(1, len(P)):
            samples = interval_samples(P[i - 1], P[i], resolution)
            t0, t1 = float(tr.times[i - 1]), float(tr.times[i])
            carrier = _carriers(holding, i)
            start = tr.object_pose(i - 1)
            moving = bool(carrier) and moves[i]
            grasp = _grasps_at(wc, tr, P, cols, i - 1, carrier[:1])[carrier[0]] if moving else None
            for s, q in enumerate(samples, 1):
                t = t0 + (t1 - t0) * s / len(samples)
                if s == len(samples):  # the last sample is point i itself
                    at_point(i, t)
                    continue
                configs = {a: q[cols[a]] for a in wc.arms}
                wc.set_configs(configs)
                pose = None
                if carrier:
                    pose = wc.kinematics.object_pose_from_grasp(carrier[0], configs[carrier[0]],
                                                                grasp) if moving else start
                wc.set_object_pose(pose)
                look(_Sample(t, i, None, tuple(carrier), moving))
    finally:
        wc.set_configs({a: wc.home(a) for a in wc.arms})
        wc.set_object_pose(None)


def _closest_over(workcell, trajectory: Trajectory, resolution: float, measure
                  ) -> tuple[float, str, str, float] | None:
    """The least of ``measure(sample)`` (a (distance m, name, name) or None) over the samples
    :func:`_each_sample` visits, with the time of its sample appended."""
    best = None

    def look(sample: _Sample) -> None:
        nonlocal best
        found = measure(sample)
        if found is not None and (best is None or found[0] < best[0]):
            best = (*found, sample.t)

    _each_sample(workcell, trajectory, resolution, look)
    return best


def closest_approach(workcell: Workcell, trajectory: Trajectory, resolution: float = RESOLUTION,
                     within: float = APPROACH_RANGE) -> tuple[float, str, str, float] | None:
    """How close the arms and the carried object come to the cell's obstacle boxes (the boxes
    themselves): the least exact distance, as (distance m, link or ``object``, obstacle, time
    s); None when nothing comes within ``within`` m.  The arms at the trajectory's first point
    and, per interval, at the samples the collision check looks at; the object at those samples
    where an arm holds it, not against a top face it is above (where it is picked or placed, as
    ``collision.clearance`` has it).  What a real cell's margin is judged by (``gmam check``)."""
    wc = workcell
    return _closest_over(wc, trajectory, resolution,
                         lambda sample: wc.distances.closest_obstacle(within, carried=bool(sample.held)))


def closest_arm_approach(workcell: Workcell, trajectory: Trajectory, resolution: float = RESOLUTION,
                         within: float = APPROACH_RANGE, arms: bool = True, carried: bool = True
                         ) -> tuple[float, str, str, float] | None:
    """How close the arms come to each other and a carried object to the arms that do not
    hold it (what ``collision.arm_clearance`` keeps): the least exact distance between links
    of two different arms (``arms``), or between the object and such a link (``carried``), as
    (distance m, link or ``object``, link, time s), at the samples :func:`closest_approach`
    looks at (the object at those of a carry, and at the points it moves to or from); None when
    nothing comes within ``within`` m.  The hands of two arms that both hold the object at
    either end of an interval (a handoff) are not counted against each other there: they hold
    it together.  An object standing still is not measured: an arm approaches it to grasp it."""
    wc, tr = workcell, trajectory

    def measure(sample: _Sample) -> tuple[float, str, str] | None:
        found = None
        if arms:
            handing: set[str] = set()
            if tr.holding:
                i = sample.interval
                holders = [set(holder_arms(tr.holding[k])) for k in ((i,) if i == 0 else (i - 1, i))]
                if any(len(h) > 1 for h in holders):
                    handing = set().union(*holders)
            found = wc.distances.closest_between_arms(within, handing)
        if carried and sample.held and sample.moving:
            near = wc.distances.closest_object_to_arms(within, list(sample.held))
            if near is not None and (found is None or near[0] < found[0]):
                found = near
        return found

    return _closest_over(wc, tr, resolution, measure)


def closest_body_approach(workcell: Workcell, trajectory: Trajectory, resolution: float = RESOLUTION,
                          within: float = APPROACH_RANGE) -> tuple[float, str, str, float] | None:
    """How close the arms and the carried object come to the robots' bodies (torso, pedestal,
    head, an arm the cell does not use; what ``collision.arm_clearance`` also keeps): the least
    exact distance, as (distance m, link or ``object``, body part, time s), at the samples
    :func:`closest_approach` looks at (the object where an arm holds it); None when nothing
    comes within ``within`` m.  Pairs the robot's SRDF never checks (a shoulder mounted inside
    the torso) do not count."""
    wc = workcell
    return _closest_over(wc, trajectory, resolution,
                         lambda sample: wc.distances.closest_to_bodies(within, carried=bool(sample.held)))


def _grasps_at(wc, tr: Trajectory, P: np.ndarray, cols: dict, i: int, arms) -> dict[str, Pose]:
    """Each of ``arms``' grasp frame in the object's frame at point ``i`` (the trajectory's
    object pose there), by forward kinematics; the arms are left at that point."""
    inv = tr.object_pose(i).inverse()
    return {a: inv * wc.kinematics.fk(a, P[i, cols[a]]) for a in arms}


def _arm_columns(workcell) -> dict[str, slice]:
    """Each arm's columns of a trajectory's positions (arms in cell order, all with one dof)."""
    dof = len(workcell.joint_names(workcell.arms[0]))
    return {a: slice(i * dof, (i + 1) * dof) for i, a in enumerate(workcell.arms)}


def mismatch(got: list[str], expected: list[str]) -> str:
    """Where two joint name lists first differ."""
    for i, (a, b) in enumerate(zip(got, expected)):
        if a != b:
            return f"joint {i} is {a!r}, the cell's is {b!r}"
    return f"{len(got)} joints, the cell has {len(expected)}"


def _collisions(wc, tr: Trajectory, arms: list[str], cols: dict, resolution: float) -> list[str]:
    P = np.asarray(tr.positions, dtype=float)
    try:
        for i in range(1, len(tr.times)):
            before, after = holder_arms(tr.holding[i - 1]), holder_arms(tr.holding[i])
            qa, qb = P[i - 1], P[i]
            pa = tr.object_pose(i - 1)
            carried = _object_moves(tr, i)
            holders = before if before == after else sorted(set(before) | set(after))
            grasps = _grasps_at(wc, tr, P, cols, i - 1, holders)
            carrier = _carriers(tr.holding, i)
            if carried and not carrier:
                return [f"the object moves between points {i - 1} and {i} with no arm holding it throughout"]
            for q in interval_samples(qa, qb, resolution):
                configs = {a: q[cols[a]] for a in arms}
                pose = pa
                if carried:
                    wc.set_configs(configs)
                    pose = wc.kinematics.object_pose_from_grasp(carrier[0], configs[carrier[0]],
                                                                grasps[carrier[0]])
                if not wc.state_valid(configs, pose, {a: grasps[a] for a in holders} or None,
                                      object_moves=carried):
                    pairs = "; ".join(f"{p[0]} with {p[1]} ({-p[2] * 1000:.1f} mm deep)"
                                      for p in wc.colliding_pairs()[:3])
                    if not pairs:
                        pairs = _margin_broken(wc, holders, carried)
                    return [f"collision between points {i - 1} and {i} "
                            f"({tr.times[i - 1]:.2f}-{tr.times[i]:.2f} s): "
                            f"{pairs or 'contact'}"]
    finally:
        wc.set_configs({a: wc.home(a) for a in arms})
    return []


def _carriers(holding, i: int) -> list[str]:
    """The arms holding the object across the interval between points i-1 and i (at both
    ends): the ones that can carry it there."""
    after = holder_arms(holding[i])
    return [a for a in holder_arms(holding[i - 1]) if a in after]


def _object_moves(tr: Trajectory, i: int) -> bool:
    """Whether the object moves between trajectory points i-1 and i (it is carried there)."""
    a, b = tr.object_pose(i - 1), tr.object_pose(i)
    return a.distance(b) > 1e-9 or a.angle(b) > 1e-9


def _margin_broken(wc, holders: list[str], carried: bool) -> str:
    """Which margin a state without contacts breaks (``collision.clearance`` from an obstacle
    box, ``collision.arm_clearance`` between arms, from a body, or of a carried object from an
    arm not holding it), named with the two things and their distance; '' when none is found."""
    from ..world.collision import CONTACT_TOLERANCE
    near = wc.distances.closest_obstacle(wc.clearance, carried=bool(holders)) if wc.clearance else None
    if near is not None and near[0] < wc.clearance - CONTACT_TOLERANCE:
        return (f"{near[1]} with {near[2]} {near[0] * 1000:.1f} mm apart, closer than "
                f"collision.clearance {wc.clearance * 1000:.1f} mm")
    if wc.arm_clearance:
        near = (wc.distances.closest_between_arms(wc.arm_clearance, holders)
                or wc.distances.closest_to_bodies(wc.arm_clearance, carried=bool(holders))
                or (wc.distances.closest_object_to_arms(wc.arm_clearance, holders) if carried else None))
        if near is not None:
            return (f"{near[1]} with {near[2]} {near[0] * 1000:.1f} mm apart, closer than "
                    f"collision.arm_clearance {wc.arm_clearance * 1000:.1f} mm")
    return ""


__all__ = ["APPROACH_RANGE", "RESOLUTION", "check_resolution", "check_trajectory", "closest_approach",
           "closest_arm_approach", "closest_body_approach", "grasp_deviation", "mismatch",
           "trajectory_collisions"]
