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
    keep = ds["time"].values >= 60
    m = wind_metrics(U[keep], channel_si(ds, "RtVAvgxh")[keep], 0.01)
    f = thrust_metrics(F[keep], channel_si(ds, "RtAeroFxh")[keep])
    assert m["wind_correlation"] > 0.9
    assert m["wind_rmse_mps"] < 0.7
    assert 0.0 < m["wind_lag_s"] < 1.0
    assert 2.0 < f["thrust_bias_percent"] < 9.0  # the steady map's bias
    assert sps > 1e-5  # a Python loop: tens of microseconds at the very least
