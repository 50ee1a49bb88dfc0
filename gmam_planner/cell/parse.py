"""A cell parsed from its ROS 2 parameters: every check of a cell file's values, each error
naming the parameter and the offending value."""
from __future__ import annotations

import difflib
from dataclasses import fields
from pathlib import Path

from .model import (
    ARM_JOINTS,
    ARM_SIDES,
    CHECK_RESOLUTION_RANGE,
    MAX_ARM_CLEARANCE,
    MAX_CHILD_CANDIDATES,
    MAX_CLEARANCE,
    MAX_GOAL_TOLERANCE,
    MAX_GRIPPER_TIME,
    MAX_JOBS,
    MAX_TIMEOUT,
    MIN_ACCELERATION,
    MIN_VELOCITY_SCALING,
    ROBOT_MODELS,
    ROBOT_NAME,
    ROS_OWNED,
    ROS_OWNED_PREFIXES,
    ArmBinding,
    ArmSet,
    Box,
    Cell,
    ObjectSpec,
    PlannerParams,
    PreprocessingParams,
    Robot,
    SigEdge,
    expand_path,
)
from .params import (
    ParameterError,
    Params,
    get_bool,
    get_float,
    get_int,
    get_str,
    get_str_list,
    get_vector,
    load_params_file,
)


def parse_arm_set(text: str, arms: tuple[str, ...], k: int, name: str, edge: str) -> ArmSet:
    members = text.split("+")
    if any(not m.strip() for m in members):
        raise ParameterError(name, edge, f"malformed arm set '{text}' (arm names joined by '+')")
    members = [m.strip() for m in members]
    for m in members:
        if m not in arms:
            raise ParameterError(name, edge, f"unknown arm '{m}' (arms are {', '.join(arms)})")
    if len(set(members)) != len(members):
        raise ParameterError(name, edge, f"arm repeated in set '{text}'")
    if len(members) != k:
        raise ParameterError(name, edge, f"set '{text}' has {len(members)} arms, k = {k}")
    return tuple(a for a in arms if a in members)


def parse_sig(params: Params, name: str, arms: tuple[str, ...], k: int) -> tuple[SigEdge, ...] | None:
    raw = get_str_list(params, name, default=None, allow_empty_marker=True)
    if raw is None:
        return None
    edges: list[SigEdge] = []
    seen: set[frozenset[ArmSet]] = set()
    for text in raw:
        parts = text.split(":")
        if len(parts) != 2 or not parts[0].strip() or not parts[1].strip():
            raise ParameterError(name, text,
                                 "malformed edge, expected 'U:V' with U, V arm sets like 'a' or 'a+b'")
        u = parse_arm_set(parts[0], arms, k, name, text)
        v = parse_arm_set(parts[1], arms, k, name, text)
        if u == v:
            raise ParameterError(name, text, "self-loop: both ends are the same arm set")
        key = frozenset((u, v))
        if key in seen:
            raise ParameterError(name, text, "edge listed twice")
        seen.add(key)
        edges.append((u, v))
    return tuple(edges)


def parse_arms(params: Params) -> tuple[tuple[str, ...], int]:
    arms = get_str_list(params, "arms")
    if not arms:
        raise ParameterError("arms", arms, "at least one arm is required")
    for arm in arms:
        if not arm or any(c in arm for c in "+: "):
            raise ParameterError("arms", arms,
                                 f"arm name '{arm}' must be non-empty without '+', ':' or spaces")
    if len(set(arms)) != len(arms):
        raise ParameterError("arms", arms, "arm names must be unique")
    k = get_int(params, "k", lo=1, hi=len(arms))
    return tuple(arms), k


def _parse_robots(params: Params) -> tuple[Robot, ...]:
    names = get_str_list(params, "robots", default=None)
    if not names:
        return ()
    robots = []
    for name in names:
        if not ROBOT_NAME.match(name):
            raise ParameterError("robots", names, f"robot name '{name}' must be a ROS name token: a letter, "
                                                  "then letters, digits or '_'")
        model = get_str(params, f"robot.{name}.model", default="baxter", choices=ROBOT_MODELS)
        base = get_vector(params, f"robot.{name}.base", length=4)
        robots.append(Robot(name, model, tuple(base)))  # type: ignore[arg-type]
    if len({r.name for r in robots}) != len(robots):
        raise ParameterError("robots", names, "robot names must be unique")
    return tuple(robots)


def _parse_bindings(params: Params, arms: tuple[str, ...], robots: tuple[Robot, ...]) -> dict[str,
                                                                                              ArmBinding]:
    robot_names = {r.name for r in robots}
    bindings: dict[str, ArmBinding] = {}
    for arm in arms:
        name = f"arm.{arm}"
        text = get_str(params, name)
        robot, _, side = text.partition("/")
        if robot not in robot_names:
            raise ParameterError(name, text,
                                 f"unknown robot '{robot}' (robots are {', '.join(sorted(robot_names))})")
        if side not in ARM_SIDES:
            raise ParameterError(name, text, "expected '<robot>/left' or '<robot>/right'")
        binding = ArmBinding(robot, side)
        if binding in bindings.values():
            raise ParameterError(name, text, "this robot arm is already bound to another arm name")
        bindings[arm] = binding
    return bindings


def _parse_obstacles(params: Params) -> tuple[Box, ...]:
    names = get_str_list(params, "obstacles", default=[""], allow_empty_marker=True) or []
    boxes = []
    for name in names:
        color = get_vector(params, f"obstacle.{name}.color", length=4, default=[0.6, 0.6, 0.6, 1.0])
        if not all(0.0 <= c <= 1.0 for c in color):
            raise ParameterError(f"obstacle.{name}.color", color, "RGBA values must be in [0, 1]")
        boxes.append(Box(
            name,
            tuple(get_vector(params, f"obstacle.{name}.size", length=3, positive=True)),  # type: ignore[arg-type]
            tuple(get_vector(params, f"obstacle.{name}.position", length=3)),  # type: ignore[arg-type]
            get_float(params, f"obstacle.{name}.yaw", default=0.0),
            tuple(color),  # type: ignore[arg-type]
        ))
    if len({b.name for b in boxes}) != len(boxes):
        raise ParameterError("obstacles", names, "obstacle names must be unique")
    return tuple(boxes)


def _parse_surfaces(params: Params, role: str, obstacles: tuple[Box, ...], required: bool) -> tuple[str, ...]:
    name = f"surfaces.{role}"
    surfaces = get_str_list(params, name, default=None if required else [""], allow_empty_marker=True)
    if surfaces is None or (required and not surfaces):
        raise ParameterError(name, surfaces, "at least one support surface (an obstacle name) is required")
    known = {b.name for b in obstacles}
    for s in surfaces:
        if s not in known:
            raise ParameterError(name, surfaces,
                                 f"'{s}' is not an obstacle (obstacles are {', '.join(sorted(known))})")
    return tuple(surfaces)


def _parse_preprocessing(params: Params) -> PreprocessingParams:
    d = PreprocessingParams()
    p = "preprocessing."
    return PreprocessingParams(
        seed=get_int(params, p + "seed", d.seed, lo=0),
        stable_poses_per_surface=get_int(params, p + "stable_poses_per_surface", d.stable_poses_per_surface,
                                         lo=1, hi=1000),
        grasps_per_pose=get_int(params, p + "grasps_per_pose", d.grasps_per_pose, lo=1, hi=100),
        handoffs_per_edge=get_int(params, p + "handoffs_per_edge", d.handoffs_per_edge, lo=1, hi=1000),
        roadmap_milestones=get_int(params, p + "roadmap_milestones", d.roadmap_milestones, lo=10, hi=200000),
        ik_restarts=get_int(params, p + "ik_restarts", d.ik_restarts, lo=1, hi=1000),
        cache_dir=get_dir(params, p + "cache_dir", d.cache_dir),
        jobs=get_int(params, p + "jobs", d.jobs, lo=1, hi=MAX_JOBS),
    )


def get_dir(params: Params, name: str, default: str) -> str:
    """A directory parameter, as written (``~`` is expanded where it is used): non-empty, its
    ``~user`` known, not an existing file and not under one, so that nothing fails only when
    it is written.  Nothing is created here (every node and the CLI read the cell): where it is
    written, it is probed (:func:`gmam_planner.bags.names.writable_bag_dir`)."""
    text = get_str(params, name, default)
    if not text.strip():
        raise ParameterError(name, text, "must name a directory")
    try:
        path = expand_path(text)
    except RuntimeError as exc:  # '~nosuchuser': pathlib cannot find that home
        raise ParameterError(name, text, f"cannot expand '~': {exc}") from None
    if path.exists() and not path.is_dir():
        raise ParameterError(name, text, "exists and is not a directory")
    for above in path.absolute().parents:
        if above.exists():
            if not above.is_dir():  # mkdir would fail there, saying only "Not a directory"
                raise ParameterError(name, text, f"cannot write there: {above} is a file, not a directory")
            break
    return text


def _parse_planner(params: Params) -> PlannerParams:
    d = PlannerParams()
    return PlannerParams(
        timeout=get_float(params, "planner.timeout", d.timeout, lo=0.0, lo_open=True, hi=MAX_TIMEOUT),
        goal_tolerance=get_float(params, "planner.goal_tolerance", d.goal_tolerance, lo=0.0, lo_open=True,
                                 hi=MAX_GOAL_TOLERANCE),
        bag_dir=get_dir(params, "planner.bag_dir", d.bag_dir),
        warm_up=get_bool(params, "planner.warm_up", d.warm_up),
        velocity_scaling=get_float(params, "planner.velocity_scaling", d.velocity_scaling,
                                   lo=MIN_VELOCITY_SCALING,
                                   hi=1.0),
        max_acceleration=_parse_max_acceleration(params),
        gripper_time=get_float(params, "planner.gripper_time", d.gripper_time, lo=0.0, hi=MAX_GRIPPER_TIME),
        check_resolution=get_float(params, "planner.check_resolution", d.check_resolution,
                                   lo=CHECK_RESOLUTION_RANGE[0], hi=CHECK_RESOLUTION_RANGE[1]),
        planning_time=get_float(params, "planner.planning_time", d.planning_time, lo=0.0, hi=MAX_TIMEOUT),
        overlap_motions=get_bool(params, "planner.overlap_motions", d.overlap_motions),
        lazy_search=get_bool(params, "planner.lazy_search", d.lazy_search),
        child_candidates=get_int(params, "planner.child_candidates", d.child_candidates, lo=1,
                                 hi=MAX_CHILD_CANDIDATES),
    )


def _parse_max_acceleration(params: Params) -> tuple[float, ...] | None:
    """``planner.max_acceleration``: one value for every joint, or one per joint s0..w2;
    ``[0.0]`` or absent means no limit (the paper's timing)."""
    name = "planner.max_acceleration"
    if name not in params:
        return None
    value = params[name]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    values = get_vector({name: value}, name)
    if values == [0.0]:
        return None
    if len(values) not in (1, len(ARM_JOINTS)):
        raise ParameterError(name, params[name], f"expected 1 value or {len(ARM_JOINTS)} (joints "
                                                 f"{' '.join(ARM_JOINTS)}), got {len(values)}")
    if not all(v >= MIN_ACCELERATION for v in values):
        raise ParameterError(name, params[name], f"accelerations must be >= {MIN_ACCELERATION} rad/s^2 "
                                                 "([0.0] = no limit)")
    return tuple(values * len(ARM_JOINTS) if len(values) == 1 else values)


def known_names(arms: tuple[str, ...], robots: tuple[str, ...], obstacles: tuple[str, ...]) -> list[str]:
    """Every parameter name a cell with these arms, robots and obstacles may set."""
    names = ["cell.name", "arms", "k", "sig_s", "sig_h", "robots", "obstacles", "object.size",
             "object.mass", "surfaces.start", "surfaces.goal", "surfaces.other", "collision.clearance",
             "collision.arm_clearance"]
    names += [f"preprocessing.{f.name}" for f in fields(PreprocessingParams)]
    names += [f"planner.{f.name}" for f in fields(PlannerParams)]
    names += [f"robot.{r}.{key}" for r in robots for key in ("model", "base")]
    names += [f"arm.{a}" for a in arms]
    names += [f"obstacle.{o}.{key}" for o in obstacles for key in ("size", "position", "yaw", "color")]
    return names


def check_names(params: Params, arms: tuple[str, ...], robots: tuple[str, ...] = (),
                obstacles: tuple[str, ...] = ()) -> None:
    """Reject a parameter the cell does not read, so a misspelt name fails at start-up
    instead of silently leaving its default in place."""
    known = set(known_names(arms, robots, obstacles))
    for name in sorted(params):
        if name in known or name in ROS_OWNED or name.startswith(ROS_OWNED_PREFIXES):
            continue
        reason = "unknown parameter"
        head, _, rest = name.partition(".")
        listed = {"robot": ("robots", robots), "arm": ("arms", arms), "obstacle": ("obstacles", obstacles)}
        entity = rest.split(".")[0]
        close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.75)
        if head in listed and entity and entity not in listed[head][1]:
            reason += f": '{entity}' is not listed in '{listed[head][0]}'"
        elif close:
            reason += f" (did you mean '{close[0]}'?)"
        raise ParameterError(name, params[name], reason)


def cell_from_params(params: Params, require_geometry: bool = False) -> Cell:
    """Validate a flat parameter dict and build the :class:`Cell`.

    The automaton part (``arms``, ``k``, ``sig_s``, ``sig_h``) is always required; the
    geometry (``robots`` ...) only with ``require_geometry``.  A name the cell does not read
    is an error (:func:`check_names`).
    """
    arms, k = parse_arms(params)
    sig_s = parse_sig(params, "sig_s", arms, k)
    sig_h = parse_sig(params, "sig_h", arms, k)
    name = get_str(params, "cell.name", default="cell")
    robots = _parse_robots(params)
    if require_geometry and not robots:
        raise ParameterError("robots", params.get("robots"), "the cell needs at least one robot for planning")
    if not robots:
        check_names(params, arms, (), tuple(get_str_list(params, "obstacles", default=[""],
                                                         allow_empty_marker=True) or []))
        return Cell(name, arms, k, sig_s, sig_h, params=dict(params))
    bindings = _parse_bindings(params, arms, robots)
    obstacles = _parse_obstacles(params)
    check_names(params, arms, tuple(r.name for r in robots), tuple(b.name for b in obstacles))
    size = get_vector(params, "object.size", length=3, positive=True)
    mass = get_float(params, "object.mass", default=0.5, lo=0.0, lo_open=True)
    return Cell(
        name, arms, k, sig_s, sig_h, robots, bindings, obstacles, ObjectSpec(tuple(size), mass),  # type: ignore[arg-type]
        _parse_surfaces(params, "start", obstacles, True),
        _parse_surfaces(params, "goal", obstacles, True),
        _parse_surfaces(params, "other", obstacles, False),
        _parse_preprocessing(params), _parse_planner(params),
        get_float(params, "collision.clearance", 0.0, lo=0.0, hi=MAX_CLEARANCE),
        get_float(params, "collision.arm_clearance", 0.0, lo=0.0, hi=MAX_ARM_CLEARANCE), params=dict(params),
    )


def load_cell(path: str | Path, require_geometry: bool = False) -> Cell:
    return cell_from_params(load_params_file(path), require_geometry=require_geometry)

__all__ = ["cell_from_params", "check_names", "get_dir", "known_names", "load_cell", "parse_arm_set",
           "parse_arms",
           "parse_sig"]
