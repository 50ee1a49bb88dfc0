"""The closed-chain planner (gmam_planner.motion.closed_chain) on the Shelves Baxter: both arms
carry a bar grasped top-down 0.2 m either side of its centre, in front of the robot.

The grasps are checked by FK computed in chain_fixtures, on pybullet's joints and links
directly, not by the planner's own object poses."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chain_fixtures import (
    ARMS,
    CAGE_AT,
    GOAL,
    GRASPS,
    POST,
    START,
    bar_workcell,
    cage,
    grasp_deviation,
    grasp_frames,
    holding,
)
from gmam_planner.cell.geometry import Pose
from gmam_planner.motion.closed_chain import (
    GRASP_TOLERANCE_M,
    GRASP_TOLERANCE_RAD,
    MAX_JOINT_STEP,
    ChainStatus,
    ClosedChainPlanner,
    carry_edge_valid,
)
from gmam_planner.world.workcell import Workcell


@pytest.fixture(scope="module")
def post_cell():
    wc = bar_workcell(POST)
    yield wc
    wc.close()


@pytest.fixture(scope="module")
def cage_cell():
    wc = bar_workcell(cage(CAGE_AT))
    yield wc
    wc.close()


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
                                holding=holding, resolution=0.01)
    return {"points": len(route), "max_m": dev[:, 0].max(), "max_rad": dev[:, 1].max(),
            "mid_max_m": mid[:, 0].max(), "mid_max_rad": mid[:, 1].max(), "max_step": max(steps)}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_carry_over_the_post_keeps_both_grasps_rigid(post_cell, seed):
    wc = post_cell
    qs, qg = holding(wc, START), holding(wc, GOAL)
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
    return float((grasp_frames(wc, q)[0] * GRASPS["left"].inverse()).position[2])


def test_the_same_seed_gives_the_same_route(post_cell):
    wc = post_cell
    qs, qg = holding(wc, START), holding(wc, GOAL)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    routes = [ClosedChainPlanner(wc, GRASPS, seed=4, seconds=20.0).plan_motion(ARMS, qs, qg, edge_valid)
              for _ in range(2)]
    assert routes[0] is not None and len(routes[0]) == len(routes[1])
    assert all(np.array_equal(a, b) for a, b in zip(*routes))


def test_a_goal_pose_is_reached_by_ik_and_carried_to(post_cell):
    wc = post_cell
    qs = holding(wc, START)
    goal = Pose.of((0.75, 0.05, 1.05), (0, 0, math.sin(0.15), math.cos(0.15)))  # turned 0.3 rad
    planner = ClosedChainPlanner(wc, GRASPS, seed=0, seconds=20.0)
    result = planner.plan(ARMS, qs, goal, carry_edge_valid(wc, ARMS, GRASPS))
    assert result.status == ChainStatus.FOUND, result.reason
    _check_route(wc, result.route, qs, result.route[-1])
    end = grasp_frames(wc, result.route[-1])[0] * GRASPS["left"].inverse()
    assert end.distance(goal) <= GRASP_TOLERANCE_M and end.angle(goal) <= GRASP_TOLERANCE_RAD


def test_a_goal_out_of_both_arms_reach_is_impossible(post_cell):
    wc = post_cell
    qs = holding(wc, START)
    result = ClosedChainPlanner(wc, GRASPS, seconds=20.0).plan(ARMS, qs, Pose.of((1.6, 0.0, 0.95)),
                                                            carry_edge_valid(wc, ARMS, GRASPS))
    assert result.status == ChainStatus.IMPOSSIBLE and "out of the reach of left, right" in result.reason
    assert result.route is None and result.seconds < 1.0


def test_a_goal_enclosed_by_obstacles_is_impossible_not_a_timeout(cage_cell):
    wc = cage_cell
    qs = holding(wc, START)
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
    wc = bar_workcell({"wall": ([0.02, 3.0, 3.0], [0.7, 0.0, 1.0])})
    try:
        result = ClosedChainPlanner(wc, GRASPS, seconds=20.0).plan(
            ARMS, holding(wc, START), Pose.of(GOAL), carry_edge_valid(wc, ARMS, GRASPS))
    finally:
        wc.close()
    assert result.status == ChainStatus.IMPOSSIBLE and "no passage" in result.reason, result.reason
    assert result.seconds < 15.0


def test_a_goal_that_breaks_the_grasps_or_collides_is_impossible(post_cell):
    wc = post_cell
    qs, qg = holding(wc, START), holding(wc, GOAL)
    edge_valid = carry_edge_valid(wc, ARMS, GRASPS)
    torn = np.concatenate([qg[:7], qs[7:]])  # the right hand left at the start
    result = ClosedChainPlanner(wc, GRASPS).plan(ARMS, qs, torn, edge_valid)
    assert result.status == ChainStatus.IMPOSSIBLE and "goal violates the grasps" in result.reason
    inside = holding(wc, (0.7, 0.0, 0.95))  # the bar through the post
    result = ClosedChainPlanner(wc, GRASPS).plan(ARMS, qs, inside, edge_valid)
    assert result.status == ChainStatus.IMPOSSIBLE and "in collision" in result.reason


def test_running_out_of_time_is_a_timeout(post_cell):
    wc = post_cell
    qs, qg = holding(wc, START), holding(wc, GOAL)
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
    qs, qg = holding(wc, START), holding(wc, GOAL)
    planner = ClosedChainPlanner(wc, GRASPS, seconds=20.0, deadline=_Spent())
    result = planner.plan(ARMS, qs, qg, carry_edge_valid(wc, ARMS, GRASPS))
    assert result.status == ChainStatus.TIMEOUT and result.seconds < 1.0


def test_one_arm_or_an_arm_without_a_grasp_is_refused(post_cell):
    wc = post_cell
    qs = holding(wc, START)
    planner = ClosedChainPlanner(wc, {"left": GRASPS["left"]})
    with pytest.raises(ValueError):
        planner.plan(ARMS, qs, qs, carry_edge_valid(wc, ARMS, GRASPS))
