"""The heuristic c_{U,V} of the preprocessing (gmam_planner.preprocessing.heuristic) on
synthetic roadmaps (2-D C-spaces) and a two-arm automaton."""
import numpy as np
import pytest

from gmam_planner.automaton import build_automaton
from gmam_planner.cell.geometry import Pose
from gmam_planner.motion.roadmap import RoadmapGraph
from gmam_planner.preprocessing.artifacts import ArmGrasp, Artifacts, Handoff, StablePose
from gmam_planner.preprocessing.heuristic import compute_heuristic, state_configurations
from gmam_planner.preprocessing.roadmaps import build_roadmap

LO, HI = -np.ones(2), np.ones(2)


def wall(q):
    return not (abs(q[0]) < 0.1 and abs(q[1]) < 0.8)


@pytest.fixture(scope="module")
def setup():
    home = {"a": np.array([-0.9, -0.9]), "b": np.array([0.9, -0.9])}
    qa = [np.array([-0.5, 0.5]), np.array([0.5, 0.5]), np.array([0.6, -0.2])]
    qb = [np.array([0.4, 0.4]), np.array([-0.6, 0.0])]
    stable = [
        StablePose(0, "t", Pose.identity(), {"a": [ArmGrasp("a", 0, qa[0]), ArmGrasp("a", 1, qa[1])],
                                             "b": [ArmGrasp("b", 2, qb[0])]}),
        StablePose(1, "t", Pose.identity(), {"a": [ArmGrasp("a", 0, qa[2])], "b": []}),
    ]
    hq = (np.array([0.2, 0.9]), np.array([-0.3, 0.9]))
    handoffs = [Handoff(0, (("a",), ("b",)), Pose.identity(), (ArmGrasp("a", 1, hq[0]),), (ArmGrasp("b", 3,
                                                                                                    hq[1]),))]
    art = Artifacts("x", [], stable, handoffs, home)
    seeds = {"a": [home["a"], *qa, hq[0]], "b": [home["b"], *qb, hq[1]]}
    for i, arm in enumerate("ab"):
        art.roadmaps[arm] = build_roadmap(arm, ["x", "y"], LO, HI, wall, seeds[arm], milestones=120, seed=i
                                          + 1)
    graphs = {arm: RoadmapGraph(rm) for arm, rm in art.roadmaps.items()}
    automaton = build_automaton(("a", "b"), 1)
    return automaton, art, graphs, qa, qb, hq, home


def test_configurations(setup):
    automaton, art, graphs, qa, qb, hq, home = setup
    configs = state_configurations(automaton, art, graphs, np.random.default_rng(0))
    names = [s.name for s in automaton.states]
    sa, sb, h = configs[names.index("a")], configs[names.index("b")], configs[names.index("a|b")]
    assert len(sa) == 3 and len(sb) == 1 and len(h) == 1
    for c in sa:  # b at home
        assert c["b"] == graphs["b"].vertex_of(home["b"])
    assert h[0] == {"a": graphs["a"].vertex_of(hq[0]), "b": graphs["b"].vertex_of(hq[1])}


def test_costs_match_brute_force(setup):
    automaton, art, graphs, qa, qb, hq, home = setup
    heur = compute_heuristic(automaton, art, graphs, samples=1000, rng=np.random.default_rng(0))
    names = [s.name for s in automaton.states]
    assert heur.state_names == names and heur.costs.shape == (len(names), len(names))

    def free(a, b):
        return True

    def cost(arm, x, y):
        return graphs[arm].path_cost(graphs[arm].path(x, y, free))

    # a -> a|b: the three stable configurations of "a" to the one handoff configuration
    expect = np.mean([max(cost("a", q, hq[0]), cost("b", home["b"], hq[1])) for q in qa])
    assert heur.cost("a", "a|b") == pytest.approx(expect)
    # a -> a: ordered pairs of distinct configurations; b stays home
    expect = np.mean([cost("a", x, y) for x in qa for y in qa if x is not y])
    assert heur.cost("a", "a") == pytest.approx(expect)
    # b -> b with one configuration: 0
    assert heur.cost("b", "b") == 0.0
    assert heur.cost("a", "b") == pytest.approx(heur.cost("b", "a"))  # all pairs: symmetric
    assert np.all(np.isfinite(heur.costs)) and np.all(heur.costs >= 0)


def test_sampling_deterministic(setup):
    automaton, art, graphs, *_ = setup
    h1 = compute_heuristic(automaton, art, graphs, samples=2, rng=np.random.default_rng(5))
    h2 = compute_heuristic(automaton, art, graphs, samples=2, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(h1.costs, h2.costs)


def test_unreachable_is_inf(setup):
    automaton, art, graphs, qa, qb, hq, home = setup
    # a handoff configuration that is not on b's roadmap -> that state has no configuration
    bad = Handoff(0, (("a",), ("b",)), Pose.identity(), (ArmGrasp("a", 1, hq[0]),), (ArmGrasp("b", 3,
                                                                                              np.array([0.0,
                                                                                                        0.0])),))
    art2 = Artifacts("x", [], art.stable_poses, [bad], art.home, art.roadmaps)
    heur = compute_heuristic(automaton, art2, graphs, rng=np.random.default_rng(0))
    assert heur.cost("a", "a|b") == np.inf and np.isfinite(heur.cost("a", "b"))
