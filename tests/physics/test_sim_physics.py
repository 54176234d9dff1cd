"""Physical limits and balances of the simulator (no reference code needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from towerwind.sim import PitchPerturbation, simulate, steady_wind_field
from towerwind.turbine import load_turbine

WP = "windpact-1.5mw"


@pytest.fixture(scope="module")
def sheared_fixed_speed():
    """Steady sheared wind, rotor at a fixed speed, fixed pitch: a periodic steady state."""
    t = load_turbine(WP)
    field = steady_wind_field(t, 14.0, shear_exponent=0.2)
    ds = simulate(t, field, duration=50.0, fixed_rotor_speed_rpm=20.463, fixed_pitch_deg=12.5,
                  tower_ss_modes=0)
    return ds.sel(time=slice(30.0, None))


def test_steady_wind_outputs_are_periodic_at_1p_and_3p(sheared_fixed_speed):
    ds = sheared_fixed_speed
    period = 60.0 / 20.463
    n = int(round(period / 0.01))
    k3 = int(round(period / 3 / 0.01))
    thrust = ds.RtAeroFxh.values
    oop = ds.OoPDefl1.values
    # 3-bladed rotor in shear: the thrust repeats every third of a revolution, the blade
    # load every revolution (to the 0.01-s sampling of the period)
    assert np.ptp(thrust) > 100.0  # there is a 3P ripple
    tol3 = 0.03 * np.ptp(thrust)
    assert np.max(np.abs(thrust[k3:] - thrust[:-k3])) < tol3
    tol1 = 0.03 * np.ptp(oop)
    assert np.ptp(oop) > 1e-3
    assert np.max(np.abs(oop[n:] - oop[:-n])) < tol1
    f, p = welch(thrust - thrust.mean(), fs=100.0, nperseg=2000)
    assert f[np.argmax(p)] == pytest.approx(3 * 20.463 / 60, rel=0.03)


def test_aerodynamic_power_balances_generator_power(sheared_fixed_speed):
    ds = sheared_fixed_speed
    t = load_turbine(WP)
    p_aero = float((ds.RtAeroMxh * ds.RotSpeed * math.pi / 30).mean())
    p_gen = float(ds.GenPwr.mean()) * 1e3 / t.drivetrain.generator_efficiency
    # fixed speed: the generator absorbs exactly the aerodynamic power (no net storage)
    assert p_gen == pytest.approx(p_aero, rel=1e-3)


def test_closed_loop_energy_balance():
    """Regulated run: mean shaft power = mean aerodynamic power (drivetrain stores nothing)."""
    ds = simulate(WP, 16.0, duration=40.0).sel(time=slice(10.0, None))
    p_aero = float((ds.RtAeroMxh * ds.RotSpeed * math.pi / 30).mean())
    p_shaft = float((ds.RotTorq * ds.RotSpeed * math.pi / 30).mean()) * 1e3
    p_gen = float((ds.GenTq * ds.GenSpeed * math.pi / 30).mean()) * 1e3
    assert p_shaft == pytest.approx(p_aero, rel=2e-3)
    assert p_gen == pytest.approx(p_aero, rel=2e-3)
    assert float(ds.GenPwr.mean()) == pytest.approx(1500.0, rel=0.005)


def test_rotor_weight_along_the_tilted_shaft():
    """RotThrust (shaft force) - RtAeroFxh = rotor weight x sin(tilt) in steady operation."""
    t = load_turbine(WP)
    ds = simulate(t, 14.0, duration=20.0, blade_flap=False).sel(time=slice(5.0, None))
    w = t.rotor_mass * 9.80665 * math.sin(math.radians(t.rotor.shaft_tilt_deg))
    diff = float((ds.RotThrust * 1e3 - ds.RtAeroFxh).mean())
    assert diff == pytest.approx(w, rel=0.02)


def test_static_tower_deflection_from_thrust():
    """Steady state: the tower-base moment balances thrust x height plus the top weights."""
    t = load_turbine(WP)
    ds = simulate(t, 18.0, duration=20.0).sel(time=slice(5.0, None)).mean()
    arm = t.rotor.hub_height
    moment_thrust = float(ds.RtAeroFxh) * arm
    assert float(ds.TwrBsMyt) * 1e3 == pytest.approx(moment_thrust, rel=0.10)


def test_pitch_perturbation_excites_the_tower():
    """Thesis 3.5.2 / README 3.3: a +-0.5 deg random binary pitch signal raises the tower motion."""
    t = load_turbine(WP)
    field = steady_wind_field(t, 18.0, shear_exponent=0.2)
    base = simulate(t, field, duration=60.0).sel(time=slice(10.0, None))
    pert = simulate(t, field, duration=60.0,
                    pitch_perturbation=PitchPerturbation(0.5, 0.2, seed=2803)
                    ).sel(time=slice(10.0, None))
    assert float(pert.TTDspFA.std()) > 3 * float(base.TTDspFA.std())
    assert float(pert.YawBrTAxp.std()) > 3 * float(base.YawBrTAxp.std())
    # means stay (the perturbation has zero mean), README 3.3
    assert float(pert.GenPwr.mean()) == pytest.approx(float(base.GenPwr.mean()), rel=0.01)
    assert float(pert.TTDspFA.mean()) == pytest.approx(float(base.TTDspFA.mean()), rel=0.02)


def test_tower_potential_flow_adds_a_3p_dip():
    """Blades passing in front of the tower see less wind (AeroDyn TwrPotent = 1)."""
    t = load_turbine("nrel-5mw")
    diam = ([0.0, 87.6], [6.0, 3.87])
    kw = dict(duration=20.0, fixed_rotor_speed_rpm=12.1, fixed_pitch_deg=8.0, tower_ss_modes=0,
              blade_flap=False)
    off = simulate(t, 14.0, **kw).sel(time=slice(5.0, None))
    on = simulate(t, 14.0, tower_potential_flow=True, tower_diameter=diam,
                  **kw).sel(time=slice(5.0, None))
    assert float(on.RtAeroFxh.mean()) < float(off.RtAeroFxh.mean())
    assert np.ptp(on.RtAeroFxh.values) > 3 * np.ptp(off.RtAeroFxh.values)
    f, p = welch(on.RtAeroFxh.values - on.RtAeroFxh.values.mean(), fs=100.0, nperseg=1024)
    assert f[np.argmax(p)] == pytest.approx(3 * 12.1 / 60, rel=0.05)


def test_aero_coupling_per_stage_agrees_with_the_extrapolation():
    """One BEM solve per step (extrapolated loads) vs four (per RK4 stage)."""
    from towerwind.wind import generate_field

    t = load_turbine(WP)
    f = generate_field(mean_wind_speed=14.0, hub_height=t.rotor.hub_height, grid_width=80.0,
                       ny=7, duration=40.0, dt=0.1, turbulence_intensity=0.15, seed=5)
    a = simulate(t, f, duration=25.0)
    b = simulate(t, f, duration=25.0, aero_coupling="stages")
    for ch in ("TTDspFA", "RtAeroFxh", "RotSpeed", "OoPDefl1"):
        err = float(np.abs(a[ch] - b[ch]).max())
        assert err < 0.01 * float(np.abs(b[ch]).max() + np.ptp(b[ch].values)), ch


def test_steady_state_of_a_prebent_rotor_is_its_bem():
    # uniform steady wind on an untilted, coned, prebent rotor at fixed speed and pitch:
    # the simulator's mean loads are the steady BEM's. Its blade geometry had left the
    # precurve out of the element radius (thrust +0.27 %, torque -0.20 % on this rotor)
    from towerwind.aero import rotor_loads

    t = load_turbine(WP)
    rot = t.rotor
    bent = t.replace(rotor=rot.replace(precurve=-0.003 * (rot.radius - rot.hub_radius) ** 2,
                                       shaft_tilt_deg=0.0, precone_deg=-3.0))
    field = steady_wind_field(bent, 12.0, shear_exponent=0.0)
    ds = simulate(bent, field, duration=40.0, fixed_rotor_speed_rpm=20.463, fixed_pitch_deg=3.0,
                  tower_ss_modes=0).sel(time=slice(20.0, None))
    b = rotor_loads(bent, 12.0, 20.463, 3.0)
    assert float(ds.RtAeroFxh.mean()) == pytest.approx(float(b.thrust), rel=2e-5)
    assert float(ds.RtAeroMxh.mean()) == pytest.approx(float(b.torque), rel=2e-5)
