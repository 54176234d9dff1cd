"""Tower identification against the OpenFAST v5 references (thrust RtAeroFxh -> TTDspFA).

Truth: parked free decay (structure only) and operating plucks (aero-damped), from
``openfast/modal/modal_summary.json``. Validation is always on a different record than
the one identified on, after discarding t < 60 s, at 20 Hz (decimation 5) for speed.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from threadpoolctl import threadpool_limits
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.io import read_record
from towerwind.sysid import (
    TILT_INPUT,
    IdentificationWarning,
    fit_one_mode_oe,
    identify_tower,
    resample_to,
    tower_signals,
)

pytestmark = pytest.mark.openfast

DECIMATE = 5
CASES = {
    "NREL 5MW land-based": ("NREL5MW_U14_PRBS_s1403",
                            ["NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402",
                             "NREL5MW_U11_TIB_s1101"], "U14"),
    "WindPACT 1.5MW": ("WP1.5MW_U18_PRBS_s2803",
                       ["WP1.5MW_U14_TIB_s2401", "WP1.5MW_U25_TI12_s2501"], "U18"),
}


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def modal_truth(openfast_dir):
    return json.loads((openfast_dir / "modal" / "modal_summary.json").read_text())


CHANNELS = ["RtAeroFxh", "TTDspFA", "RootMyc1", "RootMyc2", "RootMyc3", "Azimuth"]
TWO_INPUTS = ["RtAeroFxh", TILT_INPUT]


@pytest.fixture(scope="module")
def identified(openfast_dir):
    """Per turbine: PBSID model, one-mode OE baseline, validation signals at 20 Hz."""
    out = {}
    with threadpool_limits(1):
        for turbine, (train, vals, _) in CASES.items():
            rec = read_record(openfast_dir / train / f"{train}.outb", channels=CHANNELS)
            model = identify_tower(rec, method="pbsid", decimate=DECIMATE)
            u, y, dt, _ = tower_signals(rec)
            oe = fit_one_mode_oe(u, y, dt, decimate=DECIMATE)
            sig = {}
            for v in vals:
                r = read_record(openfast_dir / v / f"{v}.outb", channels=CHANNELS)
                uv, yv, dtv, _ = tower_signals(r)
                sig[v] = (resample_to(uv, dtv, model.dt), resample_to(yv, dtv, model.dt))
            out[turbine] = (model, oe, sig)
    return out


@pytest.fixture(scope="module")
def identified_with_tilt(openfast_dir):
    """Per turbine: PBSID model with thrust and rotor tilt moment, validation signals."""
    out = {}
    with threadpool_limits(1):
        for turbine, (train, vals, _) in CASES.items():
            rec = read_record(openfast_dir / train / f"{train}.outb", channels=CHANNELS)
            model = identify_tower(rec, input=TWO_INPUTS, method="pbsid", decimate=DECIMATE)
            sig = {}
            for v in vals:
                r = read_record(openfast_dir / v / f"{v}.outb", channels=CHANNELS)
                uv, yv, dtv, _ = tower_signals(r, input=TWO_INPUTS)
                sig[v] = (resample_to(uv, dtv, model.dt), resample_to(yv, dtv, model.dt))
            out[turbine] = model, sig
    return out


def _first_fa(model):
    return max(model.modes(), key=lambda d: d["participation"])


@pytest.mark.parametrize("turbine", list(CASES))
def test_first_fore_aft_mode_between_structural_and_operating(turbine, identified,
                                                              modal_truth):
    model = identified[turbine][0]
    truth = modal_truth[turbine]
    parked = truth["free_decay_parked_no_aero"]["FA1"]
    oper = truth["operating_pluck_steady_wind_controller_on"][CASES[turbine][2]]
    d = _first_fa(model)
    f_lo = min(parked["matrix_pencil_fn_Hz"], oper["matrix_pencil_fn_Hz"])
    f_hi = max(parked["matrix_pencil_fn_Hz"], oper["matrix_pencil_fn_Hz"])
    # in the band the references span (0.5 % margin: PSD resolution / fit windows)
    assert f_lo * 0.995 <= d["frequency_hz"] <= f_hi * 1.005
    # the thrust input already carries the aerodynamic damping force, so the identified
    # thrust -> deflection mode must not show the aero-damped (closed-loop) value
    assert parked["matrix_pencil_zeta"] < d["damping_ratio"] < 0.5 * oper["matrix_pencil_zeta"]
    assert model.is_stable()


@pytest.mark.parametrize("turbine", list(CASES))
def test_simulated_vaf_on_other_records_beats_one_mode_oe(turbine, identified):
    model, oe, sig = identified[turbine]
    wins = 0
    for name, (u, y) in sig.items():
        v_model = float(model.vaf(u, y))
        v_oe = float(oe.vaf(u, y))
        # never much worse on any record, including the other operating point (U11)
        assert v_model > v_oe - 1.0, name
        wins += v_model > v_oe
        # the same mean thrust region: at least 14 m/s records must be matched well
        assert v_model > 70.0, name
    # better than the baseline on the records at the identification's wind speed
    same_speed = [n for n in sig if ("_U14_" in n) or ("WP1.5MW" in n)]
    for name in same_speed:
        assert float(model.vaf(*sig[name])) > float(oe.vaf(*sig[name])), name
    assert wins >= len(sig) - 1


def test_one_step_prediction_beats_simulation(identified):
    model, _, sig = identified["NREL 5MW land-based"]
    u, y = sig["NREL5MW_U14_TIB_s1401"]
    assert float(model.vaf(u, y, k=1)) > float(model.vaf(u, y)) > 0.0
    assert float(model.vaf(u, y, k=1)) > 99.0


def test_openfast_records_are_not_taken_for_noise_free(identified):
    # the int16-quantised OpenFAST outputs are noisy enough: no noise floor is added, so
    # their models are those of the plain PBSID (docs/sysid.md, "Noise-free records")
    for model, *_ in identified.values():
        assert model.meta["settings"]["noise_floor"] == 0


def test_json_carries_what_the_kalman_filter_needs(identified, tmp_path):
    model = identified["WindPACT 1.5MW"][0]
    d = json.loads(model.to_json(tmp_path / "wp.json").read_text())
    assert d["inputs"][0]["name"] == "RtAeroFxh" and d["inputs"][0]["units"] == "N"
    assert d["outputs"][0]["name"] == "TTDspFA" and d["outputs"][0]["units"] == "m"
    assert d["inputs"][0]["offset"] == pytest.approx(103.8e3, rel=0.02)  # summary mean
    assert d["outputs"][0]["offset"] == pytest.approx(0.1423, rel=0.02)
    prov = d["meta"]["provenance"]
    assert prov["source"].endswith("WP1.5MW_U18_PRBS_s2803.outb")
    assert prov["t_range"][0] >= 60.0 and prov["decimate"] == DECIMATE
    assert prov["sample_rate_hz"] == pytest.approx(20.0)
    assert np.array(d["process_cov"]).shape == (model.order, model.order)
    assert np.all(np.linalg.eigvalsh(np.array(d["innovation_cov"])) > 0)


def test_rotthrust_input_warns(openfast_dir):
    case = "NREL5MW_U14_TIB_s1401"
    rec = read_record(openfast_dir / case / f"{case}.outb", channels=["RotThrust", "TTDspFA"])
    with pytest.warns(IdentificationWarning, match="RotThrust is the shaft force"):
        u, _, _, info = tower_signals(rec, input="RotThrust")
    assert info["input_units"] == "N" and u.mean() > 4e5  # kN converted to N


@pytest.mark.parametrize("turbine", list(CASES))
def test_tilt_moment_input_beats_one_mode_oe_on_every_record(turbine, identified,
                                                             identified_with_tilt):
    """Issue #4: simulated VAF on every other record above the one-mode OE baseline.

    The thrust-only model loses on the 5MW 11 m/s record (see docs/sysid.md); the
    residual is the rotor tilt moment, which the second input supplies.
    """
    _, oe, sig_thrust = identified[turbine]
    model, sig = identified_with_tilt[turbine]
    assert model.input_names == ("RtAeroFxh", TILT_INPUT) and model.is_stable()
    for name, (u, y) in sig.items():
        v_model = float(model.vaf(u, y))
        v_oe = float(oe.vaf(*sig_thrust[name]))
        assert v_model > v_oe + 2.0, (name, v_model, v_oe)
        assert v_model > 95.0, name


@pytest.mark.parametrize("turbine", list(CASES))
def test_tilt_moment_input_removes_most_of_the_damping_bias(turbine, identified,
                                                            identified_with_tilt,
                                                            modal_truth):
    parked = modal_truth[turbine]["free_decay_parked_no_aero"]["FA1"]
    zeta_thrust = _first_fa(identified[turbine][0])["damping_ratio"]
    d = _first_fa(identified_with_tilt[turbine][0])
    assert d["frequency_hz"] == pytest.approx(parked["matrix_pencil_fn_Hz"], rel=0.01)
    z0 = parked["matrix_pencil_zeta"]
    # thrust only: 1.4x (WindPACT) to 8x (5MW) the structural damping; with the moment
    # the bias must be at least halved and stay below 1.5x
    assert abs(d["damping_ratio"] - z0) < 0.5 * abs(zeta_thrust - z0)
    assert 0.5 * z0 < d["damping_ratio"] < 1.5 * z0


def test_identify_cli_on_outb_reports_structural_and_operating_modes(openfast_dir, tmp_path,
                                                                     modal_truth):
    case, val = "WP1.5MW_U18_PRBS_s2803", "WP1.5MW_U14_TIB_s2401"
    plots = tmp_path / "plots"
    r = CliRunner().invoke(app, [
        "identify", str(openfast_dir / case / f"{case}.outb"), "--decimate", str(DECIMATE),
        "--validate", str(openfast_dir / val / f"{val}.outb"), "--out",
        str(tmp_path / "wp.json"), "--json", "--plots", str(plots)])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert {"order", "modes", "vaf_percent", "vaf_validation_percent", "samples",
            "seconds"} <= set(summary)
    assert all(set(m) == {"frequency_hz", "damping_ratio"} for m in summary["modes"])
    assert summary["vaf_validation_percent"] > 90.0
    truth = modal_truth["WindPACT 1.5MW"]
    parked = truth["free_decay_parked_no_aero"]["FA1"]
    oper = truth["operating_pluck_steady_wind_controller_on"]["U18"]
    structural = max(summary["modes_structural"], key=lambda m: m["participation"])
    operating = summary["modes_operating"]
    assert structural["damping_ratio"] < 2 * parked["matrix_pencil_zeta"]
    # the first listed mode is the tower's first fore-aft mode, not a noise pole
    assert summary["modes"][0]["frequency_hz"] == pytest.approx(structural["frequency_hz"])
    assert all(m["structural"] == (m["damping_ratio"] < 0.3) for m in summary["modes_structural"]
               if m["frequency_hz"] < 0.98 * 0.5 / (0.01 * DECIMATE))
    assert operating["input"] == "Wind1VelX"
    assert operating["frequency_hz"] == pytest.approx(oper["matrix_pencil_fn_Hz"], rel=0.03)
    assert 0.6 * oper["matrix_pencil_zeta"] < operating["damping_ratio"] < (
        1.5 * oper["matrix_pencil_zeta"])
    for name in ("singular_values.png", "comparison_training.png",
                 "comparison_validation_1.png"):
        assert (plots / name).stat().st_size > 1000
