"""Lazy queries on PRM* roadmaps (gmam_planner.motion.roadmap) on analytic C-spaces (box
obstacles, conftest's `rm2` and `rm7`)."""
import numpy as np
import pytest

from cspace_fixtures import SEEDS2, segment_valid, valid_2d, valid_7d
from gmam_planner.motion.roadmap import RoadmapGraph


def test_query_around_obstacle(rm2):
    g = RoadmapGraph(rm2)
    calls = []

    def ev(a, b):
        calls.append(1)
        return segment_valid(valid_2d, a, b)

    path = g.path(SEEDS2[0], SEEDS2[1], ev)
    assert path is not None
    np.testing.assert_allclose(path[0], SEEDS2[0])
    np.testing.assert_allclose(path[-1], SEEDS2[1])
    for a, b in zip(path[:-1], path[1:]):
        assert segment_valid(valid_2d, a, b)
    assert g.path_cost(path) > 1.6  # must go around the wall
    # not-vertex start and goal
    path = g.path(np.array([-0.9, 0.3]), np.array([0.9, -0.3]), ev)
    assert path is not None and all(segment_valid(valid_2d, a, b) for a, b in zip(path[:-1], path[1:]))
    # direct edge when free
    path = g.path(np.array([-0.9, 0.3]), np.array([-0.85, 0.35]), ev)
    assert len(path) == 2


def test_lazy_replanning_avoids_blocked_edge(rm2):
    g = RoadmapGraph(rm2)

    def free(a, b):
        return segment_valid(valid_2d, a, b)

    first = g.path(SEEDS2[0], SEEDS2[1], free)
    # an online obstacle (another arm) blocks the upper gap: everything with y > 0.6
    blocked = []

    def ev(a, b):
        ok = free(a, b) and segment_valid(lambda q: q[1] < 0.6 or abs(q[0]) > 0.5, a, b)
        if not ok:
            blocked.append((tuple(a), tuple(b)))
        return ok

    second = g.path(SEEDS2[0], SEEDS2[1], ev, max_replans=500)
    assert second is not None
    assert all(ev(a, b) for a, b in zip(second[:-1], second[1:]))
    if any(q[1] > 0.6 and abs(q[0]) <= 0.5 for q in first):
        assert blocked  # the first path was rejected lazily
    # nothing persists across queries
    again = g.path(SEEDS2[0], SEEDS2[1], free)
    assert g.path_cost(again) == pytest.approx(g.path_cost(first))


def test_no_path_returns_none(rm2):
    g = RoadmapGraph(rm2)
    assert g.path(SEEDS2[0], SEEDS2[1], lambda a, b: False, max_replans=5) is None


def test_distances_from(rm2):
    g = RoadmapGraph(rm2)
    s, t = g.vertex_of(SEEDS2[0]), g.vertex_of(SEEDS2[1])
    d = g.distances_from(s)
    assert d[s] == 0.0
    path = g.path(SEEDS2[0], SEEDS2[1], lambda a, b: True)
    assert d[t] == pytest.approx(g.path_cost(path))
    assert np.all(d >= 0)


def test_a_7d_roadmap_query_returns_a_valid_path_between_seeds(rm7):
    rm, seeds = rm7
    g = RoadmapGraph(rm)
    path = g.path(seeds[0], seeds[1], lambda a, b: segment_valid(valid_7d, a, b, 0.02))
    assert path is not None
    assert all(segment_valid(valid_7d, a, b) for a, b in zip(path[:-1], path[1:]))
