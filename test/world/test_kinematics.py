"""FK and IK of the workcell's arms (gmam_planner.world.kinematics), on the real cell files
(config/shelves.yaml, config/table.yaml; conftest's `shelves` and `table`)."""
from __future__ import annotations

import numpy as np

from gmam_planner.cell.geometry import Pose


def test_fk_ik_round_trip(table):
    rng = np.random.default_rng(3)
    done = 0
    for arm in ("a_left", "b_right"):
        tries = 0
        while tries < 50 and done < 6:
            tries += 1
            q = table.sample_config(arm, rng)
            if not table.arm_valid(arm, q):
                continue
            target = table.kinematics.fk(arm, q)
            sol = table.kinematics.ik(arm, target, rng, seed_q=q + rng.normal(0, 0.2, 7), restarts=8)
            assert sol is not None, (arm, q)
            got = table.kinematics.fk(arm, sol)
            assert got.distance(target) <= 0.005 and got.angle(target) <= 0.05
            lo, hi = table.limits(arm)
            assert np.all(sol >= lo) and np.all(sol <= hi)
            done += 1
    assert done >= 6


def test_the_wrist_reach_test_never_rejects_a_reachable_pose(table):
    """IK skips targets whose wrist point no configuration reaches; every grasp frame that FK
    gives for a sampled configuration passes, and points far out do not."""
    rng = np.random.default_rng(11)
    for arm in table.arms:
        for _ in range(400):
            reachable = table.kinematics.fk(arm, table.sample_config(arm, rng))
            assert table.kinematics.wrist_reaches(arm, reachable)
        home = table.kinematics.fk(arm, table.home(arm))
        above = Pose.of(home.position + np.array([0.0, 0.0, 1.5]), home.orientation)
        assert not table.kinematics.wrist_reaches(arm, above)


def test_the_grasp_reach_ball_holds_every_pose_the_wrist_test_passes(table):
    """Every FK grasp frame lies in the ball, and so does every wrist-passing target sampled
    in a box about it; the ball is an arm's size, not the cell's."""
    rng = np.random.default_rng(12)
    for arm in table.arms:
        centre, radius = table.kinematics.grasp_reach(arm)
        assert 0.8 < radius < 2.0
        for _ in range(200):
            grasp = table.kinematics.fk(arm, table.sample_config(arm, rng))
            assert np.linalg.norm(grasp.position - centre) <= radius
        home = table.kinematics.fk(arm, table.home(arm))
        passed = 0
        for _ in range(400):
            target = Pose.of(centre + rng.uniform(-1.5, 1.5, 3) * radius, home.orientation)
            if table.kinematics.wrist_reaches(arm, target):
                passed += 1
                assert np.linalg.norm(target.position - centre) <= radius
        assert passed > 0
    table.set_configs({a: table.home(a) for a in table.arms})


def test_ik_out_of_reach_fails_at_once_and_draws_its_seeds(table):
    """A target out of the wrist's reach returns None without solving, having drawn the same
    random seeds as a full attempt: the caller's random stream, and so its plans, are the
    same with or without the test."""
    arm = table.arms[0]
    home = table.kinematics.fk(arm, table.home(arm))
    far = Pose.of(home.position + np.array([0.0, 0.0, 1.5]), home.orientation)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    assert table.kinematics.ik(arm, far, a, restarts=4) is None
    lo, hi = table.limits(arm)
    for _ in range(4):
        b.uniform(lo, hi)
    assert a.random() == b.random()


def test_ik_tries_the_next_seed_when_accept_rejects_a_solution(table):
    """A solution the caller's ``accept`` rejects (e.g. a hand in the held object) counts as
    a failed branch: IK goes on to its restarts and returns the first accepted one, or None."""
    arm = table.arms[0]
    rng = np.random.default_rng(4)
    q0 = table.home(arm) + 0.2
    target = table.kinematics.fk(arm, q0)
    first = table.kinematics.ik(arm, target, np.random.default_rng(8), seed_q=q0, restarts=8)
    assert first is not None and np.allclose(first, q0, atol=1e-3)  # the seed itself solves it
    seen = []

    def not_the_seed(q: np.ndarray) -> bool:
        seen.append(q)
        return not np.allclose(q, first, atol=1e-2)

    other = table.kinematics.ik(arm, target, np.random.default_rng(8), seed_q=q0, restarts=8,
                                accept=not_the_seed)
    assert other is not None and len(seen) >= 2  # a random restart found another branch
    assert not np.allclose(other, first, atol=1e-2)
    got = table.kinematics.fk(arm, other)
    assert got.distance(target) <= 0.005 and got.angle(target) <= 0.05
    assert table.kinematics.ik(arm, target, rng, seed_q=q0, restarts=3, accept=lambda q: False) is None
    table.set_configs({a: table.home(a) for a in table.arms})


def test_grasp_frame_convention(shelves):
    """Grasp frame 1.5 cm behind the <side>_gripper frame, z = approach, y = fingers."""
    q = np.zeros(7)
    g = shelves.kinematics.fk("left", q)
    a = shelves.scene.arm_info["left"]
    pb = shelves.client
    tips = [j for j in range(pb.getNumJoints(a.body)) if pb.getJointInfo(a.body, j)[12].decode()
            in ("l_gripper_l_finger", "l_gripper_r_finger")]
    centres = [np.mean(pb.getAABB(a.body, j), axis=0) for j in tips]
    mid = (centres[0] + centres[1]) / 2
    rot = g.matrix()[:3, :3]
    local = rot.T @ (centres[0] - centres[1])
    assert abs(local[1]) > 0.03 and abs(local[0]) < 0.01  # fingers separate along y
    assert abs((rot.T @ (mid - g.position))[1]) < 0.005
    shelves.set_config("left", shelves.home("left"))
