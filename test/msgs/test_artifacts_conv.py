"""Round trips of the preprocessing artifacts <-> live rclpy messages (gmam_msgs_py.artifacts_conv)."""
import time

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("gmam_msgs.msg")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from gmam_msgs_py import artifacts_conv as ac  # noqa: E402
from gmam_planner.cell.geometry import Pose  # noqa: E402
from gmam_planner.preprocessing.artifacts import Grasp, Handoff, Roadmap, StablePose  # noqa: E402
from msg_fixtures import assert_pose_equal, make_artifacts  # noqa: E402


def test_artifacts_round_trip():
    a = make_artifacts()
    msg, roadmaps, heur = ac.artifacts_to_msgs(a)
    msg = deserialize_message(serialize_message(msg), type(msg))
    roadmaps = deserialize_message(serialize_message(roadmaps), type(roadmaps))
    heur = deserialize_message(serialize_message(heur), type(heur))
    b = ac.artifacts_from_msgs(msg, roadmaps, heur)
    assert b.cell_hash == a.cell_hash
    assert [g.index for g in b.grasps] == [0, 1, 2]
    for ga, gb in zip(a.grasps, b.grasps):
        assert_pose_equal(ga.gripper_in_object, gb.gripper_in_object)
    sa, sb = a.stable_poses[0], b.stable_poses[0]
    assert sb.surface == "table" and list(sb.grasps) == ["a", "b"]
    assert_pose_equal(sa.pose, sb.pose)
    for arm in sa.grasps:
        for x, y in zip(sa.grasps[arm], sb.grasps[arm], strict=True):
            assert (x.arm, x.grasp) == (y.arm, y.grasp)
            np.testing.assert_array_equal(x.q, y.q)
    ha, hb = a.handoffs[0], b.handoffs[0]
    assert hb.sets == (("a",), ("b",))
    np.testing.assert_array_equal(ha.first[0].q, hb.first[0].q)
    assert hb.second[0].grasp == 1
    assert set(b.home) == {"a", "b"}
    np.testing.assert_array_equal(a.home["a"], b.home["a"])
    for arm in ("a", "b"):
        ra, rb = a.roadmaps[arm], b.roadmaps[arm]
        np.testing.assert_array_equal(ra.vertices, rb.vertices)
        np.testing.assert_array_equal(ra.edges, rb.edges)
        np.testing.assert_array_equal(ra.costs, rb.costs)
        assert rb.joint_names == ra.joint_names and rb.dof == 7
    np.testing.assert_array_equal(np.isnan(b.heuristic.costs), np.isnan(a.heuristic.costs))
    np.testing.assert_array_equal(np.nan_to_num(b.heuristic.costs), np.nan_to_num(a.heuristic.costs))
    assert b.heuristic.state_names == ["a", "b", "a|b"]


def test_artifact_poses_come_back_bit_for_bit():
    """The planner node must plan as the same artifacts do in process: a pose's unit quaternion
    normalised a second time can move its last bit, and with it a plan."""
    rng = np.random.default_rng(0)
    unit = (Pose.of((0.0, 0.0, 0.0), rng.normal(size=4)).orientation for _ in range(1000))
    q = next(q for q in unit if not np.array_equal(Pose.of((0.0, 0.0, 0.0), q).orientation, q))
    a = make_artifacts()
    a.grasps[0] = Grasp(0, Pose(np.array([0.1, 0.2, 0.3]), q))
    a.stable_poses[0] = StablePose(0, "table", Pose(np.array([0.7, 0.0, 0.8]), q), a.stable_poses[0].grasps)
    a.handoffs[0] = Handoff(0, a.handoffs[0].sets, Pose(np.array([0.6, 0.1, 1.2]), q), a.handoffs[0].first,
                            a.handoffs[0].second)
    msgs = ac.artifacts_to_msgs(a)
    b = ac.artifacts_from_msgs(*(deserialize_message(serialize_message(m), type(m)) for m in msgs))
    for pose in (b.grasps[0].gripper_in_object, b.stable_poses[0].pose, b.handoffs[0].pose):
        assert pose.orientation.tobytes() == q.tobytes()


def test_artifacts_hash_mismatch():
    msg, roadmaps, heur = ac.artifacts_to_msgs(make_artifacts())
    roadmaps.cell_hash = "other"
    with pytest.raises(ValueError, match="RoadmapArray"):
        ac.artifacts_from_msgs(msg, roadmaps, heur)
    assert ac.artifacts_from_msgs(msg, roadmaps, heur, check_hash=False).roadmaps


def test_returned_arrays_do_not_alias_message():
    msg = ac.roadmap_to_msg(make_artifacts(10).roadmaps["a"])
    r = ac.roadmap_from_msg(msg)
    r.vertices[0, 0] = 99.0
    assert msg.vertices[0] != 99.0


def test_roadmap_2000_vertices_converts_in_milliseconds():
    rng = np.random.default_rng(3)
    edges = rng.integers(0, 2000, (20000, 2))
    r = Roadmap("a", [f"j{i}" for i in range(7)], rng.uniform(-2, 2, (2000, 7)), edges, rng.uniform(0, 1,
                                                                                                    20000))
    best_to = best_from = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        msg = ac.roadmap_to_msg(r)
        t1 = time.perf_counter()
        back = ac.roadmap_from_msg(msg)
        t2 = time.perf_counter()
        best_to, best_from = min(best_to, t1 - t0), min(best_from, t2 - t1)
    np.testing.assert_array_equal(back.vertices, r.vertices)
    print(f"roadmap 2000x7 + 20000 edges: to_msg {best_to * 1e3:.3f} ms, from_msg {best_from * 1e3:.3f} ms")
    assert best_to < 0.02 and best_from < 0.02  # generous on a loaded 2-core machine
