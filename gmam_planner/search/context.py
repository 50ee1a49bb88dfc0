"""What one query's collaborators share: the cell, its workcell and automaton, the
preprocessing artifacts, the validated query with its generator and deadline, the settings of
the expansion and the planner's task-invariant caches.  Each collaborator (poses, Cartesian
lines, grasps, Find_Path, the expander) keeps its own caches and counters."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..trajectory.timing import workcell_vmax

if TYPE_CHECKING:
    from ..automaton import Automaton
    from ..cell.geometry import Pose
    from ..cell.model import Cell
    from ..preprocessing.artifacts import Artifacts
    from ..world.workcell import Workcell
    from .query import Deadline, Query

RESOLUTION = 0.05  # rad, the search's online collision-checking step (per joint)


@dataclass(frozen=True)
class SearchSettings:
    """How a query's transitions are sampled and planned (the Planner's choices)."""

    per_edge: int = 2  # new children sampled per automaton edge and expansion
    child_candidates: int = 1  # G_MAM: candidates resolved per child; the cheapest kept
    resolution: float = RESOLUTION  # rad, the roadmap edges' online check step
    ik_restarts: int = 4  # random restarts of IK at a pose
    query_ik_restarts: int | None = None  # ... at the query's own poses (None: ik_restarts)
    connect_k: int = 15  # roadmap neighbours a configuration off the roadmap connects to
    max_replans: int = 100  # lazy A* replans per roadmap query
    prefer_goal_grasps: bool = False  # G_MAM: grasps the goal admits first (not in the paper)


@dataclass
class QueryContext:
    """The query and the world it is planned in (see the module docstring)."""

    cell: Cell
    wc: Workcell
    automaton: Automaton
    artifacts: Artifacts
    query: Query
    rng: np.random.Generator
    deadline: Deadline
    settings: SearchSettings = field(default_factory=SearchSettings)
    # task-invariant results a Planner keeps across queries, by name (see warm_cache.STORED)
    shared: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.arms: tuple[str, ...] = tuple(self.cell.arms)
        # the home configurations the roadmaps were built with
        self.home = {a: np.asarray(self.artifacts.home.get(a, self.wc.home(a)), dtype=float)
                     for a in self.arms}
        self.vmax = {a: self.wc.velocity_limits(a) for a in self.arms}
        self.vmax_all = workcell_vmax(self.wc, self.arms)
        self.grasp_pose: dict[int, Pose] = {g.index: g.gripper_in_object for g in self.artifacts.grasps}


__all__ = ["QueryContext", "RESOLUTION", "SearchSettings"]
