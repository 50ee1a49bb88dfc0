"""`gmam preprocess --scheduler` (gmam_planner.preprocessing.cluster): one roadmap task per arm
on a scheduler and two worker processes gives the artifacts a local run caches, under the same
key; a worker with other preprocessing code or libraries refuses the task, and a build that
fails for good stops the preprocessing with one line."""
from __future__ import annotations

import pytest

from conftest import CONFIG
from gmam_planner.cli.main import main as gmam_main


@pytest.mark.slow
def test_roadmaps_on_the_cluster_cache_what_a_local_run_does(small_bench, dask_cluster, tmp_path, capsys):
    params, _, _ = small_bench  # its preprocessing ran here, one local job, into params.parent/cache
    fresh = tmp_path / "cache"
    rc = gmam_main(["preprocess", "--params", str(params), "--cache-dir", str(fresh), "--scheduler",
                    dask_cluster.address, "--no-progress", "--json"])
    err = capsys.readouterr().err
    assert rc == 0, err
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.preprocessing.cache import cache_key
    key = cache_key(load_cell(params, require_geometry=True))
    local = sorted((params.parent / "cache").glob(f"{key}.*.npz"))
    assert [p.name for p in fresh.glob(f"{key}.*.npz")] == [p.name for p in local] != []  # same payload sha
    for arm in ("left", "right"):
        assert f"roadmap {arm}: built on Dask worker w" in err


def test_a_worker_with_other_code_refuses_the_task(in_process):
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.preprocessing import cluster
    cell = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    fut = in_process.submit(cluster.build_on_worker, cell, {"cache_format": "0"}, "left", [], pure=False)
    with pytest.raises(RuntimeError, match="other preprocessing code or libraries"):
        fut.result()


def test_a_build_that_fails_for_good_stops_the_preprocessing(in_process, monkeypatch):
    from gmam_planner.cell.parse import load_cell
    from gmam_planner.preprocessing import cluster, pipeline
    from gmam_planner.util.dask_client import ClusterError

    def fail(*args):
        raise ValueError("no roadmap")

    monkeypatch.setattr(cluster, "build_arm_roadmap", fail)
    monkeypatch.setattr(cluster, "roadmap_seeds", lambda artifacts, arm: [])
    cell = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    with pytest.raises(ClusterError, match=r"roadmap of arm .* \(tried 2 times\): ValueError: no roadmap"):
        cluster.ClusterRoadmaps(in_process, retries=1)(cell, None, pipeline.ProgressBars(False))
