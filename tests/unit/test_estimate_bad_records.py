"""Records that cannot be right for the turbine or the model are refused, not estimated."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import xarray as xr
from _tower_models import one_mode_tower_model

from towerwind.estimate.pipeline import (
    check_record_plausibility,
    check_scoring_window,
    score,
)
from towerwind.exceptions import InputDataError, PlausibilityWarning
from towerwind.turbine import load_turbine

T5 = load_turbine("nrel-5mw")


_model = one_mode_tower_model


def _record(n=2000, *, rpm=12.1, pitch_deg=8.0, gentq_knm=43.09, defl=0.27, pitch_unit="deg",
            genpwr_kw=None):
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.01
    d = {"RotSpeed": ("time", rpm + 0.1 * rng.normal(size=n), {"units": "rpm"}),
         "BldPitch1": ("time", pitch_deg + 1.0 * rng.normal(size=n), {"units": pitch_unit}),
         "GenTq": ("time", np.full(n, gentq_knm), {"units": "kN-m"}),
         "TTDspFA": ("time", defl + 0.02 * rng.normal(size=n), {"units": "m"})}
    if genpwr_kw is not None:
        d["GenPwr"] = ("time", np.full(n, genpwr_kw), {"units": "kW"})
    return xr.Dataset(d, coords={"time": t}, attrs={"source": "rec.nc"})


def test_a_normal_record_passes():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_record_plausibility(_record(genpwr_kw=5000.0), T5, _model())


@pytest.mark.parametrize("kw, match", [
    ({"rpm": 12.1 * 9.55}, "RotSpeed averages 116 rpm"),  # rad/s read as rpm x 9.55
    ({"gentq_knm": 43.09 * 5}, "GenTq averages 215.* kN m, 5.0x the rated 43.09 kN m"),
    ({"genpwr_kw": 15000.0}, "GenPwr averages 1.5e\\+04 kW, 3.0x the rated 5000 kW"),
    ({"pitch_deg": 400.0}, "BldPitch1 reaches"),
])
def test_another_turbine_or_wrong_units_is_refused(kw, match):
    with pytest.raises(InputDataError, match=match):
        check_record_plausibility(_record(**kw), T5)


def test_pitch_in_radians_labelled_degrees_is_warned():
    ds = _record(pitch_deg=0.14)
    ds["BldPitch1"] = ("time", np.clip(ds["BldPitch1"].values * 0.01, -0.02, 0.2),
                       {"units": "deg"})
    with pytest.warns(PlausibilityWarning, match="pitch in radians but labelled deg"):
        check_record_plausibility(ds, T5)


@pytest.mark.parametrize("defl, match", [(0.27e3, "wrong units"), (-0.27, "opposite sign")])
def test_tower_channel_far_from_the_model_is_refused(defl, match):
    with pytest.raises(InputDataError, match=match):
        check_record_plausibility(_record(defl=defl), T5, _model())


def test_a_constant_tower_channel_is_a_dead_sensor():
    ds = _record()
    ds["TTDspFA"] = ("time", np.zeros(ds.sizes["time"]), {"units": "m"})
    with pytest.raises(InputDataError, match="TTDspFA is constant"):
        check_record_plausibility(ds, T5, _model())


def test_rotor_speed_in_rad_per_s_labelled_rpm_is_refused_by_the_generator_load():
    # 1.27 "rpm" looks like a slow rotor to the rated-speed check; at rated power it is not
    with pytest.raises(InputDataError, match="RotSpeed runs at 1.2. rpm .* GenPwr is at 100% "
                                             "of rated.*rad/s labelled rpm"):
        check_record_plausibility(_record(rpm=12.1 * np.pi / 30, genpwr_kw=5000.0), T5)
    # the same slow rotor idling without load is possible (start-up): not refused
    check_record_plausibility(_record(rpm=12.1 * np.pi / 30, gentq_knm=1.0), T5)


@pytest.mark.parametrize("rot_factor, gen_factor, match", [
    (np.pi / 30, 1.0, "RotSpeed in rad/s labelled rpm"),
    (1.0, np.pi / 30, "GenSpeed in rad/s labelled rpm"),
    (1.0, 0.5, "GenSpeed / RotSpeed is 48.5 .* gearbox ratio 97"),
])
def test_generator_speed_cross_checks_the_rotor_speed(rot_factor, gen_factor, match):
    ds = _record(gentq_knm=1.0)  # no load: only the gearbox ratio can tell
    rpm = ds["RotSpeed"].values.copy()
    ds["RotSpeed"] = ("time", rpm * rot_factor, {"units": "rpm"})
    ds["GenSpeed"] = ("time", rpm * 97.0 * gen_factor, {"units": "rpm"})
    with pytest.raises(InputDataError, match=match):
        check_record_plausibility(ds, T5)
    ds["RotSpeed"] = ("time", rpm, {"units": "rpm"})
    ds["GenSpeed"] = ("time", rpm * 97.0, {"units": "rpm"})
    check_record_plausibility(ds, T5)


def test_a_record_starting_after_t_min_warns_that_the_start_up_is_scored():
    ds = _truth_record(200.0)
    ds = ds.assign_coords(time=ds["time"].values + 100.0)
    with pytest.warns(UserWarning, match="starts at t = 100 s, at or after t_min = 60 s.*"
                                         "pass t_min = 160"):
        check_scoring_window(ds, 60.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_scoring_window(ds, 160.0)
        check_scoring_window(_truth_record(200.0), 60.0)


def _truth_record(seconds):
    n = int(seconds / 0.01) + 1
    t = np.arange(n) * 0.01
    u = 14 + np.sin(0.3 * t)
    return xr.Dataset({"RtVAvgxh": ("time", u, {"units": "m/s"})}, coords={"time": t},
                      attrs={"source": "short.nc"})


def test_an_empty_scored_window_is_refused_up_front():
    with pytest.raises(InputDataError, match="short.nc: the scored window t >= 700 s holds 0 s"):
        check_scoring_window(_truth_record(100.0), 700.0)
    check_scoring_window(_truth_record(100.0).drop_vars("RtVAvgxh"), 700.0)  # nothing to score


def test_a_window_too_short_for_the_low_band_gives_nan_not_an_error():
    ds = _truth_record(90.0)
    out = xr.Dataset({"RtVAvgxh_x_est": ("time", ds["RtVAvgxh"].values + 0.1)},
                     coords={"time": ds["time"].values})
    with pytest.warns(UserWarning, match="too short for coherence_low"):
        res = score(out, ds, t_min=60.0)
    assert np.isnan(res["x"]["coherence_low"]) and np.isfinite(res["x"]["wind_rmse_mps"])


def test_a_short_window_warns_its_low_band_is_indicative():
    ds = _truth_record(200.0)
    out = xr.Dataset({"RtVAvgxh_x_est": ("time", ds["RtVAvgxh"].values + 0.1)},
                     coords={"time": ds["time"].values})
    # 140 s scored: 35-s segments, bins at 1/35, 2/35, 3/35 Hz in 0.02-0.1 Hz
    with pytest.warns(UserWarning, match=r"rests on 3 Welch bin\(s\)"):
        res = score(out, ds, t_min=60.0)
    assert np.isfinite(res["x"]["coherence_low"])


def test_a_steady_anemometer_is_named_not_called_too_short():
    ds = _truth_record(700.0)
    ds["Wind1VelX"] = ("time", np.full(ds.sizes["time"], 11.0), {"units": "m/s"})
    out = xr.Dataset({"RtVAvgxh_x_est": ("time", ds["RtVAvgxh"].values + 0.1)},
                     coords={"time": ds["time"].values})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = score(out, ds, t_min=60.0)
    msgs = [str(w.message) for w in caught]
    assert any(m.startswith("hub_anemometer (Wind1VelX):") and "constant" in m for m in msgs)
    assert not any("too short" in m for m in msgs), msgs
    assert np.isnan(res["hub_anemometer"]["wind_correlation"])
    assert res["hub_anemometer"]["wind_bias_mps"] == pytest.approx(
        11.0 - float(np.mean(ds["RtVAvgxh"].values[ds["time"].values >= 60.0])))


def test_identification_names_a_gap_in_the_channels_it_uses():
    from towerwind.sysid import tower_signals

    n = 3000
    t = np.arange(n) * 0.01
    y = 0.27 + 0.01 * np.sin(t)
    y[2000:2010] = np.nan
    ds = xr.Dataset({"RtAeroFxh": ("time", 4e5 + 1e4 * np.sin(t), {"units": "N"}),
                     "TTDspFA": ("time", y, {"units": "m"}),
                     "TTDspSS": ("time", np.full(n, np.nan), {"units": "m"})},  # unused
                    coords={"time": t}, attrs={"source": "gap.nc"})
    with pytest.raises(InputDataError, match=r"gap.nc: TTDspFA has 10 NaN samples .* t = 20 s"):
        tower_signals(ds, t_min=0.0)
    tower_signals(ds, t_min=0.0, t_max=19.0)  # the stretch before the gap is fine


def test_a_calibration_on_a_record_with_implausible_units_is_refused():
    """The estimate only warns; a calibration would carry the mistake into the model file."""
    from towerwind.estimate.pipeline import calibrate

    ds = _record(pitch_deg=0.14)
    ds["BldPitch1"] = ("time", np.clip(ds["BldPitch1"].values * 0.01, -0.02, 0.2),
                       {"units": "deg"})
    ds["RtVAvgxh"] = ("time", np.full(ds.sizes["time"], 14.0), {"units": "m/s"})
    with pytest.raises(InputDataError, match="calibration refused: .*pitch in radians"):
        calibrate(None, ds, turbine=T5, t_min=0.0)


def test_a_torque_in_kilonewton_metres_labelled_newton_metres_is_refused():
    # 1000x too small a generator torque looks like a light load; against the power it is
    # a units error (through the CLI it gave 6.8 m/s RMSE, silently)
    ds = _record(genpwr_kw=5000.0)
    ds["GenTq"] = ("time", ds["GenTq"].values, {"units": "Nm"})  # kN m values
    with pytest.raises(InputDataError, match="GenTq is in other units than its label says"):
        check_record_plausibility(ds, T5)
    ds = ds.drop_vars("GenPwr")  # no power to compare with: the rotor near rated tells
    with pytest.warns(PlausibilityWarning, match="kN m labelled N m"):
        check_record_plausibility(ds, T5)
    ds = _record(genpwr_kw=5000.0)
    ds["GenPwr"] = ("time", ds["GenPwr"].values, {"units": "W"})  # kW values
    with pytest.raises(InputDataError, match="GenPwr is .*GenPwr is in other units"):
        check_record_plausibility(ds, T5)


def _with_truth(**kw):
    ds = _record(genpwr_kw=5000.0, **kw)
    n = ds.sizes["time"]
    ok = {"RtAeroFxh": (462e3, "N"), "RtAeroMxh": (4.13e6, "N-m"), "Wind1VelX": (14.0, "m/s"),
          "RtVAvgxh": (14.0, "m/s")}
    for k, (v, u) in ok.items():
        ds[k] = ("time", np.full(n, v), {"units": u})
    return ds


@pytest.mark.parametrize("name, values, unit, match", [
    ("RtAeroFxh", 462.0, "N", "RtAeroFxh averages 462 N.*kN labelled N"),
    ("RtAeroFxh", 4.62e8, "N", "RtAeroFxh averages"),
    ("RtAeroMxh", 4.13e9, "N-m", "RtAeroMxh averages 4.13e\\+09 N m.*N m labelled kN m"),
    ("Wind1VelX", 14.0 * 3.6, "m/s", "over twice the cut-out"),
])
def test_truth_channels_in_the_wrong_units_are_refused(name, values, unit, match):
    # they only score the estimates, but scored in the wrong units the scores are nonsense
    # (a thrust in kN labelled N gave a thrust error of 101 031 %)
    ds = _with_truth()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_record_plausibility(ds, T5)
    ds[name] = ("time", np.full(ds.sizes["time"], values), {"units": unit})
    with pytest.raises(InputDataError, match=match):
        check_record_plausibility(ds, T5)


@pytest.mark.parametrize("name, values, unit, match", [
    ("RtAeroMxh", 4130.0, "N-m", "RtAeroMxh averages 4130 N m .*kN m labelled N m"),
    ("RtVAvgxh", 14.0 / 3.6, "m/s", "Wind1VelX is 3.6x RtVAvgxh"),
])
def test_truth_channels_that_may_be_legitimate_are_only_warned(name, values, unit, match):
    # a tiny torque can be real (a free-wheeling rotor) and a hub/disk ratio can be a yaw
    # error: warned, and only near rated speed / near the km/h factor
    ds = _with_truth()
    ds[name] = ("time", np.full(ds.sizes["time"], values), {"units": unit})
    with pytest.warns(UserWarning, match=match):
        check_record_plausibility(ds, T5)


def test_legitimate_light_loads_and_yaw_are_not_refused():
    # region 1.5 at cut-in (6.9 rpm, 53 kN m aero torque), a free-wheeling WindPACT at
    # 3 m/s (640 N m), a rotor yawed 70 deg (hub wind cos 70 = 0.34x the disk average)
    ds = _with_truth(rpm=6.9, gentq_knm=1.0)
    ds = ds.drop_vars("GenPwr")
    ds["RtAeroMxh"] = ("time", np.full(ds.sizes["time"], 5.3e4), {"units": "N-m"})
    ds["RtAeroFxh"] = ("time", np.full(ds.sizes["time"], 5.5e4), {"units": "N"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_record_plausibility(ds, T5)
    wp = load_turbine("windpact-1.5mw")
    ds = _with_truth(rpm=11.66, gentq_knm=0.0).drop_vars("GenPwr")
    ds["RtAeroMxh"] = ("time", np.full(ds.sizes["time"], 640.0), {"units": "N-m"})
    ds["RtAeroFxh"] = ("time", np.full(ds.sizes["time"], 1.7e4), {"units": "N"})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_record_plausibility(ds, wp)
    ds = _with_truth()
    ds["Wind1VelX"] = ds["Wind1VelX"] * np.cos(np.radians(70.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_record_plausibility(ds, T5)


def test_truth_loads_of_a_parked_rotor_are_not_bounded():
    ds = _record(rpm=0.0, gentq_knm=0.0, genpwr_kw=0.0)
    ds["RtAeroFxh"] = ("time", np.full(ds.sizes["time"], 2.0e3), {"units": "N"})
    ds["Wind1VelX"] = ("time", np.full(ds.sizes["time"], 60.0), {"units": "m/s"})  # a storm
    check_record_plausibility(ds, T5)


def test_a_tower_level_of_an_idling_rotor_is_not_a_units_error():
    # 3 % of the identification record's level and 4 % of its motion on a rotor at 1 rpm
    ds = _record(rpm=1.0, gentq_knm=0.0)
    ds["TTDspFA"] = ("time", 0.03 * 0.27 + 0.04 * 0.05 * np.sin(np.arange(ds.sizes["time"])),
                     {"units": "m"})
    check_record_plausibility(ds, T5, _model())


def test_a_tower_channel_a_thousand_times_too_small_is_refused():
    ds = _record()
    ds["TTDspFA"] = ("time", ds["TTDspFA"].values, {"units": "mm"})  # m values
    with pytest.raises(InputDataError, match="TTDspFA averages .*m labelled mm"):
        check_record_plausibility(ds, T5, _model())
