"""Round trips of plans and poses <-> live rclpy messages (gmam_msgs_py.plan_conv)."""

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("gmam_msgs.msg")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from gmam_msgs_py import plan_conv as pc  # noqa: E402
from gmam_planner.cell.geometry import Pose  # noqa: E402
from msg_fixtures import JOINTS, assert_pose_equal, make_plan  # noqa: E402


def test_pose_round_trip():
    p = Pose.of((1.0, -2.0, 3.5), (0.1, 0.2, 0.3, 0.9))
    msg = pc.pose_to_msg(p)
    assert msg.orientation.w == pytest.approx(p.orientation[3])
    assert_pose_equal(pc.pose_from_msg(msg), p)
    from geometry_msgs.msg import Pose as PoseMsg
    assert_pose_equal(pc.pose_from_msg(PoseMsg()), Pose.identity())  # zero quaternion -> identity


@pytest.mark.parametrize("t", [0.0, 1.5, 2.000000001, 1e-9, 12345.678901234, -0.25])
def test_a_duration_round_trips_with_nanoseconds_below_one_second(t):
    msg = pc.duration_to_msg(t)
    assert 0 <= msg.nanosec < 1_000_000_000
    assert pc.duration_from_msg(msg) == pytest.approx(t, abs=1e-9)


def test_plan_round_trip_through_serialization():
    plan = make_plan()
    transitions, traj, stats = pc.plan_to_msgs(plan)
    assert traj.joint_names == JOINTS and len(traj.points) == 40
    # through CDR, as a service response would travel
    traj = deserialize_message(serialize_message(traj), type(traj))
    transitions = [deserialize_message(serialize_message(t), type(t)) for t in transitions]
    back = pc.plan_from_msgs(transitions, traj, stats, plan.trajectory.object_poses, plan.trajectory.holding)
    np.testing.assert_array_equal(back.trajectory.positions, plan.trajectory.positions)
    np.testing.assert_allclose(back.trajectory.times, plan.trajectory.times, atol=1e-9)
    np.testing.assert_array_equal(back.trajectory.object_poses, plan.trajectory.object_poses)
    assert back.trajectory.holding == plan.trajectory.holding
    assert back.transitions == plan.transitions
    assert back.statistics == plan.statistics
    # without the object data: NaN poses, empty holding
    bare = pc.plan_from_msgs(transitions, traj, stats)
    assert bare.trajectory.object_poses.shape == (40, 7) and np.isnan(bare.trajectory.object_poses).all()


def test_a_filled_response_survives_serialization():
    from gmam_msgs.srv import PlanManipulation
    resp = pc.fill_response(PlanManipulation.Response(), make_plan())
    assert len(resp.transitions) == 2 and resp.statistics.expansions == 17
    assert deserialize_message(serialize_message(resp),
                               PlanManipulation.Response).trajectory.joint_names == JOINTS


def test_trajectory_shape_mismatch():
    plan = make_plan()
    plan.trajectory.positions = plan.trajectory.positions[:, :3]
    with pytest.raises(ValueError):
        pc.trajectory_to_msg(plan.trajectory)


def test_velocities_and_accelerations_travel_with_the_trajectory():
    plan = make_plan()
    n, j = plan.trajectory.positions.shape
    plan.trajectory.velocities = np.linspace(-1, 1, n * j).reshape(n, j)
    plan.trajectory.accelerations = np.linspace(3, -3, n * j).reshape(n, j)
    _, traj, _ = pc.plan_to_msgs(plan)
    traj = deserialize_message(serialize_message(traj), type(traj))
    back = pc.trajectory_from_msg(traj)
    np.testing.assert_array_equal(back.velocities, plan.trajectory.velocities)
    np.testing.assert_array_equal(back.accelerations, plan.trajectory.accelerations)
    assert pc.trajectory_from_msg(pc.trajectory_to_msg(make_plan().trajectory)).velocities is None
