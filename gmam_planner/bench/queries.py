"""Random valid planning queries for a cell (the benchmark and ``gmam queries`` use these).

A query is (start pose, goal pose): the start a stable pose on one of ``cell.start_surfaces``,
the goal on one of ``cell.goal_surfaces``; both upright at a random position and yaw on the
surface's top face (2 mm above it, footprint inside), free of the static scene with every arm
home, and graspable: some k-arm set has collision-free IK grasps (over the box's grasp family,
distinct grasps) for all its arms.  Deterministic for a seed (numpy generator + pybullet).
"""
from __future__ import annotations

import itertools
import sys
from typing import TYPE_CHECKING

import numpy as np

from ..cell.geometry import Pose
from ..cell.model import Cell, check_planned_k
from ..cell.params import ParameterError
from ..preprocessing.grasps import make_context, solve_grasps
from ..preprocessing.stable_poses import sample_surface_pose

if TYPE_CHECKING:
    from ..preprocessing.grasps import GraspContext
    from ..world.workcell import Workcell

MAX_TRIES_PER_POSE = 200


def graspable(ctx: GraspContext, pose: Pose, rng: np.random.Generator) -> bool:
    """Some k-arm set can grasp the object at ``pose`` (one IK grasp per arm, distinct)."""
    cell = ctx.cell
    found = {}
    for arm in cell.arms:
        found[arm] = {g.grasp for g in solve_grasps(ctx, arm, pose, rng, max_count=cell.k, max_tries=12)}
    for s in itertools.combinations(cell.arms, cell.k):
        if all(found[a] for a in s) and len(set().union(*(found[a] for a in s))) >= cell.k:
            return True
    return False


def _sample(ctx, surfaces, rng: np.random.Generator, which: str) -> Pose:
    cell, wc = ctx.cell, ctx.wc
    for _ in range(MAX_TRIES_PER_POSE):
        box = cell.obstacle(surfaces[int(rng.integers(len(surfaces)))])
        pose = sample_surface_pose(box, cell.obj.size, rng)
        if pose is None:
            continue
        if not wc.state_valid(ctx.home, pose, None):
            continue
        if graspable(ctx, pose, rng):
            return pose
    raise ParameterError(f"surfaces.{which}", list(surfaces),
                         f"no stable pose that {cell.k} arm(s) can grasp "
                                                             f"found on these surfaces in "
                                                             f"{MAX_TRIES_PER_POSE} samples")


def random_queries(cell: Cell, workcell: Workcell, count: int, seed: int,
                   progress: bool = False) -> list[tuple[Pose, Pose]]:
    """``count`` (start, goal) pairs, deterministic for ``seed``; with ``progress``, a bar on
    stderr (each takes about 0.1-0.3 s of IK)."""
    from tqdm import tqdm
    check_planned_k(cell)  # else every surface would be "one no arm set can grasp"
    ctx = make_context(workcell, cell)
    rng = np.random.default_rng([int(seed) % (2 ** 32), 7])
    out = []
    try:
        with tqdm(total=int(count), desc="queries", unit="query", disable=not progress,
                  dynamic_ncols=True, file=sys.stderr) as bar:
            for _ in range(int(count)):
                start = _sample(ctx, list(cell.start_surfaces), rng, "start")
                goal = _sample(ctx, list(cell.goal_surfaces), rng, "goal")
                out.append((start, goal))
                bar.update()
    finally:
        workcell.set_configs(ctx.home)
    return out


__all__ = ["graspable", "random_queries"]
