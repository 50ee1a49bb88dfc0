"""Find_Path (gmam_planner.search.find_path): each transition's motion, its verification at
the cell's check resolution, the routes it shortcuts, the goal configurations it refuses, and
the summary of what failed.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.bench.queries import random_queries
from gmam_planner.cell.geometry import Pose
from gmam_planner.planner import Planner, PlanningRequest
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, check_plan


@pytest.mark.slow
def test_plans_are_collision_free_at_the_cells_check_resolution(setup):
    """planner.check_resolution is the step the returned plan is verified at. Query 15 of the
    shelves bench (seed 0) is solved at the default 0.01 rad with a finger grazing the object
    0.4 mm deep between two of those samples (its first plan); verified at
    0.002 rad, its plan is clear there."""
    import dataclasses

    from gmam_planner.bench import plan_seed
    cell, wc, artifacts, planner, _ = setup
    start, goal = random_queries(cell, wc, 16, seed=0)[15]
    request = PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, plan_seed(0, 15))
    cells = {res: dataclasses.replace(cell, planner=dataclasses.replace(cell.planner, check_resolution=res))
             for res in (0.01, 0.002)}
    plans = {res: Planner(c, wc, planner.automaton, artifacts).plan(request).plan for res, c in cells.items()}
    tol = cell.planner.goal_tolerance
    assert not check_plan(cell, wc, planner.home, plans[0.01], start, goal, tol)
    assert "with object" in " ".join(check_plan(cell, wc, planner.home, plans[0.01], start, goal, tol, 0.002))
    assert not check_plan(cell, wc, planner.home, plans[0.002], start, goal, tol, 0.002)


@pytest.mark.slow
def test_an_exhausted_search_says_which_transitions_and_motions_failed(setup):
    """Query 60 of the benchmark's seed 0: grasps exist at the start pose, but no straight line
    leads onto any of them, so every approach fails and the search runs out of nodes."""
    cell, wc, artifacts, planner, _ = setup
    start, goal = random_queries(cell, wc, 61, seed=0)[60]
    for method in ("gmam", "random_mmp"):
        result = planner.plan(PlanningRequest(start, goal, 0.0, method, TIMEOUT, 60))
        assert result.status == Status.UNREACHABLE
        assert "no plan over the precomputed poses and grasps; 2 transitions tried, 2 failed " \
               "(every approach tried failed: 2); the object never reached the goal pose; failed motions: " \
               "2 x retreat IK (no straight line onto or off a grasp)" in result.message, result.message


def test_failure_summaries_count_the_reasons_most_frequent_first():
    from collections import Counter
    from types import SimpleNamespace

    from gmam_planner.search.find_path import FindPath
    nothing = SimpleNamespace(attempts_by_edge=Counter(), fail_by_edge=Counter(), fail_reasons=Counter())
    assert FindPath.failure_summary(nothing) == "no transition could be tried (no grasp or pose to go to)"
    assert FindPath.failure_summary(nothing, exhausted=False) == "no transition tried yet"  # out of time
    some = SimpleNamespace(attempts_by_edge=Counter(transfer=5, release=1), fail_by_edge=Counter(transfer=2,
                                                                                                 release=1),
                           fail_reasons=Counter({"roadmap carrying": 2, "lift IK": 1, "odd": 1,
                                                 "goal collision": 1}))
    assert FindPath.failure_summary(some, most=2) == (  # a release at the goal was tried: no word of it
        "6 transitions tried, 3 failed (every release tried failed: 1); failed motions: 2 x roadmap carrying "
        "(no collision-free roadmap route carrying the object), 1 x goal collision (the arm's end "
        "configuration "
        "collides)")
    some.attempts_by_edge = Counter(transfer=5)
    some.fail_by_edge = Counter(transfer=2)
    assert FindPath.failure_summary(some, most=1, exhausted=False) == (
        "5 transitions tried, 2 failed; the object never reached the goal pose yet; failed motions: "
        "2 x roadmap carrying (no collision-free roadmap route carrying the object)")


@pytest.mark.slow
def test_the_roadmap_routes_of_a_returned_plan_are_shortcut(found):
    """While a plan is verified, every route is shortcut (gmam_planner.routes), a roadmap's
    shortest path as much as RRT-Connect's: from each kept waypoint, the farthest later one
    in straight reach."""
    ex, *_ = found
    motion = ex.find.motion
    g = motion.graphs["right"]
    qa, qb = g.vertices[0], g.vertices[int(np.argmax(np.linalg.norm(g.vertices - g.vertices[0], axis=1)))]

    def no_direct(a, b):  # everything is free except the straight start-goal line
        return not ({_key(a), _key(b)} == {_key(qa), _key(qb)})

    raw = g.path(qa, qb, no_direct, connect_k=motion.connect_k, max_replans=motion.max_replans)
    assert raw is not None and len(raw) > 3
    got = ex.find.route(motion, "right", qa, qb, no_direct, no_direct, verifying=True)
    assert len(got) == 3 and np.array_equal(got[0], qa) and np.array_equal(got[-1], qb)
    assert got[1] is raw[-2] or np.array_equal(got[1], raw[-2])  # the last waypoint before qb
    assert len(ex.find.route(motion, "right", qa, qb, no_direct, no_direct,
                             verifying=False)) == len(raw)  # as found


def _key(q) -> bytes:
    return np.asarray(q, float).round(9).tobytes()


@pytest.mark.slow
def test_a_motion_into_a_colliding_goal_is_refused_before_any_route(setup, found):
    """The goal of every arm motion is checked as a configuration of its own: the route
    planners check edges outwards from the trees they grow, and RRT-Connect never samples the
    root of its goal tree (a random_mmp_online plan once released an arm into a home the other
    arm's wrist occupied)."""
    cell, wc, artifacts, planner, queries = setup
    ex = found[0]
    home = {a: wc.home(a) for a in cell.arms}
    # the object where the left palm is at home: home is not a valid goal for the left arm
    palm = wc.kinematics.fk("left", home["left"]) * Pose.of([0.0, 0.0, -0.06])
    assert not wc.state_valid(home, palm, None)
    start = home["left"].copy()
    start[0] += 0.3
    assert wc.state_valid({"left": start, "right": home["right"]}, palm, None)
    wps, why = ex.find.arm_motion("left", start, home["left"], {"right": home["right"]}, palm, {}, None, [],
                                  None, None)
    assert wps is None and why == "goal collision"
    wc.set_configs(home)
