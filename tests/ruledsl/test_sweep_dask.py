"""Sweeps on a real Dask cluster: a ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1.

The fixture starts the cluster as subprocesses (the repository root on ``PYTHONPATH`` so the
workers can import the toy plant) and always tears it down.  The same plan run through the local
pool and through Dask must give the same numbers, bit for bit, and every row must name the Dask
worker it ran on.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from ruledsl.errors import UsageError
from ruledsl.executors import dask_executor, local_pool
from ruledsl.sweep import parse_plan, run_sweep

ROOT = Path(__file__).resolve().parents[2]
RUNNER = "tests.studies_toy:toy_run"
PLAN = """
plant = "tests.studies_toy:ToyPlant"
[grid]
machine = ["toy", "toy-heavy"]
"param.throttle" = [0.5, 1.0]
"set.site.goal_m" = [2.0, 4.0]
"""


def _dask(*args: str) -> list[str]:
    return [sys.executable, "-m", "distributed.cli." + args[0], *args[1:]]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(scheduler address, worker addresses) of a local cluster with 2 single-thread workers."""
    from distributed import Client

    tmp = tmp_path_factory.mktemp("dask")
    sched_file = tmp / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    log = open(tmp / "dask.log", "wb")  # noqa: SIM115 - closed in the teardown below
    procs = [subprocess.Popen(
        _dask("dask_scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(sched_file)),
        env=env, cwd=tmp, stdout=log, stderr=subprocess.STDOUT)]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert sched_file.exists(), (tmp / "dask.log").read_text()
        procs.append(subprocess.Popen(
            _dask("dask_worker", "--scheduler-file", str(sched_file), "--host", "127.0.0.1",
                  "--nworkers", "2", "--nthreads", "1", "--no-dashboard", "--memory-limit", "0"),
            env=env, cwd=tmp, stdout=log, stderr=subprocess.STDOUT))
        with Client(scheduler_file=str(sched_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
            workers = set(client.nthreads())
        yield address, workers
    finally:
        for p in reversed(procs):
            _stop(p)
        log.close()


def test_a_sweep_runs_on_the_dask_workers_and_matches_the_local_pool(cluster, tmp_path):
    address, workers = cluster
    assert address.startswith("tcp://127.0.0.1:")
    plan = parse_plan(PLAN)
    with dask_executor(address) as handle:
        assert handle.workers == 2
        rep = run_sweep(plan, "toy.rules", tmp_path / "dask", handle, runner=RUNNER)
    assert (rep.total, rep.ran, rep.failed) == (8, 8, 0)
    with local_pool(2) as handle:
        run_sweep(plan, "toy.rules", tmp_path / "local", handle, runner=RUNNER)
    d = pd.read_parquet(tmp_path / "dask" / "results.parquet")
    loc = pd.read_parquet(tmp_path / "local" / "results.parquet")
    assert set(d["worker"]) <= workers and len(set(d["worker"])) >= 1
    assert not set(loc["worker"]) & workers
    for col in ("run_id", "machine", "cycle_time_s", "energy_kJ", "fuel_g", "final_speed_m_s"):
        assert d[col].tolist() == loc[col].tolist(), col  # bit for bit
    # each Dask worker process built its plant once
    assert (d["plant_builds"] == 1).all()
    assert all((tmp_path / "dask" / "runs" / rid / "summary.json").exists() for rid in d["run_id"])


def test_a_dask_sweep_resumes_and_records_failures(cluster, tmp_path):
    address, _ = cluster
    plan = parse_plan(PLAN + '"param.crash" = [0, 1]\n')
    with dask_executor(address) as handle:
        first = run_sweep(plan, "toy.rules", tmp_path / "out", handle, runner=RUNNER)
        again = run_sweep(plan, "toy.rules", tmp_path / "out", handle, runner=RUNNER)
    assert (first.ran, first.failed) == (16, 8)
    assert (again.skipped, again.ran) == (16, 0)
    df = pd.read_parquet(tmp_path / "out" / "results.parquet")
    crashed = df[df["param.crash"] == 1]
    assert (crashed["status"] == "failed").all()
    assert crashed["error"].str.contains("the toy was asked to crash").all()


def test_an_unreachable_scheduler_is_a_usage_error():
    with pytest.raises(UsageError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"), \
            dask_executor("tcp://127.0.0.1:9", timeout=2):
        pass
