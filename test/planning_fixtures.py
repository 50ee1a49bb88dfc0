"""Helpers of the planning tests (no fixtures; those are in conftest.py): the independent re-check
of a plan, where a plan holds the object in the air, and a plan recorded to a bag."""
from __future__ import annotations

import copy
import dataclasses

from gmam_planner.cell.geometry import Pose
from gmam_planner.trajectory.check import check_trajectory

TIMEOUT = 40.0


def check_plan(cell, wc, home, plan, start: Pose, goal: Pose, tolerance: float, resolution: float = 0.01,
               start_holding: str = ""):
    """The independent re-check of a plan's trajectory (:mod:`gmam_planner.trajectory.check`,
    whose own tests show it catches bad trajectories); ``home``: the arms' start configurations."""
    return check_trajectory(wc, plan.trajectory, home, start, goal, tolerance, resolution, start_holding)


def held_at(planner, plan, where):
    """(object pose, joint names, positions, holder) at the first trajectory point after
    fraction ``where`` of the plan where one arm alone holds the object in the air."""
    tr = plan.trajectory
    i = next(i for i in range(int(where * len(tr.times)), len(tr.times))
             if tr.holding[i] and "+" not in tr.holding[i]
             and planner.resting_surface(tr.object_pose(i))[0] is None)
    return tr.object_pose(i), list(tr.joint_names), list(tr.positions[i]), tr.holding[i]


def trajectory_copy(plan):
    """A deep copy of the plan's trajectory, to break."""
    return copy.deepcopy(plan.trajectory)


def recorded_bag(tmp_path, planned, trajectory=None, start=None):
    """The ``planned`` fixture's plan (or it with ``trajectory``) recorded as tmp_path/plan."""
    from gmam_planner.bags import write_plan_bag
    cell, wc, plan, s, goal = planned
    if trajectory is not None:
        plan = dataclasses.replace(plan, trajectory=trajectory)
    request = {"object_start": (start or s).as_list(), "object_goal": goal.as_list(), "seed": 5}
    return write_plan_bag(tmp_path, "plan", request, plan)
