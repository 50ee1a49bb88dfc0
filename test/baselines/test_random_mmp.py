"""Random-MMP (gmam_planner.baselines.random_mmp), with RRT-Connect motions and over the PRM*
roadmaps, on the shelves cell.

Planned on the real shelves workcell, roadmaps and primitives (no mocks): the shared
preprocessing, planner and plans are conftest.py's session fixtures.  Plans are re-checked
independently of the planner (planning_fixtures.check_plan): continuity, joint limits,
collision-free at 0.01 rad (the cell's planner.check_resolution) with the real workcell, start
and end states.
"""
from __future__ import annotations

import numpy as np
import pytest

from gmam_planner.planner import PlanningRequest
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT, check_plan

# every test plans on the shipped shelves cell (the shared planner and plans of conftest.py)
pytestmark = pytest.mark.slow


@pytest.mark.parametrize("method", ["random_mmp", "random_mmp_roadmap"])
def test_random_mmp_solves_a_shelves_query(setup, method):
    """Random-MMP with RRT-Connect motions, and over the PRM* roadmaps: both give plans that
    pass the independent check, and the same request and seed give the same plan."""
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    result = planner.plan(PlanningRequest(start, goal, 0.0, method, TIMEOUT, 5))
    assert result.status == Status.SUCCESS, result.message
    assert result.plan.statistics.method == method
    assert not check_plan(cell, wc, planner.home, result.plan, start, goal, cell.planner.goal_tolerance)
    again = planner.plan(PlanningRequest(start, goal, 0.0, method, TIMEOUT, 5))
    assert np.array_equal(again.plan.trajectory.positions, result.plan.trajectory.positions)
