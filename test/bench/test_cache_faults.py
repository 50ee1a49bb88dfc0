"""Cache corruption of gmam soak (gmam_planner.bench.cache_faults), on the shelves cell with
small preprocessing counts and a cache of its own: every corrupted file is refused by the
cache's reader, a rebuild loads equal to the original, and the source entry is left as it was."""
from __future__ import annotations

import pytest

from cell_fixtures import small_cell
from gmam_planner.bench.cache_faults import run_corruptions
from gmam_planner.bench.soak_plan import SoakConfig
from gmam_planner.preprocessing.pipeline import preprocess

pytestmark = pytest.mark.slow


def test_every_corruption_is_detected_and_a_rebuild_loads_equal(tmp_path):
    cell = small_cell("shelves", **{"preprocessing.cache_dir": str(tmp_path / "cache"),
                                    "preprocessing.jobs": 1})
    preprocess(cell, progress=False)
    source = sorted((tmp_path / "cache").iterdir())
    before = {p.name: p.read_bytes() for p in source}
    work = tmp_path / "work"
    work.mkdir()
    config = SoakConfig(params="", corruptions=8, rebuilds=1, seed=0, progress=False)
    got = run_corruptions(config, cell, work)
    assert got["corruptions"] == 8 and got["manifests"] >= 1 and got["payloads"] >= 1
    assert got["detected"] == 8 and got["wrongly_accepted"] == 0, got["trials"]
    assert got["rebuild_tried"] == 1 and got["rebuilt"] == 1
    assert all(t["reason"] for t in got["trials"])  # each said why
    assert {p.name: p.read_bytes() for p in sorted((tmp_path / "cache").iterdir())} == before
