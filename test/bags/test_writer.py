"""MCAP rosbag2 recording of plans (gmam_planner.bags.writer, .messages, .storage): what a bag
holds, read back with rosbags and with mcap + mcap_ros2; bags written atomically, under new
names, reproducibly; plans that cannot be recorded refused."""
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from bag_fixtures import ARM_JOINTS, JOINTS, REQUEST, URDF, make_plan
from conftest import ROOT
from gmam_planner import bags
from gmam_planner.bags.messages import MessageBuilder
from gmam_planner.bags.names import TMP_PREFIX


def test_round_trip_rosbags(written):
    directory, path, plan = written
    assert path == directory / "plan_1" and (path / "metadata.yaml").is_file()
    assert [p.name for p in directory.iterdir()] == ["plan_1"]  # no temporaries left
    request, back = bags.read_plan_bag(path)
    np.testing.assert_array_equal(back.trajectory.positions, plan.trajectory.positions)
    np.testing.assert_allclose(back.trajectory.times, plan.trajectory.times, atol=1e-9)
    np.testing.assert_allclose(back.trajectory.object_poses, plan.trajectory.object_poses, atol=1e-15)
    assert back.trajectory.joint_names == JOINTS
    assert back.trajectory.holding == plan.trajectory.holding
    assert back.statistics == plan.statistics
    assert [(t.kind, t.arms, t.from_state, t.to_state, t.cost, t.comment) for t in back.transitions] == \
        [(t.kind, t.arms, t.from_state, t.to_state, t.cost, t.comment) for t in plan.transitions]
    for a, b in zip(back.transitions, plan.transitions):
        assert a.start_time == pytest.approx(b.start_time, abs=1e-9)
        assert a.end_time == pytest.approx(b.end_time, abs=1e-9)
    assert request["seed"] == 7 and request["method"] == "gmam" and request["timeout"] == 30.0
    np.testing.assert_allclose(request["object_start"].position, REQUEST["object_start"].position)
    np.testing.assert_allclose(request["object_goal"].position, [0.7, -0.3, 0.8])


def test_topics_timing_and_joint_states(written):
    _, path, plan = written
    msgs = list(bags.read_messages(path))
    by_topic: dict[str, list] = {}
    for topic, ns, _, msg in msgs:
        by_topic.setdefault(topic, []).append((ns, msg))
    assert set(by_topic) == {"/gmam/request", "/gmam/statistics", "/gmam/trajectory",
                             "/gmam/object_trajectory",
                             "/gmam/transitions", "/joint_states", "/baxter_a/joint_states",
                             "/baxter_b/joint_states", "/tf", "/robot_description",
                             "/baxter_a/robot_description", "/baxter_b/robot_description"}
    stamps = [ns for _, ns, _, _ in msgs]
    assert stamps == sorted(stamps) and stamps[0] == bags.BASE_TIME_NS
    # transitions at their start time
    assert [ns - bags.BASE_TIME_NS for ns, _ in by_topic["/gmam/transitions"]] == \
        [round(t.start_time * 1e9) for t in plan.transitions]
    # joint states: 0, 0.05 ... 1.25 and the end 1.3 -> 27 samples, interpolated linearly
    js = by_topic["/joint_states"]
    t = np.array([(ns - bags.BASE_TIME_NS) * 1e-9 for ns, _ in js])
    np.testing.assert_allclose(t, np.append(np.arange(26) * 0.05, 1.3), atol=1e-9)
    for ns, m in js:
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == ns
        assert list(m.name) == JOINTS
    pos = np.array([m.position for _, m in js])
    for j in (0, 9, 20):
        np.testing.assert_allclose(pos[:, j], np.interp(t, plan.trajectory.times,
                                                        plan.trajectory.positions[:, j]),
                                   atol=1e-12)
    # per robot: URDF names, same values
    a = by_topic["/baxter_a/joint_states"]
    assert list(a[0][1].name) == [f"left_{j}" for j in ARM_JOINTS] + [f"right_{j}" for j in ARM_JOINTS]
    b = by_topic["/baxter_b/joint_states"]
    assert list(b[0][1].name) == [f"left_{j}" for j in ARM_JOINTS]
    np.testing.assert_array_equal(np.array([m.position for _, m in b]), pos[:, 14:])
    # tf: world -> object, at the same samples; at the end the object's last pose
    tf = by_topic["/tf"]
    assert len(tf) == len(js)
    last = tf[-1][1].transforms[0]
    assert (last.header.frame_id, last.child_frame_id) == ("world", "object")
    assert last.transform.translation.x == pytest.approx(0.9)
    # robot descriptions: one per robot, the first also on /robot_description
    assert by_topic["/robot_description"][0][1].data == URDF["baxter_a"]
    assert by_topic["/baxter_b/robot_description"][0][1].data == URDF["baxter_b"]


def test_robot_description_is_transient_local(written):
    from ruamel.yaml import YAML
    meta = YAML(typ="safe").load((written[1] / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    for topic in ("/robot_description", "/baxter_a/robot_description"):
        assert qos[topic][0]["durability"] == "transient_local"
        assert qos[topic][0]["reliability"] == "reliable"
    assert qos["/joint_states"][0]["durability"] == "volatile"
    assert meta["storage_identifier"] == "mcap" and meta["version"] == 9
    assert meta["custom_data"]["gmam.format"] == "1"


def test_a_new_bag_under_a_taken_name_gets_the_next_free_one(written):
    """Two plans recorded in the same second with the same seed: both kept, none overwritten."""
    directory, path, plan = written
    before = path.stat().st_mtime_ns
    second = bags.write_new_plan_bag(directory, "plan_1", REQUEST, plan, URDF)
    third = bags.write_new_plan_bag(directory, "plan_1", REQUEST, plan, URDF)
    assert (second.name, third.name) == ("plan_1_2", "plan_1_3")
    assert path.stat().st_mtime_ns == before
    for p in (path, second, third):
        assert bags.read_plan_bag(p)[1].trajectory.joint_names == JOINTS


def test_the_same_plan_writes_byte_identical_bags(tmp_path):
    plan = make_plan()
    a = bags.write_plan_bag(tmp_path / "1", "same", REQUEST, plan, URDF)
    b = bags.write_plan_bag(tmp_path / "2", "same", REQUEST, plan, URDF)
    assert (a / "same.mcap").read_bytes() == (b / "same.mcap").read_bytes()
    assert (a / "metadata.yaml").read_text() == (b / "metadata.yaml").read_text()


def test_existing_name_refused(written):
    directory, path, plan = written
    with pytest.raises(FileExistsError):
        bags.write_plan_bag(directory, "plan_1", REQUEST, plan)
    assert bags.read_plan_bag(path)[1].trajectory.joint_names == JOINTS


def test_read_with_mcap_ros2(written):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    _, path, plan = written
    files = list(path.glob("*.mcap"))
    assert len(files) == 1
    with files[0].open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        topics = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=["/gmam/trajectory", "/gmam/transitions", "/joint_states", "/robot_description"]):
            topics.setdefault(channel.topic, []).append((message.log_time, decoded, schema.name))
    (log_time, traj, schema_name), = topics["/gmam/trajectory"]
    assert schema_name == "trajectory_msgs/msg/JointTrajectory" and log_time == bags.BASE_TIME_NS
    assert list(traj.joint_names) == JOINTS
    np.testing.assert_array_equal(np.array([p.positions for p in traj.points]), plan.trajectory.positions)
    np.testing.assert_allclose([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                                for p in traj.points],
                               plan.trajectory.times, atol=1e-9)
    assert [m.kind for _, m, _ in topics["/gmam/transitions"]] == ["move", "transfer"]
    assert topics["/gmam/transitions"][1][1].start_time.nanosec == round(plan.transitions[1].start_time * 1e9)
    assert len(topics["/joint_states"]) == 27
    assert topics["/robot_description"][0][1].data == URDF["baxter_a"]


def test_exception_mid_write_leaves_nothing(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = MessageBuilder.serialize

    def failing(self, msg):
        calls["n"] += 1
        if calls["n"] == 40:
            raise RuntimeError("disk on fire")
        return real(self, msg)

    monkeypatch.setattr(MessageBuilder, "serialize", failing)
    with pytest.raises(RuntimeError, match="disk on fire"):
        bags.write_plan_bag(tmp_path, "broken", REQUEST, make_plan(), URDF)
    assert calls["n"] == 40
    assert list(tmp_path.iterdir()) == []
    assert bags.list_bags(tmp_path) == []


def test_killed_writer_leaves_no_bag_and_is_cleaned(tmp_path):
    """A writer killed (SIGKILL) mid-write leaves only a dot temporary; the next write removes it."""
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(ROOT / 'test')!r})
        from bag_fixtures import make_plan, REQUEST, URDF
        from gmam_planner.bags.messages import MessageBuilder
        from gmam_planner import bags
        real = MessageBuilder.serialize
        n = [0]
        def slow(self, msg):
            n[0] += 1
            if n[0] == 30:
                print("WRITING", flush=True)
                time.sleep(60)
            return real(self, msg)
        MessageBuilder.serialize = slow
        bags.write_plan_bag(sys.argv[1], "victim", REQUEST, make_plan(), URDF)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "WRITING"
        temps = [p for p in tmp_path.iterdir() if p.name.startswith(TMP_PREFIX)]
        assert len(temps) == 1 and (temps[0] / "victim" / "victim.mcap").exists()
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert not (tmp_path / "victim").exists() and bags.list_bags(tmp_path) == []
    bags.write_plan_bag(tmp_path, "next", REQUEST, make_plan(), URDF)
    assert [p.name for p in tmp_path.iterdir()] == ["next"]
    assert bags.list_bags(tmp_path) == [tmp_path / "next"]


def test_invalid_plans_refused(tmp_path):
    plan = make_plan()
    plan.trajectory.positions = plan.trajectory.positions[:, :5]
    with pytest.raises(bags.BagError):
        bags.write_plan_bag(tmp_path, "bad", REQUEST, plan)
    with pytest.raises(bags.BagError, match="robot name"):
        bags.write_plan_bag(tmp_path, "bad2", REQUEST, make_plan(), {"bad name": "<robot/>"})
    assert list(tmp_path.iterdir()) == []


def test_single_point_plan(tmp_path):
    plan = make_plan(n=1)
    _, back = bags.read_plan_bag(bags.write_plan_bag(tmp_path, "one", REQUEST, plan))
    np.testing.assert_array_equal(back.trajectory.positions, plan.trajectory.positions)


def test_request_from_service_request(tmp_path):
    pytest.importorskip("rclpy")
    srv = pytest.importorskip("gmam_msgs.srv")
    req = srv.PlanManipulation.Request(method="random_mmp", timeout=5.0, seed=99, goal_tolerance=0.1)
    req.object_start.position.x = 0.4
    req.object_start.orientation.w = 1.0  # object_goal keeps the all-zero quaternion: read as identity
    path = bags.write_plan_bag(tmp_path, "srv", req, make_plan(n=2))
    request, _ = bags.read_plan_bag(path)
    assert (request["method"], request["seed"], request["timeout"]) == ("random_mmp", 99, 5.0)
    assert request["goal_tolerance"] == pytest.approx(0.1)
    assert request["object_start"].position[0] == pytest.approx(0.4)
    np.testing.assert_allclose(request["object_goal"].orientation, [0, 0, 0, 1])


def test_velocities_and_accelerations_of_a_timed_trajectory_read_back(tmp_path):
    plan = make_plan()
    n, j = plan.trajectory.positions.shape
    rng = np.random.default_rng(9)
    plan.trajectory.velocities = rng.uniform(-1, 1, (n, j))
    plan.trajectory.accelerations = rng.uniform(-3, 3, (n, j))
    path = bags.write_plan_bag(tmp_path, "timed", REQUEST, plan, URDF, joint_state_rate=20.0)
    _, back = bags.read_plan_bag(path)
    np.testing.assert_array_equal(back.trajectory.velocities, plan.trajectory.velocities)
    np.testing.assert_array_equal(back.trajectory.accelerations, plan.trajectory.accelerations)
    # the paper's timing has none, and reads back as none
    _, bare = bags.read_plan_bag(bags.write_plan_bag(tmp_path, "bare", REQUEST, make_plan(), URDF))
    assert bare.trajectory.velocities is None and bare.trajectory.accelerations is None


def test_the_requests_start_state_is_recorded(tmp_path):
    request = dict(REQUEST, start_joint_names=JOINTS[:7], start_joint_positions=[0.1 * i for i in range(7)])
    request_back, _ = bags.read_plan_bag(bags.write_plan_bag(tmp_path, "from_state", request, make_plan(),
                                                             URDF))
    assert request_back["start_joint_names"] == list(JOINTS[:7])
    assert request_back["start_joint_positions"] == pytest.approx([0.1 * i for i in range(7)])
    plain, _ = bags.read_plan_bag(bags.write_plan_bag(tmp_path, "plain", REQUEST, make_plan(), URDF))
    assert plain["start_joint_names"] == [] and plain["start_joint_positions"] == []


def test_a_trajectory_with_a_non_finite_position_is_not_recorded(tmp_path):
    plan = make_plan()
    plan.trajectory.positions[3, 2] = np.inf
    with pytest.raises(bags.BagError, match="not all finite"):
        bags.write_plan_bag(tmp_path, "plan", REQUEST, plan, URDF)
    assert list(tmp_path.iterdir()) == []


def test_a_bag_directory_that_is_a_file_is_said_so_not_taken_for_a_used_name(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(NotADirectoryError, match="is not a directory"):
        bags.write_new_plan_bag(blocker, "plan", REQUEST, make_plan(), URDF)


def test_a_bag_path_is_absolute_whatever_directory_it_was_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = bags.write_plan_bag(Path("bags"), "plan", REQUEST, make_plan(), URDF)
    assert path.is_absolute() and path == tmp_path / "bags" / "plan"
