"""Mode-level shortcutting (gmam_planner.search.shortcut) of the plan G_MAM's search found.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import pytest

from planning_fixtures import check_plan

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_shortcutting_never_lengthens_a_plan(found):
    *_, result = found
    s = result.plan.statistics
    assert s.transitions == len(result.plan.transitions) <= s.found_transitions
    assert s.path_duration <= s.found_path_duration + 1e-6
    assert (s.shortcuts > 0) == (s.transitions < s.found_transitions)


def test_a_regrasp_there_and_back_is_cut_out(setup, found):
    """A detour through another grasp and back to the same node is replaced by the direct
    transition into it; the plan stays valid under the independent checker."""
    from gmam_planner.search.assembly import build_plan
    from gmam_planner.search.shortcut import direct_candidate, shortcut_plan
    from gmam_planner.trajectory.plan import PlanStatistics

    cell, wc, artifacts, planner, queries = setup
    ex, start_node, steps, _ = found
    first = steps[0][0]  # the arm holds the object at the start pose
    detour = None
    for c in ex.candidates(first, "regrasp", next(e for t, e in ex.edges_for(first) if t == "regrasp")):
        other = ex.resolve(first, c)
        there = ex.find.transition(first, other, c) if other is not None else None
        back_c = direct_candidate(ex, other, first) if there is not None else None
        back = ex.find.transition(other, first, back_c) if back_c is not None else None
        if back is not None:
            detour = [(other, there), (first, back)]
            break
    assert detour is not None, "no regrasp there and back at the start pose"
    longer = [steps[0], *detour, *steps[1:]]
    short, jumps = shortcut_plan(ex, start_node, longer)
    assert jumps >= 1
    assert detour[0][0] not in [n for n, _ in short]
    assert sum(t.cost for _, t in short) <= sum(t.cost for _, t in steps) + 1e-6
    plan = build_plan(ex, short, PlanStatistics())
    start, goal = queries[0]
    assert not check_plan(cell, wc, planner.home, plan, start, goal, cell.planner.goal_tolerance)


def test_only_transitions_of_the_automaton_are_jumps(found):
    """The start cannot reach a handoff or the goal in one transition, so no jump goes there."""
    from gmam_planner.search.shortcut import direct_candidate

    ex, start_node, steps, _ = found
    nodes = [n for n, _ in steps]
    handoff = next(n for n in nodes if n.pose_key.in_air)
    assert direct_candidate(ex, start_node, handoff) is None
    assert direct_candidate(ex, start_node, nodes[-1]) is None
    assert direct_candidate(ex, nodes[-2], nodes[-1]) is not None  # the release at the goal


def test_a_failing_shortcut_pass_keeps_the_plan_as_found(found, monkeypatch):
    from gmam_planner.search import shortcut

    ex, start_node, steps, _ = found

    def broken(*args):
        raise RuntimeError("bug")

    monkeypatch.setattr(shortcut, "direct_candidate", broken)
    out, jumps = shortcut.shortcut_plan(ex, start_node, steps)
    assert jumps == 0 and [n for n, _ in out] == [n for n, _ in steps]
