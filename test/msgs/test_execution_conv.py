"""A planning response executed (gmam_msgs_py.execution_conv): one joint trajectory per arm and
the gripper commands."""

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("gmam_msgs.msg")


from gmam_msgs_py import plan_conv as pc  # noqa: E402
from msg_fixtures import make_plan  # noqa: E402


def test_a_response_executes_as_one_joint_trajectory_per_arm_and_gripper_commands():
    from gmam_msgs.srv import PlanManipulation
    from gmam_msgs_py.execution_conv import arm_trajectories, response_gripper_events
    plan = make_plan()
    resp = pc.fill_response(PlanManipulation.Response(), plan)
    parts = arm_trajectories(resp, ["a", "b"])
    assert list(parts) == ["a", "b"]
    assert list(parts["b"].joint_names) == [f"right_{j}" for j in "s0 s1 e0 e1 w0 w1 w2".split()]
    for i, part in enumerate(parts.values()):
        assert len(part.points) == len(resp.trajectory.points)
        assert part.points[-1].time_from_start == resp.trajectory.points[-1].time_from_start
        np.testing.assert_array_equal(pc.to_numpy(part.points[3].positions),
                                      plan.trajectory.positions[3, 7 * i:7 * (i + 1)])
    events = response_gripper_events(resp, ["a", "b"])
    assert [(e.arm, e.action) for e in events] == [("a", "close")]  # make_plan: "a" holds from the middle
