"""``towerwind identify`` on small synthetic records."""

from __future__ import annotations

import json

import numpy as np
import pytest
from threadpoolctl import threadpool_limits
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.exceptions import InputDataError
from towerwind.io import record_from_arrays, write_record
from towerwind.sysid import StateSpaceModel
from towerwind.sysid.synthetic import two_mode_tower_data


@pytest.fixture(autouse=True)
def _one_blas_thread():
    # small dense problems: threaded BLAS only thrashes on the shared 2-core machines
    with threadpool_limits(1):
        yield


def _record(path, seed):
    u, y, truth = two_mode_tower_data(8000, dt=0.05, seed=seed)
    t = np.arange(u.size) * 0.05
    if path.suffix == ".csv":  # header row, units row, as openfast-io's text tables
        rows = ["Time,RtAeroFxh,TTDspFA", "(s),(N),(m)"]
        rows += [f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(t, u, y, strict=True)]
        path.write_text("\n".join(rows) + "\n")
        return path, truth
    ds = record_from_arrays(t, {"RtAeroFxh": u, "TTDspFA": y}, source=f"synthetic {seed}")
    return write_record(ds, path), truth


@pytest.mark.parametrize("fmt", [".nc", ".parquet", ".csv"])
def test_identify_command_json_model_and_plots(tmp_path, fmt):
    train, truth = _record(tmp_path / f"train{fmt}", 1)
    val, _ = _record(tmp_path / "val.parquet", 2)
    out = tmp_path / "tower.json"
    plots = tmp_path / "plots"
    result = CliRunner().invoke(app, [
        "identify", str(train), "--input", "RtAeroFxh", "--output", "TTDspFA", "--t-min", "0",
        "--decimate", "1", "--validate", str(val), "--method", "pbsid", "--out", str(out),
        "--json", "--plots", str(plots)])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert {"order", "modes", "vaf_percent", "vaf_validation_percent", "samples",
            "seconds"} <= set(summary)
    assert all(set(md) == {"frequency_hz", "damping_ratio"} for md in summary["modes"])
    # the CSV reader regrids the text time column (t0 = -3e-14 s), so --t-min 0 may drop
    # the first sample there
    assert summary["samples"] in (7999, 8000) and summary["seconds"] > 0
    # no undisturbed-wind channel in the record: no operating modes, not an error
    assert summary["modes_operating"] is None
    assert summary["order"] == 4
    got = [m["frequency_hz"] for m in summary["modes"]]
    np.testing.assert_allclose(got, truth["frequency_hz"], rtol=0.01)
    assert summary["vaf_validation_percent"] > 99.0
    model = StateSpaceModel.from_json(out)
    assert model.meta["provenance"]["source"] == str(train)
    assert model.meta["validation"][0]["source"] == str(val)
    for name in ("singular_values.png", "comparison_training.png",
                 "comparison_validation_1.png"):
        assert (plots / name).stat().st_size > 1000


def test_identify_command_errors(tmp_path):
    train, _ = _record(tmp_path / "train.nc", 1)
    r = CliRunner().invoke(app, ["identify", str(train), "--output", "YawBrTAxp", "--t-min", "0",
                                 "--out", str(tmp_path / "m.json")])
    assert isinstance(r.exception, InputDataError)
    assert "'YawBrTAxp'" in str(r.exception) and "train.nc" in str(r.exception)
    r = CliRunner().invoke(app, ["identify", str(train), "--order", "many", "--t-min", "0",
                                 "--out", str(tmp_path / "m.json")])
    assert isinstance(r.exception, InputDataError)
    assert "--order 'many'" in str(r.exception)


def test_identify_refuses_two_outputs_and_an_unusable_model(tmp_path):
    from towerwind.exceptions import ConfigurationError, ModelError

    train, _ = _record(tmp_path / "train.nc", 1)
    r = CliRunner().invoke(app, ["identify", str(train), "--output", "TTDspFA,YawBrTAxp",
                                 "--out", str(tmp_path / "m.json")])
    assert isinstance(r.exception, ConfigurationError)
    assert "one tower channel per model" in str(r.exception)
    # the input is white noise unrelated to the output: a model explaining nothing
    rng = np.random.default_rng(5)
    u, y, _ = two_mode_tower_data(8000, dt=0.05, seed=1)
    t = np.arange(u.size) * 0.05
    junk = write_record(record_from_arrays(t, {"RtAeroFxh": rng.normal(size=u.size),
                                               "TTDspFA": y}, source="junk"),
                        tmp_path / "junk.nc")
    r = CliRunner().invoke(app, ["identify", str(junk), "--t-min", "0", "--order", "2",
                                 "--out", str(tmp_path / "junk.json")])
    assert isinstance(r.exception, ModelError), r.output
    assert "not usable" in str(r.exception)
    # only the advice that applies: 400 s is long enough, 5 Hz Nyquist well above the mode
    msg = str(r.exception)
    assert "check the input and output channels" in msg
    assert "200-300 s" not in msg and "--decimate" not in msg
    assert not (tmp_path / "junk.json").exists()
    r = CliRunner().invoke(app, ["identify", str(junk), "--t-min", "230", "--order", "2",
                                 "--decimate", "1", "--out", str(tmp_path / "junk.json")])
    assert isinstance(r.exception, ModelError) and "200-300 s" in str(r.exception)


@pytest.mark.parametrize("order", ["2", "auto"])
def test_identify_command_text_output(tmp_path, order):
    train, _ = _record(tmp_path / "train.nc", 3)
    r = CliRunner().invoke(app, ["identify", str(train), "--t-min", "0", "--order", order,
                                 "--method", "n4sid", "--out", str(tmp_path / "m.json")])
    assert r.exit_code == 0, r.output
    assert "wrote" in r.stdout and "mode" in r.stdout


def test_identify_calibrates_a_record_simulated_from_a_description_file(tmp_path):
    # the record names the YAML's turbine ("wp-copy"), which is no built-in: identify
    # used to stop there; it now finds the file the record was simulated from
    from towerwind.turbine import load_turbine
    from towerwind.turbine.files import write_turbine_yaml

    yml = write_turbine_yaml(load_turbine("windpact-1.5mw").replace(name="wp-copy"),
                             tmp_path / "wp-copy.yaml")
    rec = tmp_path / "sim.nc"
    r = CliRunner().invoke(app, ["simulate", "--turbine", str(yml), "--wind-speed", "18",
                                 "--ti", "0.15", "--duration", "240", "--prbs-pitch", "0.5",
                                 "--seed", "4", "--out", str(rec)])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(app, ["identify", str(rec), "--out", str(tmp_path / "m.json")])
    assert r.exit_code == 0, r.output
    cal = json.loads((tmp_path / "m.json").read_text())["meta"]["calibration"]
    assert cal["turbine"] == "wp-copy" and 0.8 < cal["thrust_scale"] < 1.2
    # moved away, the file is gone: a note says why there is no calibration
    yml.unlink()
    r = CliRunner().invoke(app, ["identify", str(rec), "--out", str(tmp_path / "m2.json")])
    assert r.exit_code == 0, r.output
    assert "names turbine 'wp-copy', which is neither a built-in turbine nor a file" in r.output


def test_identify_lists_structural_modes_and_flags_noise_poles():
    # a 0.12-Hz pole with 75 % damping (the README chain's) or one at the Nyquist
    # frequency is no tower mode: kept in modes_structural, flagged, not in modes
    from towerwind.sysid.modal import is_structural

    assert is_structural({"frequency_hz": 0.40, "damping_ratio": 0.019}, 0.02)
    assert is_structural({"frequency_hz": 1.30, "damping_ratio": 0.14}, 0.02)
    assert not is_structural({"frequency_hz": 0.12, "damping_ratio": 0.75}, 0.02)
    assert not is_structural({"frequency_hz": 24.9, "damping_ratio": 0.05}, 0.02)


def test_a_poor_validation_vaf_is_warned(tmp_path):
    # a validation record whose tower channel the model cannot explain: the VAF was printed
    # without a word, although the docs tell the user to check it
    train, _ = _record(tmp_path / "train.nc", 1)
    u, y, _ = two_mode_tower_data(8000, dt=0.05, seed=2)
    t = np.arange(u.size) * 0.05
    rng = np.random.default_rng(5)
    bad = record_from_arrays(t, {"RtAeroFxh": u, "TTDspFA": rng.permutation(y)},
                             source="shuffled")
    val = write_record(bad, tmp_path / "val.nc")
    result = CliRunner().invoke(app, [
        "identify", str(train), "--t-min", "0", "--decimate", "1", "--validate", str(val),
        "--method", "pbsid", "--out", str(tmp_path / "m.json")])
    assert result.exit_code == 0, result.output
    assert "warning: validation VAF" in result.stderr and "val.nc" in result.stderr
    good, _ = _record(tmp_path / "good.nc", 3)
    result = CliRunner().invoke(app, [
        "identify", str(train), "--t-min", "0", "--decimate", "1", "--validate", str(good),
        "--method", "pbsid", "--out", str(tmp_path / "m2.json")])
    assert result.exit_code == 0 and "validation VAF" not in result.stderr
