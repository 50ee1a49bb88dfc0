"""Shared test fixtures: cell files, an isolated ROS domain per test session, and the expensive
set-ups several test modules share (workcells, preprocessing, planned queries, a small bench).

The expensive fixtures are session-scoped, so splitting the tests that use them over several
modules costs nothing: each is built once per run, when a test first asks for it.  Plain helpers
(no fixtures) live in the ``*_fixtures`` modules beside this file; ``pythonpath = test``
(setup.cfg) makes both importable from every test/<subpackage>/ module.
"""
from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "config"
DATA = ROOT / "test" / "data"


@pytest.fixture(scope="session")
def ros_env() -> dict[str, str]:
    """Environment for child ROS processes: a domain of their own, localhost discovery only."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(100, 200))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def write_params(tmp_path: Path, body: str, name: str = "cell.yaml") -> Path:
    """A ROS 2 params file whose ros__parameters are ``body`` (indented YAML lines)."""
    path = tmp_path / name
    lines = "\n".join("    " + line for line in body.strip().splitlines())
    path.write_text(f"/**:\n  ros__parameters:\n{lines}\n")
    return path


def shelves_planning():
    """The shipped shelves cell with its preprocessing (from the artifact cache, else computed),
    a workcell and the automaton: (cell, workcell, artifacts, automaton).  Close the workcell."""
    from gmam_planner.automaton import build_automaton
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.preprocessing.pipeline import preprocess
    from gmam_planner.world.workcell import Workcell
    cell = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    artifacts, _ = preprocess(cell, progress=False)
    return cell, Workcell(cell), artifacts, build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h)


def object_arm_distance_brute(wc, holders, within: float):
    """The least distance from the object (where it was last set) to any link of an arm not in
    ``holders``, every link measured (no bounding-box cull); None when none is within ``within``."""
    best = None
    for arm in wc.arms:
        if arm not in holders:
            a = wc.scene.arm_info[arm]
            for link in a.link_order:
                for c in wc.client.getClosestPoints(wc.scene.object, a.body, within, linkIndexB=link):
                    best = c[8] if best is None else min(best, c[8])
    return best


# ---- the shipped cells' workcells (test/world/) ---------------------------------------------

@pytest.fixture(scope="session")
def shelves():
    """The shelves cell's Workcell; a test that moves its arms or the object puts them back."""
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.world.workcell import Workcell
    wc = Workcell(load_cell(CONFIG / "shelves.yaml", require_geometry=True))
    yield wc
    wc.close()


@pytest.fixture(scope="session")
def table():
    """The table cell's Workcell (four arms); a test that moves them puts them back."""
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.world.workcell import Workcell
    wc = Workcell(load_cell(CONFIG / "table.yaml", require_geometry=True))
    yield wc
    wc.close()


# ---- the shelves cell planned (test/planner/, test/search/, test/baselines/) ----------------

@pytest.fixture(scope="session")
def setup():
    """The shelves cell, its workcell, artifacts, a Planner and two queries (seed 3)."""
    from gmam_planner.bench.queries import random_queries
    from gmam_planner.planner import Planner
    cell, wc, artifacts, automaton = shelves_planning()
    planner = Planner(cell, wc, automaton, artifacts)
    queries = random_queries(cell, wc, 2, seed=3)
    yield cell, wc, artifacts, planner, queries
    wc.close()


@pytest.fixture(scope="session")
def gmam_result(setup):
    """G_MAM's plan of query 0 (request seed 5) and the seconds it took: (result, elapsed)."""
    import time

    from gmam_planner.planner import PlanningRequest
    from planning_fixtures import TIMEOUT
    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    t0 = time.monotonic()
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    return result, time.monotonic() - t0


@pytest.fixture(scope="session")
def found_once(setup):
    """The expander, start node and steps of a G_MAM plan of query 0 as the search found it
    (before the mode-level shortcutting), and the result."""
    from gmam_planner.planner import PlanningRequest
    from gmam_planner.search import assembly as search
    from gmam_planner.status import Status
    from planning_fixtures import TIMEOUT

    cell, wc, artifacts, planner, queries = setup
    start, goal = queries[0]
    seen = []
    real = search.shortcut_plan

    def spy(ex, start_node, steps):
        seen.append((ex, start_node, list(steps)))
        return real(ex, start_node, steps)

    search.shortcut_plan = spy
    try:
        result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    finally:
        search.shortcut_plan = real
    assert result.status == Status.SUCCESS and seen, result.message
    ex, start_node, steps = seen[-1]
    return ex, start_node, steps, result


@pytest.fixture()
def found(found_once):
    """:func:`found_once` with a fresh deadline for each test: the query's own deadline ran
    while it was planned, and the tests that use the expander run long after."""
    from gmam_planner.search.query import Deadline
    from planning_fixtures import TIMEOUT
    ex = found_once[0]
    ex.ctx.deadline = Deadline(TIMEOUT)
    return found_once


@pytest.fixture(scope="session")
def planned():
    """A G_MAM plan of the shelves cell's query 0 (seed 3), planned in a workcell of its own:
    (cell, workcell, plan, start, goal)."""
    from gmam_planner.automaton import build_automaton
    from gmam_planner.bench.queries import random_queries
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.planner import Planner, PlanningRequest
    from gmam_planner.preprocessing.pipeline import preprocess
    from gmam_planner.status import Status
    from gmam_planner.world.workcell import Workcell
    cell = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    artifacts, _ = preprocess(cell, progress=False)
    wc = Workcell(cell)
    planner = Planner(cell, wc, build_automaton(cell.arms, cell.k, cell.sig_s, cell.sig_h), artifacts)
    start, goal = random_queries(cell, wc, 1, seed=3)[0]
    result = planner.plan(PlanningRequest(start, goal, 0.0, "gmam", 40.0, 5))
    assert result.status == Status.SUCCESS, result.message
    yield cell, wc, result.plan, start, goal
    wc.close()


# ---- preprocessing primitives on the shelves cell with small counts (test/preprocessing/) ----

@pytest.fixture(scope="session")
def shelves_primitives():
    """The small shelves cell, its workcell, grasp context, stable poses and handoffs."""
    from cell_fixtures import small_cell
    from gmam_planner.preprocessing.grasps import make_context
    from gmam_planner.preprocessing.handoffs import generate_handoffs
    from gmam_planner.preprocessing.stable_poses import generate_stable_poses
    from gmam_planner.world.workcell import Workcell
    cell = small_cell("shelves")
    wc = Workcell(cell)
    ctx = make_context(wc, cell)
    stable = generate_stable_poses(ctx)
    handoffs = generate_handoffs(ctx)
    yield cell, wc, ctx, stable, handoffs
    wc.close()


# ---- PRM* roadmaps on analytic C-spaces (test/preprocessing/, test/motion/) -----------------

@pytest.fixture(scope="session")
def rm2():
    """A 2-D roadmap around the wall of :mod:`cspace_fixtures` (150 milestones and the seeds)."""
    from cspace_fixtures import HI2, LO2, SEEDS2, valid_2d
    from gmam_planner.preprocessing.roadmaps import build_roadmap
    return build_roadmap("a", ["x", "y"], LO2, HI2, valid_2d, SEEDS2, milestones=150, seed=3)


@pytest.fixture(scope="session")
def rm7():
    """A 7-D roadmap around the slab of :mod:`cspace_fixtures`, and its two seeds."""
    import numpy as np

    from cspace_fixtures import HI7, LO7, valid_7d
    from gmam_planner.preprocessing.roadmaps import build_roadmap
    seeds = [np.array([-0.8, 0, 0, 0, 0, 0, 0.0]), np.array([0.8, 0, 0, 0.5, 0, 0, 0.0])]
    return build_roadmap("b", [f"j{i}" for i in range(7)], LO7, HI7, valid_7d, seeds,
                         milestones=200, seed=4), seeds


# ---- a small real bench (test/bench/, test/ros/) --------------------------------------------

@pytest.fixture(scope="session")
def small_bench(tmp_path_factory):
    """`gmam bench` on the shelves cell with small preprocessing counts: 2 queries, both
    methods, 1 job, --check: (params file, output directory, results document)."""
    from bench_fixtures import METHODS, TIMEOUT, small_shelves
    from gmam_planner.bench import BenchConfig, run_bench
    tmp = tmp_path_factory.mktemp("bench")
    params = small_shelves(tmp)
    out = tmp / "out"
    config = BenchConfig(params=str(params), queries=2, seed=3, timeout=TIMEOUT, methods=METHODS, jobs=1,
                         out=str(out), progress=False, argv=["gmam", "bench", "--params", str(params)],
                         check=True)
    doc = run_bench(config)
    return params, out, doc


# ---- a Dask cluster of local processes (test/bench/, test/preprocessing/) -------------------

@pytest.fixture(scope="session")
def dask_cluster(tmp_path_factory):
    """A scheduler and two workers (w1, w2), each a process of its own: a DaskProcesses."""
    from cluster_fixtures import DaskProcesses
    cluster = DaskProcesses(tmp_path_factory.mktemp("dask"), workers=2)
    yield cluster
    cluster.close()


@pytest.fixture()
def in_process():
    """A Client of a scheduler and one worker in this process (threads: a module patched here
    is patched on the worker), for the error paths."""
    from distributed import Client, LocalCluster

    from cluster_fixtures import IN_PROCESS
    with LocalCluster(n_workers=1, threads_per_worker=1, **IN_PROCESS) as lc, \
            Client(lc, set_as_default=False) as client:
        yield client


# ---- plan bags (test/bags/, test/cli/, test/ros/) -------------------------------------------

@pytest.fixture()
def written(tmp_path):
    """A short plan recorded as plan_1 in tmp_path: (tmp_path, bag path, plan)."""
    from bag_fixtures import REQUEST, URDF, make_plan
    from gmam_planner import bags
    plan = make_plan()
    path = bags.write_plan_bag(tmp_path, "plan_1", REQUEST, plan, URDF, joint_state_rate=20.0)
    return tmp_path, path, plan


@pytest.fixture()
def new_bag(tmp_path) -> Path:
    """A bag written by today's code (chunked, with every CRC) in tmp_path/bags."""
    from bag_fixtures import REQUEST, URDF, make_plan
    from gmam_planner import bags
    return bags.write_plan_bag(tmp_path / "bags", "plan", REQUEST, make_plan(), URDF, joint_state_rate=20.0)
