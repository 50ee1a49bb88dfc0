"""The independent plan check (gmam_planner.trajectory.check): a planned trajectory (conftest's
`planned`) passes; each way of breaking one is caught and named; the closest approaches are
the exact distances (`gmam check` itself: test/cli/test_check.py)."""
from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import pytest

from conftest import CONFIG, object_arm_distance_brute
from gmam_planner.cli.main import main
from gmam_planner.trajectory.check import (
    APPROACH_RANGE,
    check_trajectory,
    closest_approach,
    closest_arm_approach,
    closest_body_approach,
    grasp_deviation,
)
from planning_fixtures import recorded_bag, trajectory_copy

# every test checks a plan of the shipped shelves cell (conftest's `planned`)
pytestmark = pytest.mark.slow

SHELVES = CONFIG / "shelves.yaml"


def _check(planned, trajectory, start=None):
    cell, wc, plan, s, goal = planned
    home = {a: wc.home(a) for a in cell.arms}
    return check_trajectory(wc, trajectory, home, start or s, goal, cell.planner.goal_tolerance)


def test_a_planned_trajectory_passes(planned):
    assert _check(planned, planned[2].trajectory) == []


def test_the_object_moving_while_it_rests_is_caught(planned):
    tr = trajectory_copy(planned[2])
    assert tr.holding[:3] == ["", "", ""]  # the first arm's approach
    tr.object_poses[1, 2] += 0.01
    assert any("the object moves while resting at point" in p for p in _check(planned, tr))


def test_a_joint_beyond_its_limit_is_caught(planned):
    cell, wc, *_ = planned
    tr = trajectory_copy(planned[2])
    lo, _ = wc.limits(cell.arms[0])
    tr.positions[len(tr.times) // 2, 0] = lo[0] - 0.5
    problems = _check(planned, tr)
    assert f"{cell.arms[0]} outside its joint limits" in problems
    assert any(p.startswith("a step of") for p in problems)


def test_a_trajectory_timed_too_fast_is_caught(planned):
    tr = trajectory_copy(planned[2])
    tr.times = tr.times * 0.5
    assert any(p.endswith("exceeds its velocity limits") for p in _check(planned, tr))


def test_an_object_inside_its_shelf_is_a_collision(planned):
    tr = trajectory_copy(planned[2])
    resting = [i for i in range(len(tr.times)) if tr.holding[i] == ""]
    first = [i for i in resting if i < tr.holding.index(next(h for h in tr.holding if h))]
    tr.object_poses[first, 2] -= 0.03  # the box sinks 3 cm into the board it stands on
    start = tr.object_pose(0)
    problems = _check(planned, tr, start)
    assert len(problems) == 1 and problems[0].startswith("collision between points"), problems


def test_a_plan_cut_short_does_not_end_home(planned):
    cell, *_ = planned
    tr = trajectory_copy(planned[2])
    tr = dataclasses.replace(tr, times=tr.times[:-5], positions=tr.positions[:-5],
                             object_poses=tr.object_poses[:-5], holding=tr.holding[:-5])
    problems = _check(planned, tr)
    assert any(p.endswith("does not end at home") for p in problems)


def test_a_non_finite_joint_position_is_named_and_nothing_else_is_measured(planned):
    tr = trajectory_copy(planned[2])
    tr.positions[10, 3] = np.nan
    assert _check(planned, tr) == ["a non-finite joint position or time at point 10"]


def test_closest_approach_is_the_least_exact_arm_obstacle_distance_at_the_checked_samples(planned):
    cell, wc, plan, _, _ = planned
    d, link, box, t = closest_approach(wc, plan.trajectory)
    assert 0.0 < d < APPROACH_RANGE and box.startswith("obstacle/") and link.startswith("baxter/")
    assert 0.0 <= t <= plan.trajectory.duration
    # a coarser step looks at fewer samples, so it can only find the arms farther
    assert closest_approach(wc, plan.trajectory, resolution=0.05)[0] >= d
    assert closest_approach(wc, plan.trajectory, within=d / 2) is None


def test_closest_approach_counts_the_carried_object_but_not_above_the_face_it_rests_on(planned):
    cell, wc, plan, _, _ = planned
    tr = trajectory_copy(plan)
    held = [i for i, h in enumerate(tr.holding) if h]
    wall = cell.obstacle("shelf_side_near")
    beside = [wall.position[0] + wall.size[0] / 2 + 0.005 + 0.02, 1.1, 0.9, 0.0, 0.0, 0.0, 1.0]
    # the last point the object is held at, just before the release (between it and the next
    # point the object is not held; the samples before it have the object in the hand)
    tr.object_poses[held[-1]] = beside  # 5 mm from the wall, boards far above and below
    d, what, box, t = closest_approach(wc, tr)
    assert what == "object" and box == "obstacle/shelf_side_near" and d == pytest.approx(0.005, abs=1e-4)
    assert t == pytest.approx(tr.times[held[-1]])
    # the same pose with nobody holding it is where the object rests: not the arms' business
    tr.holding[held[-1]] = ""
    assert closest_approach(wc, tr)[1] != "object"
    # 2 mm above a board, held at its grasp: the top face it is above does not count
    board = cell.obstacle("shelf_low")
    tr.object_poses[held[0]] = [0.5, 1.1, board.top + 0.072, 0.0, 0.0, 0.0, 1.0]
    assert closest_approach(wc, tr)[1] != "object"


def _first_carry_as_one_interval(tr):
    """The trajectory's first carry (the points from where the object starts moving to where it
    stops) as one interval: its two end points, joined by a straight joint-space line."""
    moving = [i for i in range(1, len(tr.times)) if tr.object_pose(i - 1).distance(tr.object_pose(i)) > 1e-9]
    a = b = moving[0] - 1
    while b + 1 in moving:
        b += 1
    out = copy.deepcopy(tr)
    out.times, out.positions, out.object_poses = tr.times[[a, b]], tr.positions[[a, b]], tr.object_poses[[a,
            b]]
    out.holding = [tr.holding[a], tr.holding[b]]
    out.velocities = out.accelerations = None
    return out, (a, b)


def test_the_carried_object_is_measured_between_the_points_where_its_hand_has_it(planned):
    """Joined by one straight joint-space line, the plan's first carry takes the object through
    a shelf board: found between the two points (where the holding hand has the object), though
    at the points themselves nothing comes near that close."""
    cell, wc, plan, _, _ = planned
    tr, ends = _first_carry_as_one_interval(plan.trajectory)
    at_points = []
    for i in range(2):
        _at_point(wc, tr, i)
        wc.set_object_pose(tr.object_pose(i))
        at_points.append(wc.distances.closest_obstacle(1.0, carried=True)[0])
    d, what, box, t = closest_approach(wc, tr, within=1.0)
    assert what == "object" and box.startswith("obstacle/") and d < 0.0 < min(at_points)
    assert tr.times[0] < t < tr.times[1]
    assert plan.trajectory.holding[ends[0]] == plan.trajectory.holding[ends[1]] != ""
    wc.set_object_pose(None)
    wc.set_configs({a: wc.home(a) for a in wc.arms})


def _at_point(wc, tr, i):
    """The arms at trajectory point i (7 positions per arm, in the cell's arm order)."""
    wc.set_configs({a: tr.positions[i][7 * k:7 * k + 7] for k, a in enumerate(wc.arms)})


def _arm_distance_brute(wc, within):
    """The least distance between two arms' links, every link pair measured (no bounding-box cull)."""
    best = None
    for x, a in enumerate(wc.arms):
        for b in wc.arms[x + 1:]:
            A, B = wc.scene.arm_info[a], wc.scene.arm_info[b]
            for i in A.links:
                for j in B.links:
                    for c in wc.client.getClosestPoints(A.body, B.body, within, linkIndexA=i, linkIndexB=j):
                        best = c[8] if best is None else min(best, c[8])
    return best


def test_closest_between_arms_is_the_least_exact_distance_of_two_arms_links(planned):
    cell, wc, plan, _, _ = planned
    tr = plan.trajectory
    handoff = next(i for i, h in enumerate(tr.holding) if "+" in h)  # both arms hold the object
    found = 0
    for i in range(0, len(tr.times), 3):
        _at_point(wc, tr, i)
        got, brute = wc.distances.closest_between_arms(0.1), _arm_distance_brute(wc, 0.1)
        assert (got is None) == (brute is None)
        if got is not None:
            found += 1
            assert got[0] == pytest.approx(brute, abs=1e-9) and got[1] != got[2]
    assert found > 0
    # at the handoff the two hands hold the object together: excused, the arms are farther
    _at_point(wc, tr, handoff)
    hands = wc.distances.closest_between_arms(0.1)
    excused = wc.distances.closest_between_arms(0.1, handing={"left", "right"})
    assert hands is not None and (excused is None or excused[0] > hands[0])
    wc.set_configs({a: wc.home(a) for a in wc.arms})


def test_closest_arm_approach_looks_between_the_points_and_excuses_only_a_handoff(planned, tmp_path, capsys):
    cell, wc, plan, _, _ = planned
    d, a, b, t = closest_arm_approach(wc, plan.trajectory)
    assert 0.0 < d < APPROACH_RANGE and a.startswith("baxter/") and b.startswith("baxter/")
    assert closest_arm_approach(wc, plan.trajectory, resolution=0.05)[0] >= d
    assert closest_arm_approach(wc, plan.trajectory, within=d / 2) is None
    # nobody handing over: the hands at the handoff count (in the plan they are excused there)
    tr = trajectory_copy(plan)
    handoff = next(i for i, h in enumerate(tr.holding) if "+" in h)
    _at_point(wc, tr, handoff)
    hands = wc.distances.closest_between_arms(APPROACH_RANGE)[0]
    tr.holding = ["left" if h else "" for h in tr.holding]
    assert closest_arm_approach(wc, tr)[0] <= min(d, hands) + 1e-9
    bag = recorded_bag(tmp_path, planned)
    assert main(["check", str(bag), "--params", str(SHELVES), "--min-arm-clearance", f"{d - 0.001:.4f}"]) == 0
    out = capsys.readouterr().out
    assert f"closest approach between arms {d * 1000:.1f} mm ({a} to {b} at {t:.2f} s" in out
    assert main(["check", str(bag), "--params", str(SHELVES), "--min-arm-clearance", f"{d + 0.001:.4f}"]) == 1
    out = capsys.readouterr().out
    assert out.startswith(f"FAILED: {bag}: 1 problem(s)") and "less than --min-arm-clearance" in out


def test_closest_arm_approach_measures_a_carried_object_against_the_arms_not_holding_it(planned):
    """The object counts at the samples of a carry (and the points it moves to or from)
    against every link of an arm that does not hold it there, every link measured; standing
    still (held for the handoff, or resting) it does not count: a hand approaches it to grasp
    it."""
    cell, wc, plan, _, _ = planned
    tr = plan.trajectory
    last = len(tr.times) - 1

    def moves(i):
        return tr.object_pose(i - 1).distance(tr.object_pose(i)) > 1e-9

    def brute(i):
        _at_point(wc, tr, i)
        wc.set_object_pose(tr.object_pose(i))
        return object_arm_distance_brute(wc, tr.holding[i].split("+"), APPROACH_RANGE)

    held = [i for i in range(len(tr.times)) if tr.holding[i]]
    carry = [i for i in held if (i > 0 and moves(i)) or (i < last and moves(i + 1))]
    assert carry and len(carry) < len(held)  # the plan carries, and also holds the object still
    found = [d for d in map(brute, carry) if d is not None]
    got = closest_arm_approach(wc, tr, arms=False)
    if found:
        assert got is not None and got[0] <= min(found) + 1e-9 and got[1] == "object"  # between them too
    else:
        assert got is None
    # the receiving hand at the handoff is right at the object it is about to hold: not counted
    arriving = [i for i in held if i not in carry and "+" not in tr.holding[i] and (brute(i) or 1.0) < 0.005]
    assert arriving and (got is None or got[0] > 0.005)
    both = closest_arm_approach(wc, tr)
    arms_only = closest_arm_approach(wc, tr, carried=False)
    assert both[0] == min(arms_only[0], got[0] if got else np.inf)
    wc.set_object_pose(None)
    wc.set_configs({a: wc.home(a) for a in wc.arms})


def _reaching_to_the_body(wc, plan, within=0.03):
    """The plan with one more motion at its end: the left arm (the object resting at the goal)
    to a free configuration within ``within`` m of the robot's body (sampled, seeded)."""
    rng = np.random.default_rng(3)
    lo, hi = wc.limits("left")
    while True:
        q = rng.uniform(lo, hi)
        if wc.arm_valid("left", q):
            found = wc.distances.closest_to_bodies(within)
            if found is not None and found[0] > 0.002:
                break
    tr = trajectory_copy(plan)
    last = tr.positions[-1].copy()
    last[wc.arms.index("left") * 7:wc.arms.index("left") * 7 + 7] = q
    tr.times = np.append(tr.times, tr.times[-1] + 3.0)
    tr.positions = np.vstack([tr.positions, last])
    tr.object_poses = np.vstack([tr.object_poses, tr.object_poses[-1]])
    tr.holding = [*tr.holding, ""]
    wc.set_configs({a: wc.home(a) for a in wc.arms})
    return tr


def test_closest_body_approach_is_the_arms_least_distance_to_the_robots_body(planned, tmp_path, capsys):
    cell, wc, plan, _, _ = planned
    # this plan keeps its arms away from the robot's body; gmam check says so
    assert closest_body_approach(wc, plan.trajectory) is None
    recorded = recorded_bag(tmp_path, planned)
    assert main(["check", str(recorded), "--params", str(SHELVES)]) == 0
    assert "; no arm and no carried object comes within 100 mm of a robot's body" in capsys.readouterr().out
    assert main(["check", str(recorded), "--params", str(SHELVES), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["closest_to_body"] is None
    tr = _reaching_to_the_body(wc, plan)
    d, link, body, t = closest_body_approach(wc, tr)
    assert 0.0 < d < 0.03 and link.startswith("baxter/") and t > plan.trajectory.duration
    assert body.split("/")[1] in {"torso", "pedestal", "head", "collision_head_link_1",
                                  "collision_head_link_2"}
    assert closest_body_approach(wc, tr, within=d / 2) is None
    # (the added motion is no valid plan: one big step, and the arm does not end at home)
    bag = recorded_bag(tmp_path / "near", planned, tr)
    assert main(["check", str(bag), "--params", str(SHELVES), "--json", "--min-arm-clearance",
                 f"{d - 0.001:.4f}"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["closest_to_body"] == {"distance": pytest.approx(d), "link": link, "body": body,
                                         "time": pytest.approx(t)}
    assert not any("robot's body" in p for p in report["problems"])
    # --min-arm-clearance gates the approach to a body as well as the one between arms
    assert main(["check", str(bag), "--params", str(SHELVES), "--json", "--min-arm-clearance",
                 f"{d + 0.001:.4f}"]) == 1
    problems = json.loads(capsys.readouterr().out)["problems"]
    assert f"closest approach to a robot's body {d * 1000:.1f} mm ({link} to {body} at {t:.2f} s), " \
           f"less than --min-arm-clearance {(d + 0.001) * 1000:.1f} mm" in problems


def test_a_handoff_holds_both_grasps_still_and_json_says_no_deviation(planned, tmp_path, capsys):
    cell, wc, plan, _, _ = planned
    holds = [h for h in plan.trajectory.holding if "+" in h]
    assert holds  # this plan hands the object off: both hands hold it there
    dm, da, runs = grasp_deviation(wc, plan.trajectory)
    assert (dm, da) == (0.0, 0.0) and runs >= 1
    recorded = recorded_bag(tmp_path, planned)
    assert main(["check", str(recorded), "--params", str(SHELVES), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["max_grasp_deviation_m"] == 0.0 and report["max_grasp_deviation_rad"] == 0.0
    assert main(["check", str(recorded), "--params", str(SHELVES)]) == 0
    assert "grasps rigid over" in capsys.readouterr().out


def test_a_two_arm_carry_passes_rigid_and_fails_when_one_hand_slips():
    """A bar carried by both hands (the closed-chain planner's route), as a trajectory with the
    object where the left hand holds it; one joint of the right arm moved mid-carry breaks it."""
    from chain_fixtures import ARMS, GOAL, GRASPS, START, bar_workcell, holding
    from gmam_planner.motion.closed_chain import (
        GRASP_TOLERANCE_M,
        ChainStatus,
        ClosedChainPlanner,
        carry_edge_valid,
    )
    from gmam_planner.trajectory.plan import Trajectory
    from gmam_planner.trajectory.timing import workcell_joint_names
    wc = bar_workcell({})
    try:
        qs, qg = holding(wc, START), holding(wc, GOAL)
        planner = ClosedChainPlanner(wc, GRASPS, seed=0, seconds=20.0)
        result = planner.plan(ARMS, qs, qg, carry_edge_valid(wc, ARMS, GRASPS))
        assert result.status == ChainStatus.FOUND, result.reason
        P = np.array(result.route)
        objects = [wc.kinematics.fk("left", q[:7]) * GRASPS["left"].inverse() for q in P]
        tr = Trajectory(workcell_joint_names(wc, list(wc.arms)), np.arange(len(P), dtype=float), P,
                        np.array([np.r_[o.position, o.orientation] for o in objects]),
                        ["left+right"] * len(P))
        dm, da, runs = grasp_deviation(wc, tr)
        assert runs == 1 and dm <= GRASP_TOLERANCE_M and da < 0.01
        home = {a: P[0, 7 * i:7 * i + 7] for i, a in enumerate(wc.arms)}
        rigid = check_trajectory(wc, tr, home, objects[0], objects[-1], 1e-3, start_holding="left+right")
        assert not any("grasp strays" in p for p in rigid), rigid
        slipped = copy.deepcopy(tr)
        slipped.positions[len(P) // 2, 7] += 0.02  # the right arm's first joint
        dm2, _, _ = grasp_deviation(wc, slipped)
        assert dm2 > 5 * GRASP_TOLERANCE_M
        problems = check_trajectory(wc, slipped, home, objects[0], objects[-1], 1e-3,
                                    start_holding="left+right")
        assert any(p.startswith("a grasp strays") and "while arms hold the object together" in p
                   for p in problems), problems
    finally:
        wc.close()
