"""The pybullet workcell (gmam_planner.world.workcell) on the real cell files (config/shelves.yaml,
config/table.yaml; conftest's `shelves` and `table`): its arms' description, the collision
checks, its state, and the cell designs."""
from __future__ import annotations

import numpy as np
import pybullet

from gmam_planner.cell.geometry import Pose
from gmam_planner.cell.model import ARM_JOINTS
from workcell_fixtures import ORIENTATIONS, STABLE_Z, can_grasp, side_grasp, surface_points, top_grasp


def test_joint_names_and_limits_match_urdf(table):
    assert table.arms == ("a_left", "a_right", "b_left", "b_right")
    assert table.joint_names("b_right") == [f"baxter_b/right_{j}" for j in ARM_JOINTS]
    for arm in table.arms:
        assert table.dof(arm) == 7
        lo, hi = table.limits(arm)
        np.testing.assert_allclose(lo, [-1.7017, -2.147, -3.0542, -0.05, -3.059, -1.5708, -3.059], atol=1e-4)
        np.testing.assert_allclose(hi, [1.7017, 1.047, 3.0542, 2.618, 3.059, 2.094, 3.059], atol=1e-4)
        np.testing.assert_allclose(table.velocity_limits(arm), [1.5] * 4 + [4.0] * 3)


def test_home_configurations_valid(shelves, table):
    for wc in (shelves, table):
        home = {a: wc.home(a) for a in wc.arms}
        for arm, q in home.items():
            lo, hi = wc.limits(arm)
            assert np.all(q >= lo) and np.all(q <= hi)
            assert wc.arm_valid(arm, q)
        assert wc.state_valid(home, None), wc.colliding_pairs()


def test_arm_inside_obstacles_invalid(shelves, table):
    rng = np.random.default_rng(0)
    cases = [(table, "a_left", table.cell.obstacle("table"), (0.6, 0.2)),
             (shelves, "left", shelves.cell.obstacle("shelf_high"), (0.45, 1.05))]
    for wc, arm, box, (x, y) in cases:
        q = None
        for _, quat in ORIENTATIONS:  # the grasp frame 1 cm inside the board / table top
            q = wc.kinematics.ik(arm, Pose.of((x, y, box.top - 0.01), quat), rng, restarts=8,
                                 check_collision=False)
            if q is not None:
                break
        assert q is not None
        assert not wc.arm_valid(arm, q)
        assert not wc.state_valid({arm: q})
        assert not wc.motion_valid(arm, wc.home(arm), q)
        wc.set_config(arm, wc.home(arm))
    assert shelves.motion_valid("left", shelves.home("left"), shelves.home("left"))


def test_two_arms_overlapping_invalid(shelves):
    rng = np.random.default_rng(1)
    target = Pose.of((0.65, 0.0, 1.0), top_grasp())
    ql = shelves.kinematics.ik("left", target, rng)
    qr = shelves.kinematics.ik("right", target, rng)
    assert ql is not None and qr is not None
    assert shelves.arm_valid("left", ql) and shelves.arm_valid("right", qr)
    assert not shelves.state_valid({"left": ql, "right": qr})
    assert shelves.state_valid({"left": ql, "right": shelves.home("right")})
    assert not shelves.segment_valid({"right": shelves.home("right")}, {"right": qr})
    shelves.set_configs({"left": shelves.home("left"), "right": shelves.home("right")})


def test_grasped_object_carried_without_false_contacts(shelves):
    rng = np.random.default_rng(2)
    bin_top = shelves.cell.obstacle("bin").top
    grasp = Pose.of((0.0, 0.0, 0.04), top_grasp())  # gripper in object frame
    q = None
    for x, y in ((0.32, -0.95), (0.35, -1.0), (0.38, -0.95)):  # top grasps reach the bin's near side
        obj = Pose.of((x, y, bin_top + STABLE_Z))
        q = shelves.kinematics.ik("right", obj * grasp, rng)
        if q is not None:
            break
    assert q is not None
    others = {"left": shelves.home("left")}
    held = {"right": grasp}
    assert shelves.state_valid({"right": q, **others}, obj, held), shelves.colliding_pairs()
    assert shelves.kinematics.object_pose_from_grasp("right", q, grasp).distance(obj) < 0.006
    # sunk 1 cm into the bin: object vs obstacle
    sunk = Pose.of(obj.position - [0, 0, 0.012], obj.orientation)
    assert not shelves.state_valid({"right": q}, sunk, {"right": grasp})
    # fingers through the object: allowed only for the holding arm
    shifted = Pose.of((0.0, 0.012, 0.04), top_grasp())
    q2 = shelves.kinematics.ik("right", obj * shifted, rng, seed_q=q)
    assert q2 is not None
    assert not shelves.state_valid({"right": q2}, obj, None)
    assert shelves.state_valid({"right": q2}, obj, {"right": shifted})
    # carried 15 cm up along a straight segment: object follows the grasp
    above = Pose.of(obj.position + [0, 0, 0.15], obj.orientation)
    lifted = shelves.kinematics.ik("right", above * grasp, rng, seed_q=q)
    assert lifted is not None
    assert shelves.segment_valid({"right": q}, {"right": lifted}, holding=held, resolution=0.02)
    # the object absent: nothing to touch
    assert shelves.state_valid({"right": q2}, None)
    shelves.set_configs({a: shelves.home(a) for a in shelves.arms})


def test_two_workcells_do_not_interfere(shelves, table):
    # both fixtures alive: each uses its own client
    assert shelves.scene.cid != table.scene.cid
    q = shelves.home("left")
    before = shelves.checks
    assert shelves.arm_valid("left", q)
    assert shelves.checks == before + 1


def test_shelves_no_surface_shared_but_handoff_possible(shelves):
    rng = np.random.default_rng(0)
    cell = shelves.cell
    for surface in cell.start_surfaces:
        pts = surface_points(shelves, surface)
        assert any(can_grasp(shelves, "left", p, rng) for p in pts), surface
        assert not any(can_grasp(shelves, "right", p, rng) for p in pts), surface
    pts = surface_points(shelves, "bin")
    assert any(can_grasp(shelves, "right", p, rng) for p in pts)
    assert not any(can_grasp(shelves, "left", p, rng) for p in pts)
    # a handoff pose in the air: left grasps from the top, right from the side
    obj = Pose.of((0.6, 0.0, 1.1))
    gl = Pose.of((0.0, 0.0, 0.04), top_grasp())  # gripper poses in the object frame
    gr = Pose.of((0.0, 0.0, -0.03), side_grasp(np.pi / 2))
    ql = shelves.kinematics.ik("left", obj * gl, rng)
    qr = shelves.kinematics.ik("right", obj * gr, rng)
    assert ql is not None and qr is not None
    assert shelves.state_valid({"left": ql, "right": qr}, obj, {"left": gl, "right": gr}), \
        shelves.colliding_pairs()
    shelves.set_configs({a: shelves.home(a) for a in shelves.arms})


def test_table_no_arm_reaches_start_and_goal(table):
    rng = np.random.default_rng(0)
    start = surface_points(table, "start_pad", n=5)
    goal = surface_points(table, "bin", n=5)
    reach_start = {a for a in table.arms if any(can_grasp(table, a, p, rng, restarts=1) for p in start)}
    reach_goal = {a for a in table.arms if any(can_grasp(table, a, p, rng, restarts=1) for p in goal)}
    assert reach_start == {"a_right"}
    assert reach_goal == {"b_right"}
    assert not reach_start & reach_goal


def test_table_right_arms_share_no_point(table):
    rng = np.random.default_rng(0)
    quats = [q for _, q in ORIENTATIONS[1::2]]
    hits = 0
    for z in (1.1,):
        for x in np.arange(0.3, 1.21, 0.2):
            for y in np.arange(-0.3, 1.91, 0.2):
                p = (x, y, z)
                if not any(table.kinematics.ik("a_right", Pose.of(p, q), rng, restarts=1,
                                               check_collision=False) is not None for q in quats):
                    continue
                hits += 1
                assert not any(table.kinematics.ik("b_right", Pose.of(p, q), rng, restarts=2,
                                                   check_collision=False) is not None for q in quats), p
    assert hits > 5


def test_the_joints_pybullet_holds_are_the_configurations_last_set(table):
    """set_config skips an arm already at the requested configuration, which is only right
    while pybullet's joints are what the workcell last set: IK (with its restarts), FK and the
    validity checks must all leave them so."""
    wc = table
    rng = np.random.default_rng(7)

    def agree() -> None:
        for arm in wc.arms:
            a = wc.scene.arm_info[arm]
            held = [s[0] for s in pybullet.getJointStates(a.body, a.joints, physicsClientId=wc.scene.cid)]
            assert np.array_equal(np.array(held), wc.config(arm)), arm

    for arm in wc.arms:
        target = wc.kinematics.fk(arm, wc.sample_config(arm, rng))
        agree()
        wc.set_config(arm, wc.home(arm))
        wc.kinematics.ik(arm, target, rng, restarts=3)
        agree()
        wc.kinematics.ik(arm, Pose.of([5.0, 0.0, 1.0]), rng, restarts=2)  # out of reach
        agree()
        wc.arm_valid(arm, wc.sample_config(arm, rng))
        wc.state_valid({a: wc.sample_config(a, rng) for a in wc.arms}, None, None)
        agree()
        q = wc.config(arm)
        wc.set_config(arm, q)  # the skipped case
        agree()
    for arm in wc.arms:
        wc.set_config(arm, wc.home(arm))
