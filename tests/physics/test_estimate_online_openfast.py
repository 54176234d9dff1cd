"""The online API as a controller loop would call it, on an OpenFAST record.

`FusedEstimator.from_model` on a model that `towerwind identify` made (and calibrated) on
NREL5MW_U14_PRBS_s1403, stepped sample by sample over NREL5MW_U14_TIB_s1401 (at the model's
50 Hz). Independent reference: OpenFAST's RtVAvgxh.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.estimate.fused import FusedEstimator
from towerwind.exceptions import NotOperatingError
from towerwind.io import channel_si, read_record
from towerwind.pipeline import record_at_dt

pytestmark = [pytest.mark.openfast, pytest.mark.slow]


@pytest.fixture(scope="module")
def model_and_record(openfast_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("online")
    case = "NREL5MW_U14_PRBS_s1403"
    r = CliRunner().invoke(app, ["identify", str(openfast_dir / case / f"{case}.outb"),
                                 "--turbine", "nrel-5mw", "--out", str(d / "tower.json")])
    assert r.exit_code == 0, r.output
    est = FusedEstimator.from_model(d / "tower.json", "nrel-5mw")
    case = "NREL5MW_U14_TIB_s1401"
    ds = record_at_dt(read_record(openfast_dir / case / f"{case}.outb"), est.model_.dt)
    return d / "tower.json", ds


def _inputs(ds):
    rng = np.random.default_rng(0)
    y = channel_si(ds, "TTDspFA") + 1e-3 * rng.standard_normal(ds.sizes["time"])
    return (y, ds["RotSpeed"].values, ds["BldPitch1"].values,
            channel_si(ds, "GenTq"), channel_si(ds, "RtVAvgxh"))


def _step_through(path, y, om, pitch, tq):
    """The online estimator stepped over a whole record as a controller loop would (NaN
    where it says "not operating")."""
    est = FusedEstimator.from_model(path, "nrel-5mw")
    out = np.full(om.size, np.nan)
    for k in range(om.size):
        try:
            out[k] = est.step(y[k], om[k], pitch[k], tq[k])
        except NotOperatingError:
            pass
    return out


def test_a_started_estimator_is_right_within_its_first_second(model_and_record):
    # started mid-record, as a controller restarting its estimator would; the dynamic
    # correction used to amplify the filter's convergence to 4-5 m/s errors here
    path, ds = model_and_record
    y, om, pitch, tq, truth = _inputs(ds)
    dt = float(ds["time"].values[1] - ds["time"].values[0])
    for t0 in (100.0, 300.0, 500.0):
        est = FusedEstimator.from_model(path, "nrel-5mw")
        k0 = int(round(t0 / dt))
        n = int(round(10.0 / dt))
        w = np.array([est.step(y[k], om[k], pitch[k], tq[k]) for k in range(k0, k0 + n)])
        err = np.abs(w - truth[k0:k0 + n])
        assert err[: int(1 / dt)].max() < 2.0, (t0, err[: int(1 / dt)].max())
        assert err.max() < 2.0, t0


def test_a_nan_pitch_or_torque_is_held_not_spread(model_and_record):
    # one NaN pitch and one NaN torque sample: the step loop holds the last finite value
    # (as run() does) and stays as good as without them
    path, ds = model_and_record
    y, om, pitch, tq, truth = _inputs(ds)
    t = ds["time"].values
    pitch = pitch.copy()
    tq = tq.copy()
    pitch[np.searchsorted(t, 100.0)] = np.nan
    tq[np.searchsorted(t, 200.0)] = np.nan
    est = FusedEstimator.from_model(path, "nrel-5mw")
    w = np.empty(t.size)
    held = 0
    for k in range(t.size):
        w[k] = est.step(y[k], om[k], pitch[k], tq[k])
        held += est.inputs_held
    assert held == 2
    assert np.isfinite(w).all()
    keep = t >= 60.0
    rmse = float(np.sqrt(np.mean((w[keep] - truth[keep]) ** 2)))
    assert rmse < 0.40, rmse


def test_a_torque_in_kilonewton_metres_is_warned_once(model_and_record):
    # the record path checks units; a controller loop's bare numbers are checked over
    # the first operating steps (kN m on s1401 had given 6.7 m/s RMSE, silently)
    from towerwind.estimate.fused import MONITOR_STEPS
    from towerwind.exceptions import PlausibilityWarning

    path, ds = model_and_record
    y, om, pitch, tq, _ = _inputs(ds)
    k0 = int(np.searchsorted(ds["time"].values, 100.0))
    for scale, warned in ((1e-3, True), (1.0, False)):
        est = FusedEstimator.from_model(path, "nrel-5mw")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for k in range(k0, k0 + MONITOR_STEPS + 100):
                est.step(y[k], om[k], pitch[k], scale * tq[k])
        hits = [w for w in caught if issubclass(w.category, PlausibilityWarning)
                and "kN m given" in str(w.message)]
        assert len(hits) == (1 if warned else 0)


@pytest.mark.parametrize("case", ["NREL5MW_U14_TIB_s1401", "NREL5MW_U11_TIB_s1101"])
def test_a_pitch_in_radians_is_warned_above_rated(model_and_record, openfast_dir, case):
    # a pitch in radians (0-0.3) looks like a small pitch in degrees; it shows where the
    # rotor holds rated speed and torque, since there the pitch must move. U11 runs
    # around rated, where genuine degrees must not be warned
    from towerwind.estimate.fused import PITCH_MONITOR_BLOCKS, PITCH_MONITOR_S
    from towerwind.exceptions import PlausibilityWarning

    path, _ = model_and_record
    est0 = FusedEstimator.from_model(path, "nrel-5mw")
    ds = record_at_dt(read_record(openfast_dir / case / f"{case}.outb"), est0.model_.dt)
    y, om, pitch, tq, _ = _inputs(ds)
    k0 = int(np.searchsorted(ds["time"].values, 60.0))
    n = int(round(PITCH_MONITOR_BLOCKS * PITCH_MONITOR_S / est0.model_.dt)) + 10
    for radians, warned in ((True, True), (False, False)):
        p = np.radians(pitch) if radians else pitch
        est = FusedEstimator.from_model(path, "nrel-5mw")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for k in range(k0, min(k0 + n, om.size)):
                est.step(y[k], om[k], p[k], tq[k])
        hits = [w for w in caught if issubclass(w.category, PlausibilityWarning)
                and "radians given" in str(w.message)]
        assert len(hits) == (1 if warned else 0), (case, radians, [str(w.message) for w in hits])


def test_a_genuine_small_pitch_just_above_rated_is_not_warned(model_and_record):
    # steady wind at rated: rated speed and torque with a genuine 0.4-0.6 deg pitch
    # (the steady rotor needs 0.65 deg at 11.4 m/s) must not read as radians
    from towerwind.estimate.fused import PITCH_MONITOR_S
    from towerwind.exceptions import PlausibilityWarning

    path, _ = model_and_record
    est = FusedEstimator.from_model(path, "nrel-5mw")
    n = int(round(1.2 * PITCH_MONITOR_S / est.model_.dt))
    pitch = 0.5 + 0.1 * np.sin(np.arange(n) * 0.01)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for k in range(n):
            est.step(0.36, 12.1, pitch[k], 43093.0)
    assert not [w for w in caught if issubclass(w.category, PlausibilityWarning)
                and "radians" in str(w.message)]


def test_run_holds_a_nan_pitch_or_torque_as_step_does(model_and_record):
    # a 10-sample NaN gap in GenTq (or one NaN pitch) used to turn every later sample of
    # run() NaN -- 32 000 of 33 001 -- silently; step() held them
    path, ds = model_and_record
    k0 = int(np.searchsorted(ds["time"].values, 100.0))
    ds = ds.isel(time=slice(k0, k0 + 3000))
    g = ds["GenTq"].values.copy()
    g[500:510] = np.nan
    g[2001] = np.nan  # a NaN torque right after a NaN pitch: each channel holds its own
    p = ds["BldPitch1"].values.copy()
    p[1500] = np.nan
    p[2000] = np.nan
    om = ds["RotSpeed"].values.copy()
    om[1000:1050] = 0.0  # a stop, the blades feathered: never carried over by the hold
    p[1000:1050] = 90.0
    p[1050] = np.nan
    gappy = ds.assign(GenTq=("time", g, ds["GenTq"].attrs),
                      BldPitch1=("time", p, ds["BldPitch1"].attrs),
                      RotSpeed=("time", om, ds["RotSpeed"].attrs))
    y, om, pitch, tq, truth = _inputs(gappy)
    est = FusedEstimator.from_model(path, "nrel-5mw")
    with pytest.warns(UserWarning, match="NaN samples in BldPitch1 3, GenTq 11: held"):
        w_run = est.run(gappy, measurements=y)["RtVAvgxh_fused_est"].values
    turning = om > 0
    assert np.isfinite(w_run[turning]).all()
    w_step = _step_through(path, y, om, pitch, tq)
    np.testing.assert_allclose(w_run[turning], w_step[turning], rtol=0, atol=1e-9)
    assert np.sqrt(np.mean((w_run[turning][200:] - truth[turning][200:]) ** 2)) < 0.6
    # the rotor EKF baseline had the same fault (every later sample NaN)
    from towerwind.estimate.rotor import RotorEKF

    with pytest.warns(UserWarning, match="held at the last finite value"):
        w_ekf = RotorEKF("nrel-5mw").run(gappy)["RtVAvgxh_rotor_est"].values
    assert np.isfinite(w_ekf[turning]).all()


def test_run_restarts_like_step_after_a_stop(model_and_record):
    # a 1-s stop at 300 s: run() restarted the filter but kept the correction's state,
    # so the fade-in after the restart was missing there (6.8 m/s error, 0.8 with step)
    path, ds = model_and_record
    y, om, pitch, tq, truth = _inputs(ds)
    t = ds["time"].values
    om = om.copy()
    om[(t >= 300.0) & (t < 301.0)] = 0.0
    rec = ds.copy()
    rec["RotSpeed"] = ("time", om, ds["RotSpeed"].attrs)
    est = FusedEstimator.from_model(path, "nrel-5mw")
    batch = est.run(rec, measurements=y[:, None])["RtVAvgxh_fused_est"].values
    online = _step_through(path, y, om, pitch, tq)
    ok = np.isfinite(online)
    np.testing.assert_allclose(batch[ok], online[ok], atol=1e-9)
    after = (t >= 301.0) & (t < 304.0)
    assert np.max(np.abs(batch[after] - truth[after])) < 2.0


def test_a_parked_step_is_not_operating_whatever_its_pitch_and_torque(model_and_record):
    # the NaN hold ran before the operating check: a parked NaN torque raised "nothing to
    # hold", and parked values (90 deg, 0 N m) were held after the restart
    path, ds = model_and_record
    y, om, pitch, tq, _ = _inputs(ds)
    est = FusedEstimator.from_model(path, "nrel-5mw")
    with pytest.raises(NotOperatingError):
        est.step(y[0], 0.0, 0.0, float("nan"))
    est.step(y[1000], om[1000], pitch[1000], tq[1000])
    with pytest.raises(NotOperatingError):
        est.step(y[1001], 0.0, 90.0, 0.0)
    est.step(y[1002], om[1002], float("nan"), tq[1002])
    assert est.inputs_held and est._last_inputs[0] == pitch[1000]


def test_estimate_record_says_when_the_models_calibration_is_not_applied(model_and_record):
    from towerwind.estimate.pipeline import estimate_record

    path, ds = model_and_record
    part = ds.isel(time=slice(0, 6000))
    with pytest.warns(UserWarning, match="carries a calibration that estimate_record does "
                                         "not apply"):
        estimate_record(part, turbine="nrel-5mw", model=path, methods=("fused-ekf",))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        estimate_record(part, turbine="nrel-5mw", model=path, methods=("fused-ekf",),
                        calibration={})
    assert not [w for w in caught if "does not apply" in str(w.message)]
