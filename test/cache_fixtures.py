"""Helpers of the cache tests: synthetic artifacts (no workcell) and their exact equality."""
from __future__ import annotations

import numpy as np

from gmam_planner.cell.geometry import Pose
from gmam_planner.preprocessing.artifacts import (
    ArmGrasp,
    Artifacts,
    Grasp,
    Handoff,
    Heuristic,
    Roadmap,
    StablePose,
)


def make_artifacts(seed=0) -> Artifacts:
    rng = np.random.default_rng(seed)

    def pose():
        return Pose.of(rng.normal(size=3), rng.normal(size=4))

    grasps = [Grasp(i, pose()) for i in range(5)]
    stable = [StablePose(i, "table" if i % 2 else "shelf", pose(),
                         {"a": [ArmGrasp("a", int(g), rng.normal(size=7)) for g in range(i % 3)],
                          "b": [ArmGrasp("b", 4, rng.normal(size=7))]}) for i in range(4)]
    handoffs = [Handoff(0, (("a",), ("b",)), pose(), (ArmGrasp("a", 1, rng.normal(size=7)),),
                        (ArmGrasp("b", 2, rng.normal(size=7)),))]
    home = {"a": rng.normal(size=7), "b": rng.normal(size=7)}
    roadmaps = {arm: Roadmap(arm, [f"{arm}_j{i}" for i in range(7)], rng.normal(size=(30, 7)),
                             rng.integers(0, 30, size=(50, 2)), rng.random(50)) for arm in ("a", "b")}
    heuristic = Heuristic(["s0", "s1", "h0"], rng.random((3, 3)))
    return Artifacts("deadbeef", grasps, stable, handoffs, home, roadmaps, heuristic)


def assert_artifacts_equal(x: Artifacts, y: Artifacts) -> None:
    def pose_eq(p, q):
        np.testing.assert_array_equal(p.position, q.position)
        np.testing.assert_array_equal(p.orientation, q.orientation)

    def ag_eq(p, q):
        assert (p.arm, p.grasp) == (q.arm, q.grasp)
        np.testing.assert_array_equal(p.q, q.q)

    assert x.cell_hash == y.cell_hash
    assert [g.index for g in x.grasps] == [g.index for g in y.grasps]
    for g, h in zip(x.grasps, y.grasps):
        pose_eq(g.gripper_in_object, h.gripper_in_object)
    assert len(x.stable_poses) == len(y.stable_poses)
    for s, t in zip(x.stable_poses, y.stable_poses):
        assert (s.index, s.surface, list(s.grasps)) == (t.index, t.surface, list(t.grasps))
        pose_eq(s.pose, t.pose)
        for arm in s.grasps:
            assert len(s.grasps[arm]) == len(t.grasps[arm])
            for p, q in zip(s.grasps[arm], t.grasps[arm]):
                ag_eq(p, q)
    assert len(x.handoffs) == len(y.handoffs)
    for h, k in zip(x.handoffs, y.handoffs):
        assert (h.index, h.sets) == (k.index, k.sets)
        pose_eq(h.pose, k.pose)
        for p, q in zip(h.first + h.second, k.first + k.second):
            ag_eq(p, q)
    assert list(x.home) == list(y.home)
    for arm in x.home:
        np.testing.assert_array_equal(x.home[arm], y.home[arm])
    assert list(x.roadmaps) == list(y.roadmaps)
    for arm in x.roadmaps:
        r, s = x.roadmaps[arm], y.roadmaps[arm]
        assert (r.arm, r.joint_names) == (s.arm, s.joint_names)
        np.testing.assert_array_equal(r.vertices, s.vertices)
        np.testing.assert_array_equal(r.edges, s.edges)
        np.testing.assert_array_equal(r.costs, s.costs)
    assert (x.heuristic is None) == (y.heuristic is None)
    if x.heuristic is not None:
        assert x.heuristic.state_names == y.heuristic.state_names
        np.testing.assert_array_equal(x.heuristic.costs, y.heuristic.costs)
