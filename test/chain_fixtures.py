"""Helpers of the closed-chain tests and benchmark: the Shelves Baxter carrying a bar with both
hands (grasped top-down 0.2 m either side of its centre, in front of the robot), cells with
boxes added, both arms' IK at a bar pose, and the grasps measured by FK computed here, on
pybullet's joints and links directly, not by the planner's own object poses."""
from __future__ import annotations

import numpy as np

from conftest import CONFIG
from gmam_planner.cell.geometry import Pose, matrix_to_quat
from gmam_planner.cell.params import load_params_file
from gmam_planner.cell.parse import cell_from_params
from gmam_planner.world.workcell import Workcell

ARMS = ("left", "right")
# approaching down, the fingers closing along x (across the bar)
TOP_ACROSS = matrix_to_quat(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))
GRASPS = {"left": Pose.of((0.0, 0.2, 0.0), TOP_ACROSS), "right": Pose.of((0.0, -0.2, 0.0), TOP_ACROSS)}
BAR = [0.04, 0.5, 0.04]  # along the shoulders (y)
START, GOAL = (0.6, 0.0, 0.95), (0.8, 0.0, 0.95)  # 2 cm above the base link's height
# a post between them, its top 5 cm above the bar: the bar must go over it, between the hands
POST = {"post": ([0.06, 0.12, 1.0], [0.7, 0.0, 0.5])}
CAGE_AT = (0.78, 0.0, 0.95)


def cage(centre, inner=(0.2, 0.64, 0.2), wall=0.02) -> dict:
    """Six plates closing a box of ``inner`` size around ``centre``."""
    out = {}
    for axis in range(3):
        for sign in (-1, 1):
            size = [i + 2 * wall for i in inner]
            size[axis] = wall
            pos = list(centre)
            pos[axis] += sign * (inner[axis] / 2 + wall / 2)
            out[f"cage{axis}{'np'[sign > 0]}"] = (size, pos)
    return out


def bar_workcell(boxes: dict) -> Workcell:
    params = load_params_file(CONFIG / "shelves.yaml")
    params["object.size"] = BAR
    params["obstacles"] = list(params["obstacles"]) + list(boxes)
    for name, (size, pos) in boxes.items():
        params[f"obstacle.{name}.size"], params[f"obstacle.{name}.position"] = size, pos
    return Workcell(cell_from_params(params, require_geometry=True))


def holding(wc: Workcell, centre) -> np.ndarray:
    """Both arms holding the bar at ``centre`` (tight IK, restarts)."""
    rng = np.random.default_rng(0)
    obj = Pose.of(centre)
    parts = [wc.kinematics.ik(a, obj * GRASPS[a], rng, restarts=8, tol_pos=2e-4, tol_ang=2e-3,
                              max_iterations=500) for a in ARMS]
    assert all(p is not None for p in parts), centre
    return np.concatenate(parts)


def grasp_frames(wc: Workcell, q: np.ndarray) -> list[Pose]:
    """Each arm's grasp frame at ``q``: pybullet's joints set and links read here, then the
    arms put back where the workcell holds them."""
    pb, out = wc.client, []
    for i, arm in enumerate(ARMS):
        a = wc.scene.arm_info[arm]
        for j, v in zip(a.joints, q[7 * i:7 * i + 7]):
            pb.resetJointState(a.body, j, float(v))
        s = pb.getLinkState(a.body, a.gripper_link, computeForwardKinematics=True)
        out.append(Pose.of(s[4], s[5]) * wc.scene.grasp_in_link[arm])
    for arm in ARMS:
        a = wc.scene.arm_info[arm]
        for j, v in zip(a.joints, a.q):
            pb.resetJointState(a.body, j, float(v))
    return out


def grasp_deviation(wc: Workcell, q: np.ndarray) -> tuple[float, float]:
    """How far (m, rad) the right hand is from where the left hand's object pose puts its grasp."""
    left, right = grasp_frames(wc, q)
    want = left * GRASPS["left"].inverse() * GRASPS["right"]
    return right.distance(want), right.angle(want)
