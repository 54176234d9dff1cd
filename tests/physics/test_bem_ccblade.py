"""Against the stored CCBlade reference on the thesis WindPACT blade.

``reference/ccblade_windpact15.json``: CCBlade (wisdem 4.2.9), tip and hub loss,
wake rotation, drag in the induction, rho = 1.225. Two differences to our
defaults are by construction, not physics: CCBlade integrates with the
trapezoidal rule closed by zero load at hub and tip (our ``quadrature=
"trapezoid"``), and it fits smoothing splines through the polars (cubic, s =
0.01 on c_l and 0.001 on c_d, a published property of its ``CCAirfoil``).
With both reproduced, the surface must agree to solver tolerance; with the
thesis tables interpolated linearly (our model) the remaining differences are
the spline's.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.interpolate import RectBivariateSpline

from towerwind.aero import rotor_loads
from towerwind.turbine import Airfoil, load_turbine


@pytest.fixture(scope="module")
def ref(shared_data):
    with open(shared_data / "reference" / "ccblade_windpact15.json") as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def grid(ref):
    s = ref["surface"]
    lam = np.asarray(s["tsr"])
    beta = np.asarray(s["pitch_deg"])
    L, B = np.meshgrid(lam, beta, indexing="ij")
    return L, B, np.asarray(s["CT"]), np.asarray(s["CP"])


def _static_polars():
    # CCBlade ran the static tables; the built-in turbine's default polar is the steady
    # state of AeroDyn's unsteady airfoil model (docs/aero.md), so switch it off here.
    t = load_turbine("windpact-1.5mw")
    return t.replace(aero_options={**t.aero_options, "unsteady_steady_state": False})


def _surface(turbine, L, B, u=10.0):
    rpm = L * u / turbine.rotor.tip_radius * 30 / np.pi
    return rotor_loads(turbine, u, rpm, B, quadrature="trapezoid")


def _ccblade_smoothed(turbine):
    """The turbine with its polars replaced by CCBlade-style smoothing splines."""
    grid = np.linspace(-180.0, 180.0, 7201)
    afs = []
    for af in turbine.rotor.airfoils:
        a = np.radians(af.alpha_deg)
        kx = min(a.size - 1, 3)
        re = [1e1, 1e15]
        cl = RectBivariateSpline(a, re, np.c_[af.cl, af.cl], kx=kx, ky=1, s=0.01)
        cd = RectBivariateSpline(a, re, np.c_[af.cd, af.cd], kx=kx, ky=1, s=0.001)
        x = np.radians(grid)
        afs.append(Airfoil(af.name, grid, cl.ev(x, 1e6), np.maximum(cd.ev(x, 1e6), 0.0)))
    return turbine.replace(rotor=turbine.rotor.replace(airfoils=tuple(afs)))


def test_reproduces_ccblade_surface_with_its_polar_smoothing_and_quadrature(ref, grid):
    L, B, CT, CP = grid
    t = _ccblade_smoothed(_static_polars())
    ds = _surface(t, L, B)
    assert bool(ds.converged.all())
    # whole 40 x 40 surface, lambda 2-14, beta -2..30 deg incl. negative thrust
    assert np.abs(ds.CT.values - CT).max() < 2e-4
    assert np.abs(ds.CP.values - CP).max() < 2e-4
    sweep = ref["pitch_sweep_at_U18_20p46rpm"]
    pitch = np.array([p["pitch_deg"] for p in sweep])
    thrust = np.array([p["thrust_N"] for p in sweep])
    d = rotor_loads(t, 18.0, 20.46, pitch, quadrature="trapezoid")
    np.testing.assert_allclose(d.thrust.values, thrust, rtol=2e-5)


def test_thesis_polars_thrust_coefficient_within_0p01(grid):
    L, B, CT, CP = grid
    ds = _surface(_static_polars(), L, B)
    region = (L >= 4) & (L <= 12) & (B >= -2) & (B <= 15)
    d = np.abs(ds.CT.values - CT)
    assert d[region & (CT >= 0)].max() < 0.01
    # the two negative-thrust corner points (lambda 11.8, beta >= 13.6 deg) differ
    # by up to 0.011: c_d of the smoothed polar between -10 and -20 deg
    assert d[region].max() < 0.012


def test_thesis_polars_power_coefficient(grid):
    L, B, CT, CP = grid
    ds = _surface(_static_polars(), L, B)
    d = np.abs(ds.CP.values - CP)
    # lambda <= 7 (and all pitches to 15 deg): within 0.01
    assert d[(L >= 4) & (L <= 7) & (B >= -2) & (B <= 15)].max() < 0.01
    # at higher lambda C_P is drag-sensitive and CCBlade's c_d spline sits
    # 0.0005-0.0015 above the tables at alpha 0-8 deg (s = 0.001): grows with lambda
    reg = (L >= 4) & (L <= 12) & (B >= -2) & (B <= 5)
    assert np.all(d[reg] < 0.01 + 0.001 * L[reg])


def test_thrust_at_reference_point_and_pitch_sweep_within_2_percent(ref):
    t = _static_polars()
    op = ref["operating_point"]
    ds = rotor_loads(t, op["wind_speed"], op["rotor_speed_rpm"], op["pitch_deg"],
                     quadrature="trapezoid")
    assert float(ds.thrust) == pytest.approx(op["thrust_N"], rel=0.02)
    assert float(ds.power) == pytest.approx(op["power_W"], rel=0.02)
    sweep = ref["pitch_sweep_at_U18_20p46rpm"]
    pitch = np.array([p["pitch_deg"] for p in sweep])
    thrust = np.array([p["thrust_N"] for p in sweep])
    d = rotor_loads(t, 18.0, 20.46, pitch, quadrature="trapezoid")
    np.testing.assert_allclose(d.thrust.values, thrust, rtol=0.02)


def test_element_sum_quadrature_carries_the_outer_half_elements(ref):
    # Our default sums f_j dr_j (each element carries its centre load to its
    # edges); CCBlade's trapezoid drops linearly to zero load over the outer
    # half elements. Their difference is exactly the half-element triangles.
    t = _static_polars()
    op = ref["operating_point"]
    el = rotor_loads(t, op["wind_speed"], op["rotor_speed_rpm"], op["pitch_deg"],
                     per_element=True)
    tr = rotor_loads(t, op["wind_speed"], op["rotor_speed_rpm"], op["pitch_deg"],
                     quadrature="trapezoid")
    rot = t.rotor
    fn = el.fn.values
    interior = 0.5 * (fn[:-1] + fn[1:]) @ np.diff(rot.radius)
    ends = fn[0] * (rot.radius[0] - rot.hub_radius) * 0.5 + fn[-1] * (rot.tip_radius
                                                                       - rot.radius[-1]) * 0.5
    assert float(tr.thrust) == pytest.approx(3 * (interior + ends), rel=1e-10)
    assert float(el.thrust) / float(tr.thrust) - 1 == pytest.approx(0.0206, abs=0.002)
