"""PRM* roadmaps built on analytic C-spaces (gmam_planner.preprocessing.roadmaps; box obstacles,
conftest's `rm2` and `rm7`)."""
import numpy as np

from cspace_fixtures import HI2, LO2, SEEDS2, WALL, segment_valid, valid_2d
from gmam_planner.motion.roadmap import RoadmapGraph
from gmam_planner.preprocessing.roadmaps import build_roadmap, prm_star_k


def test_the_roadmap_holds_seeds_and_unique_edges_costed_by_length(rm2):
    assert rm2.arm == "a" and rm2.joint_names == ["x", "y"] and rm2.dof == 2
    assert len(rm2.vertices) == 150 + len(SEEDS2)
    e = rm2.edges
    assert e.shape[1] == 2 and np.all(e[:, 0] < e[:, 1])
    assert len({tuple(x) for x in e}) == len(e)  # no duplicates
    np.testing.assert_allclose(rm2.costs, np.linalg.norm(rm2.vertices[e[:, 0]] - rm2.vertices[e[:, 1]],
                                                         axis=1))
    assert all(valid_2d(q) for q in rm2.vertices)
    assert np.all(rm2.vertices >= LO2) and np.all(rm2.vertices <= HI2)


def test_edges_valid_at_fine_resolution(rm2, rm7):
    # Edges are checked with steps <= 0.05 rad, so a segment may clip an obstacle corner by
    # at most half a step: it must be valid at 0.005 against the obstacles eroded by 0.025.
    h = 0.025 + 1e-9

    def eroded_2d(q):
        return not bool(np.all(q >= WALL[0] + h) & np.all(q <= WALL[1] - h))

    def eroded_7d(q):
        return not (abs(q[0]) < 0.3 - h and abs(q[1]) < 1.0 - h)

    rng = np.random.default_rng(0)
    for rm, valid in ((rm2, eroded_2d), (rm7[0], eroded_7d)):
        for a, b in rm.edges[rng.choice(len(rm.edges), 400, replace=False)]:
            assert segment_valid(valid, rm.vertices[a], rm.vertices[b], step=0.005)


def test_seeds_are_connected_vertices(rm2):
    g = RoadmapGraph(rm2)
    for q in SEEDS2:
        v = g.vertex_of(q)
        assert v is not None and len(g.adj[v]) > 0


def test_invalid_seed_left_out():
    rm = build_roadmap("a", ["x", "y"], LO2, HI2, valid_2d, [np.zeros(2), SEEDS2[0]],
                       milestones=30, seed=1)
    g = RoadmapGraph(rm)
    assert g.vertex_of(np.zeros(2)) is None and g.vertex_of(SEEDS2[0]) is not None


def test_the_same_seed_builds_the_same_roadmap():
    a = build_roadmap("a", ["x", "y"], LO2, HI2, valid_2d, SEEDS2, milestones=60, seed=9)
    b = build_roadmap("a", ["x", "y"], LO2, HI2, valid_2d, SEEDS2, milestones=60, seed=9)
    c = build_roadmap("a", ["x", "y"], LO2, HI2, valid_2d, SEEDS2, milestones=60, seed=10)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.edges, b.edges)
    assert not np.array_equal(a.vertices, c.vertices)


def test_progress_and_k():
    seen = []
    build_roadmap("a", ["x", "y"], LO2, HI2, valid_2d, SEEDS2, milestones=20, seed=2,
                  progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (23, 23) and seen[0][0] <= 1
    assert prm_star_k(1000, 7) == int(np.ceil((np.e + np.e / 7) * np.log(1000)))
