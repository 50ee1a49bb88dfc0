"""The whole preprocessing pipeline of Section IV.A, with progress and the artifact cache.

    stable poses -> grasps (IK per arm per pose) -> handoffs (per SIG_h edge)
      -> roadmaps (PRM* per arm, seeded with every grasp / handoff / home configuration of
         that arm; one arm per worker process, each with its own Workcell)
      -> heuristic c_{U,V} -> SIG check -> cache

A second run with the same cell (same :func:`~gmam_planner.cache.cache_key`) loads the
artifacts from the cache instead.
"""
from __future__ import annotations

import logging
import multiprocessing as mp
import queue as queue_mod
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from ..cell.model import Cell, check_planned_k
from ..util.process_pool import stop_now
from .artifacts import Artifacts
from .cache import ArtifactCache, cache_key, cache_root

if TYPE_CHECKING:
    from ..motion.roadmap import Roadmap
    from ..world.workcell import Workcell

logger = logging.getLogger(__name__)

ROADMAP_RESOLUTION = 0.05  # rad, longest unchecked step of a roadmap edge (static scene)
HEURISTIC_SAMPLES = 40  # sampled configuration pairs per ordered pair of automaton states


@dataclass
class Report:
    cell: str
    key: str
    cache_path: str
    loaded_from_cache: bool
    times: dict[str, float] = field(default_factory=dict)  # phase -> seconds
    counts: dict[str, int] = field(default_factory=dict)
    roadmaps: dict[str, dict[str, int]] = field(default_factory=dict)  # arm -> vertices, edges
    sig_check: list[str] = field(default_factory=list)
    jobs: int = 1
    # support surface -> stable poses kept on it; 0 means no arm can grasp the object there
    surfaces: dict[str, int] = field(default_factory=dict)

    @property
    def total_time(self) -> float:
        return self.times.get("total", sum(self.times.values()))

    def lines(self) -> list[str]:
        src = "loaded from cache" if self.loaded_from_cache else "computed"
        out = [f"cell '{self.cell}': artifacts {src} in {self.total_time:.2f} s ({self.cache_path})"]
        phases = [f"{k} {v:.2f} s" for k, v in self.times.items() if k != "total"]
        if phases:
            out.append("phases: " + ", ".join(phases))
        if self.counts:
            out.append("counts: " + ", ".join(f"{k} {v}" for k, v in self.counts.items()))
        for arm, rm in self.roadmaps.items():
            out.append(f"roadmap {arm}: {rm['vertices']} vertices, {rm['edges']} edges")
        if self.surfaces:
            out.append("stable poses per surface: " + ", ".join(f"{s} {n}" for s, n in self.surfaces.items()))
            out += [f"warning: surface {s!r} has no stable pose: no arm can grasp the object resting on it"
                    for s, n in self.surfaces.items() if n == 0]
        out += [f"SIG check: {line}" for line in self.sig_check]
        return out

    def as_dict(self) -> dict:
        d = asdict(self)
        d["total_time"] = self.total_time
        return d


def _describe(report: "Report", cell: Cell, a: Artifacts) -> None:
    """The report's counts of the artifacts, computed or loaded."""
    report.counts = _counts(a)
    report.surfaces = {name: sum(sp.surface == name for sp in a.stable_poses)
                       for name in cell.support_surfaces}
    report.roadmaps = {arm: {"vertices": len(r.vertices), "edges": len(r.edges)} for arm,
                       r in a.roadmaps.items()}


def _counts(a: Artifacts) -> dict[str, int]:
    grasp_configs = sum(len(v) for sp in a.stable_poses for v in sp.grasps.values())
    return {"grasps": len(a.grasps), "stable_poses": len(a.stable_poses),
            "grasp_configurations": grasp_configs, "handoffs": len(a.handoffs),
            "roadmap_vertices": sum(len(r.vertices) for r in a.roadmaps.values()),
            "roadmap_edges": sum(len(r.edges) for r in a.roadmaps.values())}


def roadmap_seeds(artifacts: Artifacts, arm: str) -> list[np.ndarray]:
    """Home, then every grasp configuration and handoff configuration of ``arm``."""
    seeds = [np.asarray(artifacts.home[arm], dtype=float)]
    for sp in artifacts.stable_poses:
        seeds += [g.q for g in sp.grasps.get(arm, [])]
    for h in artifacts.handoffs:
        seeds += [g.q for g in h.first + h.second if g.arm == arm]
    return seeds


# ---- roadmap workers -----------------------------------------------------------------------

_worker: dict = {}


def _worker_init(cell: Cell, q) -> None:
    from ..world.workcell import Workcell
    _worker["wc"] = Workcell(cell)
    _worker["queue"] = q


def build_arm_roadmap(wc: Workcell, cell: Cell, arm: str, seeds: list[np.ndarray],
                      report: Callable[[int, int], None] | None) -> Roadmap:
    """``arm``'s PRM* roadmap in ``wc`` (the static scene: the other arms home, the object
    hidden), seeded with ``seeds`` and reproducible from the cell's preprocessing seed;
    ``report(done, total)``: progress, or None."""
    from .roadmaps import build_roadmap
    lo, hi = wc.limits(arm)
    seed = cell.preprocessing.seed * 1000 + list(cell.arms).index(arm) + 1
    # arm_valid ignores the other arms and the object, but Bullet still pays for their
    # overlaps: an arm left where its last roadmap ended made a worker's next roadmap (table,
    # b_right) take 47 s instead of 12 s for the same checks.  Home and hidden, they cost none.
    for other in cell.arms:
        wc.set_config(other, wc.home(other))
    wc.set_object_pose(None)
    return build_roadmap(arm, wc.joint_names(arm), lo, hi, lambda q: wc.arm_valid(arm, q), seeds,
                         cell.preprocessing.roadmap_milestones, seed, ROADMAP_RESOLUTION, progress=report)


def _worker_build(cell: Cell, arm: str, seeds: list[np.ndarray]):
    q = _worker["queue"]
    last = [0.0]

    def report(done: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] > 0.2 or done == total:
            last[0] = now
            q.put((arm, done, total))

    return build_arm_roadmap(_worker["wc"], cell, arm, seeds, report)


class ProgressBars:
    """tqdm bars when enabled, else nothing."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bars: dict[str, object] = {}

    def update(self, name: str, done: int, total: int, position: int = 0) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm
        bar = self.bars.get(name)
        if bar is None:
            bar = self.bars[name] = tqdm(total=total, desc=name, position=position, leave=True,
                                         dynamic_ncols=True)
        bar.total = total
        bar.n = done
        bar.refresh()

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()
        self.bars.clear()


def build_roadmaps(cell: Cell, artifacts: Artifacts, jobs: int, bars: ProgressBars,
                   wc: Workcell | None = None) -> dict:
    seeds = {arm: roadmap_seeds(artifacts, arm) for arm in cell.arms}
    jobs = max(1, min(jobs, len(cell.arms)))
    if jobs == 1:
        if wc is None:
            from ..world.workcell import Workcell
            wc = Workcell(cell)
        out = {}
        for i, arm in enumerate(cell.arms):
            out[arm] = build_arm_roadmap(wc, cell, arm, seeds[arm],
                                         lambda d, t, arm=arm, i=i: bars.update(f"roadmap {arm}", d, t, i))
        return out
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    out = {}
    pool = ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_worker_init, initargs=(cell, q))
    try:
        futures = {arm: pool.submit(_worker_build, cell, arm, seeds[arm]) for arm in cell.arms}
        position = {arm: i for i, arm in enumerate(cell.arms)}
        while not all(f.done() for f in futures.values()):
            try:
                arm, d, t = q.get(timeout=0.2)
                bars.update(f"roadmap {arm}", d, t, position[arm])
            except queue_mod.Empty:
                pass
        for arm, f in futures.items():
            out[arm] = f.result()
            n = len(out[arm].vertices)
            bars.update(f"roadmap {arm}", n, n, position[arm])
    except BaseException:
        stop_now(pool)  # Ctrl-C, SIGTERM or a failed build: do not wait out the other roadmaps
        raise
    pool.shutdown(wait=True)
    return out


# ---- pipeline ------------------------------------------------------------------------------

def check_cache_dir(name: str, cell: Cell, cache_dir: str | Path | None = None) -> None:
    """Refuse, before minutes of work, a cache directory that cannot keep what preprocessing
    would compute (ParameterError naming ``name``); a read-only one that already holds the
    cell's artifacts is fine."""
    from ..util.files import writable_dir
    root = cache_root(cell, cache_dir)
    if not ArtifactCache(root).manifest_path(cache_key(cell)).is_file():
        writable_dir(name, root)


# (cell, artifacts so far, progress bars) -> arm -> its roadmap, in the cell's arm order
RoadmapBuilder = Callable[[Cell, Artifacts, "ProgressBars"], dict]


def preprocess(cell: Cell, cache_dir: str | Path | None = None, progress: bool = True,
               jobs: int | None = None, log: Callable[[str], None] | None = None,
               use_cache: bool = True, roadmaps: RoadmapBuilder | None = None) -> tuple[Artifacts, Report]:
    """Compute (or load from the cache) the artifacts of ``cell``; returns them and a Report.
    ``roadmaps`` builds the per-arm roadmaps instead of ``jobs`` local worker processes (e.g.
    :class:`~gmam_planner.preprocessing.cluster.ClusterRoadmaps`, one task per arm on a Dask
    cluster, each :func:`build_arm_roadmap`)."""
    check_planned_k(cell)
    say = log or logger.info
    t_start = time.monotonic()
    root = cache_root(cell, cache_dir)
    cache = ArtifactCache(root)
    key = cache_key(cell)
    jobs = jobs if jobs is not None else cell.preprocessing.jobs
    report = Report(cell.name, key, str(cache.manifest_path(key)), False, jobs=jobs)
    if use_cache:
        cached = cache.load(key)
        if cached is not None:
            report.loaded_from_cache = True
            report.times["load"] = time.monotonic() - t_start
            report.times["total"] = report.times["load"]
            _describe(report, cell, cached)
            say(f"artifacts of cell '{cell.name}' loaded from {report.cache_path}")
            return cached, report

    from ..automaton import build_automaton
    from ..motion.roadmap import RoadmapGraph
    from ..world.workcell import Workcell
    from .grasps import make_context
    from .handoffs import generate_handoffs
    from .heuristic import compute_heuristic
    from .sig_check import check_sigs
    from .stable_poses import generate_stable_poses

    bars = ProgressBars(progress)
    times = report.times
    try:
        t = time.monotonic()
        say(f"preprocessing cell '{cell.name}': loading the workcell")
        wc = Workcell(cell)
        ctx = make_context(wc, cell)
        times["workcell"] = time.monotonic() - t

        t = time.monotonic()
        say("stable poses and grasps")
        stable = generate_stable_poses(ctx, progress=lambda d, n: bars.update("stable poses", d, n))
        times["stable_poses"] = time.monotonic() - t

        t = time.monotonic()
        say("handoffs")
        handoffs = generate_handoffs(ctx, progress=lambda d, n: bars.update("handoff edges", d, n))
        times["handoffs"] = time.monotonic() - t

        artifacts = Artifacts(cell.digest(), ctx.grasps, stable, handoffs, dict(ctx.home))

        t = time.monotonic()
        where = f"{jobs} jobs" if roadmaps is None else "on the cluster"
        say(f"roadmaps ({cell.preprocessing.roadmap_milestones} milestones per arm, {where})")
        artifacts.roadmaps = (build_roadmaps(cell, artifacts, jobs, bars, wc) if roadmaps is None
                              else roadmaps(cell, artifacts, bars))
        times["roadmaps"] = time.monotonic() - t

        t = time.monotonic()
        say("heuristic")
        automaton = build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h)
        graphs = {arm: RoadmapGraph(rm) for arm, rm in artifacts.roadmaps.items()}
        artifacts.heuristic = compute_heuristic(
            automaton, artifacts, graphs, samples=HEURISTIC_SAMPLES,
            rng=np.random.default_rng([cell.preprocessing.seed, 4]),
            progress=lambda d, n: bars.update("heuristic", d, n))
        times["heuristic"] = time.monotonic() - t

        t = time.monotonic()
        sig = check_sigs(cell, stable, handoffs, workcell=wc, grasps=ctx.grasps)
        report.sig_check = sig.lines() or ["SIGs agree with the geometry"]
        times["sig_check"] = time.monotonic() - t
        wc.close()
    finally:
        bars.close()

    t = time.monotonic()
    if use_cache:
        try:
            cache.save(key, artifacts)
        except OSError as exc:
            logger.warning("could not write the artifact cache %s: %s", root, exc)
            report.cache_path = f"not saved: {exc.strerror or exc}"
    times["save"] = time.monotonic() - t
    times["total"] = time.monotonic() - t_start
    _describe(report, cell, artifacts)
    for line in report.sig_check:
        say(f"SIG check: {line}")
    return artifacts, report


__all__ = ["ProgressBars", "Report", "RoadmapBuilder", "build_arm_roadmap", "build_roadmaps",
           "check_cache_dir", "preprocess", "roadmap_seeds"]
