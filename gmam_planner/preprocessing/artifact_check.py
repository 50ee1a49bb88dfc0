"""Whether received artifacts fit the cell they claim to be for.

The planner node takes its artifacts from three topics; a message with the right cell hash
but other contents (another tool's, a damaged recording replayed) must not replace a working
planner: built on it, every query would fail with a pybullet or numpy error, or plan over
wrong data.  :func:`artifact_problem` says what does not fit, naming the part (the message)
and the field, before a planner is built.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np

from ..cell.model import ARM_JOINTS, Cell
from .artifacts import ArmGrasp, Artifacts

Part = str  # "artifacts", "roadmaps" or "heuristic": the message a problem is in


def _configuration(where: str, q: np.ndarray) -> str | None:
    q = np.asarray(q, dtype=float)
    if q.shape != (len(ARM_JOINTS),):
        return f"{where}: {q.size} joint positions, expected {len(ARM_JOINTS)}"
    if not np.all(np.isfinite(q)):
        return f"{where}: joint positions not all finite"
    return None


def _finite_pose(where: str, pose) -> str | None:
    if not (np.all(np.isfinite(pose.position)) and np.all(np.isfinite(pose.orientation))):
        return f"{where}: pose not finite"
    return None


def _grasps(where: str, grasps: Iterable[ArmGrasp], cell: Cell, n_grasps: int) -> str | None:
    for ag in grasps:
        if ag.arm not in cell.arm_bindings:
            return f"{where}: arm {ag.arm!r} is not one of {', '.join(cell.arms)}"
        if not 0 <= ag.grasp < n_grasps:
            return f"{where}: grasp {ag.grasp} of {n_grasps}"
        problem = _configuration(f"{where} ({ag.arm})", ag.q)
        if problem:
            return problem
    return None


def _artifacts_problem(a: Artifacts, cell: Cell) -> str | None:
    for arm in cell.arms:
        if arm not in a.home:
            return f"home: no configuration of arm {arm}"
        problem = _configuration(f"home of {arm}", a.home[arm])
        if problem:
            return problem
    for g in a.grasps:
        problem = _finite_pose(f"grasp {g.index}", g.gripper_in_object)
        if problem:
            return problem
    for sp in a.stable_poses:
        problem = _finite_pose(f"stable pose {sp.index}", sp.pose) or _grasps(
            f"stable pose {sp.index}", [ag for ags in sp.grasps.values() for ag in ags], cell, len(a.grasps))
        if problem:
            return problem
    for h in a.handoffs:
        problem = _finite_pose(f"handoff {h.index}", h.pose) or _grasps(
            f"handoff {h.index}", (*h.first, *h.second), cell, len(a.grasps))
        if problem:
            return problem
    return None


def _roadmaps_problem(a: Artifacts, cell: Cell) -> str | None:
    for arm in cell.arms:
        rm = a.roadmaps.get(arm)
        if rm is None:
            return f"no roadmap of arm {arm}"
        v, e, c = np.asarray(rm.vertices), np.asarray(rm.edges), np.asarray(rm.costs)
        if v.ndim != 2 or v.shape[1] != len(ARM_JOINTS) or not np.all(np.isfinite(v)):
            return f"roadmap {arm}: vertices of shape {v.shape}, expected (N, {len(ARM_JOINTS)}) and finite"
        if list(rm.joint_names) != cell.joint_names(arm):
            return f"roadmap {arm}: joint_names {list(rm.joint_names)[:2]}..., expected " \
                   f"{cell.joint_names(arm)[:2]}..."
        if e.size and (e.ndim != 2 or e.shape[1] != 2 or e.min() < 0 or e.max() >= len(v)):
            return f"roadmap {arm}: edges must join two of its {len(v)} vertices"
        if c.shape != (len(e),) or not np.all(np.isfinite(c)) or (c.size and c.min() < 0):
            return f"roadmap {arm}: {c.size} edge costs for {len(e)} edges, expected finite and >= 0"
    return None


def _heuristic_problem(a: Artifacts, state_names: Iterable[str]) -> str | None:
    h = a.heuristic
    if h is None:
        return None
    expected = sorted(state_names)
    if sorted(h.state_names) != expected:
        return f"heuristic: states {sorted(h.state_names)[:3]}..., expected the automaton's {expected[:3]}..."
    costs = np.asarray(h.costs, dtype=float)
    if np.any(costs[~np.isnan(costs)] < 0):
        return "heuristic: negative costs (NaN is 'not connected')"
    return None


def artifact_problem(artifacts: Artifacts, cell: Cell, state_names: Iterable[str]) -> tuple[Part, str] | None:
    """The first thing in ``artifacts`` that does not fit ``cell`` (and its automaton's
    ``state_names``), with the part it is in; None when they fit."""
    for part, problem in (("artifacts", _artifacts_problem(artifacts, cell)),
                          ("roadmaps", _roadmaps_problem(artifacts, cell)),
                          ("heuristic", _heuristic_problem(artifacts, state_names))):
        if problem:
            return part, problem
    return None


__all__ = ["artifact_problem"]
