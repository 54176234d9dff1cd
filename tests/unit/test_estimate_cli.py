"""`towerwind identify` then `towerwind estimate` on simulated records, as a user runs them."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.io import write_record
from towerwind.sim import PitchPerturbation, simulate
from towerwind.turbine import load_turbine
from towerwind.wind import generate_field

KEYS = {"thrust_mean_abs_error_percent", "wind_rmse_mps", "wind_bias_mps", "wind_correlation",
        "wind_lag_s", "coherence_low", "coherence_mid", "samples_per_second"}


def _record(turbine, seed: int, prbs: bool):
    field = generate_field(mean_wind_speed=18.0, hub_height=turbine.rotor.hub_height,
                           grid_width=90.0, duration=260.0, dt=0.05, ny=9,
                           turbulence_intensity=0.16, seed=seed)
    pert = PitchPerturbation(0.5, 0.2, seed=seed) if prbs else None
    return simulate(turbine, field, duration=240.0, pitch_perturbation=pert)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    t = load_turbine("windpact-1.5mw")
    write_record(_record(t, 11, prbs=True), d / "ident.nc")
    write_record(_record(t, 12, prbs=False), d / "test.nc")
    return d


def _ensure_model(runner, files: Path) -> None:
    # the tests share identify's output; a test run alone makes it itself
    if not (files / "tower.json").is_file():
        runner.invoke(app, ["identify", str(files / "ident.nc"), "--t-min", "30",
                            "--out", str(files / "tower.json")])


def _lidar_record(src: Path, dst: Path) -> None:
    """A field-like copy of a record: no load channels, the reference wind as a lidar's."""
    from towerwind.io import read_record

    field = read_record(src).drop_vars(["RtAeroFxh", "RtAeroMxh"])
    write_record(field.rename({"RtVAvgxh": "LidarREWS"}), dst)


def test_identify_then_estimate(files: Path):
    runner = CliRunner()
    r = runner.invoke(app, ["identify", str(files / "ident.nc"), "--input", "RtAeroFxh",
                            "--output", "TTDspFA", "--t-min", "30",
                            "--out", str(files / "tower.json"), "--json"])
    assert r.exit_code == 0, r.output
    # identify's default decimation gives a 0.02 s model for this 0.01 s record
    assert json.loads((files / "tower.json").read_text())["dt"] == pytest.approx(0.02)
    r = runner.invoke(app, ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
                            "--model", str(files / "tower.json"), "--method", "fused",
                            "--method", "augmented", "--t-min", "30",
                            "--out", str(files / "est.nc"), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output[r.output.index("{"):])
    fused = out["methods"]["fused"]
    assert KEYS <= set(fused)
    hub = out["baselines"]["hub_anemometer"]
    # the rotor-effective estimate is much closer to RtVAvgxh than the hub anemometer
    assert fused["wind_rmse_mps"] < 0.6 * hub["wind_rmse_mps"]
    assert fused["wind_correlation"] > hub["wind_correlation"]
    assert (files / "est.nc").is_file()


def test_model_of_another_turbine_is_refused(files: Path):
    runner = CliRunner()
    _ensure_model(runner, files)
    r = runner.invoke(app, ["estimate", str(files / "test.nc"), "--turbine", "nrel-5mw",
                            "--model", str(files / "tower.json"), "--method", "augmented",
                            "--out", str(files / "x.nc")])
    assert r.exit_code != 0
    assert "windpact-1.5mw" in str(r.exception) + r.output


def test_calibration_on_a_lidar_record_without_load_channels(files: Path):
    # a field record: no RtAeroFxh / RtAeroMxh, the reference wind in a lidar channel

    runner = CliRunner()
    _ensure_model(runner, files)
    _lidar_record(files / "ident.nc", files / "lidar.nc")
    r = runner.invoke(app, ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
                            "--model", str(files / "tower.json"),
                            "--calibration-record", str(files / "lidar.nc"),
                            "--wind-reference", "LidarREWS", "--t-min", "30",
                            "--out", str(files / "est_lidar.nc"), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output[r.output.index("{"):])
    cal = out["calibration"]
    assert cal["wind_reference"] == "LidarREWS"
    assert "static gain" in cal["thrust_scale_source"]
    assert "drivetrain" in cal["torque_scale_source"]
    # the simulator's loads are the BEM's own: the scales come out close to 1
    assert cal["thrust_scale"] == pytest.approx(1.0, abs=0.05)
    assert cal["torque_scale"] == pytest.approx(1.0, abs=0.05)
    assert out["calibration_source"].startswith("calibration record")
    best = out["methods"]["fused"]  # the default method, with the dynamic correction
    assert best["wind_rmse_mps"] < 0.6 * out["baselines"]["hub_anemometer"]["wind_rmse_mps"]
    r = runner.invoke(app, ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
                            "--model", str(files / "tower.json"),
                            "--calibration-record", str(files / "lidar.nc"),
                            "--out", str(files / "x.nc")])
    assert r.exit_code != 0
    assert "RtVAvgxh" in str(r.exception) + r.output


def test_calibration_record_tunes_the_thrust_estimators(files: Path):
    # --method rls / augmented with a calibration record: their settings are picked on it
    # (tune_thrust_estimator) and reported, and they beat the untuned defaults there
    runner = CliRunner()
    _ensure_model(runner, files)
    args = ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
            "--model", str(files / "tower.json"), "--method", "augmented", "--t-min", "30",
            "--json"]
    r = runner.invoke(app, args + ["--calibration-record", str(files / "ident.nc"),
                                   "--out", str(files / "tuned.nc")])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output[r.output.index("{"):])
    cal = out["calibration"]
    assert set(cal["augmented_settings"]) == {"thrust_noise", "process_noise_scale"}
    assert "rls_settings" not in cal  # only what was asked for is tuned
    assert np.isfinite(cal["augmented_tuning_error_percent"])
    tuned = out["methods"]["augmented"]["thrust_mean_abs_error_percent"]
    r = runner.invoke(app, args + ["--out", str(files / "untuned.nc")])
    untuned = json.loads(r.output[r.output.index("{"):])["methods"]["augmented"]
    assert tuned <= untuned["thrust_mean_abs_error_percent"] + 0.5


def _json(r):
    return json.loads(r.output[r.output.index("{"):])


def test_identify_stores_the_calibration_and_estimate_uses_it(files: Path):
    # the simulator's records name their turbine: identify calibrates the fused estimator
    # on the identification record and the model file carries it
    runner = CliRunner()
    r = runner.invoke(app, ["identify", str(files / "ident.nc"), "--t-min", "30",
                            "--out", str(files / "tower_cal.json"), "--json"])
    assert r.exit_code == 0, r.output
    summary = _json(r)
    stored = json.loads((files / "tower_cal.json").read_text())["meta"]["calibration"]
    assert stored["turbine"] == "windpact-1.5mw"
    assert stored["thrust_scale"] == pytest.approx(summary["calibration"]["thrust_scale"])
    assert stored["dynamic_correction"]["dt"] == pytest.approx(0.02, rel=1e-6)
    args = ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
            "--model", str(files / "tower_cal.json"), "--t-min", "30", "--json"]
    r = runner.invoke(app, args + ["--out", str(files / "est_cal.nc")])
    assert r.exit_code == 0, r.output
    out = _json(r)
    assert out["calibration_source"].startswith("stored in the model file")
    fused = out["methods"]["fused"]
    plain = out["without_calibration"]["fused"]
    assert KEYS <= set(fused) and {"wind_rmse_mps", "wind_lag_s"} <= set(plain)
    # the calibrated estimator (dynamic correction) is faster and closer than the plain one
    assert fused["wind_lag_s"] < plain["wind_lag_s"] - 0.05
    assert fused["wind_rmse_mps"] < plain["wind_rmse_mps"]
    from towerwind.io import read_record

    saved = read_record(files / "est_cal.nc")
    assert saved.attrs["dynamic_correction_fused"] == 1
    # the identified first FA mode travels with the estimates (evaluate marks it); the
    # WindPACT simulator tower's is 0.40 Hz (OpenFAST parked 0.4007 Hz)
    assert 0.36 < saved.attrs["tower_fa_frequency_hz"] < 0.44
    assert saved.attrs["calibration_source"] == out["calibration_source"]
    assert "RtVAvgxh_fused-ekf-uncalibrated_est" in saved
    # without --json: the same figures as a table
    r = runner.invoke(app, args[:-1] + ["--out", str(files / "est_table.nc")])
    assert r.exit_code == 0, r.output
    assert "RMSE m/s" in r.output and "fused (uncalibrated)" in r.output
    assert f"{fused['wind_rmse_mps']:.3f}" in r.output
    r = runner.invoke(app, args + ["--no-calibration", "--out", str(files / "est_nocal.nc")])
    assert r.exit_code == 0, r.output
    out = _json(r)
    assert out["calibration_source"] == "none" and out["without_calibration"] is None
    assert out["methods"]["fused"]["wind_rmse_mps"] == pytest.approx(plain["wind_rmse_mps"])
    # the thesis KF + RLS and the augmented KF are tuned by identify as well: the stored
    # model gives what --calibration-record on the same record gives (before round 14 they
    # ran untuned from the model file: 0.90 against 0.54 m/s for augmented on s1401)
    assert {"rls_settings", "augmented_settings"} <= set(stored)
    by = {}
    for extra in ([], ["--calibration-record", str(files / "ident.nc")]):
        r = runner.invoke(app, args + ["--method", "augmented", "--method", "rls",
                                       "--out", str(files / f"est_tuned{len(extra)}.nc")]
                          + extra)
        assert r.exit_code == 0, r.output
        by[len(extra)] = _json(r)
    for m in ("rls", "augmented"):
        assert by[0]["calibration"][f"{m}_settings"] == by[2]["calibration"][f"{m}_settings"]
        a, b = by[0]["methods"][m], by[2]["methods"][m]
        assert a["thrust_mean_abs_error_percent"] == pytest.approx(
            b["thrust_mean_abs_error_percent"], rel=0.05)


def test_estimate_calibrates_on_the_models_identification_record(files: Path):
    # a model written without a calibration: estimate makes one on the record the model
    # was identified on (named in the model file), and none once that record is gone
    import shutil

    runner = CliRunner()
    shutil.copy(files / "ident.nc", files / "ident_copy.nc")
    r = runner.invoke(app, ["identify", str(files / "ident_copy.nc"), "--t-min", "30",
                            "--no-calibrate", "--out", str(files / "tower_nocal.json")])
    assert r.exit_code == 0, r.output
    assert "calibration" not in json.loads((files / "tower_nocal.json").read_text())["meta"]
    args = ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
            "--model", str(files / "tower_nocal.json"), "--t-min", "30", "--json"]
    r = runner.invoke(app, args + ["--out", str(files / "e1.nc")])
    assert r.exit_code == 0, r.output
    out = _json(r)
    assert out["calibration_source"].startswith("made on the model's identification record")
    assert "ident_copy.nc" in out["calibration_source"]
    assert "dynamic_correction" in out["calibration"]
    (files / "ident_copy.nc").unlink()
    # not silently: the missing record is named, and stderr says there is no calibration
    with pytest.warns(UserWarning, match="ident_copy.nc' is not found.*runs uncalibrated"):
        r = runner.invoke(app, args + ["--out", str(files / "e2.nc")])
    assert r.exit_code == 0, r.output
    assert _json(r)["calibration_source"] == "none"
    assert "calibration: none (the model file carries none" in r.output


def test_a_model_identified_by_a_relative_path_calibrates_from_anywhere(files: Path,
                                                                        monkeypatch):
    # the model stores its identification record as an absolute path: a model made with
    # `identify ident.nc` in one directory used to lose its calibration in another
    runner = CliRunner()
    monkeypatch.chdir(files)
    r = runner.invoke(app, ["identify", "ident.nc", "--t-min", "30", "--no-calibrate",
                            "--out", "tower_rel.json"])
    assert r.exit_code == 0, r.output
    prov = json.loads((files / "tower_rel.json").read_text())["meta"]["provenance"]
    assert Path(prov["source"]).is_absolute() and Path(prov["source"]).is_file()
    other = files / "elsewhere"
    other.mkdir(exist_ok=True)
    monkeypatch.chdir(other)
    r = runner.invoke(app, ["estimate", "../test.nc", "--turbine", "windpact-1.5mw",
                            "--model", "../tower_rel.json", "--t-min", "30", "--json",
                            "--out", "e.nc"])
    assert r.exit_code == 0, r.output
    assert _json(r)["calibration_source"].startswith("made on the model's identification")


def test_online_estimator_from_a_calibrated_model_file(files: Path):
    # the model file is the whole tuned estimator: from_model takes its calibration
    from towerwind.estimate import FusedEstimator

    runner = CliRunner()
    if not (files / "tower_cal.json").is_file():
        runner.invoke(app, ["identify", str(files / "ident.nc"), "--t-min", "30",
                            "--out", str(files / "tower_cal.json")])
    stored = json.loads((files / "tower_cal.json").read_text())["meta"]["calibration"]
    fe = FusedEstimator.from_model(files / "tower_cal.json", "windpact-1.5mw")
    assert fe.thrust_scale == pytest.approx(stored["thrust_scale"])
    assert fe.torque_scale == pytest.approx(stored["torque_scale"])
    assert fe.correction_ is not None
    plain = FusedEstimator.from_model(files / "tower_cal.json", "windpact-1.5mw",
                                      calibrated=False)
    assert plain.thrust_scale == 1.0 and plain.correction_ is None
    explicit = FusedEstimator.from_model(files / "tower_cal.json", "windpact-1.5mw",
                                         thrust_scale=0.9)
    assert explicit.thrust_scale == 0.9
    with pytest.raises(Exception, match="windpact-1.5mw"):
        FusedEstimator.from_model(files / "tower_cal.json", "nrel-5mw")


def test_identify_keeps_the_model_when_the_calibration_is_impossible(files: Path):
    # field record, accelerometer model: no load channels, and an accelerometer has no
    # static gain to take the thrust scale from -> a warning, the model is still written

    runner = CliRunner()
    _lidar_record(files / "ident.nc", files / "lidar_acc.nc")
    r = runner.invoke(app, ["identify", str(files / "lidar_acc.nc"), "--input", "bem",
                            "--wind-channel", "LidarREWS", "--turbine", "windpact-1.5mw",
                            "--output", "YawBrTAxp", "--t-min", "30",
                            "--out", str(files / "tower_acc.json")])
    assert r.exit_code == 0, r.output
    assert "no calibration stored" in r.output
    assert "calibration" not in json.loads((files / "tower_acc.json").read_text())["meta"]


def test_a_pitch_perturbation_unseen_in_calibration_is_warned(files: Path):
    # calibrated on normal operation, run on a record with a random binary pitch
    # perturbation: the correction's pitch terms do not hold there -> a warning
    import warnings

    from towerwind.estimate import FusedEstimator
    from towerwind.estimate.correction import CalibrationRangeWarning, DynamicCorrection
    from towerwind.io import read_record

    runner = CliRunner()
    _ensure_model(runner, files)
    from towerwind.pipeline import record_at_dt

    # identify's default model runs at 50 Hz: the records are taken every second sample
    normal = record_at_dt(read_record(files / "test.nc"), 0.02)
    prbs = record_at_dt(read_record(files / "ident.nc"), 0.02)
    fe = FusedEstimator(files / "tower.json", "windpact-1.5mw").calibrate(
        normal, dynamic=True, t_min=30.0)
    assert fe.correction.pitch_activity_deg_ < 0.05  # controller pitch only
    with pytest.warns(CalibrationRangeWarning, match="pitch perturbation"):
        fe.run(prbs)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationRangeWarning)
        fe.run(normal)
    # the statistic travels with the correction (model file, calibration dict)
    back = DynamicCorrection.from_dict(fe.correction.to_dict())
    assert back.pitch_activity_deg_ == pytest.approx(fe.correction.pitch_activity_deg_)
    # calibrated on the perturbed record itself: no warning on either record
    fe2 = FusedEstimator(files / "tower.json", "windpact-1.5mw").calibrate(
        prbs, dynamic=True, t_min=30.0)
    assert fe2.correction.pitch_activity_deg_ > 0.2  # the +-0.5 deg random binary signal
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationRangeWarning)
        fe2.run(normal)
        fe2.run(prbs)


def test_model_less_options_are_refused_with_the_cli_names(files: Path):
    from towerwind.exceptions import ConfigurationError

    runner = CliRunner()
    base = ["estimate", str(files / "test.nc"), "--turbine", "windpact-1.5mw",
            "--out", str(files / "x.nc")]
    r = runner.invoke(app, base + ["--measurement", "YawBrTAxp"])
    assert isinstance(r.exception, ConfigurationError)
    assert "--measurement YawBrTAxp needs --model" in str(r.exception)
    r = runner.invoke(app, base + ["--method", "rls"])
    assert isinstance(r.exception, ConfigurationError)
    assert "method(s) rls need a tower model" in str(r.exception)
    assert "rotor-ekf runs without one" in str(r.exception)


def test_dropouts_in_a_record_are_bridged_and_flagged(files: Path):
    """NaN gaps: the tower channel is bridged by prediction, the rotor speed held, both
    flagged in the output; a gap in a channel no estimator uses does not matter."""
    import xarray as xr

    from towerwind.io import read_record

    runner = CliRunner()
    _ensure_model(runner, files)
    ds = read_record(files / "test.nc")
    t = ds["time"].values
    gap = (t >= 100.0) & (t < 102.0)
    d = ds["TTDspFA"].values.copy()
    d[gap] = np.nan
    ds["TTDspFA"] = ("time", d, ds["TTDspFA"].attrs)
    om = ds["RotSpeed"].values.copy()
    om[5000:5003] = np.nan
    ds["RotSpeed"] = ("time", om, ds["RotSpeed"].attrs)
    ds["TTDspSS"] = ("time", np.where(t > 50, np.nan, 0.0), {"units": "m"})
    write_record(ds, files / "gappy.nc")
    r = runner.invoke(app, ["estimate", str(files / "gappy.nc"), "--turbine", "windpact-1.5mw",
                            "--model", str(files / "tower.json"), "--t-min", "30",
                            "--out", str(files / "gappy_est.nc"), "--json"])
    assert r.exit_code == 0, r.output
    out = xr.load_dataset(files / "gappy_est.nc")
    te = out["time"].values
    in_gap = (te >= 100.0) & (te < 102.0)
    assert out["dropout_fused"].values[in_gap].all()
    assert not out["dropout_fused"].values[te < 99.0].any()
    assert np.isfinite(out["RtVAvgxh_fused_est"].values[in_gap]).all()
    assert out["input_dropout"].values.sum() >= 1
    rep = json.loads(r.stdout[r.stdout.index("{"):])
    assert rep["methods"]["fused"]["wind_rmse_mps"] < 1.0


def test_an_unwritable_output_format_is_refused_before_the_work(files: Path):
    from towerwind.exceptions import ConfigurationError

    r = CliRunner().invoke(app, ["estimate", str(files / "test.nc"), "--turbine",
                                 "windpact-1.5mw", "--out", str(files / "est.csv")])
    assert isinstance(r.exception, ConfigurationError)
    assert "write .nc or .parquet" in str(r.exception)


def test_the_tower_level_warning_comes_once(files: Path):
    # estimate runs the methods calibrated and again uncalibrated (for the JSON's
    # without_calibration): the tower-level check used to warn twice, with two thrusts
    from towerwind.io import read_record

    runner = CliRunner()
    model = files / "tower_level.json"
    r = runner.invoke(app, ["identify", str(files / "ident.nc"), "--t-min", "30",
                            "--out", str(model)])
    assert r.exit_code == 0, r.output
    ds = read_record(files / "test.nc")
    ds["TTDspFA"] = ds["TTDspFA"] + 0.1  # a sensor offset: the level no longer fits
    write_record(ds, files / "offset.nc")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = runner.invoke(app, ["estimate", str(files / "offset.nc"), "--turbine",
                                "windpact-1.5mw", "--model", str(model), "--method", "rls",
                                "--t-min", "30", "--json", "--out", str(files / "lvl.nc")])
    assert r.exit_code == 0, r.output
    level = [w for w in caught if "mean thrust" in str(w.message)]
    assert len(level) == 1, [str(w.message) for w in level]


def test_an_epoch_time_record_keeps_its_clock_in_the_estimate_file(files: Path):
    from towerwind.io import read_record

    runner = CliRunner()
    _ensure_model(runner, files)
    ds = read_record(files / "test.nc")
    clock = ds.assign_coords(time=ds["time"].values + 1.7e9)
    clock.to_netcdf(files / "clock.nc")
    r = runner.invoke(app, ["estimate", str(files / "clock.nc"), "--turbine", "windpact-1.5mw",
                            "--model", str(files / "tower.json"), "--t-min", "30", "--json",
                            "--out", str(files / "clock_est.nc")])
    assert r.exit_code == 0, r.output
    out = read_record(files / "clock_est.nc")
    assert out["time"].values[0] == 0.0
    assert out.attrs["clock_offset_s"] == pytest.approx(1.7e9)
    r = runner.invoke(app, ["estimate", str(files / "clock.nc"), "--turbine", "windpact-1.5mw",
                            "--model", str(files / "tower.json"), "--t-min", "1700000030",
                            "--out", str(files / "clock_est2.nc")])
    assert r.exit_code != 0 and "clock_offset_s" in str(r.exception)
