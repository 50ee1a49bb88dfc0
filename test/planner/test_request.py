"""Requests are validated field by field (gmam_planner.planner.request): each bad field, the
start_state and start_holding included, is answered INVALID_REQUEST with a message naming it.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from gmam_planner.cell.geometry import Pose
from gmam_planner.planner import PlanningRequest
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, held_at


@pytest.mark.parametrize("holder,fragment", [
    ("elbow", "start_holding: unknown arm 'elbow' (arms are left, right)"),
    ("left", "start_holding: left's gripper (from start_state) is not at a grasp of the object"),
])
def test_a_bad_start_holding_names_the_field(setup, holder, fragment):
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, start_holding=holder))
    assert result.status == Status.INVALID_REQUEST and fragment in result.message, result.message


def test_an_object_in_the_air_needs_an_arm_holding_it(setup, gmam_result):
    cell, wc, artifacts, planner, queries = setup
    earlier, _ = gmam_result
    pose, names, positions, _holder = held_at(planner, earlier.plan, 0.3)
    result = planner.plan(PlanningRequest(pose, queries[0][1], 0.0, "gmam", TIMEOUT, 5, names, positions))
    assert result.status == Status.INVALID_REQUEST, result.message
    assert result.message.startswith("object_start: "), result.message


def test_bad_start_states_name_the_field(setup):
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    left = wc.joint_names("left")
    lo, hi = wc.limits("left")
    rng = np.random.default_rng(0)
    while True:  # a left-arm configuration in collision
        q = rng.uniform(lo, hi)
        if not wc.state_valid({"left": q, "right": planner.home["right"]}, start, None):
            break
    cases = [
        ((left[:1], [0.1, 0.2]), "1 names but 2 positions"),
        ((["baxter/left_s9"], [0.1]), "unknown joint 'baxter/left_s9'"),
        ((left[:1] * 2, [0.1, 0.1]), "given twice"),
        ((left[:3], [0.1] * 3), "given 3 of its 7 joints"),
        ((left, [float("nan")] * 7), "not finite"),
        ((np.array(left), np.full(7, np.nan)), "not finite"),  # numpy arrays as well as lists
        ((left, list(hi + 0.5)), "outside its limits"),
        ((left, list(q)), "in collision"),
    ]
    for (names, positions), fragment in cases:
        result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5, names, positions))
        assert result.status == Status.INVALID_REQUEST, (fragment, result.message)
        assert result.message.startswith("start_state: ") and fragment in result.message, result.message
    ok = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    assert ok.status == Status.SUCCESS  # the planner still plans


def _bad(pose: Pose, position=None, orientation=None) -> Pose:
    return Pose(np.array(position if position is not None else pose.position, dtype=float),
                np.array(orientation if orientation is not None else pose.orientation, dtype=float))


def test_bad_requests_name_the_field(setup):
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    nan_pos = _bad(start, position=[math.nan, 0.0, 1.0])
    inf_quat = _bad(goal, orientation=[0.0, 0.0, math.inf, 1.0])
    long_quat = _bad(start, orientation=[0.0, 0.0, 0.0, 1.01])
    floating = _bad(goal, position=goal.position + [0.0, 0.0, 0.2])
    tilted = _bad(start, orientation=[0.0, math.sin(0.3), 0.0, math.cos(0.3)])
    off_edge = _bad(goal, position=[*cell.obstacle("bin").position[:2] + np.array([0.16, 0.0]),
                                    goal.position[2]])
    cases = [
        (PlanningRequest(nan_pos, goal), "object_start", "non-finite"),
        (PlanningRequest(start, inf_quat), "object_goal", "non-finite"),
        (PlanningRequest(long_quat, goal), "object_start", "unit quaternion"),
        (PlanningRequest(start, floating), "object_goal", "support surface"),
        (PlanningRequest(tilted, goal), "object_start", "upright"),
        (PlanningRequest(start, off_edge), "object_goal", "footprint"),
        (PlanningRequest(start, goal, method="rrt"), "method", "unknown method"),
        (PlanningRequest(start, goal, timeout=-1.0), "timeout", ">= 0"),
        (PlanningRequest(start, goal, timeout=math.nan), "timeout", "finite"),
        (PlanningRequest(start, goal, timeout=1e9), "timeout", "must be <= 3600"),
        (PlanningRequest(start, goal, timeout=True), "timeout", "expected a number"),
        (PlanningRequest(start, goal, timeout="5"), "timeout", "expected a number"),
        (PlanningRequest(start, goal, goal_tolerance=True), "goal_tolerance", "expected a number"),
        (PlanningRequest(start, goal, seed=2 ** 64), "seed", "must be an integer in [0, 4294967295]"),
        (PlanningRequest(start, goal, seed=-1), "seed", "must be an integer"),
        (PlanningRequest(start, goal, seed=1.9), "seed", "must be an integer"),
        (PlanningRequest(start, goal, seed=True), "seed", "must be an integer"),
        (PlanningRequest(start, goal, seed=math.inf), "seed", "must be an integer"),
        (PlanningRequest(start, goal, start_joint_names=[["baxter/left_s0"]], start_joint_positions=[0.0]),
         "start_state", "is not a string"),
        (PlanningRequest(start, goal, goal_tolerance=-0.1), "goal_tolerance", ">= 0"),
        # metres of tolerance made a resting object "already at the goal" on its shelf
        (PlanningRequest(start, goal, goal_tolerance=5.0), "goal_tolerance", "must be <= 0.25"),
        (PlanningRequest(None, goal), "object_start", "not a pose"),
    ]
    assert planner.plan(None).message == "request: expected a PlanningRequest, got NoneType"
    for req, field, why in cases:
        result = planner.plan(req)
        assert result.status == Status.INVALID_REQUEST, (field, result.message)
        assert result.message.startswith(field + ":") and why in result.message, result.message
        assert result.plan is None
