"""Received artifacts checked against the cell (gmam_planner.preprocessing.artifact_check):
the shipped cell's own artifacts fit; each kind of misfit is named with the message it is in,
as the planner node logs it before it would build a planner on them."""
from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from conftest import shelves_planning
from gmam_planner.preprocessing.artifact_check import artifact_problem
from gmam_planner.preprocessing.artifacts import Heuristic


@pytest.fixture(scope="module")
def shelves():
    cell, wc, artifacts, automaton = shelves_planning()
    wc.close()
    return cell, artifacts, [s.name for s in automaton.states]


def _stable_grasp(a, **change):
    sp = a.stable_poses[0]
    arm, ags = next(iter(sp.grasps.items()))
    sp.grasps[arm] = [replace(ags[0], **change), *ags[1:]]


def _roadmap(a, **change):
    a.roadmaps["left"] = replace(a.roadmaps["left"], **change)


CASES = {
    "home of 3 joints": (lambda a: a.home.update(left=np.zeros(3)),
                         ("artifacts", "home of left: 3 joint positions, expected 7")),
    "home not finite": (lambda a: a.home.update(right=np.full(7, np.nan)),
                        ("artifacts", "home of right: joint positions not all finite")),
    "a grasp index out of range": (lambda a: _stable_grasp(a, grasp=9999), ("artifacts", "grasp 9999 of 28")),
    "a grasp configuration of one joint": (lambda a: _stable_grasp(a, q=np.zeros(1)),
                                           ("artifacts", "1 joint positions, expected 7")),
    "a roadmap of 3 joints": (lambda a: _roadmap(a, vertices=a.roadmaps["left"].vertices[:, :3]),
                              ("roadmaps", "roadmap left: vertices of shape")),
    "a roadmap vertex not finite": (lambda a: a.roadmaps["left"].vertices.__setitem__((0, 0), np.nan),
                                    ("roadmaps", "roadmap left: vertices of shape")),
    "an edge to no vertex": (lambda a: a.roadmaps["left"].edges.__setitem__((0, 0), 10 ** 6),
                             ("roadmaps", "roadmap left: edges must join two of its")),
    "no roadmap of an arm": (lambda a: a.roadmaps.pop("right"), ("roadmaps", "no roadmap of arm right")),
    "heuristic states of another automaton": (
        lambda a: setattr(a, "heuristic", Heuristic(["x", "y", "z"], a.heuristic.costs)),
        ("heuristic", "heuristic: states ['x', 'y', 'z']")),
    "negative heuristic costs": (lambda a: setattr(a, "heuristic", Heuristic(a.heuristic.state_names,
                                                                             -np.ones_like(a.heuristic.costs))),
                                 ("heuristic", "heuristic: negative costs")),
}


def test_the_shipped_cells_own_artifacts_fit(shelves):
    cell, artifacts, states = shelves
    assert artifact_problem(artifacts, cell, states) is None


@pytest.mark.parametrize("case", list(CASES))
def test_a_misfit_is_named_with_its_message(shelves, case):
    cell, artifacts, states = shelves
    edit, (part, fragment) = CASES[case]
    bad = copy.deepcopy(artifacts)
    edit(bad)
    problem = artifact_problem(bad, cell, states)
    assert problem is not None and problem[0] == part and fragment in problem[1], problem
