"""Issue #5 targets on the OpenFAST NREL 5MW records (independent reference: OpenFAST).

Protocol: the tower model is identified on NREL5MW_U14_PRBS_s1403 and every calibration
(BEM thrust/torque scale, dynamic correction) uses that record only; the estimators
are then scored on NREL5MW_U14_TIB_s1401 and s1402 (other seeds, never seen) against
OpenFAST's RtVAvgxh (wind) and RtAeroFxh (thrust), t >= 60 s, with 1 mm RMS sensor
noise on TTDspFA (seed 0; seed 1 on the calibration record).

Asserted: the targets the best method meets there (docs/estimate.md): RMSE <= 0.40 m/s,
correlation >= 0.965, lag <= 0.3 s, thrust error <= 5 % of the mean thrust, and better
RMSE and lag than the issue's welib tower-nacelle KF (U14: 0.452 m/s, +0.37 s), and a
lower error than the ROSCO-style rotor EKF and the tower-only augmented KF in every band
below 1 Hz; what the tower channel does and does not change in fused.
Not asserted because not met: coherence 0.1-0.5 Hz >= 0.55 (0.476 / 0.425; the signals
carry about 0.47-0.52 in that band, docs/estimate.md "Findings").
"""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.estimate import AeroSurface, TableInverse, calibrate_thrust_scale
from towerwind.estimate.correction import CalibrationRangeWarning
from towerwind.estimate.fused import FusedEstimator
from towerwind.estimate.tuning import add_sensor_noise
from towerwind.evaluate.metrics import thrust_mean_abs_error_percent, wind_metrics

pytestmark = [pytest.mark.openfast, pytest.mark.slow]

TEST_RECORDS = ("NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402")
#: the issue's measured welib tower-nacelle KF at 5 MW, 14 m/s (the bar to beat)
WELIB_U14 = {"wind_rmse_mps": 0.452, "wind_lag_s": 0.37}


@pytest.fixture(scope="module")
def setup(openfast_dir):
    from towerwind.io import read_record
    from towerwind.sysid import identify_tower
    from towerwind.turbine import load_turbine

    def rec(c):
        return read_record(openfast_dir / c / f"{c}.outb")

    train = rec("NREL5MW_U14_PRBS_s1403")
    model = identify_tower(train, output="TTDspFA", decimate=1, turbine="nrel-5mw")
    turbine = load_turbine("nrel-5mw")
    surface = AeroSurface.from_turbine(turbine)
    best = FusedEstimator(model, turbine, surface=surface).calibrate(
        train, dynamic=True, noise={"TTDspFA": 1e-3}, seed=1)
    tests = {c: rec(c) for c in TEST_RECORDS}
    return dict(train=train, tests=tests, model=model, turbine=turbine, surface=surface,
                best=best)


def _truth(ds, name):
    from towerwind.io import channel_si

    keep = ds["time"].values >= 60.0
    return channel_si(ds, name)[keep], keep


def test_thrust_calibration_removes_the_bem_bias(setup):
    s = setup
    k = calibrate_thrust_scale(s["surface"], s["train"])
    # the steady BEM (with UA's steady-state polars) over-predicts AeroDyn's thrust by
    # 2-3 % (static polars: 6 %)
    assert 0.94 < k < 0.99
    ds = s["tests"]["NREL5MW_U14_TIB_s1401"]
    F, keep = _truth(ds, "RtAeroFxh")
    U, _ = _truth(ds, "RtVAvgxh")
    raw, _ = TableInverse(s["surface"]).wind_speed(F, ds.isel(time=keep))
    cal, _ = TableInverse(s["surface"], thrust_scale=k).wind_speed(F, ds.isel(time=keep))
    assert wind_metrics(raw, U, 0.01)["wind_bias_mps"] < -0.1
    assert abs(wind_metrics(cal, U, 0.01)["wind_bias_mps"]) < 0.1


@pytest.mark.parametrize("case", TEST_RECORDS)
def test_best_method_meets_the_issue_targets_on_held_out_seeds(setup, case):
    s = setup
    ds = s["tests"][case]
    Y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise={"TTDspFA": 1e-3})
    import warnings

    from towerwind.estimate.correction import CalibrationRangeWarning

    # calibrated on the PRBS record (0.36 deg rms pitch above 1 Hz): a normal record is
    # within its range, no warning
    assert s["best"].correction.pitch_activity_deg_ > 0.3
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationRangeWarning)
        out = s["best"].run(ds, measurements=Y)
    U_true, keep = _truth(ds, "RtVAvgxh")
    F_true, _ = _truth(ds, "RtAeroFxh")
    m = wind_metrics(out["RtVAvgxh_fused_est"].values[keep], U_true, 0.01)
    thrust = thrust_mean_abs_error_percent(out["RtAeroFxh_fused_est"].values[keep], F_true)
    assert m["wind_rmse_mps"] <= 0.40, m
    assert m["wind_correlation"] >= 0.965, m
    assert m["wind_lag_s"] <= 0.30, m
    assert abs(m["wind_bias_mps"]) < 0.1, m
    assert thrust <= 5.0, thrust
    # beats the issue's welib tower-nacelle KF on RMSE and lag
    assert m["wind_rmse_mps"] < WELIB_U14["wind_rmse_mps"]
    assert m["wind_lag_s"] < WELIB_U14["wind_lag_s"]


def test_dynamic_correction_improves_on_the_uncorrected_filter(setup):
    # the calibration step is what brings the fused filter to the targets: same filter,
    # same record, with and without the correction
    s = setup
    ds = s["tests"]["NREL5MW_U14_TIB_s1401"]
    Y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise={"TTDspFA": 1e-3})
    plain = FusedEstimator(s["model"], s["turbine"], surface=s["surface"],
                           thrust_scale=s["best"].thrust_scale,
                           torque_scale=s["best"].torque_scale).fit(ds)
    U_true, keep = _truth(ds, "RtVAvgxh")
    F_true, _ = _truth(ds, "RtAeroFxh")
    r0 = plain.run(ds, measurements=Y)
    r1 = s["best"].run(ds, measurements=Y)
    m0 = wind_metrics(r0["RtVAvgxh_fused_est"].values[keep], U_true, 0.01)
    m1 = wind_metrics(r1["RtVAvgxh_fused_est"].values[keep], U_true, 0.01)
    assert m1["wind_rmse_mps"] < m0["wind_rmse_mps"] - 0.05
    assert m1["wind_lag_s"] < m0["wind_lag_s"] - 0.05
    e0 = thrust_mean_abs_error_percent(r0["RtAeroFxh_fused_est"].values[keep], F_true)
    e1 = thrust_mean_abs_error_percent(r1["RtAeroFxh_fused_est"].values[keep], F_true)
    assert e1 < e0
    # the online step reproduces the record run (same kernels, one sample at a time)
    from towerwind.io import channel_si

    best = s["best"]
    om = channel_si(ds, "RotSpeed")
    best.reset(rotor_speed=float(om[0]), pitch=float(channel_si(ds, "BldPitch1")[0]))
    rpm = ds["RotSpeed"].values
    pit = ds["BldPitch1"].values
    qg = channel_si(ds, "GenTq")
    online = np.array([best.step(Y[k, 0], rpm[k], pit[k], qg[k]) for k in range(3000)])
    np.testing.assert_allclose(online, r1["RtVAvgxh_fused_est"].values[:3000], atol=1e-6)


#: welib's TN-KF run on NREL5MW_U14_PRBS_s1403 by towerwind.estimate.peers (docs/estimate.md:
#: its published settings, accelerometer 0.08 m/s^2): RMSE 0.596 m/s
WELIB_S1403_RMSE = 0.596


def test_pitch_perturbation_switches_off_the_pitch_terms(setup, openfast_dir):
    """Calibrated on normal operation (s1401), scored on the PRBS record s1403: the
    correction's pitch terms stand for the controller's response to the wind there, so
    they are switched off while the pitch moves far more than on the calibration record;
    the pitch-free set fitted on the same record keeps most of the gain."""
    import warnings

    from towerwind.estimate.correction import CalibrationRangeWarning
    from towerwind.io import read_record
    from towerwind.sysid import identify_tower

    s = setup
    cal = read_record(openfast_dir / "NREL5MW_U14_TIB_s1401" / "NREL5MW_U14_TIB_s1401.outb")
    model = identify_tower(cal, output="TTDspFA", decimate=1, turbine="nrel-5mw")
    best = FusedEstimator(model, s["turbine"], surface=s["surface"]).calibrate(
        cal, dynamic=True, noise={"TTDspFA": 1e-3}, seed=1)
    assert best.correction.switch_threshold_deg() < 0.1
    ds = s["train"]
    Y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise={"TTDspFA": 1e-3})
    with pytest.warns(CalibrationRangeWarning, match="switched off"):
        out = best.run(ds, measurements=Y)
    plain = FusedEstimator(model, s["turbine"], surface=s["surface"],
                           thrust_scale=best.thrust_scale, torque_scale=best.torque_scale)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CalibrationRangeWarning)
        ref = plain.run(ds, measurements=Y)
    U_true, keep = _truth(ds, "RtVAvgxh")
    m = wind_metrics(out["RtVAvgxh_fused_est"].values[keep], U_true, 0.01)
    r = wind_metrics(ref["RtVAvgxh_fused_est"].values[keep], U_true, 0.01)
    assert m["wind_rmse_mps"] < WELIB_S1403_RMSE, m
    assert m["wind_rmse_mps"] < r["wind_rmse_mps"] - 0.05, (m, r)
    assert m["wind_lag_s"] < r["wind_lag_s"] - 0.1, (m, r)
    # the controller-loop path switches the same way, sample by sample
    from towerwind.io import channel_si

    best.reset()
    rpm, pit = ds["RotSpeed"].values, ds["BldPitch1"].values
    qg = channel_si(ds, "GenTq")
    online = np.array([best.step(float(Y[k, 0]), float(rpm[k]), float(pit[k]), float(qg[k]))
                       for k in range(ds.sizes["time"])])
    np.testing.assert_allclose(online, out["RtVAvgxh_fused_est"].values, rtol=0, atol=1e-9)


@pytest.mark.parametrize("case", TEST_RECORDS)
def test_thrust_correction_from_the_tower_lowers_the_thrust_error(setup, case):
    """The thrust correction (fitted on s1403's RtAeroFxh from the increments of the
    measured deflection) lowers the held-out thrust error and leaves the wind alone."""
    s = setup
    best = s["best"]
    tc = best.thrust_correction_
    assert tc is not None and tuple(tc.inputs) == ("TTDspFA",)
    assert tc.fit_rmse_["after"] < tc.fit_rmse_["before"]
    ds = s["tests"][case]
    Y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise={"TTDspFA": 1e-3})
    without = FusedEstimator(s["model"], s["turbine"], surface=s["surface"],
                             thrust_scale=best.thrust_scale, torque_scale=best.torque_scale,
                             correction=best.correction).fit(ds)
    r0 = without.run(ds, measurements=Y)
    r1 = best.run(ds, measurements=Y)
    F_true, keep = _truth(ds, "RtAeroFxh")
    e0 = thrust_mean_abs_error_percent(r0["RtAeroFxh_fused_est"].values[keep], F_true)
    e1 = thrust_mean_abs_error_percent(r1["RtAeroFxh_fused_est"].values[keep], F_true)
    assert e1 < e0 - 0.2, (e0, e1)  # measured: s1401 3.94 -> 3.51 %, s1402 4.25 -> 3.67 %
    np.testing.assert_array_equal(r0["RtVAvgxh_fused_est"].values,
                                  r1["RtVAvgxh_fused_est"].values)


@pytest.fixture(scope="module")
def sides(setup):
    """fused, rotor-ekf (rotor side alone) and augmented (tower side alone, tuned) on the
    held-out records, all calibrated on s1403 as the CLI does (--calibration-record)."""
    from towerwind.estimate.pipeline import calibrate, estimate_record

    s = setup
    cal = calibrate(s["surface"], s["train"], turbine=s["turbine"], model=s["model"],
                    noise={"TTDspFA": 1e-3}, seed=1, tune=("augmented",))
    return {c: estimate_record(ds, turbine=s["turbine"], model=s["model"],
                               methods=("fused", "rotor-ekf", "augmented"),
                               surface=s["surface"], calibration=cal,
                               noise={"TTDspFA": 1e-3}, seed=0)
            for c, ds in s["tests"].items()}


@pytest.mark.parametrize("case", TEST_RECORDS)
def test_fused_beats_the_rotor_ekf_and_the_tower_only_filter_in_every_band_below_1_hz(
        sides, case):
    """fused against the ROSCO-style rotor EKF and the tower-only augmented KF, per band.
    Not a proof that the tower helps the wind: fused's wind is its rotor side's (see
    test_an_unrelated_tower_signal_spoils_the_thrust_not_the_wind); it is better than
    rotor-ekf through its calibrated rotor model and correction. Error RMS per band,
    measured on s1401 (docs/estimate.md):
    fused 0.199 / 0.185 / 0.141 / 0.123 m/s in 0-0.02 / 0.02-0.1 / 0.1-0.5 / 0.5-1 Hz
    against rotor-ekf 0.270 / 0.241 / 0.188 / 0.151 and augmented 0.290 / 0.240 / 0.198 /
    0.268 (ratios 0.74-0.81; s1402 0.68-0.83). Above 1 Hz (the truth's 6P and
    blade/tower-node content, 0.16 m/s, which none of them tracks) fused is 0.175 against
    0.159 / 0.188: not claimed."""
    from towerwind.evaluate import band_error_rms

    out = sides[case]
    keep = out["time"].values >= 60.0
    truth = out["RtVAvgxh"].values[keep]
    err = {m: band_error_rms(out[f"RtVAvgxh_{m}_est"].values[keep], truth, 0.01)
           for m in ("fused", "rotor-ekf", "augmented")}
    for band in ("0-0.02", "0.02-0.1", "0.1-0.5", "0.5-1"):
        fused = err["fused"][band]
        assert fused < 0.92 * min(err["rotor-ekf"][band], err["augmented"][band]), (band, err)
    assert err["fused"]["total"] < min(err["rotor-ekf"]["total"], err["augmented"]["total"])


@pytest.mark.parametrize("case", TEST_RECORDS)
def test_an_unrelated_tower_signal_spoils_the_thrust_not_the_wind(setup, case):
    """What the tower channel contributes to fused (benchmarks/estimate_tower_contribution.py).
    The record's TTDspFA against the same channel shifted by 200 s (right level and
    spectrum, wrong stretch of wind): the thrust gets worse (measured s1401 3.46 -> 4.35 %,
    s1402 3.62 -> 4.67 %), the wind does not move (the filter weights the rotor-speed
    equation; a failed tower sensor cannot spoil it)."""
    s = setup
    best = s["best"]
    ds = s["tests"][case]
    Y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise={"TTDspFA": 1e-3})
    real = best.run(ds, measurements=Y)
    other = best.run(ds, measurements=np.roll(Y, 20000, axis=0))
    F_true, keep = _truth(ds, "RtAeroFxh")
    U_true, _ = _truth(ds, "RtVAvgxh")
    e = [thrust_mean_abs_error_percent(r["RtAeroFxh_fused_est"].values[keep], F_true)
         for r in (real, other)]
    assert e[1] > e[0] + 0.5, e
    rmse = [float(np.sqrt(np.mean((r["RtVAvgxh_fused_est"].values[keep] - U_true) ** 2)))
            for r in (real, other)]
    assert abs(rmse[1] - rmse[0]) < 0.005, rmse


def test_thrust_on_the_prbs_record_within_five_percent(openfast_dir):
    """The protocol's pair for the PRBS record (model and calibration on s1402): the thrust
    error meets the issue's <= 5 % there too (4.8 %; 5.3 % without the thrust correction)."""
    from towerwind.io import read_record
    from towerwind.sysid import identify_tower
    from towerwind.turbine import load_turbine

    def rec(c):
        return read_record(openfast_dir / c / f"{c}.outb")

    cal = rec("NREL5MW_U14_TIB_s1402")
    t = load_turbine("nrel-5mw")
    model = identify_tower(cal, output="TTDspFA", decimate=1, turbine="nrel-5mw")
    best = FusedEstimator(model, t).calibrate(cal, dynamic=True, noise={"TTDspFA": 1e-3},
                                              seed=1)
    ds = rec("NREL5MW_U14_PRBS_s1403")
    Y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise={"TTDspFA": 1e-3})
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the pitch-perturbation warning (tested above)
        out = best.run(ds, measurements=Y)
    F_true, keep = _truth(ds, "RtAeroFxh")
    assert thrust_mean_abs_error_percent(out["RtAeroFxh_fused_est"].values[keep],
                                         F_true) <= 5.0


def test_short_calibration_record_keeps_the_wind_correction(setup):
    """A calibration record too short for the thrust correction's 6.4-s lag (50 s here)
    still gives the wind correction; the thrust correction is left out, with a warning."""
    s = setup
    short = s["train"].sel(time=slice(0.0, 50.0))
    with pytest.warns(CalibrationRangeWarning, match="thrust correction needs at least 64 s"):
        fe = FusedEstimator(s["model"], s["turbine"], surface=s["surface"]).calibrate(
            short, dynamic=True, noise={"TTDspFA": 1e-3}, seed=1, t_min=10.0)
    assert fe.correction_ is not None and fe.thrust_correction_ is None


@pytest.mark.parametrize("change, ratio", [("none", None), ("offset", 1.42), ("gain", 1.23),
                                           ("mean removed", -0.20)])
def test_the_tower_level_is_checked_against_the_rotor(setup, change, ratio):
    """A TTDspFA offset or gain error is invisible to the thesis chain (it takes its mean
    thrust from the tower) but not to the rotor: warned. The real record is within 1 %
    (s1401 0.994; U11 1.003, WindPACT 1.002 / 1.022 with the s2803 model, one-off)."""
    import warnings

    from towerwind.estimate.pipeline import check_tower_level
    from towerwind.exceptions import PlausibilityWarning

    s = setup
    ds = s["tests"]["NREL5MW_U14_TIB_s1401"].copy()
    y = ds["TTDspFA"].values
    ds["TTDspFA"] = ds["TTDspFA"].copy(data={"none": y, "offset": y + 0.1, "gain": 1.2 * y,
                                             "mean removed": y - y.mean()}[change])
    kw = dict(surface=s["surface"], thrust_scale=s["best"].thrust_scale,
              torque_scale=s["best"].torque_scale)
    if ratio is None:
        with warnings.catch_warnings():
            warnings.simplefilter("error", PlausibilityWarning)
            r = check_tower_level(ds, s["turbine"], s["model"], **kw)
        assert abs(r["ratio"] - 1.0) < 0.03, r
        return
    with pytest.warns(PlausibilityWarning, match="mean of TTDspFA .* offset or gain error"):
        r = check_tower_level(ds, s["turbine"], s["model"], **kw)
    assert r["ratio"] == pytest.approx(ratio, abs=0.05), r
