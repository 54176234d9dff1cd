"""``towerwind evaluate`` on a record too short for the 0.02-0.1 Hz coherence band."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.evaluate import evaluate_record
from towerwind.exceptions import ConfigurationError, InputDataError

DT = 0.05


def _record(n: int, seed: int = 4) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    wind = 12.0 + np.cumsum(rng.standard_normal(n)) * 0.02
    return xr.Dataset(
        {"RtVAvgxh": ("time", wind, {"units": "m/s"}),
         "RtVAvgxh_fused_est": ("time", wind + 0.1 * rng.standard_normal(n), {"units": "m/s"})},
        coords={"time": ("time", np.arange(n) * DT, {"units": "s"})},
        attrs={"source": "short.nc"})


def test_short_record_gives_null_coherence_and_a_note(tmp_path):
    # 30 s scored: Welch segments too short to resolve 0.02-0.1 Hz, as `estimate` scores it
    ds = _record(600)
    ds.to_netcdf(tmp_path / "short.nc")
    res = CliRunner().invoke(app, ["evaluate", str(tmp_path / "short.nc"), "--t-min", "0",
                                   "--out", str(tmp_path / "ev")])
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "ev" / "summary.json").read_text())
    m = summary["estimates"]["RtVAvgxh_fused_est"]
    assert m["coherence_low"] is None
    assert np.isfinite(m["coherence_mid"]) and np.isfinite(m["wind_rmse_mps"])
    assert any("coherence_low not computed" in n and "0.02-0.1 Hz" in n
               for n in summary["notes"])
    assert "coherence_low not computed" in (tmp_path / "ev" / "report.html").read_text()


def test_fewer_than_16_samples_is_still_refused(tmp_path):
    with pytest.raises(InputDataError, match="16"):
        evaluate_record(_record(10), tmp_path / "ev", t_min=0.0)


def test_bad_out_fails_before_reading_the_record(tmp_path):
    (tmp_path / "afile").write_text("x")
    res = CliRunner().invoke(app, ["evaluate", str(tmp_path / "missing.nc"),
                                   "--out", str(tmp_path / "afile" / "ev")])
    assert isinstance(res.exception, ConfigurationError)  # not "missing.nc does not exist"
    assert "afile is a file" in str(res.exception)
