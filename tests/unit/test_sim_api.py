"""Public API of towerwind.sim: validation before the run, outputs, sensors, files, CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from towerwind.exceptions import ConfigurationError
from towerwind.io import read_record, write_record
from towerwind.sim import (
    PitchPerturbation,
    SensorConfig,
    SimulationOptions,
    random_binary_signal,
    simulate,
    steady_wind_field,
)
from towerwind.turbine import load_turbine

WP = "windpact-1.5mw"


@pytest.fixture(scope="module")
def short_run():
    """3 s of WindPACT in steady sheared wind with a pitch perturbation and sensors."""
    t = load_turbine(WP)
    field = steady_wind_field(t, 16.0, shear_exponent=0.2)
    return simulate(t, field, duration=3.0, pitch_perturbation=PitchPerturbation(0.5, 0.2, 7),
                    sensors=SensorConfig(noise={"YawBrTAxp": 0.08, "TTDspFA": 0.01},
                                         bias={"TTDspFA": 0.05}, seed=3))


def test_channels_and_units(short_run):
    ds = short_run
    units = {"Wind1VelX": "m/s", "RtVAvgxh": "m/s", "RtAeroFxh": "N", "RtAeroMxh": "N-m",
             "RotThrust": "kN", "RotTorq": "kN-m", "RotSpeed": "rpm", "GenSpeed": "rpm",
             "GenTq": "kN-m", "GenPwr": "kW", "BldPitch1": "deg", "BlPitchC1": "deg",
             "Azimuth": "deg", "TTDspFA": "m", "TTDspSS": "m", "YawBrTAxp": "m/s^2",
             "TwrBsMyt": "kN-m", "RtTSR": "-", "RtAeroCt": "-", "RtAeroCp": "-",
             "OoPDefl1": "m", "RtVAvgxh_true": "m/s", "PitchPerturbation": "deg"}
    for name, u in units.items():
        assert ds[name].attrs["units"] == u, name
    assert ds.time.values[0] == 0.0 and ds.time.values[-1] == pytest.approx(3.0)
    assert ds.attrs["dt"] == pytest.approx(0.01)
    assert ds.attrs["turbine"] == WP
    assert ds.attrs["option_blade_flap"] == 1


def test_power_is_torque_times_speed(short_run):
    ds = short_run
    eta = load_turbine(WP).drivetrain.generator_efficiency
    np.testing.assert_allclose(ds.GenPwr, ds.GenTq * ds.GenSpeed * math.pi / 30 * eta, rtol=1e-12)
    np.testing.assert_allclose(ds.RotPwr, ds.RotTorq * ds.RotSpeed * math.pi / 30, rtol=1e-12)
    np.testing.assert_allclose(ds.GenSpeed, ds.RotSpeed * 87.965, rtol=1e-3)


def test_pitch_demand_carries_the_perturbation(short_run):
    ds = short_run
    p = ds.PitchPerturbation.values
    np.testing.assert_allclose(np.abs(p), 0.5)
    np.testing.assert_allclose(p, random_binary_signal(ds.time.values, 0.5, 0.2, 7))
    # no actuator model: the blade follows the demand within the step
    np.testing.assert_allclose(ds.BldPitch1, ds.BlPitchC1, atol=1e-12)
    jumps = np.abs(np.diff(ds.BlPitchC1.values))
    assert jumps.max() == pytest.approx(1.0, abs=0.05)


def test_sensors_keep_the_truth(short_run):
    ds = short_run
    d = ds.TTDspFA_meas - ds.TTDspFA
    assert float(d.mean()) == pytest.approx(0.05, abs=0.003)
    assert float(d.std()) == pytest.approx(0.01, rel=0.15)
    a = ds.YawBrTAxp_meas - ds.YawBrTAxp
    assert float(a.std()) == pytest.approx(0.08, rel=0.15)
    assert "RotSpeed_meas" not in ds
    with pytest.raises(ConfigurationError, match="NoSuchChannel"):
        from towerwind.sim import apply_sensors

        apply_sensors(ds, SensorConfig(noise={"NoSuchChannel": 1.0}))
    with pytest.raises(ConfigurationError):
        SensorConfig(noise={"TTDspFA": -1.0})


@pytest.mark.parametrize("ext", [".nc", ".parquet"])
def test_round_trip(short_run, tmp_path, ext):
    p = write_record(short_run, tmp_path / f"run{ext}")
    back = read_record(p)
    for name in short_run.data_vars:
        np.testing.assert_array_equal(back[name].values, short_run[name].values)
        assert back[name].attrs["units"] == short_run[name].attrs["units"]
    assert back.attrs["turbine"] == WP


def test_prbs_reproduces_the_reference_signal(openfast_dir):
    f = openfast_dir / "WP1.5MW_U18_PRBS_s2803" / "WP1.5MW_U18_PRBS_s2803_pitch_prbs.txt"
    ref = np.loadtxt(f, skiprows=1)
    t = np.arange(ref.size) * 0.2
    np.testing.assert_array_equal(random_binary_signal(t, 0.5, 0.2, 2803), ref)


def test_unknown_keyword_raises_type_error():
    with pytest.raises(TypeError, match="no_such_option"):
        simulate(WP, 14.0, duration=1.0, no_such_option=3)
    with pytest.raises(TypeError, match="Foo"):
        simulate(WP, 14.0, duration=1.0, initial_conditions={"Foo": 1.0})


def test_time_step_above_the_stability_limit_fails_before_the_run():
    with pytest.raises(ConfigurationError, match=r"stability limit.*generator.*rigid"):
        simulate(WP, 14.0, duration=1.0, dt=0.03)
    ds = simulate(WP, 14.0, duration=0.3, dt=0.03, drivetrain="rigid", blade_flap=False)
    assert ds.sizes["time"] == 11


@pytest.mark.parametrize("u", [2.0, 30.0])
def test_wind_speed_outside_the_operating_range(u):
    with pytest.raises(ConfigurationError, match="operating range"):
        simulate(WP, u, duration=1.0)


def test_parked_turbine_in_storm_wind_is_allowed():
    ds = simulate(WP, 30.0, duration=0.5, parked=True)
    assert float(np.abs(ds.RotSpeed).max()) == 0.0
    assert float(ds.BldPitch1.mean()) == pytest.approx(90.0)


def test_field_not_covering_the_rotor():
    t = load_turbine(WP)
    small = steady_wind_field(t, 14.0, margin=0.5)  # +-17.5 m for a 35 m blade
    with pytest.raises(ConfigurationError, match="tip_radius"):
        simulate(t, small, duration=1.0)


def test_field_too_short_in_time():
    from towerwind.wind import generate_field

    t = load_turbine(WP)
    f = generate_field(mean_wind_speed=14.0, hub_height=t.rotor.hub_height, grid_width=80.0,
                       ny=5, duration=20.0, dt=0.25, turbulence_intensity=0.1, seed=1)
    with pytest.raises(ConfigurationError, match="shorten the duration"):
        simulate(t, f, duration=30.0)


@pytest.mark.parametrize("kw", [{"dt": 0.0}, {"dt": 0.5}, {"aero_coupling": "implicit"},
                                {"tower_potential_flow": True},
                                {"fixed_rotor_speed_rpm": -1.0}])
def test_bad_options(kw):
    with pytest.raises(ConfigurationError):
        SimulationOptions(**kw)


def test_bad_duration_and_perturbation():
    with pytest.raises(ConfigurationError, match="duration"):
        simulate(WP, 14.0, duration=-1.0)
    with pytest.raises(ConfigurationError, match="amplitude"):
        PitchPerturbation(-0.5)
    with pytest.raises(ConfigurationError, match="clock"):
        random_binary_signal([0.0, 1.0], 0.5, 0.0)


def test_cli_simulate(tmp_path):
    from typer.testing import CliRunner

    from towerwind.cli import app

    out = tmp_path / "run.nc"
    r = CliRunner().invoke(app, ["simulate", "--turbine", WP, "--wind-speed", "14", "--ti", "0",
                                 "--duration", "2", "--prbs-pitch", "0.5", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "GenPwr" in r.output and "TTDspFA" in r.output
    ds = read_record(out)
    assert "PitchPerturbation" in ds
    bad = CliRunner().invoke(app, ["simulate", "--wind-speed", "14", "--ti", "-0.1",
                                   "--duration", "2", "--out", str(tmp_path / "x.nc")])
    assert bad.exit_code != 0
    assert isinstance(bad.exception, ConfigurationError)
    assert "--ti" in str(bad.exception)


def test_steady_wind_field_profile():
    t = load_turbine("nrel-5mw")
    f = steady_wind_field(t, 10.0, shear_exponent=0.2)
    assert isinstance(f, xr.Dataset)
    zh = t.rotor.hub_height
    u = f.u.isel(time=0, y=2).values
    np.testing.assert_allclose(u, 10.0 * (f.z.values / zh) ** 0.2)
    with pytest.raises(ConfigurationError):
        steady_wind_field(t, -1.0)
