"""Structural model of the simulator against analytic beam results and its own conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from towerwind.exceptions import ConfigurationError
from towerwind.sim import build_structure, modal_analysis, stability_limit
from towerwind.sim.structure import beam_modes
from towerwind.turbine import load_turbine


@pytest.fixture(scope="module")
def windpact():
    return load_turbine("windpact-1.5mw")


def test_uniform_cantilever_matches_euler_bernoulli():
    L, mu, EI = 50.0, 300.0, 2.0e9
    f, _, shapes = beam_modes(L, [0.0, 1.0], [mu, mu], [EI, EI], n_modes=2)
    beta = np.array([1.875104069, 4.694091133])  # roots of 1 + cos b cosh b = 0
    exact = beta**2 / (2 * math.pi) * math.sqrt(EI / (mu * L**4))
    np.testing.assert_allclose(f, exact, rtol=1e-4)
    # normalised to a unit tip deflection, clamped root
    assert shapes[0, 0, -1] == pytest.approx(1.0)
    assert abs(shapes[0, 0, 0]) < 1e-12 and abs(shapes[1, 0, 0]) < 1e-12


def test_cantilever_with_tip_mass_matches_frequency_equation():
    L, mu, EI, M = 80.0, 2000.0, 1.0e11, 80_000.0
    top = np.array([[M, 0.0], [0.0, 0.0]])
    f, _, _ = beam_modes(L, [0.0, 1.0], [mu, mu], [EI, EI], n_modes=1, top_body=top)
    r = M / (mu * L)

    def eq(b):  # clamped-free beam with a tip point mass
        return (1 + math.cos(b) * math.cosh(b)
                + r * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b)))

    b = scipy.optimize.brentq(eq, 0.3, 1.875)
    exact = b**2 / (2 * math.pi) * math.sqrt(EI / (mu * L**4))
    assert f[0] == pytest.approx(exact, rel=1e-4)


def test_axial_compression_lowers_the_frequency_towards_buckling():
    L, mu, EI = 60.0, 500.0, 5.0e9
    f0, _, _ = beam_modes(L, [0, 1], [mu, mu], [EI, EI], n_modes=1)
    p_cr = math.pi**2 * EI / (4 * L**2)  # Euler buckling load of a cantilever
    f1, _, _ = beam_modes(L, [0, 1], [mu, mu], [EI, EI], n_modes=1,
                          axial_force=lambda x: -0.5 * p_cr)
    # Galef's approximation f^2 = f0^2 (1 - P/Pcr) is accurate to ~1 % for a cantilever
    assert f1[0] == pytest.approx(f0[0] * math.sqrt(0.5), rel=0.02)
    with pytest.raises(ConfigurationError, match="buckles"):
        beam_modes(L, [0, 1], [mu, mu], [EI, EI], axial_force=lambda x: -1.2 * p_cr)


def test_matrices_are_symmetric_and_mass_positive_definite(windpact):
    m = build_structure(windpact)
    assert m.dof_names == ("fa1", "fa2", "ss1", "rotor", "generator", "flap1", "flap2", "flap3")
    np.testing.assert_allclose(m.M, m.M.T, rtol=0, atol=1e-9 * np.abs(m.M).max())
    np.testing.assert_allclose(m.K, m.K.T, rtol=0, atol=1e-9 * np.abs(m.K).max())
    assert np.all(np.linalg.eigvalsh(m.M) > 0)
    assert m.top_mass == pytest.approx(windpact.tower_top_mass, rel=1e-3)


def test_elastodyn_damping_convention_single_mode(windpact):
    """One tower mode: coupled zeta = input zeta x f_coupled / f_isolated (C = 2 zeta K / w_iso)."""
    m = build_structure(windpact, tower_fa_modes=1, tower_ss_modes=0, drivetrain="rigid",
                        blade_flap=False)
    (mode,) = [d for d in modal_analysis(m) if d["dof"] == "fa1"]
    f_iso = m.isolated_frequency_fa_hz[0]
    zeta_in = windpact.tower.fa_damping_ratio[0]
    # gravity softening stays in the coupled frequency, not in the damping (ElastoDyn)
    k_el = m.C[0, 0] * (2 * math.pi * f_iso) / (2 * zeta_in)
    w_c = math.sqrt(m.K[0, 0] / m.M[0, 0])
    assert mode["damping_ratio"] == pytest.approx(
        m.C[0, 0] / (2 * m.M[0, 0] * w_c), rel=1e-6)
    assert mode["damping_ratio"] == pytest.approx(
        zeta_in * (k_el / m.K[0, 0]) * w_c / (2 * math.pi * f_iso), rel=1e-6)
    assert mode["damping_ratio"] < 0.5 * zeta_in  # the top mass lowers the ratio strongly


def test_centrifugal_stiffening_raises_the_flap_frequency(windpact):
    m = build_structure(windpact, tower_fa_modes=0, tower_ss_modes=0, drivetrain="rigid")
    f0 = [d["frequency_hz"] for d in modal_analysis(m) if d["dof"].startswith("flap")]
    om = 20.463 * math.pi / 30
    f1 = [d["frequency_hz"] for d in modal_analysis(m, rotor_speed=om)
          if d["dof"].startswith("flap")]
    # Southwell: f^2 = f0^2 + S (Omega / 2 pi)^2 with S = K_cf / m_b
    s = m.K_cf[m.flap_idx[0], m.flap_idx[0]] / m.flap_mass
    assert 1.0 < s < 3.0  # Southwell coefficients of a first flap mode
    np.testing.assert_allclose(np.sort(f1), np.sqrt(np.sort(f0) ** 2 + s * (om / 2 / math.pi)**2),
                               rtol=1e-6)


def test_rk4_stability_limit_of_the_drivetrain_mode(windpact):
    m = build_structure(windpact)
    dt_max, mode, f = stability_limit(m)
    assert mode == "generator"
    assert 15.0 < f < 25.0  # the stiff WindPACT drivetrain (~20 Hz)
    # an undamped oscillator is RK4-stable up to w dt = 2 sqrt(2); damping moves it a little
    assert dt_max == pytest.approx(2 * math.sqrt(2) / (2 * math.pi * f), rel=0.1)
    rigid = build_structure(windpact, drivetrain="rigid")
    assert stability_limit(rigid)[0] > 5 * dt_max


@pytest.mark.parametrize("kw", [{"tower_fa_modes": 3}, {"tower_ss_modes": -1},
                                {"drivetrain": "soft"}, {"tower_shapes": "spline"}])
def test_bad_options_raise(windpact, kw):
    with pytest.raises(ConfigurationError):
        build_structure(windpact, **kw)


def test_flap_needs_a_blade_structure(windpact):
    t = windpact.replace(blade_structure=None)
    with pytest.raises(ConfigurationError, match="blade_flap"):
        build_structure(t, blade_flap=True)
    assert "flap1" not in build_structure(t, blade_flap=False).dof_names


def test_fe_and_polynomial_shapes_give_close_first_frequency():
    t = load_turbine("nrel-5mw")
    f = {}
    for src in ("polynomial", "fe"):
        m = build_structure(t, tower_shapes=src, blade_flap=False, drivetrain="rigid")
        f[src] = [d["frequency_hz"] for d in modal_analysis(m) if d["dof"] == "fa1"][0]
    # Rayleigh quotient: the exact (FE) shape gives the lower value, within a few percent
    assert f["fe"] <= f["polynomial"] * 1.0001
    assert f["fe"] == pytest.approx(f["polynomial"], rel=0.05)
