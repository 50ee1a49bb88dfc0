"""`gmam bench --scheduler` (gmam_planner.bench.cluster): on a scheduler and two workers that
are processes of their own, the rows equal a local run's (conftest's `small_bench`: the small
shelves cell, 2 queries, both methods, --check), each machine's cache filled once by its
workers; a worker SIGKILLed mid-run loses no row; a task that fails for good is an error row;
a worker that cannot set up, a scheduler without workers and a bad address are said clearly."""
from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from bench_fixtures import METHODS, TIMEOUT
from cluster_fixtures import IN_PROCESS, DaskProcesses, free_port, same_rows
from conftest import CONFIG, ROOT
from gmam_planner.bench import BenchConfig, run_bench
from gmam_planner.cell.params import ParameterError
from gmam_planner.cli.main import main as gmam_main
from gmam_planner.util import dask_client


def _config(params, out, scheduler, **kw) -> BenchConfig:
    return BenchConfig(params=str(params), queries=2, seed=3, timeout=TIMEOUT, methods=METHODS, out=str(out),
                       progress=False, argv=["gmam", "bench", "--scheduler", scheduler], check=True,
                       scheduler=scheduler, **kw)


@pytest.mark.slow
def test_rows_equal_a_local_run_and_each_host_fills_its_cache_once(small_bench, dask_cluster, tmp_path):
    params, _, local = small_bench
    fresh = tmp_path / "cache"  # nothing cached there: one worker computes, the other loads
    doc = run_bench(_config(params, tmp_path / "out", dask_cluster.address, cache_dir=str(fresh)))
    assert same_rows(doc["rows"]) == same_rows(local["rows"])
    assert [r["check_problems"] for r in doc["rows"] if r["success"]] == \
        [r["check_problems"] for r in local["rows"] if r["success"]]
    meta = doc["meta"]
    assert meta["dask"]["scheduler"] == dask_cluster.address and meta["jobs"] == 2
    assert sum(meta["dask"]["rows_per_worker"].values()) == len(local["rows"])
    assert set(meta["dask"]["rows_per_worker"]) <= {"w1", "w2"}
    (host, pre), = meta["preprocessing"]["hosts"].items()  # one machine: one set-up task
    assert pre["loaded_from_cache"] is False and pre["key"] == local["meta"]["preprocessing"]["key"]
    assert meta["warm_cache"]["hosts"][host]["loaded_from_cache"] is False
    assert sorted(p.name for p in fresh.glob("*.json"))[0] == f"{pre['key']}.json"
    assert len(list(fresh.glob("*.npz"))) == 2  # the artifacts and the warm cache, once each
    assert (tmp_path / "out" / "results.json").is_file()
    assert "2 Dask worker(s) at tcp://" in (tmp_path / "out" / "summary.md").read_text()


@pytest.mark.slow
def test_a_worker_killed_mid_run_loses_no_row(small_bench, tmp_path):
    params, _, local = small_bench
    cluster = DaskProcesses(tmp_path / "dask", workers=2)
    killed: dict = {}

    def kill_when_busy() -> None:  # SIGKILL w1 while it runs one of the bench's tasks
        from distributed import Client
        with Client(cluster.address, timeout=10, set_as_default=False) as client:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                info = dask_client.workers_of(client)
                w1 = next((a for a, i in info.items() if i.get("name") == "w1"), None)
                busy = client.processing(workers=[w1]).get(w1, []) if w1 else []
                if any(str(k).startswith("gmam-bench-") for k in busy):
                    killed["task"] = busy
                    killed["status"] = cluster.kill("w1")
                    return
                time.sleep(0.05)

    killer = threading.Thread(target=kill_when_busy, daemon=True)
    try:
        killer.start()
        doc = run_bench(_config(params, tmp_path / "out", cluster.address))
        killer.join(10)
    finally:
        cluster.close()
    assert killed.get("status") == -9, "w1 was never seen running a task"
    assert same_rows(doc["rows"]) == same_rows(local["rows"])  # every row, the lost one rerun on w2
    assert all(r["status"] != "INTERNAL_ERROR" for r in doc["rows"])
    assert doc["meta"]["dask"]["rows_per_worker"].get("w2", 0) >= 1


@pytest.mark.slow
def test_a_task_that_fails_for_good_is_an_error_row(small_bench, in_process):
    from gmam_planner.bench import cluster, summarize, workers
    params, _, local = small_bench
    q = local["queries"][0]
    good = [r for r in local["rows"] if r["query"] == 0]
    tasks = [(0, r["method"], q["start"], q["goal"], TIMEOUT, r["plan_seed"], 0.0) for r in good]
    tasks.append((1, "gmam", None, q["goal"], TIMEOUT, 7, 0.0))  # no start pose: solve() raises
    executor = cluster.DaskExecutor(in_process, workers.WorkerSetup(str(params), None, False, None))
    rows, per_worker = workers.solve_tasks(executor, tasks, METHODS, progress=False)
    assert same_rows(rows[:2]) == same_rows(good)
    bad = rows[2]
    assert bad["query"] == 1 and bad["status"] == "INTERNAL_ERROR" and not bad["success"]
    assert f"failed on the Dask cluster (tried {1 + cluster.RETRIES} times): TypeError: " in bad["message"]
    assert per_worker["failed"] == 1 and sum(per_worker.values()) == 3
    assert summarize(rows, METHODS)["gmam"]["success_rate"] == 0.5  # the results can still be written


def test_tasks_without_any_worker_become_error_rows(monkeypatch):
    from distributed import Client, LocalCluster

    from gmam_planner.bench import cluster, workers
    monkeypatch.setattr(cluster, "NO_WORKER_S", 0.6)
    monkeypatch.setattr(cluster, "POLL_S", 0.2)
    with LocalCluster(n_workers=0, **IN_PROCESS) as lc, \
            Client(lc, set_as_default=False) as client:
        executor = cluster.DaskExecutor(client, workers.WorkerSetup("cell.yaml", None, False, None))
        rows = list(executor.results([(0, "gmam", [0] * 7, [0] * 7, 1.0, 7, 0.0)]))
    (row, worker), = rows
    assert worker == "failed" and row["status"] == "INTERNAL_ERROR" and "no Dask worker" in row["message"]


def test_a_worker_whose_cache_key_differs_stops_the_run(in_process):
    from gmam_planner.bench import cluster, workers
    from gmam_planner.cell.parse import load_cell
    cell = load_cell(CONFIG / "shelves.yaml", require_geometry=True)
    executor = cluster.DaskExecutor(in_process, workers.WorkerSetup(cell, None, False, None, key="0" * 64))
    with pytest.raises(dask_client.ClusterError, match="could not set up.*cache key"):
        executor.prepare()


def test_a_scheduler_without_workers_is_said(monkeypatch):
    from distributed import LocalCluster
    with LocalCluster(n_workers=0, protocol="tcp://", **IN_PROCESS) as lc:
        with pytest.raises(dask_client.ClusterError, match="no worker after 0.5 s.*dask worker"):
            dask_client.connect(lc.scheduler_address, worker_wait=0.5)


@pytest.mark.parametrize("address", ["localhost:8786", "tcp://host", "http://host:8786", "tcp://host:70000",
                                     "tcp://:8786", "tcp://host:80/x", ""])
def test_a_malformed_address_names_the_flag(address):
    with pytest.raises(ParameterError) as err:
        dask_client.check_address(address)
    assert err.value.name == "--scheduler" and "tcp://HOST:PORT" in err.value.reason
    assert dask_client.check_address("tcp://10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    assert dask_client.check_address("tls://[::1]:8786") == "tls://[::1]:8786"


def test_an_unreachable_scheduler_fails_fast_with_one_line(tmp_path, capsys, monkeypatch):
    assert dask_client.CONNECT_TIMEOUT_S <= 5
    monkeypatch.setattr(dask_client, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "out"
    t0 = time.monotonic()
    rc = gmam_main(["bench", "--params", str(CONFIG / "shelves.yaml"), "--queries", "2", "--out", str(out),
                    "--scheduler", f"tcp://127.0.0.1:{free_port()}", "--no-progress"])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert rc == 2 and elapsed < 10
    assert err.startswith("gmam bench: parameter '--scheduler'") and "no Dask scheduler answered" in err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("extra, flag", [(["--jobs", "2"], "--jobs"), (["--via-service"], "--scheduler"),
                                         (["--scheduler", "nope"], "--scheduler")])
def test_conflicting_options_are_refused(tmp_path, capsys, extra, flag):
    argv = ["bench", "--params", str(CONFIG / "shelves.yaml"), "--out", str(tmp_path / "out"), *extra]
    if "--scheduler" not in extra:
        argv += ["--scheduler", "tcp://127.0.0.1:1"]
    assert gmam_main(argv) == 2
    assert f"parameter '{flag}'" in capsys.readouterr().err


def test_dask_is_imported_only_with_a_scheduler():
    code = ("import sys; import gmam_planner.cli.bench, gmam_planner.cli.preprocess, "
            "gmam_planner.bench.runner, gmam_planner.bench.workers, gmam_planner.util.dask_client; "
            "assert not {'dask', 'distributed'} & set(sys.modules), sorted(sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
