"""The collision margins (gmam_planner.world.margins, tested by gmam_planner.world.distances):
with collision.clearance or collision.arm_clearance the contact pass meets grown copies of the
boxes and of the robots' bodies, and decides as the exact distances do; and end to end, a cell
with a margin plans, and its plan keeps it.

The workcell tests run on the real cell files (conftest's `shelves` and `table`).  End to end:
The shipped shelves cell with ``collision.clearance: 0.01`` (or ``arm_clearance: 0.01``) is
preprocessed (from the artifact cache, else computed, about 15 s) and planned with G_MAM;
every sample of its trajectory is then measured with Bullet's exact distances (``gmam
check``'s closest approaches), beside the plan of the same query in the shipped cell.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pybullet
import pytest
import yaml

from conftest import CONFIG, object_arm_distance_brute, shelves_planning
from gmam_planner.bench.queries import random_queries
from gmam_planner.cell.geometry import Pose
from gmam_planner.cell.parse import load_cell
from gmam_planner.planner import Planner, PlanningRequest
from gmam_planner.preprocessing.pipeline import preprocess
from gmam_planner.status import Status
from gmam_planner.trajectory.check import (
    check_trajectory,
    closest_approach,
    closest_arm_approach,
    closest_body_approach,
)
from gmam_planner.world.workcell import Workcell
from workcell_fixtures import OBJ_HALF_H, STABLE_Z

# every test builds workcells with a margin and samples many states (or plans)
pytestmark = pytest.mark.slow


def _obstacle_distance(wc: Workcell, arm: str, q) -> float:
    """Exact least distance (m) between the arm's links at ``q`` and the cell's obstacle boxes."""
    wc.set_config(arm, q)
    info, best = wc.scene.arm_info[arm], np.inf
    for body in wc.scene.obstacle_bodies.values():
        for link in info.links:
            for p in pybullet.getClosestPoints(info.body, body, 0.1, linkIndexA=link,
                                               physicsClientId=wc.scene.cid):
                best = min(best, p[8])
    return best


def test_clearance_keeps_the_arms_that_far_from_every_obstacle(shelves):
    clearance = 0.02
    padded = Workcell(dataclasses.replace(shelves.cell, clearance=clearance))
    try:
        rng = np.random.default_rng(3)
        arm, info = "left", shelves.scene.arm_info["left"]
        near, far = [], []
        while len(near) < 6 or len(far) < 6:
            q = rng.uniform(info.lo, info.hi)
            if not shelves.state_valid({arm: q}):
                continue
            d = _obstacle_distance(shelves, arm, q)
            if d < clearance - 0.001:  # free, but within the clearance
                near.append(q)
                assert not padded.arm_valid(arm, q) and not padded.state_valid({arm: q})
                assert padded.colliding_pairs() == []  # no contact: a margin, which gmam check names
                assert padded.distances.closest_obstacle(clearance)[0] == pytest.approx(d, abs=1e-9)
            elif d > clearance + 0.001:  # the shadow is the box swept by a ball: exact at its corners too
                far.append(q)
                assert padded.arm_valid(arm, q) and padded.state_valid({arm: q})
        # the same in the arm's own filter mode, which a run of arm_valid calls switches to
        for _ in range(2):
            assert [padded.arm_valid(arm, q) for q in near + far] == [False] * len(near) + [True] * len(far)
        assert padded.filter_mode == 0
        # the object: at rest as without clearance; carried, it keeps the clearance but from
        # the top face it is above (a stable pose is 2 mm above its board)
        board, wall = shelves.cell.obstacle("shelf_low"), shelves.cell.obstacle("shelf_side_near")
        upper = shelves.cell.obstacle("shelf_high")
        rest = Pose.of((0.5, 1.1, board.top + STABLE_Z))
        by_wall = Pose.of((wall.position[0] + wall.size[0] / 2 + 0.005 + 0.02, 1.1, rest.position[2]))
        under_upper = Pose.of((0.5, 1.1, upper.position[2] - upper.size[2] / 2 - 0.01 - OBJ_HALF_H))
        home = {a: padded.home(a) for a in padded.arms}
        held = {"left": Pose.identity()}  # the flag that it is carried; the hand is far from it
        for wc in (shelves, padded):
            assert wc.state_valid(home, rest) and wc.state_valid(home, rest, held)
            assert not wc.state_valid(home, Pose.of(rest.position - [0, 0, 0.004], rest.orientation))
            assert wc.state_valid(home, by_wall)
        assert shelves.state_valid(home, by_wall, held) and not padded.state_valid(home, by_wall, held)
        assert shelves.state_valid(home, under_upper, held)
        assert not padded.state_valid(home, under_upper, held)
    finally:
        padded.close()
        shelves.set_configs({a: shelves.home(a) for a in shelves.arms})


@pytest.mark.parametrize("cell_name", ["shelves", "table"])
def test_the_rounded_shadows_decide_as_the_exact_distances_to_the_boxes_do(request, cell_name):
    """With collision.clearance the arms (and a carried object) meet each box's shadow, the box
    swept by a ball a little larger than the clearance, and only what touches one is measured:
    on random states, arm_valid and state_valid (an arm alone, and holding the object at its
    hand) say what Bullet's closest points to the boxes themselves say, at edges and corners
    as at faces."""
    from gmam_planner.world.collision import SUPPORT_NORMAL_Z
    plain: Workcell = request.getfixturevalue(cell_name)
    clearance = 0.02
    padded = Workcell(dataclasses.replace(plain.cell, clearance=clearance))
    boxes = list(plain.scene.obstacle_bodies.values())

    def within(body, link=-1, spare_tops=False):
        for box in boxes:
            for p in pybullet.getClosestPoints(body, box, clearance, linkIndexA=link,
                                               physicsClientId=plain.scene.cid):
                if p[8] < clearance - 1e-4 and not (spare_tops and p[7][2] > SUPPORT_NORMAL_Z):
                    return True
        return False

    try:
        home = {a: plain.home(a) for a in plain.arms}
        rng = np.random.default_rng(4)

        def draws():
            """Random configurations of one arm, and the last free ones on the way from one
            towards another until it collides (near something: an obstacle, mostly)."""
            for i in range(400):
                arm = plain.arms[i % len(plain.arms)]
                lo, hi = plain.scene.arm_info[arm].lo, plain.scene.arm_info[arm].hi
                q0, q1 = rng.uniform(lo, hi), rng.uniform(lo, hi)
                yield arm, q0
                free = []
                for t in np.linspace(0.0, 1.0, 60)[1:]:
                    q = q0 + (q1 - q0) * t
                    if not plain.state_valid({**home, arm: q}):
                        break
                    free.append(q)
                yield from ((arm, q) for q in free[-4:])

        near = near_object = checked = 0
        for arm, q in draws():
            configs = {**home, arm: q}
            if not plain.state_valid(configs):
                continue
            a = plain.scene.arm_info[arm]
            close = any(within(a.body, link) for link in a.links)
            near += close
            assert padded.arm_valid(arm, configs[arm]) == (not close)
            assert padded.state_valid(configs) == (not close)
            held, at_hand = {arm: Pose.identity()}, plain.kinematics.fk(arm, configs[arm])
            if plain.state_valid(configs, at_hand, held):
                checked += 1
                obj = within(plain.scene.object, spare_tops=True)
                near_object += obj and not close
                assert padded.state_valid(configs, at_hand, held) == (not (close or obj))
                assert padded.state_valid(configs, at_hand) == (not close)  # at rest: none for the object
            plain.set_object_pose(None)
        assert near >= 10 and near_object >= 3 and checked >= 100
    finally:
        plain.set_configs({a: plain.home(a) for a in plain.arms})
        padded.close()


def test_arm_clearance_keeps_two_arms_that_far_apart_but_hands_holding_together(shelves):
    margin = 0.02
    padded = Workcell(dataclasses.replace(shelves.cell, arm_clearance=margin))
    try:
        rng = np.random.default_rng(5)
        near = far = 0
        home = {a: shelves.home(a) for a in shelves.arms}
        while near < 5 or far < 5:
            configs = {a: rng.uniform(shelves.scene.arm_info[a].lo, shelves.scene.arm_info[a].hi)
                       for a in shelves.arms}
            if not shelves.state_valid(configs):
                continue
            found = shelves.distances.closest_between_arms(0.1)
            d = np.inf if found is None else found[0]
            if d < margin - 0.001:  # free, but within the margin
                near += 1
                assert not padded.state_valid(configs) and not padded.distances.arms_apart(margin)
                assert padded.distances.arms_apart(d - 0.001)  # the margin is what decides
            elif d > margin + 0.001:
                far += 1
                body = shelves.distances.closest_to_bodies(margin)  # the margin keeps the bodies too (below)
                assert padded.state_valid(configs) == (body is None or body[0] >= margin - 1e-4)
                assert padded.distances.arms_apart(margin)
            # an arm alone against the static cell answers to the margin only near a robot's body
            for a, q in configs.items():
                shelves.set_config(a, q)
                body = shelves.distances.closest_to_bodies(margin + 0.001)
                if body is None or body[0] > margin + 0.0005:
                    assert padded.arm_valid(a, q) == shelves.arm_valid(a, q)
        padded.set_configs(home)
        shelves.set_configs(home)
    finally:
        padded.close()


def _body_distance_brute(wc, within):
    """The least distance from the arms' links to the robots' body parts, every pair the SRDF
    checks measured (no bounding-box cull)."""
    best = None
    for arm in wc.arms:
        parts, _, checked, links = wc.scene.body_pairs[arm]
        for p, (pbody, plink) in enumerate(parts):
            for i, link in enumerate(links):
                if checked[p, i]:
                    for c in wc.client.getClosestPoints(wc.scene.arm_info[arm].body, pbody, within,
                                                        linkIndexA=link, linkIndexB=plink):
                        best = c[8] if best is None else min(best, c[8])
    return best


def test_arm_clearance_keeps_arms_and_a_carried_object_off_the_robots_bodies_but_srdf_exceptions(shelves):
    margin = 0.01
    padded = Workcell(dataclasses.replace(shelves.cell, arm_clearance=margin))
    try:
        # the parts: the torso, pedestal and head of the robot; a shoulder mounted inside the
        # torso is never measured against it, a wrist or a finger is
        parts, _, checked, links = shelves.scene.body_pairs["left"]
        names = [shelves.scene.name(*part) for part in parts]
        assert {"baxter/torso", "baxter/pedestal", "baxter/head"} <= set(names)
        torso = checked[names.index("baxter/torso")]
        arm = shelves.scene.arm_info["left"]
        measured = {shelves.scene.name(arm.body, link) for link, on in zip(links, torso) if on}
        assert "baxter/left_wrist" in measured and "baxter/left_upper_shoulder" not in measured
        home = {a: shelves.home(a) for a in shelves.arms}
        assert padded.state_valid(home) and all(padded.arm_valid(a, q) for a, q in home.items())
        shelves.set_configs(home)
        left_links = {shelves.scene.name(arm.body, link) for link in arm.links}
        rng = np.random.default_rng(11)
        near = far = 0
        while near < 5 or far < 5:
            q = rng.uniform(arm.lo, arm.hi)
            if not shelves.arm_valid("left", q):
                continue
            found = shelves.distances.closest_to_bodies(0.1)
            brute = _body_distance_brute(shelves, 0.1)
            assert (found is None) == (brute is None)
            d = np.inf if found is None else found[0]
            if found is not None:
                assert d == pytest.approx(brute, abs=1e-9) and found[1] in left_links
            if d < margin - 0.001:  # free, but within the margin of the robot's body
                near += 1
                assert not padded.arm_valid("left", q) and not padded.state_valid({"left": q})
            elif d > margin + 0.001 and (padded.set_config("left", q)
                                         or padded.distances.closest_between_arms(margin) is None):
                far += 1
                assert padded.arm_valid("left", q) and padded.state_valid({"left": q})
        padded.set_configs(home)
        shelves.set_configs(home)
        # the carried object keeps the margin too; an object at rest does not
        x, y, z, _ = shelves.cell.robots[0].base  # yaw 0: +x is in front of the torso
        before_torso = Pose.of((x + 0.215, y, z))
        shelves.set_object_pose(before_torso)
        d, what, part = shelves.distances.closest_to_bodies(0.05, carried=True)
        assert what == "object" and part == "baxter/torso" and 0.0 < d < margin - 0.001
        assert shelves.distances.closest_to_bodies(0.05) is None  # the arms at home are farther
        held = {"left": Pose.identity()}  # (the grasp is not checked, only who may touch the object)
        assert shelves.state_valid(home, before_torso, held) and padded.state_valid(home, before_torso)
        assert not padded.state_valid(home, before_torso, held)
        shelves.set_object_pose(None)
    finally:
        padded.close()


@pytest.mark.parametrize("cell_name", ["shelves", "table"])
def test_the_grown_body_parts_decide_as_the_exact_distances_do(request, cell_name):
    """With collision.arm_clearance the contact pass meets grown copies of the robots' body parts
    and only the pairs touching one are measured: on random states, arm_valid and state_valid
    (an arm alone, and holding the object at its hand) say what Bullet's closest points to the
    parts themselves say."""
    plain: Workcell = request.getfixturevalue(cell_name)
    margin = 0.01
    padded = Workcell(dataclasses.replace(plain.cell, arm_clearance=margin))
    try:
        home = {a: plain.home(a) for a in plain.arms}
        rng = np.random.default_rng(3)
        near = checked = 0
        for i in range(1200):
            arm = plain.arms[i % len(plain.arms)]
            configs = {**home, arm: rng.uniform(plain.scene.arm_info[arm].lo, plain.scene.arm_info[arm].hi)}
            if not plain.state_valid(configs):
                continue
            body = any(d < margin - 1e-4 for d, *_ in plain.distances.body_distances(arm, margin))
            near += body
            assert padded.arm_valid(arm, configs[arm]) == (not body)
            padded.set_configs(configs)
            if padded.distances.arms_apart(margin):
                assert padded.state_valid(configs) == (not body)
            held, at_hand = {arm: Pose.identity()}, plain.kinematics.fk(arm, configs[arm])
            if plain.state_valid(configs, at_hand, held):
                obj = any(d < margin - 1e-4 for d, *_ in plain.distances.object_body_distances(margin))
                padded.set_configs(configs)
                if padded.distances.arms_apart(margin, held):
                    checked += 1
                    assert padded.state_valid(configs, at_hand, held) == (not (body or obj))
            plain.set_object_pose(None)
        assert near >= 5 and checked >= 100
    finally:
        plain.set_configs({a: plain.home(a) for a in plain.arms})
        padded.close()


def test_arm_clearance_keeps_a_carried_object_off_the_arms_that_stand_not_one_at_rest(shelves):
    """A sample of a carry (``object_moves``) keeps the object the margin from every arm that
    does not hold it; an object standing still (held for a handoff, or resting) does not, since
    an arm approaches it to grasp it; the holders' own links are never measured against it."""
    margin = 0.01
    padded = Workcell(dataclasses.replace(shelves.cell, arm_clearance=margin))
    try:
        home = {a: shelves.home(a) for a in shelves.arms}
        held = {"left": Pose.identity()}  # (the grasp is not checked, only who may touch the object)
        shelves.set_configs(home)
        hand = shelves.kinematics.fk("right").position
        right = shelves.scene.arm_info["right"]
        right_links = {shelves.scene.name(right.body, link) for link in right.link_order}
        rng = np.random.default_rng(2)
        near = far = 0
        for _ in range(4000):
            if near >= 5 and far >= 5:
                break
            pose = Pose.of(hand + rng.uniform(-0.12, 0.12, 3))
            if not shelves.state_valid(home, pose, held):
                continue
            found = shelves.distances.closest_object_to_arms(0.1, held)
            brute = object_arm_distance_brute(shelves, held, 0.1)
            assert (found is None) == (brute is None)
            d = np.inf if found is None else found[0]
            if found is not None:
                assert d == pytest.approx(brute, abs=1e-9)
                assert found[1] == "object" and found[2] in right_links
            padded.set_configs(home)
            padded.set_object_pose(pose)
            if not (padded.distances.arms_apart(margin, held) and padded.state_valid(home, pose, held)):
                continue  # (within the margin of a robot's body: not what this test is about)
            if d < margin - 0.001:
                near += 1
                assert not padded.state_valid(home, pose, held, object_moves=True)
                assert not padded.distances.object_apart(margin, held)
                assert padded.distances.object_apart(d - 0.001, held)
                # the near arm holding it too (a handoff) is not measured against it
                assert padded.distances.object_apart(margin, {"left": held["left"], "right": held["left"]})
            elif d > margin + 0.001:
                far += 1
                assert padded.state_valid(home, pose, held, object_moves=True)
        assert near >= 5 and far >= 5
    finally:
        shelves.set_object_pose(None)
        padded.close()


def test_arm_clearance_spares_the_hands_of_a_handoff_not_an_arriving_hand():
    from conftest import shelves_planning
    cell, wc, artifacts, _ = shelves_planning()
    padded = None
    try:
        handoff = artifacts.handoffs[0]
        grasps = [*handoff.first, *handoff.second]
        configs = {g.arm: g.q for g in grasps}
        both = {g.arm: artifacts.grasps[g.grasp].gripper_in_object for g in grasps}
        giver = {handoff.first[0].arm: both[handoff.first[0].arm]}
        wc.set_configs(configs)
        d = wc.distances.closest_between_arms(0.1)[0]
        assert d < 0.05  # the two hands hold the object close together
        padded = Workcell(dataclasses.replace(cell, arm_clearance=min(0.05, d + 0.01)))
        # without the margin each of these states is free
        assert wc.state_valid(configs, handoff.pose, both) and wc.state_valid(configs, handoff.pose, giver)
        assert wc.state_valid(configs)
        assert padded.state_valid(configs, handoff.pose, both)  # both hold it: spared
        assert not padded.state_valid(configs, handoff.pose, giver)  # the other hand is only arriving
        assert not padded.state_valid(configs)  # nobody holds anything: two arms that close
    finally:
        wc.close()
        if padded is not None:
            padded.close()


CLEARANCE = 0.01


def _padded_cell(tmp_path_factory, name: str):
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    doc["/**"]["ros__parameters"]["collision"] = {name: CLEARANCE}
    path = tmp_path_factory.mktemp(name) / "shelves.yaml"
    path.write_text(yaml.safe_dump(doc))
    cell = load_cell(path, require_geometry=True)
    return cell, Workcell(cell)


@pytest.fixture(scope="module")
def padded(tmp_path_factory):
    cell, wc = _padded_cell(tmp_path_factory, "clearance")
    yield cell, wc
    wc.close()


def _plan_both(cell, wc, query, request_seed):
    """The same G_MAM request in the shipped cell and in ``cell``: (plain workcell, plain plan,
    padded plan, planner home, start, goal).  Close the plain workcell."""
    artifacts, _ = preprocess(cell, progress=False)
    plain_cell, plain_wc, plain_artifacts, automaton = shelves_planning()
    assert cell.digest() != plain_cell.digest()  # its own artifacts, not the shipped cell's
    seed, index = query
    start, goal = random_queries(cell, wc, index + 1, seed=seed)[index]
    request = PlanningRequest(start, goal, 0.0, "gmam", 40.0, request_seed)
    plain_cell = dataclasses.replace(plain_cell, planner=cell.planner)  # the same planner settings
    plain = Planner(plain_cell, plain_wc, automaton, plain_artifacts).plan(request)
    assert plain.status == Status.SUCCESS, plain.message
    planner = Planner(cell, wc, automaton, artifacts)
    result = planner.plan(request)
    assert result.status == Status.SUCCESS, result.message
    tr = result.plan.trajectory
    assert not check_trajectory(wc, tr, planner.home, start, goal, cell.planner.goal_tolerance,
                                cell.planner.check_resolution, "")
    return plain_wc, plain.plan, result.plan, planner.home, start, goal


def test_a_plan_with_clearance_keeps_every_arm_that_far_from_every_obstacle(padded):
    cell, wc = padded
    # query 2 of seed 4: without clearance, its plan passes 5 mm from a box
    plain_wc, plain, plan, home, start, goal = _plan_both(cell, wc, (4, 2), 5)
    try:
        assert closest_approach(plain_wc, plain.trajectory)[0] < CLEARANCE
        # at every sample the check looks at; 0.1 mm: the tolerance every check allows
        assert closest_approach(wc, plan.trajectory)[0] >= CLEARANCE - 1e-4
        # the checker in the padded cell holds the plain plan to the clearance, and says so
        problems = check_trajectory(wc, plain.trajectory, home, start, goal, cell.planner.goal_tolerance,
                                    cell.planner.check_resolution, "")
        assert problems[0].endswith(f"mm apart, closer than collision.clearance {CLEARANCE * 1000:.1f} mm")
        assert "obstacle/" in problems[0]
    finally:
        plain_wc.close()


def test_a_plan_with_arm_clearance_keeps_the_arms_that_far_apart(tmp_path_factory):
    cell, wc = _padded_cell(tmp_path_factory, "arm_clearance")
    plain_wc = None
    try:
        # query 4 of seed 0: without the margin, the receiving gripper passes 6.9 mm from the giver's
        plain_wc, plain, plan, home, start, goal = _plan_both(cell, wc, (0, 4), 4)
        assert closest_arm_approach(plain_wc, plain.trajectory)[0] < CLEARANCE
        assert closest_arm_approach(wc, plan.trajectory)[0] >= CLEARANCE - 1e-4
        body = closest_body_approach(wc, plan.trajectory)  # and from the robot's body
        assert body is None or body[0] >= CLEARANCE - 1e-4
        # the checker in the padded cell holds the plain plan to the margin, and says so
        problems = check_trajectory(wc, plain.trajectory, home, start, goal, cell.planner.goal_tolerance,
                                    cell.planner.check_resolution, "")
        assert problems[0].endswith(
            f"mm apart, closer than collision.arm_clearance {CLEARANCE * 1000:.1f} mm")
    finally:
        wc.close()
        if plain_wc is not None:
            plain_wc.close()
