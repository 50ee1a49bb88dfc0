"""Helpers of the message-conversion tests (gmam_msgs_py): a plan of two arms and synthetic
artifacts to convert, and pose equality."""
from __future__ import annotations

import numpy as np

from gmam_planner.cell.geometry import Pose, yaw_quat
from gmam_planner.preprocessing.artifacts import (
    ArmGrasp,
    Artifacts,
    Grasp,
    Handoff,
    Heuristic,
    Roadmap,
    StablePose,
)
from gmam_planner.trajectory.plan import ModeTransition, Plan, PlanStatistics, Trajectory

JOINTS = [f"baxter/{s}_{j}" for s in ("left", "right") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]


def make_plan(n=40, seed=0) -> Plan:
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, 2.0, n)
    positions = rng.uniform(-1, 1, (n, len(JOINTS)))
    obj = np.zeros((n, 7))
    obj[:, 0] = np.linspace(0.5, 0.8, n)
    obj[:, 2] = 0.9
    obj[:, 3:] = [yaw_quat(y) for y in np.linspace(0, 1, n)]
    holding = [""] * (n // 2) + ["a"] * (n - n // 2)
    traj = Trajectory(JOINTS, times, positions, obj, holding)
    transitions = [ModeTransition("move", ["a", "b"], "b", "a", 0.0, 1.0, 1.5, "reach"),
                   ModeTransition("transfer", ["a"], "a", "a", 1.0, 2.0, 0.7)]
    return Plan(transitions, traj, PlanStatistics(0.25, 17, 2, 2.0, 12345, "gmam", 4, 3.5, 1))


def make_artifacts(n_vertices=200, seed=1) -> Artifacts:
    rng = np.random.default_rng(seed)
    grasps = [Grasp(i, Pose.of(rng.normal(size=3), rng.normal(size=4))) for i in range(3)]
    sp = StablePose(0, "table", Pose.of((0.7, 0.0, 0.8), yaw_quat(0.3)),
                    {"a": [ArmGrasp("a", 0, rng.normal(size=7)), ArmGrasp("a", 2, rng.normal(size=7))],
                     "b": [ArmGrasp("b", 1, rng.normal(size=7))]})
    ho = Handoff(0, (("a",), ("b",)), Pose.of((0.6, 0.1, 1.2)),
                 (ArmGrasp("a", 0, rng.normal(size=7)),), (ArmGrasp("b", 1, rng.normal(size=7)),))
    roadmaps = {}
    for arm in ("a", "b"):
        edges = rng.integers(0, n_vertices, (3 * n_vertices, 2))
        roadmaps[arm] = Roadmap(arm, [f"baxter/left_{j}" for j in "s0 s1 e0 e1 w0 w1 w2".split()],
                                rng.uniform(-2, 2, (n_vertices, 7)), edges, rng.uniform(0, 1, len(edges)))
    costs = rng.uniform(0, 3, (3, 3))
    costs[0, 2] = np.nan
    heur = Heuristic(["a", "b", "a|b"], costs)
    return Artifacts("f00d" * 16, grasps, [sp], [ho], {"a": rng.normal(size=7), "b": rng.normal(size=7)},
                     roadmaps, heur)


def assert_pose_equal(a: Pose, b: Pose):
    np.testing.assert_allclose(a.position, b.position, atol=1e-12)
    np.testing.assert_allclose(a.orientation, b.orientation, atol=1e-12)
