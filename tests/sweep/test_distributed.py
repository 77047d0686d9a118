"""A real cluster: `dask scheduler` and two `dask worker` processes on 127.0.0.1, reached by address.

One worker is killed (SIGKILL) in the middle of a sweep: every point must still end up in the dataset
exactly once, and each worker must have loaded the scene once. Every process is torn down at the end.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from selfimpact.cli import main
from selfimpact.runtime import Model
from selfimpact.sweep import dataset, runner
from selfimpact.sweep import spec as sp

START_TIMEOUT = 60.0   # s, for the scheduler file and the workers to appear


def _dask() -> list[str]:
    exe = Path(sys.executable).parent / "dask"
    if exe.exists():
        return [str(exe)]
    found = shutil.which("dask")
    if not found:
        pytest.skip("the dask command is not installed (sweep extra)")
    return [found]


@pytest.fixture
def cluster(tmp_path):
    """(address, {worker pid: Popen}) of a scheduler and two workers, each its own process."""
    procs = []
    logs = tmp_path / "logs"
    logs.mkdir()

    def start(name, args):
        log = open(logs / f"{name}.log", "w")
        p = subprocess.Popen(_dask() + args, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True)
        procs.append((p, log))
        return p

    try:
        sfile = tmp_path / "scheduler.json"
        start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
                            "127.0.0.1:0", "--scheduler-file", str(sfile)])
        deadline = time.monotonic() + START_TIMEOUT
        while not sfile.exists() or not sfile.read_text().strip():
            if time.monotonic() > deadline or procs[0][0].poll() is not None:
                pytest.fail(f"the scheduler did not start: {(logs / 'scheduler.log').read_text()[-2000:]}")
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = {}
        for name in ("wA", "wB"):
            p = start(name, ["worker", address, "--name", name, "--nthreads", "1", "--no-nanny",
                             "--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0", "--death-timeout", "60"])
            workers[p.pid] = p
        yield address, workers
    finally:
        for p, _ in reversed(procs):   # workers first, so none waits for a scheduler that is gone
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p, log in reversed(procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
            log.close()


def test_a_worker_killed_mid_sweep_loses_no_point_and_duplicates_none(cluster, tmp_path):
    address, workers = cluster
    s = sp.parse({"name": "kill", "scene": "paper", "t_end": 1.0, "settings": {"k": 1e12},
                  "grid": {"chi": {"start": 0.75, "stop": 1.0, "num": 12}}})
    points = s.plan(Model.load("paper").initial_state)
    killed = {}

    def on_row(row):
        if not killed and row["worker_pid"] in workers:
            pid = row["worker_pid"]
            os.kill(pid, signal.SIGKILL)    # it has just finished a point and holds the next one
            killed.update(pid=pid, after=row["index"])

    with runner.connect(address, 2, timeout=START_TIMEOUT) as client:
        assert len(client.scheduler_info(n_workers=-1)["workers"]) == 2
        outcome = runner.run(s, points, client, tmp_path / "ds", flush_seconds=0.0, on_row=on_row)
    assert killed and workers[killed["pid"]].wait(timeout=10) == -signal.SIGKILL
    t = dataset.read_runs(tmp_path / "ds")
    keys = t.column("key").to_pylist()
    assert len(keys) == len(set(keys)) == 12 and sorted(t.column("index").to_pylist()) == list(range(12))
    assert set(keys) == {sp.point_key(s, p) for p in points}
    assert set(t.column("verdict").to_pylist()) == {"pass"} and outcome.done == 12 and outcome.duplicates == 0
    pids = t.column("worker_pid").to_pylist()
    assert set(pids) <= set(workers) and len(set(pids)) == 2    # both ran points; the survivor finished them
    assert set(t.column("model_loads").to_pylist()) == {1}     # one load per worker, not per task
    assert not any(n.startswith(".") for n in os.listdir(tmp_path / "ds" / "runs"))

    # the CLI by address, through the same code path, on the surviving worker
    spec = tmp_path / "two.toml"
    spec.write_text("scene = 'paper'\nt_end = 0.5\n[grid]\nchi = [0.9, 1.0]\n")
    assert main(["sweep", str(spec), "--scheduler", address, "--out", str(tmp_path / "cli"), "--no-figures"]) == 0
    rows = dataset.read_runs(tmp_path / "cli").to_pylist()
    assert sorted(r["p_chi"] for r in rows) == [0.9, 1.0] and {r["worker_pid"] for r in rows} <= set(workers)
