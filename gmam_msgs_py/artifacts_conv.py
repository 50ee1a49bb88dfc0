"""Converters between :class:`gmam_planner.artifacts.Artifacts` and the live rclpy messages.

``Artifacts`` <-> (``gmam_msgs/Artifacts``, ``gmam_msgs/RoadmapArray``, ``gmam_msgs/Heuristic``):

* grasps: one ``geometry_msgs/Pose`` per grasp, the list position is the grasp index;
* a stable pose's ``grasps`` dict (arm -> [ArmGrasp]) is flattened to ``ArmConfiguration[]``
  in dict order and regrouped by arm (order kept) on the way back;
* a handoff's ``state`` is its automaton state name ``U|V`` (``a+b|c+d``), from which the two
  arm sets are recovered;
* ``home`` is one ``ArmConfiguration`` per arm with ``grasp = -1``;
* roadmaps: vertices (N, dof) row-major, edges (M, 2) as uint32 pairs, costs (M,);
* heuristic: costs (n, n) row-major, NaN = unknown.

Big arrays go through ``array.array`` made from the numpy buffer (no per-element Python work):
a 2000 x 7 roadmap converts in well under a millisecond each way (see test/msgs/test_artifacts_conv.py).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from gmam_planner.preprocessing.artifacts import (
    ArmGrasp,
    Artifacts,
    Grasp,
    Handoff,
    Heuristic,
    Roadmap,
    StablePose,
)

from .plan_conv import float64_array, pose_to_msg, raw_pose_from_msg, to_numpy, uint32_array


def _handoff_name(sets) -> str:
    return "|".join("+".join(s) for s in sets)


def _parse_handoff_name(name: str):
    parts = name.split("|")
    if len(parts) != 2 or not all(parts):
        raise ValueError(f"handoff state name {name!r} is not 'U|V'")
    return tuple(tuple(p.split("+")) for p in parts)


def arm_config_to_msg(arm: str, q: np.ndarray, grasp: int = -1) -> Any:
    from gmam_msgs.msg import ArmConfiguration
    return ArmConfiguration(arm=arm, positions=float64_array(q), grasp=int(grasp))


def arm_grasp_to_msg(g: ArmGrasp) -> Any:
    return arm_config_to_msg(g.arm, g.q, g.grasp)


def arm_grasp_from_msg(msg: Any) -> ArmGrasp:
    return ArmGrasp(msg.arm, int(msg.grasp), to_numpy(msg.positions))


def roadmap_to_msg(r: Roadmap) -> Any:
    from gmam_msgs.msg import Roadmap as Msg
    vertices = np.asarray(r.vertices, dtype=np.float64)
    edges = np.asarray(r.edges).reshape(-1, 2)
    costs = np.asarray(r.costs, dtype=np.float64).ravel()
    if len(costs) != len(edges):
        raise ValueError(f"roadmap {r.arm}: {len(edges)} edges but {len(costs)} costs")
    msg = Msg(arm=r.arm, joint_names=list(r.joint_names), dof=int(vertices.shape[1]))
    msg.vertices = float64_array(vertices)
    msg.edges = uint32_array(edges)
    msg.edge_costs = float64_array(costs)
    return msg


def roadmap_from_msg(msg: Any) -> Roadmap:
    dof = int(msg.dof)
    vertices = to_numpy(msg.vertices)
    if dof <= 0 or len(vertices) % dof:
        raise ValueError(f"roadmap {msg.arm}: {len(vertices)} vertex values not a multiple of dof {dof}")
    edges = to_numpy(msg.edges, np.uint32).astype(np.int64)
    if len(edges) % 2:
        raise ValueError(f"roadmap {msg.arm}: odd number of edge indices")
    costs = to_numpy(msg.edge_costs)
    return Roadmap(msg.arm, list(msg.joint_names), vertices.reshape(-1, dof), edges.reshape(-1, 2), costs)


def heuristic_to_msg(h: Heuristic, cell_hash: str = "") -> Any:
    from gmam_msgs.msg import Heuristic as Msg
    costs = np.asarray(h.costs, dtype=np.float64)
    n = len(h.state_names)
    if costs.shape != (n, n):
        raise ValueError(f"heuristic costs {costs.shape} for {n} states")
    msg = Msg(cell_hash=cell_hash, state_names=list(h.state_names))
    msg.costs = float64_array(costs)
    return msg


def heuristic_from_msg(msg: Any) -> Heuristic:
    n = len(msg.state_names)
    costs = to_numpy(msg.costs)
    if len(costs) != n * n:
        raise ValueError(f"heuristic has {len(costs)} costs for {n} states")
    return Heuristic(list(msg.state_names), costs.reshape(n, n))


def artifacts_to_msgs(a: Artifacts) -> tuple[Any, Any, Any | None]:
    """(``gmam_msgs/Artifacts``, ``gmam_msgs/RoadmapArray``, ``gmam_msgs/Heuristic`` or None)."""
    from gmam_msgs.msg import Artifacts as ArtifactsMsg
    from gmam_msgs.msg import Handoff as HandoffMsg
    from gmam_msgs.msg import RoadmapArray
    from gmam_msgs.msg import StablePose as StablePoseMsg
    msg = ArtifactsMsg(cell_hash=a.cell_hash)
    msg.grasps = [pose_to_msg(g.gripper_in_object) for g in a.grasps]
    msg.stable_poses = [
        StablePoseMsg(surface=sp.surface, pose=pose_to_msg(sp.pose),
                      grasps=[arm_grasp_to_msg(g) for gs in sp.grasps.values() for g in gs])
        for sp in a.stable_poses]
    msg.handoffs = [
        HandoffMsg(state=_handoff_name(h.sets), pose=pose_to_msg(h.pose),
                   first=[arm_grasp_to_msg(g) for g in h.first], second=[arm_grasp_to_msg(g)
                                                                         for g in h.second])
        for h in a.handoffs]
    msg.home = [arm_config_to_msg(arm, q) for arm, q in a.home.items()]
    roadmaps = RoadmapArray(cell_hash=a.cell_hash, roadmaps=[roadmap_to_msg(r) for r in a.roadmaps.values()])
    heuristic = heuristic_to_msg(a.heuristic, a.cell_hash) if a.heuristic is not None else None
    return msg, roadmaps, heuristic


def artifacts_from_msgs(msg: Any, roadmaps: Any | None = None, heuristic: Any | None = None,
                        check_hash: bool = True) -> Artifacts:
    """Rebuild :class:`Artifacts`; with ``check_hash`` the roadmaps and heuristic must come from
    the same cell (equal non-empty ``cell_hash``) or a ``ValueError`` names the mismatch."""
    for part, name in ((roadmaps, "RoadmapArray"), (heuristic, "Heuristic")):
        if check_hash and part is not None and part.cell_hash and msg.cell_hash \
                and part.cell_hash != msg.cell_hash:
            raise ValueError(f"{name} cell_hash {part.cell_hash[:12]} != Artifacts cell_hash "
                             f"{msg.cell_hash[:12]}")
    grasps = [Grasp(i, raw_pose_from_msg(p)) for i, p in enumerate(msg.grasps)]
    stable_poses = []
    for i, sp in enumerate(msg.stable_poses):
        by_arm: dict[str, list[ArmGrasp]] = {}
        for g in sp.grasps:
            by_arm.setdefault(g.arm, []).append(arm_grasp_from_msg(g))
        stable_poses.append(StablePose(i, sp.surface, raw_pose_from_msg(sp.pose), by_arm))
    handoffs = []
    for i, h in enumerate(msg.handoffs):
        sets = _parse_handoff_name(h.state)
        handoffs.append(Handoff(i, sets, raw_pose_from_msg(h.pose),  # type: ignore[arg-type]
                                tuple(arm_grasp_from_msg(g) for g in h.first),
                                tuple(arm_grasp_from_msg(g) for g in h.second)))
    home = {c.arm: to_numpy(c.positions) for c in msg.home}
    rms = {r.arm: roadmap_from_msg(r) for r in roadmaps.roadmaps} if roadmaps is not None else {}
    heur = heuristic_from_msg(heuristic) if heuristic is not None else None
    return Artifacts(msg.cell_hash, grasps, stable_poses, handoffs, home, rms, heur)


__all__ = [
    "arm_config_to_msg", "arm_grasp_from_msg", "arm_grasp_to_msg", "artifacts_from_msgs",
    "artifacts_to_msgs", "heuristic_from_msg", "heuristic_to_msg", "roadmap_from_msg", "roadmap_to_msg",
]
