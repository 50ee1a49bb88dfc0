"""The closed-chain planner (gmam_planner.motion.closed_chain) on the Shelves Baxter: both arms
carry a bar grasped top-down 0.2 m either side of its centre, in front of the robot.

The grasps are checked by FK computed here, on pybullet's joints and links directly, not by
the planner's own object poses."""
from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import CONFIG
from gmam_planner.cell.geometry import Pose, matrix_to_quat
from gmam_planner.cell.params import load_params_file
from gmam_planner.cell.parse import cell_from_params
from gmam_planner.motion.closed_chain import (
    GRASP_TOLERANCE_M,
    GRASP_TOLERANCE_RAD,
    MAX_JOINT_STEP,
    ChainStatus,
    ClosedChainPlanner,
    carry_edge_valid,
)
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


def _cage(centre, inner=(0.2, 0.64, 0.2), wall=0.02) -> dict:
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


def _bar_workcell(boxes: dict) -> Workcell:
    params = load_params_file(CONFIG / "shelves.yaml")
    params["object.size"] = BAR
    params["obstacles"] = list(params["obstacles"]) + list(boxes)
    for name, (size, pos) in boxes.items():
        params[f"obstacle.{name}.size"], params[f"obstacle.{name}.position"] = size, pos
    return Workcell(cell_from_params(params, require_geometry=True))


@pytest.fixture(scope="module")
def post_cell():
    wc = _bar_workcell(POST)
    yield wc
    wc.close()


@pytest.fixture(scope="module")
def cage_cell():
    wc = _bar_workcell(_cage(CAGE_AT))
    yield wc
    wc.close()


def _holding(wc: Workcell, centre) -> np.ndarray:
    """Both arms holding the bar at ``centre`` (tight IK, restarts)."""
    rng = np.random.default_rng(0)
    obj = Pose.of(centre)
    parts = [wc.kinematics.ik(a, obj * GRASPS[a], rng, restarts=8, tol_pos=2e-4, tol_ang=2e-3,
                              max_iterations=500) for a in ARMS]
    assert all(p is not None for p in parts), centre
    return np.concatenate(parts)


def _grasp_frames(wc: Workcell, q: np.ndarray) -> list[Pose]:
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
    left, right = _grasp_frames(wc, q)
    want = left * GRASPS["left"].inverse() * GRASPS["right"]
    return right.distance(want), right.angle(want)


def _check_route(wc: Workcell, route, start, goal) -> dict:
    assert np.array_equal(route[0], start) and np.array_equal(route[-1], goal)
    dev = np.array([grasp_deviation(wc, q) for q in route])
    mid = np.array([grasp_deviation(wc, (a + b) / 2) for a, b in zip(route, route[1:])])
    steps = [float(np.max(np.abs(b - a))) for a, b in zip(route, route[1:])]
    assert dev[:, 0].max() <= GRASP_TOLERANCE_M and dev[:, 1].max() <= GRASP_TOLERANCE_RAD
    assert max(steps) <= MAX_JOINT_STEP + 1e-12
    holding = dict(GRASPS)
    for a, b in zip(route, route[1:]):  # the workcell's own carry check, not the planner's helper
        assert wc.segment_valid({"left": a[:7], "right": a[7:]}, {"left": b[:7], "right": b[7:]},
                                holding=holding, resolution=0.05)
    return {"points": len(route), "max_m": dev[:, 0].max(), "max_rad": dev[:, 1].max(),
            "mid_max_m": mid[:, 0].max(), "mid_max_rad": mid[:, 1].max(), "max_step": max(steps)}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_carry_over_the_post_keeps_both_grasps_rigid(post_cell, seed):
    wc = post_cell
    qs, qg = _holding(wc, START), _holding(wc, GOAL)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    assert not edge_valid(qs, qg)  # the straight carry hits the post
    planner = ClosedChainPlanner(wc, GRASPS, seed=seed, seconds=20.0)
    result = planner.plan(ARMS, qs, qg, edge_valid)
    assert result.status == ChainStatus.FOUND, result.reason
    figures = _check_route(wc, result.route, qs, qg)
    # the bar went over the post: some point holds it above the post's top
    assert max(grasp_frames_z(wc, q) for q in result.route) > 1.0 + 0.02
    print(f"\nseed {seed}: {result.seconds:.2f} s, {result.vertices} vertices, "
          f"{figures['points']} points, grasp error at points {figures['max_m'] * 1000:.3f} mm / "
          f"{figures['max_rad']:.4f} rad, midway between points {figures['mid_max_m'] * 1000:.3f} mm / "
          f"{figures['mid_max_rad']:.4f} rad, largest step {figures['max_step']:.3f} rad")


def grasp_frames_z(wc: Workcell, q: np.ndarray) -> float:
    """The bar centre's height where the left hand holds it."""
    return float((_grasp_frames(wc, q)[0] * GRASPS["left"].inverse()).position[2])


def test_the_same_seed_gives_the_same_route(post_cell):
    wc = post_cell
    qs, qg = _holding(wc, START), _holding(wc, GOAL)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    routes = [ClosedChainPlanner(wc, GRASPS, seed=4, seconds=20.0).plan_motion(ARMS, qs, qg, edge_valid)
              for _ in range(2)]
    assert routes[0] is not None and len(routes[0]) == len(routes[1])
    assert all(np.array_equal(a, b) for a, b in zip(*routes))


def test_a_goal_pose_is_reached_by_ik_and_carried_to(post_cell):
    wc = post_cell
    qs = _holding(wc, START)
    goal = Pose.of((0.75, 0.05, 1.05), (0, 0, math.sin(0.15), math.cos(0.15)))  # turned 0.3 rad
    planner = ClosedChainPlanner(wc, GRASPS, seed=0, seconds=20.0)
    result = planner.plan(ARMS, qs, goal, carry_edge_valid(wc, ARMS, GRASPS))
    assert result.status == ChainStatus.FOUND, result.reason
    _check_route(wc, result.route, qs, result.route[-1])
    end = _grasp_frames(wc, result.route[-1])[0] * GRASPS["left"].inverse()
    assert end.distance(goal) <= GRASP_TOLERANCE_M and end.angle(goal) <= GRASP_TOLERANCE_RAD


def test_a_goal_out_of_both_arms_reach_is_impossible(post_cell):
    wc = post_cell
    qs = _holding(wc, START)
    result = ClosedChainPlanner(wc, GRASPS, seconds=20.0).plan(ARMS, qs, Pose.of((1.6, 0.0, 0.95)),
                                                            carry_edge_valid(wc, ARMS, GRASPS))
    assert result.status == ChainStatus.IMPOSSIBLE and "out of the reach of left, right" in result.reason
    assert result.route is None and result.seconds < 1.0


def test_a_goal_enclosed_by_obstacles_is_impossible_not_a_timeout(cage_cell):
    wc = cage_cell
    qs = _holding(wc, START)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    assert edge_valid(qs, qs)
    # the bar fits in the cage: only the way in is closed
    assert ClosedChainPlanner(wc, GRASPS)._free(Pose.of(CAGE_AT))  # noqa: SLF001
    result = ClosedChainPlanner(wc, GRASPS, seconds=20.0).plan(ARMS, qs, Pose.of(CAGE_AT), edge_valid)
    assert result.status == ChainStatus.IMPOSSIBLE and "no passage" in result.reason, result.reason
    assert result.seconds < 10.0


def test_a_goal_behind_a_wall_is_impossible_wherever_the_arms_reach():
    # the wall (3 m by 3 m, beyond both arms' reach) parts the start from the goal: the proof
    # runs over every pose both wrists reach, not only the sampling box
    wc = _bar_workcell({"wall": ([0.02, 3.0, 3.0], [0.7, 0.0, 1.0])})
    try:
        result = ClosedChainPlanner(wc, GRASPS, seconds=20.0).plan(
            ARMS, _holding(wc, START), Pose.of(GOAL), carry_edge_valid(wc, ARMS, GRASPS))
    finally:
        wc.close()
    assert result.status == ChainStatus.IMPOSSIBLE and "no passage" in result.reason, result.reason
    assert result.seconds < 15.0


def test_a_goal_that_breaks_the_grasps_or_collides_is_impossible(post_cell):
    wc = post_cell
    qs, qg = _holding(wc, START), _holding(wc, GOAL)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    torn = np.concatenate([qg[:7], qs[7:]])  # the right hand left at the start
    result = ClosedChainPlanner(wc, GRASPS).plan(ARMS, qs, torn, edge_valid)
    assert result.status == ChainStatus.IMPOSSIBLE and "goal violates the grasps" in result.reason
    inside = _holding(wc, (0.7, 0.0, 0.95))  # the bar through the post
    result = ClosedChainPlanner(wc, GRASPS).plan(ARMS, qs, inside, edge_valid)
    assert result.status == ChainStatus.IMPOSSIBLE and "in collision" in result.reason


def test_running_out_of_time_is_a_timeout(post_cell):
    wc = post_cell
    qs, qg = _holding(wc, START), _holding(wc, GOAL)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    planner = ClosedChainPlanner(wc, GRASPS, seconds=0.0)
    assert planner.plan_motion(ARMS, qs, qg, edge_valid) is None
    assert planner.last.status == ChainStatus.TIMEOUT
    # a search under way stops at its limit (seed 0 needs about 200 tree vertices, 0.3 s on a
    # 2-core EPYC, before its first route)
    result = ClosedChainPlanner(wc, GRASPS, seconds=0.02).plan(ARMS, qs, qg, edge_valid)
    assert result.status == ChainStatus.TIMEOUT and result.seconds < 0.2


class _Spent:
    def expired(self) -> bool:
        return True


def test_the_callers_deadline_ends_the_search_too(post_cell):
    wc = post_cell
    qs, qg = _holding(wc, START), _holding(wc, GOAL)
    planner = ClosedChainPlanner(wc, GRASPS, seconds=20.0, deadline=_Spent())
    result = planner.plan(ARMS, qs, qg, carry_edge_valid(wc, ARMS, GRASPS))
    assert result.status == ChainStatus.TIMEOUT and result.seconds < 1.0


def test_one_arm_or_an_arm_without_a_grasp_is_refused(post_cell):
    wc = post_cell
    qs = _holding(wc, START)
    planner = ClosedChainPlanner(wc, {"left": GRASPS["left"]})
    with pytest.raises(ValueError):
        planner.plan(ARMS, qs, qs, carry_edge_valid(wc, ARMS, GRASPS))
