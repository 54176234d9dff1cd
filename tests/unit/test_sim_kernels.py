"""Simulator kernels: rotor kinematics and loads against the steady BEM, small solvers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerwind.aero import pack_rotor, solve_bem
from towerwind.sim import _kernels as K
from towerwind.sim.simulator import SimulationOptions, _Setup, steady_wind_field
from towerwind.turbine import load_turbine


def _setup(turbine, u, **kw):
    return _Setup(turbine, steady_wind_field(turbine, u), SimulationOptions(**kw), None)


@pytest.fixture(scope="module")
def flat_rotor():
    """WindPACT with no tilt (no in-plane wind): every element sees the same inflow."""
    t = load_turbine("windpact-1.5mw")
    return t.replace(rotor=t.rotor.replace(shaft_tilt_deg=0.0))


def _loads(setup, q, qd, pitch, t=0.0):
    n = setup.model.n_dof
    Qa = np.zeros(n)
    res = np.zeros(12)
    K.rotor_aero(t, q, qd, pitch, setup.ps, setup.pw, setup.pr, Qa, res)
    return Qa, res


def test_rotor_loads_equal_steady_bem_for_uniform_axial_inflow(flat_rotor):
    s = _setup(flat_rotor, 14.0)
    n = s.model.n_dof
    om = 20.463 * math.pi / 30
    qd = np.zeros(n)
    qd[s.model.rotor_idx] = om
    pitch = math.radians(12.0)
    for az in (0.0, 0.4, 1.9):
        q = np.zeros(n)
        q[s.model.rotor_idx] = az
        Qa, res = _loads(s, q, qd, pitch)
        ref = solve_bem(pack_rotor(flat_rotor), 14.0, om, pitch)
        assert res[0] == pytest.approx(float(ref.thrust), rel=1e-9)
        assert res[1] == pytest.approx(float(ref.torque), rel=1e-9)
        assert res[8] == pytest.approx(14.0, rel=1e-12)   # RtVAvgxh of still structure
        # virtual work: fore-aft modes see the thrust at the apex height (no tilt moment)
        m = s.model
        for i in m.fa_idx:
            assert Qa[i] == pytest.approx(m.fa_top[i] * res[0] + m.fa_slope[i] * m.apex[2]
                                          * res[0], rel=1e-9)
        assert Qa[m.rotor_idx] == pytest.approx(res[1], rel=1e-12)
        assert abs(res[10]) < 1e-6 * res[0]              # no aerodynamic tilt moment


def test_tower_velocity_is_subtracted_from_the_inflow(flat_rotor):
    """Aerodynamic damping: a tower top moving downwind at v sees the wind U - v."""
    s = _setup(flat_rotor, 14.0, tower_fa_modes=1, tower_ss_modes=0, blade_flap=False)
    m = s.model
    n = m.n_dof
    om = 2.1
    v = 0.4
    qd = np.zeros(n)
    qd[m.rotor_idx] = om
    qd[m.fa_idx[0]] = v / m.fa_top[m.fa_idx[0]]
    q = np.zeros(n)
    pitch = math.radians(10.0)
    # remove the tilt rate of the mode so that every element moves at v
    s2 = s.ps._replace(fa_slope=np.zeros(n))
    Qa = np.zeros(n)
    res = np.zeros(12)
    K.rotor_aero(0.0, q, qd, pitch, s2, s.pw, s.pr, Qa, res)
    ref = solve_bem(pack_rotor(flat_rotor), 14.0 - v, om, pitch)
    assert res[0] == pytest.approx(float(ref.thrust), rel=1e-9)
    assert res[8] == pytest.approx(14.0 - v, rel=1e-12)


def test_flap_velocity_reduces_the_thrust(flat_rotor):
    s = _setup(flat_rotor, 14.0)
    m = s.model
    n = m.n_dof
    q = np.zeros(n)
    qd = np.zeros(n)
    qd[m.rotor_idx] = 2.1
    _, r0 = _loads(s, q, qd, 0.2)
    qd[m.flap_idx] = 0.5  # all tips moving downwind
    Qa, r1 = _loads(s, q, qd, 0.2)
    assert r1[0] < r0[0]
    assert r1[8] < 14.0
    # the flap generalised force is the out-of-plane load weighted by the mode shape
    assert np.all(Qa[m.flap_idx] > 0) and np.allclose(Qa[m.flap_idx], Qa[m.flap_idx[0]])


def test_tilted_rotor_thrust_close_to_axial_component():
    t = load_turbine("windpact-1.5mw")
    s = _setup(t, 14.0)
    n = s.model.n_dof
    om = 20.463 * math.pi / 30
    Qa = np.zeros(n)
    res = np.zeros(12)
    K.averaged_loads(np.zeros(n), math.radians(12.0), om, s.ps, s.pw, s.pr, 12, 0.0, Qa, res)
    ref = solve_bem(pack_rotor(t), 14.0 * math.cos(math.radians(5.0)), om, math.radians(12.0))
    # the in-plane wind of the tilt averages out to second order
    assert res[0] == pytest.approx(float(ref.thrust), rel=0.01)


def test_cholesky_solver_matches_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 3, 8):
        a = rng.standard_normal((n, n))
        A = a @ a.T + n * np.eye(n)
        b = rng.standard_normal(n)
        x = np.zeros(n)
        K._chol_solve(A.copy(), b.copy(), x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)


def test_frozen_turbulence_convects_with_the_mean_wind():
    from towerwind.wind import generate_field

    f = generate_field(mean_wind_speed=12.0, hub_height=90.0, grid_width=40.0, ny=5,
                       duration=40.0, dt=0.25, turbulence_intensity=0.1, seed=4)
    t = load_turbine("nrel-5mw")
    s = _Setup(t, f, SimulationOptions(aerodynamics=False), None)
    u_up = K.wind_at(s.pw, 20.0, -6.0, 3.0, 92.0)
    u_0 = K.wind_at(s.pw, 20.0 + 6.0 / 12.0, 0.0, 3.0, 92.0)
    np.testing.assert_allclose(u_up, u_0, rtol=1e-12)
    from towerwind.wind import sample_field

    ref = sample_field(f, 20.5, 3.0, 92.0, components="uvw")
    assert u_0[0] == pytest.approx(float(ref.u.values.ravel()[0]), rel=1e-6)
