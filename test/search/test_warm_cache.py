"""The warm-start cache on disk (gmam_planner.search.warm_cache): exact round trip, and every
unusable entry (corrupted, truncated, stale, other artifacts, garbage manifest) ignored.

Synthetic ``shared`` maps and artifacts (no workcell); and the plan-level check: the same plan
cold and warm-started on the shelves cell (conftest's `setup` and `gmam_result`)."""
from __future__ import annotations

import json
import logging
import math

import numpy as np
import pytest

from cache_fixtures import make_artifacts
from gmam_planner.cell.geometry import Pose
from gmam_planner.planner import Planner, PlanningRequest
from gmam_planner.search import warm_cache
from gmam_planner.search.keys import GOAL_POSE, START_POSE, HandoffKey, StableKey, config_key
from gmam_planner.status import Status
from planning_fixtures import TIMEOUT

KEY = "ab" * 32


def make_shared(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)

    def q():
        return rng.uniform(-math.pi, math.pi, 7)

    q0, q1 = q(), q()
    return {
        "ik": {("left", StableKey(3), 5): q(), ("right", StableKey(3), 5): None,
               ("right", HandoffKey(1, "left", 7), 2): q(),
               ("left", START_POSE, 1): q(), ("left", GOAL_POSE, 2): None},  # query poses: never stored
        "cartesian": {("left", "retreat", q0.tobytes()): [q0, q(), q()], ("right", "lift",
                                                                          config_key(q1)): None},
        "handoff_pose": {HandoffKey(1, "left", 7): Pose(rng.normal(size=3), np.array([0.0, 0.0, 0.6, 0.8]))},
        "grasp_confs": {("left", StableKey(3)): [(5, q()), (9, q())], ("right", HandoffKey(1, "left",
                                                                                           7)): []},
        "motion": {("anything",): ([q()], None)},  # not stored
    }


def same(x, y) -> bool:
    if x is None or y is None:
        return x is y
    if isinstance(x, np.ndarray):
        return isinstance(y, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y)
    if isinstance(x, Pose):
        return same(x.position, y.position) and same(x.orientation, y.orientation)
    if isinstance(x, (list, tuple)):
        return len(x) == len(y) and all(same(a, b) for a, b in zip(x, y))
    return x == y


def test_round_trip_is_exact_and_keeps_only_task_invariant_entries(tmp_path):
    art, shared = make_artifacts(), make_shared()
    path = warm_cache.save(tmp_path, KEY, art, shared, complete=True)
    assert path == warm_cache.manifest_path(tmp_path, KEY, art)
    got = warm_cache.load(tmp_path, KEY, art)
    assert got is not None and got.complete
    assert set(got.shared) == set(warm_cache.STORED)
    for name in warm_cache.STORED:
        expected = {k: v for k, v in shared[name].items()
                    if not (name == "ik" and k[1] in (START_POSE, GOAL_POSE))}
        assert set(got.shared[name]) == set(expected), name
        for k, v in expected.items():
            assert same(got.shared[name][k], v), (name, k)
    assert got.counts() == {"ik": 3, "cartesian": 2, "handoff_pose": 1, "grasp_confs": 2}
    names = sorted(p.name for p in tmp_path.iterdir())
    assert len(names) == 2 and all(n.startswith("warm-" + KEY) for n in names)  # no temp files left
    # saving again replaces the entry and removes the payload it no longer names
    shared["ik"][("left", StableKey(4), 1)] = np.zeros(7)
    warm_cache.save(tmp_path, KEY, art, shared, complete=False)
    assert len(list(tmp_path.iterdir())) == 2
    again = warm_cache.load(tmp_path, KEY, art)
    assert again is not None and not again.complete and ("left", StableKey(4), 1) in again.shared["ik"]


def _payload(tmp_path):
    (p,) = [p for p in tmp_path.iterdir() if p.suffix == ".npz"]
    return p


def _edit_manifest(tmp_path, art, **changes):
    m = warm_cache.manifest_path(tmp_path, KEY, art)
    doc = json.loads(m.read_text())
    doc.update(changes)
    m.write_text(json.dumps(doc))


@pytest.mark.parametrize("damage, why", [
    (lambda d, a: _payload(d).write_bytes(_payload(d).read_bytes()[:-10]), "truncated"),
    (lambda d, a: _payload(d).write_bytes(bytes([_payload(d).read_bytes()[0] ^ 1])
                                          + _payload(d).read_bytes()[1:]),
     "checksum"),
    (lambda d, a: _payload(d).unlink(), "payload unreadable"),
    (lambda d, a: warm_cache.manifest_path(d, KEY, a).write_text("{not json"), "manifest unreadable"),
    (lambda d, a: _edit_manifest(d, a, format=warm_cache.WARM_CACHE_FORMAT + 1), "format"),
    (lambda d, a: _edit_manifest(d, a, versions={"gmam_planner": "0.0.0"}), "stale"),
    (lambda d, a: _edit_manifest(d, a, settings={"lift_height": 1.0}), "stale"),
    (lambda d, a: _edit_manifest(d, a, key="cd" * 32), "another key"),
    (lambda d, a: _edit_manifest(d, a, artifacts_digest="0" * 64), "other preprocessing artifacts"),
    (lambda d, a: _edit_manifest(d, a, payload="../x.npz"), "bad payload name"),
])
def test_unusable_entries_are_ignored_with_a_reason(tmp_path, caplog, damage, why):
    art = make_artifacts()
    warm_cache.save(tmp_path, KEY, art, make_shared(), complete=True)
    damage(tmp_path, art)
    with caplog.at_level(logging.WARNING, logger="gmam_planner.search.warm_cache"):
        assert warm_cache.load(tmp_path, KEY, art) is None
    assert why in caplog.text


def test_entries_are_per_artifacts_and_missing_is_a_plain_miss(tmp_path, caplog):
    a, b = make_artifacts(0), make_artifacts(1)
    assert warm_cache.artifacts_digest(a) != warm_cache.artifacts_digest(b)
    warm_cache.save(tmp_path, KEY, a, make_shared(0), complete=True)
    with caplog.at_level(logging.WARNING, logger="gmam_planner.search.warm_cache"):
        assert warm_cache.load(tmp_path, KEY, b) is None  # other artifacts: another entry (absent)
        assert warm_cache.load(tmp_path / "nowhere", KEY, a) is None
    assert not caplog.text  # a miss is not a warning
    warm_cache.save(tmp_path, KEY, b, make_shared(1), complete=True)  # side by side
    assert warm_cache.load(tmp_path, KEY, a) is not None and warm_cache.load(tmp_path, KEY, b) is not None


def test_malformed_structure_despite_checksum_is_ignored(tmp_path, caplog, monkeypatch):
    art = make_artifacts()
    real = warm_cache.to_arrays

    def broken(shared):
        arrays, counts = real(shared)
        meta = json.loads(str(arrays["meta"][()]))
        meta["ik"][0][3] = [10 ** 9, 7]  # a reference outside the pool
        arrays["meta"] = np.array(json.dumps(meta))
        return arrays, counts

    monkeypatch.setattr(warm_cache, "to_arrays", broken)
    warm_cache.save(tmp_path, KEY, art, make_shared(), complete=True)
    with caplog.at_level(logging.WARNING, logger="gmam_planner.search.warm_cache"):
        assert warm_cache.load(tmp_path, KEY, art) is None
    assert "does not decode" in caplog.text


@pytest.mark.slow
def test_warm_started_plan_is_the_cold_plan(setup, gmam_result):
    """The warm cache (task-invariant IK and Cartesian lines; computed and saved next to the
    preprocessing artifacts on first use, loaded afterwards) changes no plan: the same request
    and seed give the cold planner's plan, only sooner."""
    cell, wc, artifacts, planner, queries = setup
    cold, _ = gmam_result
    start, goal = queries[0]
    Planner(cell, wc, planner.automaton, artifacts).warm_up()  # fills the cache when absent
    warm = Planner(cell, wc, planner.automaton, artifacts)
    found = warm.load_warm_cache()
    assert found is not None and found.complete and warm.warm_complete
    assert found.counts()["ik"] > 0 and found.counts()["cartesian"] > 0
    assert warm.warm_up() < 1.0 and warm.warm_source is None  # already complete: nothing to do
    again = warm.plan(PlanningRequest(start, goal, 0.0, "gmam", TIMEOUT, 5))
    assert again.status == cold.status == Status.SUCCESS
    assert [(t.kind, t.from_state, t.to_state) for t in again.plan.transitions] == \
        [(t.kind, t.from_state, t.to_state) for t in cold.plan.transitions]
    assert np.array_equal(again.plan.trajectory.positions, cold.plan.trajectory.positions)
    assert again.plan.statistics.expansions == cold.plan.statistics.expansions
