"""Calibration from a field-like record: a lidar wind and the turbine's own sensors only.

Reference: the OpenFAST record's aerodynamic loads (RtAeroFxh, RtAeroMxh), which the
load-free calibration does not see; its scale factors must agree with the load-based
ones, and the estimator calibrated that way must score like the load-calibrated one.
"""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.estimate import AeroSurface, calibrate_scales
from towerwind.estimate.pipeline import calibrate, estimate_record, score
from towerwind.exceptions import InputDataError
from towerwind.io import read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

pytestmark = pytest.mark.openfast

TRAIN = "NREL5MW_U14_PRBS_s1403"
TEST = "NREL5MW_U14_TIB_s1401"


def _field_like(ds):
    """Drop the simulation-only load channels; the rotor average becomes a 'lidar'."""
    f = ds.drop_vars(["RtAeroFxh", "RtAeroMxh", "RtAeroCt", "RtAeroCp", "RtAeroCq"],
                     errors="ignore")
    return f.rename({"RtVAvgxh": "LidarREWS"})


@pytest.fixture(scope="module")
def setup(openfast_dir):
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t)
    rec = {c: read_record(openfast_dir / c / f"{c}.outb") for c in (TRAIN, TEST)}
    model = identify_tower(rec[TRAIN], output="TTDspFA", decimate=1, turbine="nrel-5mw")
    return t, surf, rec, model


def test_load_free_scales_match_the_load_based_ones(setup):
    t, surf, rec, model = setup
    ref = calibrate_scales(surf, rec[TRAIN], turbine=t)
    assert ref["thrust_scale_source"] == "RtAeroFxh"
    field = calibrate_scales(surf, _field_like(rec[TRAIN]), turbine=t, model=model,
                             wind_channel="LidarREWS")
    assert "static gain" in field["thrust_scale_source"]
    assert "drivetrain" in field["torque_scale_source"]
    assert field["wind_reference"] == "LidarREWS"
    assert field["thrust_scale"] == pytest.approx(ref["thrust_scale"], rel=0.01)
    assert field["torque_scale"] == pytest.approx(ref["torque_scale"], rel=0.015)


def test_fused_dyn_calibrated_on_a_lidar_record(setup):
    t, surf, rec, model = setup
    cal = calibrate(surf, _field_like(rec[TRAIN]), turbine=t, model=model,
                    wind_channel="LidarREWS", seed=1)
    # no RtAeroFxh on a field record: no thrust correction can be fitted
    assert "dynamic_correction" in cal and "thrust_correction" not in cal
    ds = rec[TEST]
    est = estimate_record(ds, turbine=t, model=model, methods=("fused-dyn",), surface=surf,
                          calibration=cal, seed=0)
    sc = score(est, ds, t_min=60.0)["fused-dyn"]
    assert sc["wind_rmse_mps"] < 0.40, sc
    assert abs(sc["wind_bias_mps"]) < 0.1, sc
    assert sc["thrust_mean_abs_error_percent"] < 5.0, sc


def test_load_free_calibration_refusals(setup):
    t, surf, rec, model = setup
    field = _field_like(rec[TRAIN])
    with pytest.raises(InputDataError, match="RtAeroFxh"):
        calibrate_scales(surf, field, turbine=t, wind_channel="LidarREWS")
    acc = identify_tower(rec[TRAIN], output="YawBrTAxp", decimate=1, turbine="nrel-5mw")
    with pytest.raises(InputDataError, match="acceleration"):
        calibrate_scales(surf, field, turbine=t, model=acc, wind_channel="LidarREWS")
    with pytest.raises(InputDataError, match="GenTq"):
        calibrate_scales(surf, field.drop_vars("GenTq"), turbine=t, model=model,
                         wind_channel="LidarREWS")
    kmh = field.copy()
    kmh["LidarREWS"] = kmh["LidarREWS"] * 3.6  # km/h passed off as m/s
    with pytest.raises(InputDataError, match="implausible"):
        calibrate_scales(surf, kmh, turbine=t, model=model, wind_channel="LidarREWS")
    with pytest.raises(InputDataError, match="LidarREWS"):
        calibrate_scales(surf, field.drop_vars("LidarREWS"), turbine=t, model=model,
                         wind_channel="LidarREWS")
    assert np.isfinite(calibrate_scales(surf, rec[TRAIN], turbine=None)["torque_scale"])
