"""The carried object's passage test (gmam_planner.motion.pose_grid): grid searches in synthetic
pose spaces, and the object-alone collision test in the shelves cell."""
from __future__ import annotations

import numpy as np

from gmam_planner.cell.geometry import Pose
from gmam_planner.motion.pose_grid import ObjectFree, Passage, grid_steps, object_passage

LO, HI = np.array([0.0, 0.0, 0.0, -0.5]), np.array([1.0, 1.0, 1.0, 0.5])
START, GOAL = np.array([0.12, 0.5, 0.5, 0.0]), np.array([0.88, 0.5, 0.5, 0.1])
STEPS = grid_steps(0.1, 0.25)


def _wall(hole: bool):
    """A wall at x = 0.5, with a hole at y, z > 0.7 (every yaw) when ``hole``."""
    calls = []

    def free(x: np.ndarray) -> bool:
        calls.append(x)
        if abs(x[0] - 0.5) > 0.05:
            return True
        return hole and x[1] > 0.7 and x[2] > 0.7

    return free, calls


def test_a_wall_without_a_hole_blocks_and_one_with_a_hole_is_open():
    blocked, _ = _wall(False)
    assert object_passage(START, GOAL, LO, HI, blocked, STEPS) == Passage.BLOCKED
    holed, _ = _wall(True)
    assert object_passage(START, GOAL, LO, HI, holed, STEPS) == Passage.OPEN


def test_open_space_joins_the_ends_after_few_cells():
    free, calls = _wall(True)
    assert object_passage(START, np.array([0.3, 0.5, 0.5, 0.0]), LO, HI, free, STEPS) == Passage.OPEN
    assert len(calls) < 100


def test_an_enclosed_goal_is_blocked_after_the_cells_of_its_enclosure():
    goal = np.array([0.7, 0.5, 0.5, 0.0])
    calls = []

    def shell(x: np.ndarray) -> bool:  # a closed shell around the goal, radius 0.15 to 0.3
        calls.append(x)
        return not 0.15 <= float(np.linalg.norm(x[:3] - goal[:3])) <= 0.3

    assert object_passage(START, goal, LO, HI, shell, STEPS) == Passage.BLOCKED
    whole = np.prod(np.floor((HI - LO) / STEPS + 1e-9) + 1)
    assert len(calls) < whole / 4  # the goal's side ran out long before the grid did


def test_the_cell_budget_and_the_time_give_unknown():
    blocked, _ = _wall(False)
    assert object_passage(START, GOAL, LO, HI, blocked, STEPS, max_cells=5) == Passage.UNKNOWN
    assert object_passage(START, GOAL, LO, HI, blocked, STEPS, expired=lambda: True) == Passage.UNKNOWN


def test_the_object_alone_collides_with_a_shelf_board_not_in_the_air(shelves):
    free = ObjectFree(shelves)
    saved = shelves.object_pose
    try:
        assert not free(Pose.of((0.5, 1.1, 0.74)))  # in the shelf_low board
        assert free(Pose.of((0.5, 1.1, 0.85)))  # above it
        assert free(Pose.of((0.6, 0.0, 1.2)))
    finally:
        shelves.set_object_pose(saved)
