"""The peers' own estimators on an OpenFAST record, run by towerwind.estimate.peers.

Optional packages: ROSCO (``pip install rosco``) and welib (see the module docstring of
towerwind.estimate.peers); each test is skipped when its package is not installed, and
the runs without them are covered by tests/unit/test_estimate_peers.py.
Independent reference: the peers' published behaviour on these records (the issue's
table: ROSCO's EKF lags by over a second, welib's thrust is biased by about +5 % from its
steady aerodynamic map) and OpenFAST's RtVAvgxh / RtAeroFxh. A 240-s window keeps the
runs short (welib's Python filter costs about 1.5 ms per step).
"""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.estimate import AeroSurface, peers
from towerwind.evaluate.metrics import thrust_metrics, wind_metrics
from towerwind.io import channel_si, read_record
from towerwind.turbine import load_turbine

pytestmark = [pytest.mark.openfast, pytest.mark.slow]
CASE = "NREL5MW_U14_TIB_s1401"


@pytest.fixture(scope="module")
def record(openfast_dir):
    p = openfast_dir / CASE / f"{CASE}.outb"
    return p, read_record(p).isel(time=slice(0, 24001))


def test_rosco_compiled_ekf(record):
    pytest.importorskip("rosco")
    _, ds = record
    U = peers.rosco_wind_estimate(ds)
    keep = ds["time"].values >= 60
    m = wind_metrics(U[keep], channel_si(ds, "RtVAvgxh")[keep], 0.01)
    assert m["wind_correlation"] > 0.9
    assert 0.3 < m["wind_rmse_mps"] < 0.7
    assert m["wind_lag_s"] > 0.4  # the random-walk wind of its EKF lags


def test_welib_tower_nacelle_kf(record):
    pytest.importorskip("welib")
    path, ds = record
    t = load_turbine("nrel-5mw")
    U, F, sps = peers.welib_wind_estimate(ds, peers.find_openfast_deck(path),
                                          AeroSurface.from_turbine(t), t,
                                          performance_file=peers.rosco_performance_file(t))
    t_rec = ds["time"].values
    # started after the start-up transient; the samples before are NaN, not dropped
    assert U.size == F.size == t_rec.size
    assert np.isnan(U[t_rec < peers.WELIB_START_TIME - 0.02]).all()
    assert np.isfinite(U[t_rec >= peers.WELIB_START_TIME]).all()
    keep = t_rec >= 60
    m = wind_metrics(U[keep], channel_si(ds, "RtVAvgxh")[keep], 0.01)
    f = thrust_metrics(F[keep], channel_si(ds, "RtAeroFxh")[keep])
    assert m["wind_correlation"] > 0.9
    assert m["wind_rmse_mps"] < 0.7
    assert 0.0 < m["wind_lag_s"] < 1.0
    assert 2.0 < f["thrust_bias_percent"] < 9.0  # the steady map's bias
    assert sps > 1e-5  # a Python loop: tens of microseconds at the very least


def test_welib_high_pitch_after_startup(openfast_dir):
    """WindPACT at 25 m/s (pitch 20-33 deg): welib tracks the wind when started after the
    start-up pitch ramp. Started at t = 0 it reads about half the wind for the whole
    record (bias -5.9 m/s, measured), which was the runner's fault, not welib's."""
    pytest.importorskip("welib")
    case = "WP1.5MW_U25_TI12_s2501"
    p = openfast_dir / case / f"{case}.outb"
    ds = read_record(p).isel(time=slice(0, 15001))
    t = load_turbine("windpact-1.5mw")
    U, _, _ = peers.welib_wind_estimate(ds, peers.find_openfast_deck(p, t),
                                        AeroSurface.from_turbine(t), t)
    keep = ds["time"].values >= 60
    m = wind_metrics(U[keep], channel_si(ds, "RtVAvgxh")[keep], 0.01, short_record="nan")
    assert abs(m["wind_bias_mps"]) < 1.0
    assert m["wind_correlation"] > 0.85


def test_welib_through_the_cli_keeps_its_nan_start(record, tmp_path, openfast_dir):
    """`towerwind estimate --baseline welib` writes its estimates, NaN for the first 30 s
    (round 8: writing them used to fail on those NaN), and scores them."""
    pytest.importorskip("welib")
    import json

    import xarray as xr
    from typer.testing import CliRunner

    from towerwind.cli import app
    from towerwind.io import write_record

    _, ds = record
    write_record(ds.isel(time=slice(0, 15001)), tmp_path / "s1401_150s.nc")
    deck = openfast_dir / CASE / "input_deck" / f"{CASE}.fst"
    r = CliRunner().invoke(app, ["estimate", str(tmp_path / "s1401_150s.nc"), "--turbine",
                                 "nrel-5mw", "--baseline", "welib", "--deck", str(deck),
                                 "--out", str(tmp_path / "est.nc"), "--json"])
    assert r.exit_code == 0, r.output
    out = xr.load_dataset(tmp_path / "est.nc")
    U = out["RtVAvgxh_welib_est"].values
    t = out["time"].values
    assert np.isnan(U[t < peers.WELIB_START_TIME - 0.02]).all() and np.isfinite(U[t >= 60]).all()
    rep = json.loads(r.stdout[r.stdout.index("{"):])
    assert rep["baselines"]["welib"]["wind_rmse_mps"] < 0.8
