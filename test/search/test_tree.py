"""The search tree (gmam_planner.search.tree): a subtree cut off by a failed verification.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import pytest

from gmam_planner.planner import PlanningRequest
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, check_plan

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


def test_a_goal_cut_off_by_a_failed_verification_is_found_again(setup, monkeypatch):
    """A transition that fails the final 0.01 rad verification cuts its subtree off the search
    tree.  When the search reaches that subtree again by another transition (a regrasp into the
    rejected grasp, say), the goal below it counts as found: the search must not go on until
    it exhausts the space (seen on shelves query 4 of seed 0 before this was fixed)."""
    from gmam_planner.search.find_path import FindPath
    from gmam_planner.search.nodes import START

    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    real = FindPath.verify
    rejected = []

    def verify(self, node):
        if not rejected and node.parent is not None and node.parent.state == START:
            rejected.append((node.parent.key, node.key))  # the first plan's first grasp
            return False
        return real(self, node)

    monkeypatch.setattr(FindPath, "verify", verify)
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    assert rejected
    assert result.status == Status.SUCCESS, result.message
    assert not check_plan(cell, wc, planner.home, result.plan, start, goal, cell.planner.goal_tolerance)
