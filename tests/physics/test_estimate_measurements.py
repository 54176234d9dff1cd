"""Tower measurements other than the deflection (issue #5) on the OpenFAST NREL 5MW records.

Protocol: for each measurement (tower-top fore-aft deflection TTDspFA, tower-top fore-aft
acceleration YawBrTAxp, tower-base fore-aft moment TwrBsMyt) a tower model is identified
for that output on NREL5MW_U14_PRBS_s1403 (``identify_tower(..., output=...)``) and the
calibration (BEM scales + dynamic correction) uses that record only; the estimate is
scored on the held-out seed NREL5MW_U14_TIB_s1401 against OpenFAST's RtVAvgxh, with
sensor noise 1 mm / 0.08 m/s^2 / 100 kN m RMS (seed 0; seed 1 on the calibration record).

Asserted: each measurement's best method (``fused-dyn``; and the tower-only thesis
KF + RLS on the moment) gives a finite estimate better than the hub anemometer, and the
accelerometer alone is refused by the tower-only RLS (mean thrust not observable).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from towerwind.estimate import AeroSurface, ThrustEstimator, TowerModel, UnobservableMeanWarning
from towerwind.estimate.pipeline import calibrate, estimate_record, score
from towerwind.exceptions import ConfigurationError, ModelError

pytestmark = [pytest.mark.openfast, pytest.mark.slow]

NOISE = {"TTDspFA": 1e-3, "YawBrTAxp": 0.08, "TwrBsMyt": 1e5}
MEASUREMENTS = ("TTDspFA", "YawBrTAxp", "TwrBsMyt")


@pytest.fixture(scope="module")
def setup(openfast_dir):
    from towerwind.io import read_record
    from towerwind.sysid import identify_tower
    from towerwind.turbine import load_turbine

    def rec(c):
        return read_record(openfast_dir / c / f"{c}.outb")

    train = rec("NREL5MW_U14_PRBS_s1403")
    test = rec("NREL5MW_U14_TIB_s1401")
    turbine = load_turbine("nrel-5mw")
    surface = AeroSurface.from_turbine(turbine)
    models, cals = {}, {}
    for meas in MEASUREMENTS:
        models[meas] = identify_tower(train, output=meas, decimate=1, turbine="nrel-5mw")
        cals[meas] = calibrate(surface, train, turbine=turbine, model=models[meas],
                               noise=NOISE, seed=1)
    return dict(train=train, test=test, turbine=turbine, surface=surface, models=models,
                cals=cals)


@pytest.mark.parametrize("meas", MEASUREMENTS)
def test_best_method_per_measurement_beats_the_hub_anemometer(setup, meas):
    s = setup
    methods = ("fused-dyn", "rls") if meas == "TwrBsMyt" else ("fused-dyn",)
    est = estimate_record(s["test"], turbine=s["turbine"], model=s["models"][meas],
                          methods=methods, surface=s["surface"], calibration=s["cals"][meas],
                          noise=NOISE, seed=0, measurement=meas)
    assert est.attrs["measurement"] == meas
    assert f"{meas}_measured" in est
    res = score(est, s["test"], t_min=60.0)
    hub = res["hub_anemometer"]["wind_rmse_mps"]
    for m in methods:
        U = est[f"RtVAvgxh_{m}_est"].values[s["test"]["time"].values >= 60.0]
        assert np.all(np.isfinite(U)), m
        r = res[m]
        assert r["wind_rmse_mps"] < hub, (meas, m, r, hub)
        assert r["wind_correlation"] > res["hub_anemometer"]["wind_correlation"], (meas, m)
    # the best method keeps the deflection-based accuracy with every measurement
    assert res["fused-dyn"]["wind_rmse_mps"] <= 0.42, res["fused-dyn"]
    assert res["fused-dyn"]["thrust_mean_abs_error_percent"] <= 5.0, res["fused-dyn"]


def test_acceleration_alone_cannot_give_the_mean_thrust(setup):
    s = setup
    model = s["models"]["YawBrTAxp"]
    with pytest.raises(ModelError, match="mean thrust is not observable"):
        ThrustEstimator(model, method="rls").fit()
    with pytest.raises(ModelError, match="mean thrust is not observable"):
        estimate_record(s["test"], turbine=s["turbine"], model=model, methods=("rls",),
                        surface=s["surface"], noise=NOISE, measurement="YawBrTAxp")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        est = ThrustEstimator(model, method="rls", allow_unobservable_mean=True).fit()
    assert any(issubclass(x.category, UnobservableMeanWarning) for x in w)
    assert est.model_.mean_observable().tolist() == [False]
    # the deflection and the moment do see the mean
    for meas in ("TTDspFA", "TwrBsMyt"):
        assert TowerModel.load(s["models"][meas]).mean_observable().all(), meas


def test_measurement_must_match_the_model(setup):
    s = setup
    with pytest.raises(ConfigurationError, match="identify a model"):
        estimate_record(s["test"], turbine=s["turbine"], model=s["models"]["TTDspFA"],
                        methods=("fused",), surface=s["surface"], measurement="YawBrTAxp")
