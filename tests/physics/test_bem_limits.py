"""Analytic limits of the steady BEM: actuator disk, Betz, Buhl continuity, losses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerwind.aero import _kernels as K
from towerwind.aero import coefficient_surface, element_loads, pack_rotor, rotor_loads
from towerwind.turbine import Airfoil, load_turbine

BETZ = 16.0 / 27.0


def _thin_airfoil() -> Airfoil:
    """Drag-free airfoil, c_l = 2 pi alpha up to 0.3 rad (then falling), c_d = 0."""
    alpha = np.linspace(-180.0, 180.0, 3601)
    a = np.radians(alpha)
    cl = np.where(np.abs(a) <= 0.3, 2 * np.pi * a, 2 * np.pi * 0.3 * np.sign(a) * np.cos(a))
    return Airfoil("thin", alpha, cl, np.zeros_like(alpha))


def _ideal_rotor(a: float, tsr: float, *, n: int = 400, hub_fraction: float = 0.05):
    """Blade designed for uniform axial induction ``a`` at ``tsr`` (no drag, no losses).

    Lift-only elements satisfy a'(1 + a') lambda_r^2 = a (1 - a); the chord follows
    from sigma' c_l cos(phi) / (4 sin^2 phi) = a / (1 - a) at a design alpha of 4 deg.
    """
    base = load_turbine("windpact-1.5mw")
    R = 35.0
    edges = np.linspace(hub_fraction * R, R, n + 1)
    r = 0.5 * (edges[1:] + edges[:-1])
    lam_r = tsr * r / R
    ap = 0.5 * (-1.0 + np.sqrt(1.0 + 4.0 * a * (1.0 - a) / lam_r**2))
    phi = np.arctan((1.0 - a) / (lam_r * (1.0 + ap)))
    alpha_d = math.radians(4.0)
    cl = 2 * np.pi * alpha_d
    sigma = 4.0 * np.sin(phi) ** 2 * (a / (1.0 - a)) / (cl * np.cos(phi))
    chord = 2 * np.pi * r * sigma / 3.0
    rot = base.rotor.replace(
        hub_radius=hub_fraction * R, radius=r, chord=chord,
        twist_deg=np.degrees(phi - alpha_d), airfoil_id=np.zeros(n, dtype=int),
        airfoils=(_thin_airfoil(),), element_length=np.diff(edges), precone_deg=0.0)
    opts = {"tip_loss": False, "hub_loss": False, "tangential_induction": True,
            "drag_in_axial_induction": True, "drag_in_tangential_induction": True}
    return base.replace(rotor=rot, aero_options=opts), ap


@pytest.mark.parametrize(("a", "tsr"), [(0.05, 8.0), (0.1, 10.0), (0.2, 12.0)])
def test_lightly_loaded_ideal_rotor_approaches_actuator_disk(a, tsr):
    t, ap = _ideal_rotor(a, tsr)
    u = 10.0
    ds = rotor_loads(t, u, tsr * u / 35.0 * 30.0 / math.pi, 0.0, per_element=True)
    assert bool(ds.converged)
    np.testing.assert_allclose(ds.a.values, a, atol=1e-6)
    xh2 = 0.05**2
    # momentum theory over the annuli the blade covers
    assert float(ds.CT) == pytest.approx(4 * a * (1 - a) * (1 - xh2), rel=1e-6)
    # C_P = 4a(1-a)^2 / (1 + a'), which tends to the actuator-disk value as a' -> 0
    cp_ad = 4 * a * (1 - a) ** 2 * (1 - xh2)
    assert float(ds.CP) < cp_ad
    assert float(ds.CP) == pytest.approx(cp_ad, rel=2 * ap.max())


def test_ideal_rotor_at_betz_induction_stays_below_betz():
    for tsr in (6.0, 10.0, 16.0):
        t, _ = _ideal_rotor(1.0 / 3.0, tsr, hub_fraction=0.01)
        cp = float(rotor_loads(t, 10.0, tsr * 10.0 / 35.0 * 30 / math.pi, 0.0).CP)
        assert cp < BETZ
    assert cp > 0.98 * BETZ   # approached at high tip-speed ratio


@pytest.mark.parametrize("name", ["windpact-1.5mw", "nrel-5mw"])
def test_power_coefficient_never_exceeds_betz(name):
    s = coefficient_surface(name, np.linspace(2, 14, 40), np.linspace(-2, 30, 40))
    assert bool(s.converged.all())
    assert float(s.CP.max()) < BETZ
    assert float(s.CP.max()) > 0.4      # a real rotor, not a degenerate one


def test_thrust_changes_sign_at_high_pitch_and_tip_speed_ratio():
    lam = np.linspace(2, 14, 61)
    s = coefficient_surface("windpact-1.5mw", lam, [0.0, 30.0])
    ct0 = s.CT.sel(pitch=0.0).values
    ct30 = s.CT.sel(pitch=30.0).values
    assert np.all(ct0 > 0)
    assert ct30[0] > 0 and ct30[-1] < 0          # drag-driven at low TSR, negative lift at high
    assert np.count_nonzero(np.diff(np.sign(ct30))) == 1
    # feathered and parked: only drag, thrust downwind
    parked = rotor_loads("windpact-1.5mw", 20.0, 0.0, 90.0)
    assert bool(parked.converged) and float(parked.thrust) > 0


def test_buhl_branch_solves_its_own_thrust_curve_and_is_continuous():
    for F in (1.0, 0.7, 1.0 / 3.0, 0.1):
        k = np.r_[np.linspace(2 / 3 + 1e-9, 5.0, 200), 50.0, 1e4]
        a = np.array([K._buhl_induction(F, F * kk) for kk in k])
        ct_blade = 4 * F * k * (1 - a) ** 2
        ct_buhl = 8 / 9 + (4 * F - 40 / 9) * a + (50 / 9 - 4 * F) * a**2
        np.testing.assert_allclose(ct_blade, ct_buhl, rtol=1e-10)
        assert np.all(np.diff(a) > 0) and a[-1] < 1.0
        # value and slope of C_T(a) match momentum theory at a = 0.4
        assert 4 * F * 0.4 * 0.6 == pytest.approx(0.96 * F)
        assert (4 * F - 40 / 9) + 2 * (50 / 9 - 4 * F) * 0.4 == pytest.approx(4 * F * (1 - 0.8))
        # no jump of a(k) across the switch k = 2/3
        below = (2 / 3 - 1e-9) / (1 + 2 / 3 - 1e-9)
        assert a[0] - below == pytest.approx(0.0, abs=1e-8)


def test_induction_is_continuous_through_the_high_induction_switch():
    lam = np.linspace(6.0, 14.0, 801)
    ds = rotor_loads("windpact-1.5mw", 10.0, lam * 10 / 35 * 30 / math.pi, -2.0,
                     per_element=True)
    a = ds.a.values
    assert ds.converged.all()
    crossed = np.any((a[:-1] < 0.4) & (a[1:] >= 0.4), axis=0)
    assert crossed.sum() >= 3                  # several elements go through a = 0.4
    assert np.abs(np.diff(a, axis=0)).max() < 5e-3
    assert np.abs(np.diff(ds.CT.values)).max() < 5e-3


def test_symmetric_polar_gives_no_lift_at_zero_alpha():
    alpha = np.linspace(-180.0, 180.0, 73)
    cl = 1.2 * np.sin(2 * np.radians(alpha))
    cd = 0.008 + np.sin(np.radians(alpha)) ** 2
    af = Airfoil("sym", alpha, cl, cd)
    t = load_turbine("windpact-1.5mw")
    n = t.rotor.radius.size
    rot = t.rotor.replace(airfoils=(af,), airfoil_id=np.zeros(n, dtype=int),
                          twist_deg=np.zeros(n))
    ts = t.replace(rotor=rot, aero_options={"drag_in_axial_induction": False})
    p = pack_rotor(ts)
    for x in (0.0, 0.1, 0.5, 2.0):
        cl0, cd0 = K.polar_coefficients(x, 0, p.alpha_tab, p.cl_tab, p.cd_tab, p.n_alpha)
        cl1, cd1 = K.polar_coefficients(-x, 0, p.alpha_tab, p.cl_tab, p.cd_tab, p.n_alpha)
        assert cl1 == pytest.approx(-cl0, abs=1e-15) and cd1 == pytest.approx(cd0)
    # parked, feathered (alpha = 0 at phi = 90 deg): pure drag, no torque, no induction
    ds = element_loads(ts, 12.0, 0.0, 90.0)
    assert ds.converged.all()
    np.testing.assert_allclose(ds.alpha.values, 0.0, atol=1e-7)
    np.testing.assert_allclose(ds.ft.values, 0.0, atol=1e-9)
    np.testing.assert_allclose(ds.a.values, 0.0, atol=1e-12)
    np.testing.assert_allclose(ds.fn.values, 0.5 * 1.225 * 12.0**2 * rot.chord * 0.008,
                               rtol=1e-9)


def test_tip_loss_drives_the_driving_force_to_zero_at_the_tip():
    t = load_turbine("windpact-1.5mw")
    R = t.rotor.tip_radius
    r = np.r_[25.0, R * (1 - 10.0 ** -np.arange(1, 9))]
    n = r.size
    rot = t.rotor.replace(radius=r, chord=np.full(n, 1.2), twist_deg=np.zeros(n),
                          airfoil_id=np.full(n, 3), element_length=np.full(n, 0.01))
    ds = rotor_loads(t.replace(rotor=rot), 10.0, 20.0, 2.0, per_element=True)
    assert ds.element_converged.all()
    ft = ds.ft.values
    assert np.all(np.diff(ft) < 0) and ft[-1] < 0.05 * ft[0]
    # F itself at the station: B (R - r) / (2 r) -> 0
    p = pack_rotor(t.replace(rotor=rot))
    consts = 3 * (p.tip_radius - p.r) / (2 * p.r)
    F = np.array([K.loss_factor(c, 0.1) for c in consts])
    assert np.all(np.diff(F) < 0) and F[-1] < 1e-3 and K.loss_factor(0.0, 0.1) == 0.0
    # without tip loss the outermost element keeps its load
    ds_off = rotor_loads(t.replace(rotor=rot, aero_options={"tip_loss": False}), 10.0, 20.0,
                         2.0, per_element=True)
    assert float(ds_off.ft[-1]) > 0.5 * float(ds_off.ft[0])


def test_hub_loss_switch_and_form():
    from towerwind.aero import solve_bem

    t = load_turbine("windpact-1.5mw")
    off = t.replace(aero_options={**t.aero_options, "hub_loss": False})
    om = 18.0 * math.pi / 30
    res = {}
    for key, turb, form in (("off", off, "hub_radius"), ("hub", t, "hub_radius"),
                            ("local", t, "local_radius")):
        res[key] = solve_bem(pack_rotor(turb, hub_loss_denominator=form), 10.0, om, 0.0,
                             store_elements=True)
    ft = {k: v.ft for k, v in res.items()}
    # exponent over R_hub: F_hub ~ 1 from the second station on
    np.testing.assert_allclose(ft["hub"][1:], ft["off"][1:], rtol=2e-3)
    # exponent over r (thesis eq 2.27): a visible loss next to the hub, fading outwards
    rel = np.abs(ft["local"] / ft["off"] - 1)[1:]
    assert rel[0] > 0.03 and rel[1] > 0.03
    assert rel[-1] < 1e-6 < rel[0]
