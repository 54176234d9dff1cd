"""Estimator contract, bad input, dropouts, model refusal, not-operating handling."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import xarray as xr

from towerwind.estimate import (
    AeroSurface,
    TableInverse,
    ThrustEstimator,
    TowerModel,
    UnobservableMeanWarning,
)
from towerwind.exceptions import ConfigurationError, ModelError, NotOperatingError


def _model(D=0.0, accel=False, dt=0.01, turbine=None):
    import scipy.linalg

    w, z = 2 * np.pi * 0.4, 0.05
    Ac = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    Bc = np.array([[0.0], [w * w]])
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, 3))]]) * dt)
    A, B = M[:2, :2], M[:2, 2:]
    if accel:
        # acceleration = -w^2 q - 2 z w qdot + w^2 u  (no static response)
        C = np.array([[-w * w, -2 * z * w]])
        D = w * w
        names = ("YawBrTAxp",)
    else:
        C = np.array([[1.0, 0.0]])
        names = ("TTDspFA",)
    return TowerModel(A=A, B=B, C=C, D=[[D]], dt=dt, output_names=names, input_scale=1e5,
                      input_offset=4e5, output_scale=[1.0], output_offset=[0.1],
                      process_cov=1e-8 * np.eye(2), turbine=turbine)


def _record(y, dt=0.01, name="TTDspFA", units="m"):
    return xr.Dataset({name: ("time", np.asarray(y, float), {"units": units})},
                      coords={"time": np.arange(len(y)) * dt})


def test_offsets_and_scales_are_honoured():
    m = _model()
    # y = 0.1 m + 1.0 * (F - 4e5)/1e5  ->  y = 0.3 m  <=>  F = 4.2e5 N
    est = ThrustEstimator(m, forgetting_factor=0.98).fit()
    for _ in range(3000):
        e = est.step(0.3)
    assert e.thrust == pytest.approx(4.2e5, rel=1e-4)


def test_unknown_keywords_raise_type_error():
    with pytest.raises(TypeError, match="gama"):
        ThrustEstimator(_model(), gama=0.9)
    from towerwind.estimate.fused import FusedEstimator
    from towerwind.estimate.rotor import RotorEKF

    with pytest.raises(TypeError):
        RotorEKF("nrel-5mw", foo=1)
    with pytest.raises(TypeError):
        FusedEstimator(_model(), "nrel-5mw", bar=2)


def test_init_only_stores_arguments_and_fit_returns_self():
    est = ThrustEstimator(_model(), method="bogus")
    assert est.method == "bogus"
    with pytest.raises(ConfigurationError, match="bogus"):
        est.fit()
    est2 = ThrustEstimator(_model())
    assert est2.fit() is est2
    assert hasattr(est2, "model_")


@pytest.mark.parametrize("gam", [0.0, 1.5, -0.1])
def test_bad_forgetting_factor(gam):
    with pytest.raises(ConfigurationError, match="forgetting_factor"):
        ThrustEstimator(_model(), forgetting_factor=gam).fit()


@pytest.mark.parametrize("method", ["rls", "augmented"])
def test_dropouts_are_bridged_and_flagged(method):
    m = _model()
    y = np.full(4000, 0.3)
    y[2000:2050] = np.nan
    est = ThrustEstimator(m, method=method, forgetting_factor=0.98).fit()
    out = est.run(_record(y))
    F = out["RtAeroFxh_est"].values
    drop = out["dropout"].values
    assert drop[2000:2050].all() and drop.sum() == 50
    assert np.all(np.isfinite(F))
    assert F[1999] == pytest.approx(4.2e5, rel=1e-3)
    assert F[-1] == pytest.approx(4.2e5, rel=1e-3)
    assert est.n_dropouts_ == 50
    assert est.step(np.nan).flag == 4


def test_model_for_another_sample_rate_is_refused():
    est = ThrustEstimator(_model(dt=0.01)).fit()
    with pytest.raises(ModelError, match=r"dt=0.01 s.*dt=0.005 s.*one sample in 2.*"
                                         r"record_at_dt\(ds, 0.01\)"):
        est.run(_record(np.zeros(100), dt=0.005))
    # a record slower than the model cannot be brought to its rate: no such hint
    with pytest.raises(ModelError, match=r"sample rate$"):
        est.run(_record(np.zeros(100), dt=0.02))


def test_model_for_another_turbine_is_refused():
    m = _model(turbine="nrel-5mw")
    with pytest.raises(ModelError, match="nrel-5mw.*windpact"):
        ThrustEstimator(m, turbine="windpact-1.5mw").fit()
    ds = _record(np.zeros(100))
    ds.attrs["turbine"] = "WindPACT 1.5MW"
    with pytest.raises(ModelError, match="turbine"):
        ThrustEstimator(m).fit().run(ds)


def test_acceleration_alone_cannot_give_the_mean_thrust():
    m = _model(accel=True)
    assert not m.mean_observable()[0]
    with pytest.raises(ModelError, match="not observable"):
        ThrustEstimator(m).fit()
    with pytest.warns(UnobservableMeanWarning):
        ThrustEstimator(m, method="augmented", allow_unobservable_mean=True).fit()


def test_model_json_round_trip_without_code(tmp_path):
    m = _model(turbine="nrel-5mw")
    p = m.to_json(tmp_path / "tower.json")
    est = ThrustEstimator.from_model(p, method="augmented")
    assert est.model_.turbine == "nrel-5mw"
    np.testing.assert_allclose(est.model_.A, m.A)
    assert est.model_.input_offset == 4e5
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"A": [[0.5]]}))
    with pytest.raises(ModelError, match="lacks field"):
        TowerModel.load(bad)
    with pytest.raises(ModelError, match="not found"):
        TowerModel.load(tmp_path / "missing.json")


def test_unstable_model_is_refused():
    with pytest.raises(ModelError, match="unstable"):
        TowerModel(A=[[1.01]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.01,
                   output_names=("TTDspFA",))


def _synthetic_surface():
    lam = np.linspace(1.0, 14.0, 53)
    bet = np.linspace(-2.0, 30.0, 33)
    L, Bd = np.meshgrid(lam, bet, indexing="ij")
    # C_T rising then saturating in lambda: C_T/lambda^2 has a maximum near lambda = 2
    ct = 0.9 * (1 - np.exp(-(L / 2.2) ** 3)) * np.exp(-Bd / 12.0)
    cq = 0.06 * np.sin(np.clip(L / 14 * np.pi, 0, np.pi)) * np.exp(-Bd / 15.0)
    return AeroSurface(lam, bet, ct, cq, tip_radius=60.0, air_density=1.225, turbine="toy")


def test_not_operating_gives_flag_not_division_by_zero():
    inv = TableInverse(_synthetic_surface())
    U, fl = inv.wind_speed_arrays([4e5, 4e5, 4e5], [0.0, -1.0, 1.2], [0.1, 0.1, 0.1])
    assert np.isnan(U[0]) and np.isnan(U[1]) and np.isfinite(U[2])
    assert fl.tolist()[:2] == [1, 1] and fl[2] in (0, 2)
    est = ThrustEstimator(_model(), inverse=inv).fit()
    e = est.step(0.3, rotor_speed_rpm=0.0, pitch_deg=3.0)
    assert e.flag == 1 and math.isnan(e.wind) and math.isfinite(e.thrust)


def test_rotor_ekf_and_fused_refuse_a_parked_rotor():
    from towerwind.estimate.fused import FusedEstimator
    from towerwind.estimate.rotor import RotorEKF

    surf = _synthetic_surface()
    r = RotorEKF("nrel-5mw", surface=surf).fit(dt=0.01)
    with pytest.raises(NotOperatingError, match="rpm"):
        r.step(0.0, 5.0, 1e4)
    f = FusedEstimator(_model(), "nrel-5mw", surface=surf).fit()
    with pytest.raises(NotOperatingError):
        f.step(0.31, 0.0, 5.0, 1e4)
    ds = _record(np.full(50, 0.3))
    ds["RotSpeed"] = ("time", np.zeros(50), {"units": "rpm"})
    ds["BldPitch1"] = ("time", np.zeros(50), {"units": "deg"})
    ds["GenTq"] = ("time", np.zeros(50), {"units": "kN-m"})
    with pytest.raises(NotOperatingError, match="not operating"):
        f.run(ds)


def test_step_with_inverse_returns_wind():
    surf = _synthetic_surface()
    inv = TableInverse(surf)
    est = ThrustEstimator(_model(), inverse=inv, forgetting_factor=0.98).fit()
    for _ in range(3000):
        e = est.step(0.3, rotor_speed_rpm=12.0, pitch_deg=5.0)
    om = 12.0 * np.pi / 30
    F_back = surf.thrust(e.wind, om, 5.0)
    assert F_back == pytest.approx(e.thrust, rel=2e-3)


def test_no_warnings_from_a_plain_fit():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ThrustEstimator(_model()).fit()


@pytest.mark.parametrize("sigma", [-1e-3, float("nan")])
def test_negative_or_nan_sensor_noise_is_refused(sigma):
    from towerwind.estimate.tuning import add_sensor_noise

    ds = xr.Dataset({"TTDspFA": ("time", np.zeros(10), {"units": "m"})},
                    coords={"time": np.arange(10) * 0.01})
    with pytest.raises(ConfigurationError, match="sensor noise of 'TTDspFA' must be"):
        add_sensor_noise(ds, ["TTDspFA"], noise={"TTDspFA": sigma})


def test_calibration_low_pass_at_or_above_nyquist_is_the_identity():
    from towerwind.estimate.inverse_aero import _lowpass

    x = np.random.default_rng(0).normal(size=200)
    np.testing.assert_array_equal(_lowpass(x, 0.5, 1.0), x)  # 1 Hz record, 0.5 Hz corner
    assert np.std(_lowpass(x, 0.5, 0.01)) < 0.3 * np.std(x)


def test_an_inverse_of_another_turbine_is_refused():
    # the NREL 5 MW model with the WindPACT C_T surface gave 29.5 m/s for 13.8 m/s, silently
    inv = TableInverse(AeroSurface.from_turbine("windpact-1.5mw"))
    with pytest.raises(ModelError, match="the inverse aerodynamics is for a rotor of 35 m"):
        ThrustEstimator(_model(turbine="nrel-5mw"), inverse=inv).fit()
    ThrustEstimator(_model(turbine="nrel-5mw"),
                    inverse=TableInverse(AeroSurface.from_turbine("nrel-5mw"))).fit()


def test_from_model_applies_the_stored_calibration(tmp_path):
    # towerwind identify tunes rls / augmented and stores the settings with k_T, as the
    # fused estimator's calibration; from_model used to ignore them
    m = _model(turbine="nrel-5mw")
    m = TowerModel(**{**{f: getattr(m, f) for f in ("A", "B", "C", "D", "dt", "output_names",
                                                     "input_scale", "input_offset",
                                                     "output_scale", "output_offset",
                                                     "process_cov", "turbine")},
                      "meta": {"calibration": {"thrust_scale": 0.97,
                                               "rls_settings": {"forgetting_factor": 0.95,
                                                                "process_noise_scale": 0.01}}}})
    p = m.to_json(tmp_path / "tower.json")
    inv = TableInverse(AeroSurface.from_turbine("nrel-5mw"))
    # through model_calibration's checks: this hand-made calibration names no polars, so
    # it reads as one made with the static tables before round 10, and says so
    from towerwind.exceptions import PlausibilityWarning

    with pytest.warns(PlausibilityWarning, match="made with the BEM on 'static tables'"):
        est = ThrustEstimator.from_model(p, method="rls", inverse=inv)
    assert est.forgetting_factor_ == 0.95 and est.inverse.thrust_scale == pytest.approx(0.97)
    own = ThrustEstimator.from_model(p, method="rls", inverse=inv, forgetting_factor=0.99)
    assert own.forgetting_factor_ == 0.99  # what the caller gives wins
    plain = ThrustEstimator.from_model(p, method="rls", inverse=inv, use_calibration=False)
    assert plain.forgetting_factor_ != 0.95 and plain.inverse.thrust_scale == 1.0


def test_a_step_without_rotor_speed_flags_the_missing_input_when_a_wind_is_expected():
    inv = TableInverse(AeroSurface.from_turbine("nrel-5mw"))
    est = ThrustEstimator(_model(turbine="nrel-5mw"), inverse=inv).fit()
    e = est.step(0.3)
    assert math.isfinite(e.thrust) and math.isnan(e.wind) and e.flag == 3
    plain = ThrustEstimator(_model()).fit()  # no inverse: thrust only, nothing missing
    assert plain.step(0.3).flag == 0


def test_the_documented_entry_points_are_importable_where_the_docs_say():
    import towerwind
    from towerwind.estimate import (  # noqa: F401
        estimate_record,
        identify_modal_tower,
        model_calibration,
        tune_thrust_estimator,
    )

    assert callable(towerwind.aero.rotor_loads) and callable(towerwind.sysid.identify_tower)
    with pytest.raises(AttributeError):
        towerwind.no_such_module  # noqa: B018


def test_a_single_method_may_be_named_as_a_string():
    from towerwind.estimate.pipeline import estimate_record

    ds = xr.Dataset({"RotSpeed": ("time", np.zeros(10), {"units": "rpm"})},
                    coords={"time": np.arange(10) * 0.01})
    # "fused" is one method (not the letters): the parked record then says so
    with pytest.raises(NotOperatingError):
        estimate_record(ds, turbine="nrel-5mw", methods="fused")


def test_the_rotor_ekf_step_holds_a_nan_pitch_or_torque():
    from towerwind.estimate import RotorEKF

    ekf = RotorEKF("nrel-5mw").fit(dt=0.01)
    winds = [ekf.step(12.1, 8.0, 43093.0) for _ in range(50)]
    winds.append(ekf.step(12.1, float("nan"), 43093.0))
    winds.append(ekf.step(12.1, 8.0, float("nan")))
    winds += [ekf.step(12.1, 8.0, 43093.0) for _ in range(50)]
    assert np.isfinite(winds).all()  # one NaN used to make every later wind NaN
    fresh = RotorEKF("nrel-5mw").fit(dt=0.01)
    with pytest.raises(Exception, match="NaN before any finite value"):
        fresh.step(12.1, float("nan"), 43093.0)


def test_reset_takes_the_units_of_step_too():
    # step takes rpm and degrees, reset took rad/s and rad only: a controller loop that
    # restarted with its own rpm/deg values started the filter 9.5x too fast
    from towerwind.estimate import FusedEstimator, RotorEKF

    fe = FusedEstimator(_model(), "nrel-5mw").fit()
    fe.reset(rotor_speed=1.2, wind=11.0, pitch=math.radians(3.0))
    a = fe.step(0.1, 11.46, 3.0, 40_000.0)
    fe.reset(rotor_speed_rpm=1.2 * 30 / math.pi, wind=11.0, pitch_deg=3.0)
    assert fe.step(0.1, 11.46, 3.0, 40_000.0) == a
    with pytest.raises(ConfigurationError, match="not both"):
        fe.reset(rotor_speed=1.2, rotor_speed_rpm=11.46)
    ekf = RotorEKF("nrel-5mw").fit(dt=0.05)
    ekf.reset(rotor_speed=1.2, wind=11.0)
    b = ekf.step(11.46, 3.0, 40_000.0)
    ekf.reset(rotor_speed_rpm=1.2 * 30 / math.pi, wind=11.0)
    assert ekf.step(11.46, 3.0, 40_000.0) == b


@pytest.mark.parametrize("initial_wind", [None, 12.0])
def test_rotor_ekf_step_and_run_restart_alike_after_stops(initial_wind):
    # run restarts at each first operating sample; step did not when initial_wind was set,
    # and it counted 0.005 rpm as turning where run counted it as stopped
    from towerwind.estimate import RotorEKF
    from towerwind.io import channel_si, record_from_arrays

    rng = np.random.default_rng(4)
    n = 1200
    t = np.arange(n) * 0.05
    rpm = 12.1 + 0.2 * np.sin(0.3 * t) + 0.02 * rng.standard_normal(n)
    rpm[400:450] = 0.0
    rpm[800:805] = 0.005  # below the 0.0095-rpm threshold of both
    pitch = 4.0 + 0.5 * np.sin(0.1 * t)
    torque = 43.09 + 0.5 * rng.standard_normal(n)  # kN m, HSS
    ds = record_from_arrays(t, {"RotSpeed": rpm, "BldPitch1": pitch, "GenTq": torque},
                            units={"RotSpeed": "rpm", "BldPitch1": "deg", "GenTq": "kN-m"},
                            source="synthetic")
    ekf = RotorEKF("nrel-5mw", initial_wind=initial_wind).fit(ds)
    est = ekf.run(ds)["RtVAvgxh_rotor_est"].values
    qg = channel_si(ds, "GenTq")
    online = RotorEKF("nrel-5mw", initial_wind=initial_wind).fit(ds)
    for k in range(n):
        if rpm[k] * math.pi / 30 > 1e-3:
            assert online.step(rpm[k], pitch[k], qg[k]) == pytest.approx(est[k], rel=1e-9,
                                                                         abs=1e-9), k
        else:
            assert np.isnan(est[k])
            with pytest.raises(NotOperatingError):
                online.step(rpm[k], pitch[k], qg[k])
