"""Helpers of the workcell tests: grasp-frame orientations, whether an arm can grasp an object
somewhere, and object centres on a surface (the shipped cells' object and stable poses)."""
from __future__ import annotations

import numpy as np

from gmam_planner.cell.geometry import Pose, matrix_to_quat
from gmam_planner.world.workcell import Workcell

OBJ_HALF_H = 0.07
STABLE_Z = OBJ_HALF_H + 0.002  # stable poses 2 mm above the surface


def top_grasp(yaw: float = 0.0) -> np.ndarray:
    """Grasp frame orientation approaching straight down."""
    c, s = np.cos(yaw), np.sin(yaw)
    return matrix_to_quat(np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]]))


def side_grasp(angle: float) -> np.ndarray:
    """Grasp frame orientation approaching horizontally along ``angle``."""
    z = np.array([np.cos(angle), np.sin(angle), 0.0])
    y = np.array([-np.sin(angle), np.cos(angle), 0.0])
    return matrix_to_quat(np.column_stack([np.cross(y, z), y, z]))


ORIENTATIONS = [("top", top_grasp(0.0)), ("top", top_grasp(np.pi / 2))] + \
    [("side", side_grasp(a)) for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]


def can_grasp(wc: Workcell, arm: str, centre, rng, restarts: int = 2) -> bool:
    """Some top or side grasp of an object centred at ``centre`` has a collision-free IK."""
    for kind, q in ORIENTATIONS:
        pos = np.asarray(centre, float) + ([0, 0, 0.04] if kind == "top" else [0, 0, 0])
        if wc.kinematics.ik(arm, Pose.of(pos, q), rng, restarts=restarts) is not None:
            return True
    return False


def surface_points(wc: Workcell, name: str, inset: float = 0.05,
                   n: int = 9) -> list[tuple[float, float, float]]:
    """Object centres of stable poses on a surface: a 3 x 3 grid (n = 9) or corners + centre (n = 5)."""
    b = wc.cell.obstacle(name)
    grid = [(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    if n == 5:
        grid = [(dx, dy) for dx, dy in grid if dx * dy != 0 or dx == dy == 0]
    return [(b.position[0] + dx * (b.size[0] / 2 - inset), b.position[1] + dy * (b.size[1] / 2 - inset),
             b.top + STABLE_Z) for dx, dy in grid]
