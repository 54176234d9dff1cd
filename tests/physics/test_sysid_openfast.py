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

from towerwind.io import read_record
from towerwind.sysid import (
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


@pytest.fixture(scope="module")
def identified(openfast_dir):
    """Per turbine: PBSID model, one-mode OE baseline, validation signals at 20 Hz."""
    out = {}
    with threadpool_limits(1):
        for turbine, (train, vals, _) in CASES.items():
            rec = read_record(openfast_dir / train / f"{train}.outb",
                              channels=["RtAeroFxh", "TTDspFA"])
            model = identify_tower(rec, method="pbsid", decimate=DECIMATE)
            u, y, dt, _ = tower_signals(rec)
            oe = fit_one_mode_oe(u, y, dt, decimate=DECIMATE)
            sig = {}
            for v in vals:
                r = read_record(openfast_dir / v / f"{v}.outb", channels=["RtAeroFxh", "TTDspFA"])
                uv, yv, dtv, _ = tower_signals(r)
                sig[v] = (resample_to(uv, dtv, model.dt), resample_to(yv, dtv, model.dt))
            out[turbine] = (model, oe, sig)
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
