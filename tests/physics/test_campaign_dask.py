"""Campaigns on a real Dask cluster: same table serially, on a LocalCluster and through a
scheduler address; a worker killed mid-run does not lose or duplicate cases."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from towerwind.campaign import load_campaign, run_campaign
from towerwind.campaign.cases import prepare_model

# deterministic result columns (timings such as samples_per_second differ run to run)
TIMING = ["samples_per_second"]

CAMPAIGN = {
    "turbine": "windpact-1.5mw",
    "duration": 20.0,
    "spinup": 5.0,
    "wind_speeds": [14.0, 18.0],
    "turbulence_intensities": [0.12, 0.16],
    "seeds": [1, 2],
    "methods": ["rls", "fused"],
    "grid_points": 9,
    "identification": {"duration": 180.0, "wind_speed": 18.0},
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """Config + a model directory identified once and copied into each run's output."""
    root = tmp_path_factory.mktemp("campaign")
    cfg = load_campaign(CAMPAIGN)
    model_dir = root / "model"
    prepare_model(cfg, model_dir)
    return cfg, model_dir, root


def _out(campaign, name: str) -> Path:
    cfg, model_dir, root = campaign
    out = root / name
    shutil.copytree(model_dir, out / "model")
    return out


def _table(res) -> pd.DataFrame:
    return res.table.drop(columns=TIMING, errors="ignore").reset_index(drop=True)


@pytest.fixture(scope="module")
def serial(campaign):
    res = run_campaign(campaign[0], _out(campaign, "serial"), workers=0, progress=False)
    assert res.complete and res.done == 8
    return res


class _Cluster:
    """A `dask scheduler` and two `dask worker` processes on 127.0.0.1."""

    def __init__(self, workdir: Path):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        self.log = open(workdir / "dask.log", "w")  # closed in stop()
        common = {"stdout": self.log, "stderr": subprocess.STDOUT, "env": env,
                  "cwd": workdir}
        self.scheduler = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", str(self.port), "--no-dashboard"], **common)
        self.workers = [
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                 "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                 "--name", f"w{i}"], **common)
            for i in range(2)
        ]
        self._wait_workers(2)

    def _wait_workers(self, n: int, timeout: float = 90.0) -> None:
        from distributed import Client

        t0 = time.time()
        while True:
            try:
                with Client(self.address, timeout=5) as c:
                    c.wait_for_workers(n, timeout=timeout)
                    return
            except OSError:
                if time.time() - t0 > timeout:
                    raise
                time.sleep(0.5)

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        self.log.close()


@pytest.fixture()
def cluster(tmp_path):
    c = _Cluster(tmp_path)
    yield c
    c.stop()


def test_scheduler_address_matches_serial_and_localcluster(campaign, serial, cluster):
    remote = run_campaign(campaign[0], _out(campaign, "remote"), scheduler=cluster.address,
                          progress=False)
    assert remote.complete and remote.done == 8 and remote.failed == 0
    local = run_campaign(campaign[0], _out(campaign, "local"), workers=2, progress=False)
    assert local.complete and local.done == 8
    ref = _table(serial)
    # 8 cases x (2 methods + the fused filter without its correction + hub baseline)
    assert len(ref) == 8 * 4
    assert set(ref["method"]) == {"rls", "fused", "fused-ekf", "hub"}
    pd.testing.assert_frame_equal(_table(remote), ref)
    pd.testing.assert_frame_equal(_table(local), ref)
    # the metrics are physical numbers, not placeholders
    fused = ref[ref["method"] == "fused"]
    assert np.all(fused["wind_rmse_mps"] < ref[ref["method"] == "hub"]["wind_rmse_mps"].values)


def test_rerun_skips_finished_cases(campaign, serial):
    res = run_campaign(campaign[0], serial.out_dir, workers=0, progress=False)
    assert res.skipped == 8 and res.done == 0 and res.complete
    pd.testing.assert_frame_equal(_table(res), _table(serial))


def test_killed_worker_still_finishes_every_case_once(campaign, serial, cluster):
    out = _out(campaign, "killed")
    result = {}

    def run():
        result["res"] = run_campaign(campaign[0], out, scheduler=cluster.address,
                                     progress=False)

    th = threading.Thread(target=run)
    th.start()
    # kill a worker as soon as the first case has landed (the others are in flight)
    t0 = time.time()
    while not list((out / "cases").glob("*[!r].json")) and time.time() - t0 < 300:
        time.sleep(0.2)
    victim = cluster.workers[0]
    os.kill(victim.pid, signal.SIGKILL)
    th.join(timeout=600)
    assert not th.is_alive()
    res = result["res"]
    assert res.complete and res.failed == 0
    assert res.done == 8
    cases = [json.loads(p.read_text()) for p in (out / "cases").glob("*.json")
             if not p.name.endswith(".error.json")]
    keys = [c["key"] for c in cases]
    assert len(keys) == len(set(keys)) == 8
    pd.testing.assert_frame_equal(_table(res), _table(serial))


def test_failing_case_is_isolated(campaign, tmp_path):
    """A case that raises is recorded with its error; the campaign is marked incomplete."""
    calls = []

    def runner(spec, cfg, model, nc_dir=None, key=None):
        calls.append(spec["seed"])
        if spec["seed"] == 2:
            raise RuntimeError("sensor file corrupt")
        return [{"wind_speed": spec["wind_speed"], "seed": spec["seed"], "method": "rls"}]

    res = run_campaign(campaign[0], tmp_path / "fail", workers=0, progress=False,
                       case_runner=runner)
    assert res.failed == 4 and res.done == 4 and not res.complete
    status = json.loads((tmp_path / "fail" / "status.json").read_text())
    assert status["complete"] is False and status["failed"] == 4
    assert any("sensor file corrupt" in e for e in status["errors"].values())
    assert len(list((tmp_path / "fail" / "cases").glob("*.error.json"))) == 4


def test_model_file_carries_its_calibration(campaign):
    """`towerwind estimate --model out/model/tower-<hash>.json` must run calibrated."""
    from towerwind.estimate.pipeline import model_calibration

    _, model_dir, _ = campaign
    (model,) = model_dir.glob("tower-*.json")
    assert not list(model_dir.glob("*.calibration.json"))
    cal, source = model_calibration(model, "windpact-1.5mw", from_source=False)
    assert source.startswith("stored in the model file")
    assert cal["thrust_scale"] > 0 and "dynamic_correction" in cal


def test_worker_warnings_reach_the_caller(campaign, tmp_path):
    """Warnings raised inside Dask worker processes come back with the cases and are
    re-issued once in the calling process (a worker's stderr would lose them)."""

    def runner(spec, cfg, model, nc_dir=None, key=None):
        import warnings

        warnings.warn(f"worker says seed {spec['seed']} is odd" if spec["seed"] % 2
                      else "worker says hello", RuntimeWarning, stacklevel=1)
        return [{"wind_speed": spec["wind_speed"], "seed": spec["seed"], "method": "rls"}]

    with pytest.warns(RuntimeWarning) as record:
        res = run_campaign(campaign[0], tmp_path / "warn", workers=2, progress=False,
                           case_runner=runner)
    assert res.complete and res.done == 8
    msgs = sorted(str(w.message) for w in record if w.category is RuntimeWarning)
    assert len(msgs) == 2
    assert msgs[0].startswith("worker says hello [4 cases")
    assert msgs[1].startswith("worker says seed 1 is odd [4 cases")
    assert {len(w["cases"]) for w in res.warnings} == {4}
