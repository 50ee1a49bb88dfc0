"""Replaying a plan bag (gmam_planner.ros.replay): to a subscriber in another process, with the
recorded timing; topics it does not hold and bad rates refused; old bags' messages upgraded to
today's definitions."""

import numpy as np
import pytest

from bag_fixtures import ARM_JOINTS, JOINTS, OLD_BAG, URDF, replay_to_subscriber
from gmam_planner import bags


@pytest.mark.ros
def test_replay_to_subscriber_in_another_process(written, monkeypatch):
    from gmam_planner.ros.replay import replay_bag

    _, path, plan = written
    counts = {}
    # wait for both topics the subscriber checks from their first message on: DDS matches each
    # topic on its own, and the first transition goes out with the first joint state
    got, replay_time = replay_to_subscriber(lambda: counts.update(replay_bag(
        path, rate=1.0, wait_for_subscribers=10.0, linger=0.3, wait_topics=("/joint_states",
                                                                            "/gmam/transitions"))),
        monkeypatch)
    assert counts["/joint_states"] == 27 and counts["/gmam/object_pose"] == 27
    assert "/tf" not in counts and counts["/robot_description"] == 1
    js = got["js"]
    assert len(js) >= 25, f"received {len(js)} of 27 joint states"
    assert js[0][1] == JOINTS
    # the last sample is the last trajectory point
    np.testing.assert_allclose(js[-1][2], plan.trajectory.positions[-1], atol=1e-12)
    # timing roughly preserved: 1.3 s of plan over the received span, 0.05 s steps
    span = js[-1][0] - js[0][0]
    assert 1.0 < span < 2.0, span
    assert replay_time < 1.3 + 10.0
    steps = np.diff([t for t, _, _ in js])
    assert 0.03 < float(np.median(steps)) < 0.08
    assert got["robot"] and got["robot"][0] == [f"left_{j}" for j in ARM_JOINTS]
    assert got["pose"] >= 20
    assert got["desc"] == [URDF["baxter_a"]]
    kinds = [k for _, k in got["transitions"]]
    assert kinds == ["move", "transfer"]
    # the second transition arrives about its start time (0.6 s) after the first
    dt = got["transitions"][1][0] - got["transitions"][0][0]
    assert 0.3 < dt < 1.0, dt


@pytest.mark.ros
def test_replay_names_topics_the_bag_does_not_hold(written):
    pytest.importorskip("rclpy")
    from gmam_planner.ros.replay import UnknownTopicError, replay_bag
    with pytest.raises(UnknownTopicError,
                       match=r"topics: /jointstates not replayed from this bag \(it replays "
                                                r"/baxter_a/joint_states, .*/gmam/object_pose, "):
        replay_bag(written[1], topics=["/joint_states", "/jointstates"])
    with pytest.raises(UnknownTopicError, match="wait_topics: /joint_states not replayed"):
        replay_bag(written[1], topics=["/gmam/request"], wait_for_subscribers=1.0,
                   wait_topics=["/joint_states"])


def test_replay_rejects_bad_rate(written):
    from gmam_planner.ros.replay import replay_bag
    with pytest.raises(ValueError):
        replay_bag(written[1], rate=0.0)


@pytest.mark.ros
def test_replaying_an_old_bag_publishes_every_topic():
    """Its PlanRequest and PlanStatistics were recorded with older definitions (before
    start_state and first_plan_time): they go out as today's types."""
    pytest.importorskip("rclpy")
    from gmam_planner.ros.replay import replay_bag
    counts = replay_bag(OLD_BAG, rate=float("inf"), wait_for_subscribers=0.0, linger=0.0)
    assert counts["/gmam/request"] == 1 and counts["/gmam/statistics"] == 1
    assert counts["/gmam/trajectory"] == 1 and counts["/joint_states"] > 0


def test_an_old_definitions_message_is_upgraded_field_by_field():
    pytest.importorskip("gmam_msgs")
    from gmam_msgs.msg import PlanRequest, PlanStatistics
    from gmam_planner.ros.replay import upgraded
    old = {topic: msg for topic, _, _, msg in bags.read_messages(OLD_BAG, {"/gmam/request",
                                                                           "/gmam/statistics"})}
    stats = upgraded(old["/gmam/statistics"], PlanStatistics)
    assert stats.found_transitions == 3 and stats.method == old["/gmam/statistics"].method
    assert stats.search_time == old["/gmam/statistics"].search_time and stats.first_plan_time == 0.0
    request = upgraded(old["/gmam/request"], PlanRequest)
    assert request.seed == 7 and request.method == "gmam"
    assert request.object_goal.position.x == old["/gmam/request"].object_goal.position.x
    assert list(request.start_state.name) == []  # absent from its definition: the default


@pytest.mark.ros
def test_an_undamaged_new_bag_replays(new_bag):
    pytest.importorskip("rclpy")
    from gmam_planner.ros.replay import replay_bag
    counts = replay_bag(new_bag, rate=float("inf"))
    assert counts["/joint_states"] == 27 and counts["/gmam/trajectory"] == 1
