"""The preprocessing pipeline (gmam_planner.preprocessing.pipeline) on the shelves cell with small
counts, and its cache."""

import numpy as np
import pytest

from cell_fixtures import small_cell
from gmam_planner.motion.roadmap import RoadmapGraph
from gmam_planner.preprocessing.pipeline import preprocess, roadmap_seeds

# the module's fixture runs the whole preprocessing of a (small) cell
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    cell = small_cell("shelves")
    artifacts, report = preprocess(cell, cache_dir=cache, progress=False, jobs=1)
    return cell, cache, artifacts, report


def test_the_report_gives_times_counts_and_roadmaps_per_arm(run):
    cell, cache, artifacts, report = run
    assert not report.loaded_from_cache
    assert set(report.times) >= {"stable_poses", "handoffs", "roadmaps", "heuristic", "total"}
    assert report.counts["stable_poses"] == len(artifacts.stable_poses) > 0
    assert set(report.roadmaps) == set(cell.arms)
    assert any("roadmap left" in line for line in report.lines())
    assert report.as_dict()["loaded_from_cache"] is False
    assert list(report.surfaces) == list(cell.support_surfaces)
    assert sum(report.surfaces.values()) == len(artifacts.stable_poses)


def test_the_report_warns_of_a_surface_no_arm_can_grasp_on_even_from_the_cache(run):
    """A goal bin out of every arm's reach leaves its surface without stable poses: the
    report says so whether the artifacts were computed or loaded."""
    from gmam_planner.preprocessing.pipeline import Report
    cell, cache, artifacts, report = run
    _, again = preprocess(cell, cache_dir=cache, progress=False, jobs=1)
    assert again.loaded_from_cache and again.surfaces == report.surfaces
    lines = Report("c", "k", "p", True, surfaces={"shelf_low": 2, "bin": 0}).lines()
    assert "stable poses per surface: shelf_low 2, bin 0" in lines
    assert "warning: surface 'bin' has no stable pose: no arm can grasp the object resting on it" in lines


def test_seeds_are_roadmap_vertices(run):
    cell, cache, artifacts, report = run
    for arm in cell.arms:
        g = RoadmapGraph(artifacts.roadmaps[arm])
        assert len(g.vertices) >= cell.preprocessing.roadmap_milestones
        for q in roadmap_seeds(artifacts, arm):
            assert g.vertex_of(q) is not None


def test_roadmap_edges_collision_free_fine(run):
    from gmam_planner.world.workcell import Workcell
    cell, cache, artifacts, report = run
    wc = Workcell(cell)
    rng = np.random.default_rng(0)
    try:
        for arm, rm in artifacts.roadmaps.items():
            pick = rng.choice(len(rm.edges), min(15, len(rm.edges)), replace=False)
            for a, b in rm.edges[pick]:
                assert wc.motion_valid(arm, rm.vertices[a], rm.vertices[b], resolution=0.01)
    finally:
        wc.close()


def test_heuristic_covers_automaton(run):
    cell, cache, artifacts, report = run
    h = artifacts.heuristic
    assert h.state_names == ["left", "right", "left|right"]
    assert h.costs.shape == (3, 3) and np.all(h.costs >= 0)
    # 40 milestones do not connect every shelf configuration: some pairs may be inf, not all
    off = h.costs[~np.eye(3, dtype=bool)]
    assert np.isfinite(off).any()


def test_cache_hit_second_run(run):
    cell, cache, artifacts, report = run
    again, rep2 = preprocess(cell, cache_dir=cache, progress=False, jobs=1)
    assert rep2.loaded_from_cache and rep2.total_time < 3.0
    assert len(again.stable_poses) == len(artifacts.stable_poses)
    for arm in cell.arms:
        np.testing.assert_array_equal(again.roadmaps[arm].vertices, artifacts.roadmaps[arm].vertices)
    np.testing.assert_array_equal(again.heuristic.costs, artifacts.heuristic.costs)


def test_parallel_roadmaps_match_serial(run):
    from gmam_planner.preprocessing.pipeline import ProgressBars, build_roadmaps
    cell, cache, artifacts, report = run
    par = build_roadmaps(cell, artifacts, 2, ProgressBars(False))
    for arm in cell.arms:
        np.testing.assert_array_equal(par[arm].vertices, artifacts.roadmaps[arm].vertices)
        np.testing.assert_array_equal(par[arm].edges, artifacts.roadmaps[arm].edges)


def test_each_roadmap_is_built_with_the_other_arms_home_and_the_object_hidden(run, monkeypatch):
    """Bullet pays for overlaps the static check ignores, so a worker that left one arm where its
    roadmap ended made its next arm's roadmap several times slower; the roadmap itself must not
    depend on that state (arm_valid ignores the other arms and the object)."""
    from gmam_planner.cell.geometry import Pose
    from gmam_planner.preprocessing import pipeline as pre
    from gmam_planner.world.workcell import Workcell

    cell, cache, artifacts, report = run
    wc = Workcell(cell)
    try:
        left, right = cell.arms
        wc.set_config(right, wc.sample_config(right, np.random.default_rng(1)))
        wc.set_object_pose(Pose.of((0.6, 0.0, 1.0)))
        seen = []
        real = wc.arm_valid

        def spy(arm, q=None):
            if not seen:
                seen.append((wc.config(right), wc.object_pose))
            return real(arm, q)

        monkeypatch.setattr(wc, "arm_valid", spy)
        rm = pre.build_arm_roadmap(wc, cell, left, roadmap_seeds(artifacts, left), None)
        (q_right, object_pose), = seen
        assert np.allclose(q_right, wc.home(right)) and object_pose is None
        assert np.array_equal(rm.vertices, artifacts.roadmaps[left].vertices)
        assert np.array_equal(rm.edges, artifacts.roadmaps[left].edges)
    finally:
        wc.close()
