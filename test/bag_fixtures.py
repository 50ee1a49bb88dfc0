"""Helpers of the bag tests: a short real plan and its request (two robots), the bag recorded by
the code of 2d246e0 (test/data), a ROS subscriber in another process for the replay, and the ways
of damaging a bag that the integrity checks must refuse."""
from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import DATA
from gmam_planner.cell.geometry import Pose, yaw_quat
from gmam_planner.trajectory.plan import ModeTransition, Plan, PlanStatistics, Trajectory

ARM_JOINTS = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")
JOINTS = ([f"baxter_a/left_{j}" for j in ARM_JOINTS] + [f"baxter_a/right_{j}" for j in ARM_JOINTS]
          + [f"baxter_b/left_{j}" for j in ARM_JOINTS])


URDF = {"baxter_a": "<robot name='baxter'><link name='base'/></robot>",
        "baxter_b": "<robot name='baxter'><link name='base'/><!-- b --></robot>"}


REQUEST = {"object_start": Pose.of((0.6, 0.2, 0.8), yaw_quat(0.5)), "object_goal": [0.7, -0.3, 0.8, 0, 0, 0,
                                                                                    1],
           "goal_tolerance": 0.05, "method": "gmam", "timeout": 30.0, "seed": 7}


OLD_BAG = DATA / "bag_2d246e0"  # recorded by the code of 2d246e0


def make_plan(duration=1.3, n=14, seed=0) -> Plan:
    """A short real plan: 21 joints of two robots, the object resting then carried."""
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, duration, n)
    positions = np.cumsum(rng.uniform(-0.1, 0.1, (n, len(JOINTS))), axis=0)
    obj = np.zeros((n, 7))
    half = n // 2
    obj[:, 0] = np.concatenate([np.full(half, 0.6), np.linspace(0.6, 0.9, n - half)])
    obj[:, 2] = 0.8
    obj[:, 3:] = [yaw_quat(y) for y in np.linspace(0.0, 0.8, n)]
    holding = [""] * half + ["a"] * (n - half)
    mid = float(times[half])
    transitions = [ModeTransition("move", ["a", "b", "c"], "b", "a", 0.0, mid, 1.25, "reach grasp"),
                   ModeTransition("transfer", ["a"], "a", "a", mid, duration, 0.5, "carry")]
    return Plan(transitions, Trajectory(JOINTS, times, positions, obj, holding),
                PlanStatistics(0.12, 33, 2, duration, 4242, "gmam", 3, duration + 1.0, 1))


SUBSCRIBER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String
    from gmam_msgs.msg import ModeTransition
    expected, timeout = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("replay_probe")
    got = {"js": [], "robot": [], "pose": 0, "desc": [], "transitions": []}
    node.create_subscription(JointState, "/joint_states",
        lambda m: got["js"].append((time.monotonic(), list(m.name), list(m.position))), 50)
    node.create_subscription(JointState, "/baxter_b/joint_states",
        lambda m: got["robot"].append(list(m.name)), 50)
    node.create_subscription(PoseStamped, "/gmam/object_pose",
        lambda m: got.__setitem__("pose", got["pose"] + 1), 50)
    node.create_subscription(ModeTransition, "/gmam/transitions",
        lambda m: got["transitions"].append((time.monotonic(), m.kind)), 10)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(String, "/robot_description", lambda m: got["desc"].append(m.data), latched)
    print("READY", flush=True)
    end = time.monotonic() + timeout
    while time.monotonic() < end and len(got["js"]) < expected:
        rclpy.spin_once(node, timeout_sec=0.05)
    for _ in range(10):  # drain what is in flight on the other topics
        rclpy.spin_once(node, timeout_sec=0.02)
    print(json.dumps(got), flush=True)
    node.destroy_node()
    rclpy.shutdown()
""")


def replay_to_subscriber(replay, monkeypatch) -> tuple[dict, float]:
    """Start SUBSCRIBER in another process on a private domain, run ``replay()``, and return
    what the subscriber received and how long ``replay()`` took."""
    pytest.importorskip("rclpy")
    pytest.importorskip("gmam_msgs.msg")
    env = dict(os.environ, ROS_DOMAIN_ID=str(100 + os.getpid() % 100),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(k, env[k])
    proc = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, "27", "15"], stdout=subprocess.PIPE,
                            text=True, env=env)
    try:
        assert proc.stdout.readline().strip() == "READY"
        t0 = time.monotonic()
        replay()
        replay_time = time.monotonic() - t0
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    return json.loads(out.strip().splitlines()[-1]), replay_time


def damaged_copy(tmp_path, offset: int, length: int = 2000) -> Path:
    import shutil
    copy = tmp_path / "damaged"
    shutil.copytree(OLD_BAG, copy)
    mcap = next(copy.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    data[offset:offset + length] = b"\xff" * len(data[offset:offset + length])
    mcap.write_bytes(bytes(data))
    return copy


# ---- damage ---------------------------------------------------------------------------------

def mcap_file(bag: Path) -> Path:
    (file,) = bag.glob("*.mcap")
    return file


def flip(file: Path, offset: int, bit: int = 0) -> None:
    data = bytearray(file.read_bytes())
    data[offset] ^= 1 << bit
    file.write_bytes(bytes(data))


def message_offset(file: Path, topic: str, index: int) -> tuple[int, bytes]:
    """Where in the file the data of the ``index``-th message on ``topic`` lies (chunks are
    uncompressed), and that data."""
    from mcap.reader import make_reader
    with file.open("rb") as f:
        data = [m.data for _, _, m in make_reader(f).iter_messages(topics=[topic])][index]
    whole = file.read_bytes()
    assert whole.count(data) == 1
    return whole.index(data), data


def summary_of(file: Path):
    from mcap.reader import make_reader
    with file.open("rb") as f:
        return make_reader(f).get_summary()


def footer_start(file: Path) -> int:
    return file.stat().st_size - 8 - 29


def damage(bag: Path, where: str) -> str:
    """Damage the bag where the case says; returns what the refusal names."""
    file = mcap_file(bag)
    if where == "message":  # one bit of the last joint position of a /baxter_a/joint_states message
        offset, data = message_offset(file, "/baxter_a/joint_states", 5)
        from gmam_msgs_py.typestore import typestore
        last = struct.pack("<d", typestore().deserialize_cdr(data, "sensor_msgs/msg/JointState").position[-1])
        assert data.count(last) == 1
        flip(file, offset + data.index(last) + 1)  # a low mantissa bit of its last position
        return "checksum mismatch: crc validation failed in Chunk"
    if where == "message_index":  # outside every chunk, inside the data section
        offset = summary_of(file).chunk_indexes[0].message_index_offsets[1]
        flip(file, offset + 1 + 8 + 2 + 4 + 2)  # the first entry's log time
        return "checksum mismatch: crc validation failed in DataEnd"
    if where == "header":  # the library that tells a bag written with checksums
        flip(file, file.read_bytes().index(b"gmam_planner"), 0)
        return "checksum mismatch: crc validation failed in DataEnd"
    if where == "data_end_crc":
        start = struct.unpack_from("<Q", file.read_bytes(), footer_start(file) + 9)[0]
        flip(file, start - 2)
        return "checksum mismatch: crc validation failed in DataEnd"
    if where == "summary":  # the first schema repeated after the data section: a letter of its name
        start = struct.unpack_from("<Q", file.read_bytes(), footer_start(file) + 9)[0]
        flip(file, start + 20, 5)
        return "checksum mismatch: summary CRC"
    if where == "footer_offset":
        flip(file, footer_start(file) + 9 + 8, 1)  # summary_offset_start
        return "checksum mismatch: summary CRC"
    if where == "metadata_yaml":  # text no CRC covers: the arm holding the object at the end
        meta = bag / "metadata.yaml"
        text = meta.read_text()
        assert text.count('[["", 7], ["a", 7]]') == 1
        meta.write_text(text.replace('[["", 7], ["a", 7]]', '[["", 7], ["c", 7]]'))
        return "metadata.yaml does not say what the recording's own copy of it says"
    raise AssertionError(where)
