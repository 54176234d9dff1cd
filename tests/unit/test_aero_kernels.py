"""BEM kernels: numba vs the NumPy/SciPy twin, polar lookup, loss factor, edge states."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from towerwind.aero import _kernels as K
from towerwind.aero import pack_rotor, solve_bem
from towerwind.aero._twin import element_solution_twin, rotor_loads_twin


@pytest.fixture(scope="module")
def wp():
    return pack_rotor("windpact-1.5mw")


@pytest.fixture(scope="module")
def nrel():
    return pack_rotor("nrel-5mw")


def test_kernel_matches_twin_on_random_states(wp):
    rng = np.random.default_rng(20260314)
    for _ in range(150):
        vx = rng.uniform(2.0, 30.0)
        vt = rng.uniform(0.5, 90.0)
        pitch = math.radians(rng.uniform(-5.0, 40.0))
        i = int(rng.integers(0, wp.r.size))
        k = K.element_loads(*wp, vx, vt, pitch, i)
        t = element_solution_twin(wp, vx, vt, pitch, i)
        assert k[6] and t[6]
        scale = np.array([abs(t[0]) + 1.0, abs(t[1]) + 1.0, 1.0, 1.0, 1.0, 1.0])
        np.testing.assert_array_less(np.abs(np.array(k[:6]) - np.array(t[:6])) / scale, 1e-6)


def test_kernel_matches_twin_with_options_off():
    from towerwind.turbine import load_turbine

    t = load_turbine("windpact-1.5mw")
    opts = {"tip_loss": False, "hub_loss": True, "tangential_induction": False,
            "drag_in_axial_induction": False, "drag_in_tangential_induction": True}
    p = pack_rotor(t.replace(aero_options=opts), hub_loss_denominator="local_radius")
    for vx, vt, pitch, i in ((11.0, 40.0, 0.02, 10), (18.0, 20.0, 0.3, 5), (7.0, 60.0, -0.03, 14)):
        k = K.element_loads(*p, vx, vt, pitch, i)
        tw = element_solution_twin(p, vx, vt, pitch, i)
        np.testing.assert_allclose(k[:6], tw[:6], rtol=1e-6, atol=1e-8)
        assert k[3] == 0.0  # no tangential induction


def test_packed_and_unpacked_entry_points_agree(wp):
    a = K.element_loads(*wp, 12.0, 30.0, 0.1, 7)
    b = K.element_loads_packed(wp, 12.0, 30.0, 0.1, 7)
    assert a == b


def test_element_kernel_callable_from_user_njit_loop(wp):
    # The simulator's pattern: 3 blades x all elements inside its own @njit step.
    @njit(cache=False)
    def rotor_step(packed, vx, omega, azimuths, pitch):
        thrust = 0.0
        ok = True
        for b in range(azimuths.size):
            for i in range(packed.r.size):
                vt = omega * packed.r[i] + 1.0 * math.cos(azimuths[b])
                fn, ft, a, ap, phi, alpha, conv = K.element_loads_packed(packed, vx, vt, pitch, i)
                thrust += fn * packed.dr[i]
                ok = ok and conv
        return thrust, ok

    thrust, ok = rotor_step(wp, 12.0, 2.0, np.array([0.0, 2.094, 4.189]), 0.05)
    assert ok and thrust > 0.0


def test_polar_lookup_equals_numpy_interp(wp):
    rng = np.random.default_rng(7)
    for row in range(wp.n_alpha.size):
        n = wp.n_alpha[row]
        tab = wp.alpha_tab[row, :n]
        x = np.concatenate([rng.uniform(-math.pi, math.pi, 400), tab, [-math.pi, math.pi - 1e-12]])
        cl = np.array([K.polar_coefficients(v, row, wp.alpha_tab, wp.cl_tab, wp.cd_tab,
                                            wp.n_alpha)[0] for v in x])
        cd = np.array([K.polar_coefficients(v, row, wp.alpha_tab, wp.cl_tab, wp.cd_tab,
                                            wp.n_alpha)[1] for v in x])
        np.testing.assert_allclose(cl, np.interp(x, tab, wp.cl_tab[row, :n]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(cd, np.interp(x, tab, wp.cd_tab[row, :n]), rtol=0, atol=1e-14)


def test_polar_lookup_wraps_angles(wp):
    row = 1
    for x in (0.3, -2.5, 3.0):
        base = K.polar_coefficients(x, row, wp.alpha_tab, wp.cl_tab, wp.cd_tab, wp.n_alpha)
        for shift in (2 * math.pi, -2 * math.pi, 6 * math.pi):
            got = K.polar_coefficients(x + shift, row, wp.alpha_tab, wp.cl_tab, wp.cd_tab,
                                       wp.n_alpha)
            np.testing.assert_allclose(got, base, atol=1e-12)


def test_loss_factor_limits():
    assert K.loss_factor(0.0, 0.3) == 0.0          # at the tip/hub itself
    assert K.loss_factor(1.5, 0.0) == 1.0          # sin(phi) -> 0
    assert K.loss_factor(-0.1, 0.3) == 0.0         # outside the blade: clamped, not NaN
    f = [K.loss_factor(c, 0.2) for c in np.linspace(0.0, 3.0, 31)]
    assert np.all(np.diff(f) > 0) and 0.999 < f[-1] <= 1.0
    # Prandtl: F = 2/pi acos(exp(-c/sin phi))
    assert K.loss_factor(0.4, 0.5) == pytest.approx(2 / math.pi * math.acos(math.exp(-0.8)))


def test_buhl_induction_is_continuous_at_the_switch():
    for F in np.r_[np.linspace(0.02, 1.0, 50), 1.0 / 3.0]:
        a = K._buhl_induction(F, 2.0 * F / 3.0)
        assert a == pytest.approx(0.4, abs=1e-12)


def test_rotor_kernels_serial_parallel_and_twin_agree(wp):
    lam = np.linspace(3.0, 12.0, 9)
    pitch = np.radians(np.linspace(-2.0, 25.0, 9))
    L, B = np.meshgrid(lam, pitch, indexing="ij")
    om = L * 10.0 / 35.0
    s = solve_bem(wp, 10.0, om, B, parallel=False)
    p = solve_bem(wp, 10.0, om, B, parallel=True)
    np.testing.assert_array_equal(s.thrust, p.thrust)
    np.testing.assert_array_equal(s.torque, p.torque)
    assert s.converged.all()
    for k in ((0, 0), (4, 2), (8, 8)):
        T, Q, ok = rotor_loads_twin(wp, 10.0, om[k], B[k])
        assert ok
        assert s.thrust[k] == pytest.approx(T, rel=1e-7, abs=1.0)
        assert s.torque[k] == pytest.approx(Q, rel=1e-7, abs=10.0)


@pytest.mark.parametrize("name", ["windpact-1.5mw", "nrel-5mw"])
def test_edge_states_are_finite(name):
    p = pack_rotor(name)
    rng = np.random.default_rng(11)
    n = 20000
    vx = rng.uniform(-30, 30, n)
    vt = rng.uniform(-100, 100, n)
    pitch = rng.uniform(-math.pi, math.pi, n)
    vx[:500] = 0.0
    vt[500:1000] = 0.0
    vx[1000:1200] = 0.0
    vt[1000:1200] = 0.0
    vx[1200:1400] = 1e-13
    vt[1400:1600] = -1e-13
    idx = rng.integers(0, p.r.size, n)
    out = [np.empty(n) for _ in range(6)] + [np.empty(n, dtype=np.bool_)]
    K.element_loads_many(*p, vx, vt, pitch, idx, *out)
    for arr in out[:6]:
        assert np.all(np.isfinite(arr))
    zero = (vx == 0.0) & (vt == 0.0)
    assert np.all(out[0][zero] == 0.0) and np.all(out[1][zero] == 0.0) and out[6][zero].all()


def test_nodes_on_tip_and_hub_take_aerodyns_fixed_inductions():
    # OpenFAST blade files put nodes on the hub and the tip, where the Prandtl factor is
    # 0 for every phi; AeroDyn fixes a = 1, a' = 0 there, so the section sees the
    # in-plane flow only (phi = 0, W = vt). Reference loads from that definition.
    from towerwind.aero import effective_airfoils
    from towerwind.turbine import load_turbine

    t = load_turbine("windpact-1.5mw")
    rot = t.rotor
    r = np.concatenate([[rot.hub_radius], rot.radius, [rot.tip_radius]])
    ids = np.concatenate([[rot.airfoil_id[0]], rot.airfoil_id, [rot.airfoil_id[-1]]])
    tw = np.concatenate([[rot.twist_deg[0]], rot.twist_deg, [rot.twist_deg[-1]]])
    ch = np.concatenate([[rot.chord[0]], rot.chord, [rot.chord[-1]]])
    x = np.concatenate([[rot.hub_radius], 0.5 * (r[1:] + r[:-1]), [rot.tip_radius]])
    nodes = t.replace(rotor=rot.replace(radius=r, airfoil_id=ids, twist_deg=tw, chord=ch,
                                        element_length=np.diff(x)))
    p = pack_rotor(nodes)
    om, pitch = 20.46 * math.pi / 30.0, math.radians(11.0)
    for i in (0, r.size - 1):
        vt = om * r[i]
        fn, ft, a, ap, phi, alpha, conv = K.element_loads(*p, 14.0, vt, pitch, i)
        af = effective_airfoils(t)[int(ids[i])]  # the tables the kernel holds
        aoa = -(math.radians(tw[i]) + pitch)
        cl = np.interp(math.degrees(aoa), af.alpha_deg, af.cl)
        cd = np.interp(math.degrees(aoa), af.alpha_deg, af.cd)
        q = 0.5 * t.air_density * vt ** 2 * ch[i]
        assert conv and a == 1.0 and ap == 0.0 and phi == 0.0
        assert alpha == pytest.approx(aoa, abs=1e-12)
        assert fn == pytest.approx(q * cl, rel=1e-9, abs=1e-9)
        assert ft == pytest.approx(-q * cd, rel=1e-9)
    # the interior nodes are solved as before: identical to the 15-element rotor's
    for j in (1, 8, r.size - 2):
        k_nodes = K.element_loads(*p, 14.0, om * r[j], pitch, j)
        k_ref = K.element_loads(*pack_rotor(t), 14.0, om * r[j], pitch, j - 1)
        assert k_nodes == k_ref


def test_parked_rotor_is_continuous_in_vt(wp):
    # Parked, feathered blade in axial wind: vt -> 0 from either side.
    pitch = math.radians(88.0)
    ref = K.element_loads(*wp, 15.0, 0.0, pitch, 9)
    assert ref[6]
    for vt in (1e-6, -1e-6, 1e-3, -1e-3):
        got = K.element_loads(*wp, 15.0, vt, pitch, 9)
        assert got[6]
        assert got[0] == pytest.approx(ref[0], rel=2e-3, abs=0.5)
        assert got[1] == pytest.approx(ref[1], rel=2e-3, abs=0.5)


def test_reversed_axial_flow_mirrors_a_symmetric_section():
    # With a symmetric polar and zero twist/pitch, flow from behind (vx < 0)
    # is the mirror image of flow from the front: fn flips sign, ft does not.
    from towerwind.turbine import Airfoil, load_turbine

    alpha = np.linspace(-180.0, 180.0, 361)
    cl = 1.1 * np.sin(2.0 * np.radians(alpha))
    cd = 0.01 + 1.2 * np.sin(np.radians(alpha)) ** 2
    t = load_turbine("windpact-1.5mw")
    rot = t.rotor.replace(airfoils=(Airfoil("sym", alpha, cl, cd),),
                          airfoil_id=np.zeros(t.rotor.radius.size, dtype=int),
                          twist_deg=np.zeros(t.rotor.radius.size))
    p = pack_rotor(t.replace(rotor=rot))
    for i in (3, 8, 13):
        f = K.element_loads(*p, 9.0, 30.0, 0.0, i)
        b = K.element_loads(*p, -9.0, 30.0, 0.0, i)
        assert f[6] and b[6]
        assert b[0] == pytest.approx(-f[0], rel=1e-9)
        assert b[1] == pytest.approx(f[1], rel=1e-9)
        assert b[2] == pytest.approx(f[2], rel=1e-9, abs=1e-12)
