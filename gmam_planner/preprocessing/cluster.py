"""``gmam preprocess --scheduler tcp://HOST:PORT``: the per-arm roadmaps on a Dask cluster.

The roadmaps are preprocessing's long phase and independent per arm, so each is one task,
:func:`~gmam_planner.preprocessing.pipeline.build_arm_roadmap` in a worker's own Workcell, as a
local roadmap worker process runs it.  Everything else (stable poses, grasps, handoffs before;
the heuristic, the SIG check and the cache after) runs here, in
:func:`~gmam_planner.preprocessing.pipeline.preprocess`, which saves the artifacts under the
usual cache key.  What travels: to a worker the parsed cell, the arm's seed configurations
and this machine's :func:`~gmam_planner.preprocessing.cache.versions` (a worker whose own
differ, other code or libraries, refuses the task: its roadmap would not be this
machine's); back, the roadmap (vertices, edges, costs).  A worker that dies mid-build loses
its task to another; a task that fails for good stops the preprocessing with a
:class:`~gmam_planner.util.dask_client.ClusterError` (nothing is cached).
"""
from __future__ import annotations

import time
import uuid
from typing import TYPE_CHECKING, Any

import numpy as np

from ..util.dask_client import ClusterError, failure, one_at_a_time, short_name, this_worker
from ..util.stdio import quiet_stdout
from .cache import versions
from .pipeline import ProgressBars, build_arm_roadmap, roadmap_seeds

if TYPE_CHECKING:
    from ..cell.model import Cell
    from ..motion.roadmap import Roadmap
    from .artifacts import Artifacts

RETRIES = 2  # a build that raised is tried again this many times, on any worker

_WORKCELL: dict[str, Any] = {}  # the worker process's Workcell, by cell digest


def _workcell(cell: Cell) -> Any:
    digest = cell.digest()
    if digest not in _WORKCELL:
        for old in _WORKCELL.values():
            old.close()
        _WORKCELL.clear()
        from ..world.workcell import Workcell
        with quiet_stdout():
            _WORKCELL[digest] = Workcell(cell)
    return _WORKCELL[digest]


def build_on_worker(cell: Cell, expected: dict[str, str], arm: str,
                     seeds: list[np.ndarray]) -> tuple[Roadmap, str, float]:
    """``arm``'s roadmap, the worker's name and the seconds it took."""
    mine = versions()
    if mine != expected:
        differ = {k: (expected.get(k), mine.get(k)) for k in set(mine) | set(expected)
                  if mine.get(k) != expected.get(k)}
        raise RuntimeError(f"worker {this_worker()} runs other preprocessing code or libraries than the "
                           f"client (client, worker): {differ}")
    with one_at_a_time():
        t0 = time.monotonic()
        roadmap = build_arm_roadmap(_workcell(cell), cell, arm, seeds, None)
        return roadmap, this_worker(), time.monotonic() - t0


class ClusterRoadmaps:
    """A :data:`~gmam_planner.preprocessing.pipeline.RoadmapBuilder` on the cluster of
    ``client``: one task per arm; ``built`` says where each arm's roadmap was built and in how
    many seconds."""

    def __init__(self, client: Any, retries: int = RETRIES):
        self.client, self.retries = client, retries
        self.built: dict[str, dict] = {}

    def __call__(self, cell: Cell, artifacts: Artifacts, bars: ProgressBars) -> dict:
        from distributed import as_completed
        run = uuid.uuid4().hex[:8]
        position = {arm: i for i, arm in enumerate(cell.arms)}
        futures = {self.client.submit(build_on_worker, cell, versions(), arm, roadmap_seeds(artifacts, arm),
                                      key=f"gmam-roadmap-{run}-{arm}", pure=False, retries=self.retries): arm
                   for arm in cell.arms}
        for arm in cell.arms:
            bars.update(f"roadmap {arm}", 0, cell.preprocessing.roadmap_milestones, position[arm])
        out: dict[str, Roadmap] = {}
        try:
            for fut in as_completed(list(futures), loop=self.client.loop):
                arm = futures[fut]
                if fut.status != "finished":
                    raise ClusterError(f"the roadmap of arm {arm} failed on the Dask cluster (tried "
                                       f"{1 + self.retries} times): {failure(fut)}")
                roadmap, worker, seconds = fut.result()
                out[arm] = roadmap
                self.built[arm] = {"worker": worker, "time": seconds}
                n = len(roadmap.vertices)
                bars.update(f"roadmap {arm}", n, n, position[arm])
                if f"roadmap {arm}" in bars.bars:
                    bars.bars[f"roadmap {arm}"].set_postfix_str(short_name(worker))
        except BaseException:
            self.client.cancel(list(futures))
            raise
        return {arm: out[arm] for arm in cell.arms}


__all__ = ["ClusterRoadmaps", "RETRIES"]
