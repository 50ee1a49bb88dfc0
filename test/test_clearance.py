"""collision.clearance end to end: a cell with a clearance plans, and its plan keeps it.

The shipped shelves cell with ``collision.clearance: 0.01`` is preprocessed (from the artifact
cache, else computed, about 15 s) and planned with G_MAM; every sample of its trajectory is
then measured with Bullet's exact distances to the boxes themselves (``gmam check``'s closest
approach), beside the plan of the same query in the shipped cell.
"""
from __future__ import annotations

import dataclasses

import pytest
import yaml

from conftest import CONFIG, shelves_planning
from gmam_planner.cell import load_cell
from gmam_planner.plan_check import check_trajectory, closest_approach
from gmam_planner.planner import Planner, PlanningRequest, Status
from gmam_planner.preprocess import preprocess
from gmam_planner.queries import random_queries
from gmam_planner.workcell import Workcell

CLEARANCE = 0.01


@pytest.fixture(scope="module")
def padded(tmp_path_factory):
    doc = yaml.safe_load((CONFIG / "shelves.yaml").read_text())
    doc["/**"]["ros__parameters"]["collision"] = {"clearance": CLEARANCE}
    doc["/**"]["ros__parameters"]["planner"]["refine_factor"] = 0  # the first plan: sooner
    path = tmp_path_factory.mktemp("clearance") / "shelves.yaml"
    path.write_text(yaml.safe_dump(doc))
    cell = load_cell(path, require_geometry=True)
    wc = Workcell(cell)
    yield cell, wc
    wc.close()


def test_a_plan_with_clearance_keeps_every_arm_that_far_from_every_obstacle(padded):
    cell, wc = padded
    artifacts, _ = preprocess(cell, progress=False)
    plain_cell, plain_wc, plain_artifacts, automaton = shelves_planning()
    assert cell.digest() != plain_cell.digest()  # its own artifacts, not the shipped cell's
    try:
        # query 2 of seed 4: without clearance, its plan passes 5 mm from a box
        start, goal = random_queries(cell, wc, 3, seed=4)[2]
        request = PlanningRequest(start, goal, 0.0, "gmam", 40.0, 5)
        plain_cell = dataclasses.replace(plain_cell, planner=cell.planner)  # refine_factor 0 too
        plain = Planner(plain_cell, plain_wc, automaton, plain_artifacts).plan(request)
        assert plain.status == Status.SUCCESS, plain.message
        assert closest_approach(plain_wc, plain.plan.trajectory)[0] < CLEARANCE
        planner = Planner(cell, wc, automaton, artifacts)
        result = planner.plan(request)
        assert result.status == Status.SUCCESS, result.message
        tr = result.plan.trajectory
        assert not check_trajectory(wc, tr, planner.home, start, goal, cell.planner.goal_tolerance,
                                    cell.planner.check_resolution, "")
        # at every sample the check looks at; 0.1 mm: the depth below which any contact is
        # ignored, here the shadow's
        assert closest_approach(wc, tr)[0] >= CLEARANCE - 1e-4
    finally:
        plain_wc.close()
