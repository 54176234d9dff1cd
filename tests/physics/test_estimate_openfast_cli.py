"""Issue #5 through the command line exactly as its spec writes it, on OpenFAST records.

``towerwind identify DATA --input RtAeroFxh --output TTDspFA --out tower.json`` (issue
#4's command: no turbine given, identify's default decimation) on the pitch-excited
NREL5MW_U14_PRBS_s1403, then ``towerwind estimate DATA --turbine nrel-5mw --model
tower.json --method fused --out est.nc --json`` on records never seen (U14 seed 1401,
U11 seed 1101). No calibration is named: the estimator calibrates on the model's own
identification record. Independent reference: OpenFAST's RtVAvgxh and RtAeroFxh.
"""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from towerwind.cli import app

pytestmark = [pytest.mark.openfast, pytest.mark.slow]

#: the issue's welib tower-nacelle KF (U14; the mean over its records is 0.435 m/s)
WELIB = {"wind_rmse_mps": 0.452, "wind_lag_s": 0.37}


def _outb(openfast_dir, case):
    return str(openfast_dir / case / f"{case}.outb")


@pytest.fixture(scope="module")
def model_file(openfast_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("of_cli")
    r = CliRunner().invoke(app, ["identify", _outb(openfast_dir, "NREL5MW_U14_PRBS_s1403"),
                                 "--input", "RtAeroFxh", "--output", "TTDspFA",
                                 "--out", str(d / "tower.json")])
    assert r.exit_code == 0, r.output
    return d / "tower.json"


@pytest.mark.parametrize("case,corr_min", [("NREL5MW_U14_TIB_s1401", 0.965),
                                           ("NREL5MW_U11_TIB_s1101", 0.95)])
def test_estimate_cli_meets_the_targets_without_naming_a_calibration(openfast_dir, model_file,
                                                                     case, corr_min):
    out_nc = model_file.parent / f"{case}.nc"
    r = CliRunner().invoke(app, ["estimate", _outb(openfast_dir, case), "--turbine", "nrel-5mw",
                                 "--model", str(model_file), "--method", "fused",
                                 "--out", str(out_nc), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output[r.output.index("{"):])
    assert out["calibration_source"].startswith("made on the model's identification record")
    m = out["methods"]["fused"]
    assert m["wind_rmse_mps"] <= 0.40, m
    assert m["wind_correlation"] >= corr_min, m
    assert m["wind_lag_s"] <= 0.30, m
    assert abs(m["wind_bias_mps"]) < 0.1, m
    assert m["thrust_mean_abs_error_percent"] <= 5.0, m
    assert m["wind_rmse_mps"] < WELIB["wind_rmse_mps"] and m["wind_lag_s"] < WELIB["wind_lag_s"]
    for base in ("hub_anemometer", "rotor-ekf"):
        b = out["baselines"][base]
        assert m["wind_rmse_mps"] < b["wind_rmse_mps"] and m["wind_lag_s"] < b["wind_lag_s"]
    # reported without the calibration too (no thrust/torque scales, no dynamic
    # correction): worse in wind and thrust. With UA's steady-state polars the steady
    # BEM is within 2-3 % of AeroDyn, so the uncalibrated bias is small (measured
    # +0.04 / -0.08 m/s; static polars: -0.2 to -0.35 m/s).
    plain = out["without_calibration"]["fused"]
    assert plain["wind_rmse_mps"] > m["wind_rmse_mps"]
    assert plain["thrust_mean_abs_error_percent"] > m["thrust_mean_abs_error_percent"]
    assert out_nc.is_file()


#: welib's TN-KF run on the PRBS record by towerwind.estimate.peers (docs/estimate.md)
WELIB_S1403_RMSE = 0.596


def test_estimate_cli_on_the_pitch_perturbed_record(openfast_dir, tmp_path):
    """Model and calibration from normal operation (s1401), scored on the PRBS record: the
    correction's pitch terms are switched off and the result still beats welib there."""
    r = CliRunner().invoke(app, ["identify", _outb(openfast_dir, "NREL5MW_U14_TIB_s1401"),
                                 "--input", "RtAeroFxh", "--output", "TTDspFA",
                                 "--turbine", "nrel-5mw", "--out", str(tmp_path / "t.json"),
                                 "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.output[r.output.index("{"):])
    fit = summary["calibration"]["thrust_correction_fit_rmse_N"]
    assert fit["after"] < fit["before"]  # the record has RtAeroFxh: the thrust correction
    r = CliRunner().invoke(app, ["estimate", _outb(openfast_dir, "NREL5MW_U14_PRBS_s1403"),
                                 "--turbine", "nrel-5mw", "--model", str(tmp_path / "t.json"),
                                 "--out", str(tmp_path / "e.nc"), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output[r.output.index("{"):])
    assert out["calibration_source"].startswith("stored in the model file")
    m = out["methods"]["fused"]
    assert m["wind_rmse_mps"] < WELIB_S1403_RMSE, m
    assert m["wind_rmse_mps"] < out["baselines"]["rotor-ekf"]["wind_rmse_mps"], m
    assert abs(m["wind_lag_s"]) < 0.2, m


@pytest.mark.parametrize("wind", [11, 14, 18])
def test_estimate_cli_scores_a_steady_wind_record(openfast_dir, model_file, wind):
    # OpenFAST's steady-inflow pluck runs: the hub anemometer is constant, so its
    # correlation, lag and coherence are undefined; the run used to stop on that with
    # "est is constant" instead of reporting the level errors that such a run is for
    case = f"NREL5MW_pluck_U{wind}"
    rec = str(openfast_dir / "modal" / case / f"{case}.outb")
    r = CliRunner().invoke(app, ["estimate", rec, "--turbine", "nrel-5mw",
                                 "--model", str(model_file), "--method", "fused",
                                 "--out", str(model_file.parent / f"{case}.nc"), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output[r.output.index("{"):])
    hub = out["baselines"]["hub_anemometer"]
    assert hub["wind_correlation"] is None or hub["wind_correlation"] != hub["wind_correlation"]
    # the calibration made at 14 m/s in turbulence, used at a steady 11-18 m/s
    # (measured bias -0.19 / -0.07 / 0.00 m/s: the BEM-vs-AeroDyn torque gap grows
    # with the rotor load, docs/estimate.md "Calibration")
    m = out["methods"]["fused"]
    assert abs(m["wind_bias_mps"]) < 0.25, m
    assert m["wind_rmse_mps"] < 0.3, m


def test_estimate_cli_on_a_parked_record_says_not_operating(openfast_dir, model_file):
    # OpenFAST's parked free-decay run has no GenTq channel: the answer is that there is
    # nothing to estimate, not a missing channel
    case = "NREL5MW_freedecay_parked"
    rec = str(openfast_dir / "modal" / case / f"{case}.outb")
    r = CliRunner().invoke(app, ["estimate", rec, "--turbine", "nrel-5mw", "--model",
                                 str(model_file), "--out", str(model_file.parent / "p.nc")])
    assert r.exit_code != 0
    msg = f"{r.output} {r.exception}"
    assert "not operating" in msg and "GenTq" not in msg


def test_epoch_second_times_identify_and_calibrate_like_plain_ones(openfast_dir, tmp_path):
    # field data keeps clock time: epoch seconds (1.7e9 s, resolved to 2.4e-7 s in
    # float64). The model's sample time and the calibration's used to differ by that
    # rounding, so no calibration was stored and estimate ran uncalibrated (0.445 m/s)
    import numpy as np
    import pandas as pd

    from towerwind.io import read_record

    ds = read_record(_outb(openfast_dir, "NREL5MW_U14_PRBS_s1403"))
    names = ["TTDspFA", "RotSpeed", "BldPitch1", "GenTq", "RtVAvgxh", "RtAeroFxh", "RtAeroMxh"]
    df = pd.DataFrame({f"{n}_[{ds[n].attrs['units']}]": ds[n].values for n in names})
    df.insert(0, "Time_[s]", ds["time"].values + 1.7e9)
    rec = tmp_path / "s1403_epoch.parquet"
    df.to_parquet(rec)
    outs = {}
    for label, data in (("epoch", str(rec)), ("plain", _outb(openfast_dir,
                                                             "NREL5MW_U14_PRBS_s1403"))):
        model = tmp_path / f"{label}.json"
        r = CliRunner().invoke(app, ["identify", data, "--turbine", "nrel-5mw",
                                     "--out", str(model), "--json"])
        assert r.exit_code == 0, r.output
        assert "no calibration stored" not in r.output
        out = json.loads(r.output[r.output.index("{"):])
        outs[label] = out
    # the 60-s start-up cut applies to clock times too (t is re-based to the first sample)
    assert outs["epoch"]["samples"] == outs["plain"]["samples"]
    ke, kp = outs["epoch"]["calibration"], outs["plain"]["calibration"]
    assert np.isclose(ke["thrust_scale"], kp["thrust_scale"], rtol=1e-6)
    assert np.isclose(ke["torque_scale"], kp["torque_scale"], rtol=1e-6)
