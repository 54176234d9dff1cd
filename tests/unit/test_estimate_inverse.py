"""Inverse aerodynamics: table vs root find, branch handling, density, NN storage."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerwind.estimate import AeroSurface, ExactInverse, NeuralInverse, TableInverse
from towerwind.exceptions import ModelError


def _surface():
    lam = np.linspace(1.0, 14.0, 53)
    bet = np.linspace(-2.0, 30.0, 33)
    L, Bd = np.meshgrid(lam, bet, indexing="ij")
    ct = 0.9 * (1 - np.exp(-(L / 2.2) ** 3)) * np.exp(-Bd / 12.0)
    cq = 0.06 * np.sin(np.clip(L / 14 * np.pi, 0, np.pi)) * np.exp(-Bd / 15.0)
    return AeroSurface(lam, bet, ct, cq, tip_radius=60.0, air_density=1.225, turbine="toy")


def _operating_points(surf, rng, n=200):
    tab = TableInverse(surf)
    bet = rng.uniform(0, 25, n)
    lstar = np.interp(bet, tab._bet, tab.branch_tsr_)
    lam = rng.uniform(lstar + 0.3, 12.0)
    om = rng.uniform(0.8, 1.3, n)
    U = om * surf.tip_radius / lam
    F = surf.thrust(U, om, bet)
    return F, om, np.radians(bet), U


def test_table_inverse_recovers_the_wind_and_matches_the_root_find():
    surf = _surface()
    rng = np.random.default_rng(0)
    F, om, pit, U = _operating_points(surf, rng)
    Ut, fl = TableInverse(surf).wind_speed_arrays(F, om, pit)
    Ue, fe = ExactInverse(surf).wind_speed_arrays(F, om, pit)
    assert np.all(fe == 0)
    np.testing.assert_allclose(Ue, U, rtol=1e-6)
    np.testing.assert_allclose(Ut, U, rtol=3e-3)
    assert np.median(np.abs(Ut / U - 1)) < 3e-4


def test_air_density_enters_through_the_normalisation_only():
    surf = _surface()
    rng = np.random.default_rng(1)
    F, om, pit, U = _operating_points(surf, rng, 20)
    inv = TableInverse(surf)
    U1, _ = inv.wind_speed_arrays(F, om, pit, air_density=1.225)
    U2, _ = inv.wind_speed_arrays(F * 1.1 / 1.225, om, pit, air_density=1.1)
    np.testing.assert_allclose(U1, U2, rtol=1e-12)
    assert not np.allclose(inv.wind_speed_arrays(F, om, pit, air_density=1.0)[0], U1)


def test_nonmonotonic_region_is_reported_and_the_operating_branch_chosen():
    surf = _surface()
    inv = TableInverse(surf)
    regs = inv.nonmonotonic_regions()
    below = [r for r in regs if r["kind"] == "below_extremum"]
    assert below, "the low-lambda rising side of C_T/lambda^2 must be reported"
    # extremum of the analytic C_T/lambda^2 = 0.9 (1 - exp(-(l/2.2)^3)) / l^2 at pitch 0
    import scipy.optimize

    l_star = scipy.optimize.minimize_scalar(
        lambda x: -(1 - math.exp(-((x / 2.2) ** 3))) / x**2, bounds=(0.5, 5.0),
        method="bounded", options={"xatol": 1e-8}).x
    below = [r for r in below if r["pitch_deg"] == 0.0]
    assert below[0]["tsr_max"] == pytest.approx(l_star, abs=0.02)
    # a value reachable on both branches returns the high-lambda (operating) one
    lam_lo, b = 1.5, 0.0
    c = float(surf.thrust_coefficient(lam_lo, b)) / lam_lo**2
    lam = float(inv.tip_speed_ratio(c, b))
    assert lam > l_star and float(surf.thrust_coefficient(lam, b)) / lam**2 == pytest.approx(
        c, rel=2e-3)


def test_thrust_scale_calibration_changes_the_inverse_as_documented():
    surf = _surface()
    rng = np.random.default_rng(2)
    F, om, pit, U = _operating_points(surf, rng, 30)
    inv = TableInverse(surf).with_thrust_scale(0.95)
    U95, _ = inv.wind_speed_arrays(0.95 * F, om, pit)
    np.testing.assert_allclose(U95, U, rtol=2e-3)


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_neural_inverse_trains_saves_without_pickle_and_evaluates_in_numba(tmp_path):
    surf = _surface()
    net = NeuralInverse((16, 16, 16), max_iter=150, random_state=0, tol=1e-4)
    net = net.fit(surf, n_samples=6000)
    assert net.validation_rmse_tsr_ < 0.3
    p = net.save(tmp_path / "nn")
    assert p.suffix == ".npz" and p.with_suffix(".json").is_file()
    with np.load(p, allow_pickle=False) as z:
        assert all(z[k].dtype == np.float64 for k in z.files)
    net2 = NeuralInverse.load(p)
    rng = np.random.default_rng(3)
    F, om, pit, U = _operating_points(surf, rng, 100)
    U1, _ = net.wind_speed_arrays(F, om, pit)
    U2, _ = net2.wind_speed_arrays(F, om, pit)
    np.testing.assert_allclose(U1, U2, rtol=1e-12)
    # numba forward pass == NumPy forward pass
    c = 2 * F / (1.225 * math.pi * surf.tip_radius**4 * om**2)
    lam_np = net.predict_tsr(np.column_stack([np.log(c), pit]))
    np.testing.assert_allclose(surf.tip_radius * om / lam_np, U1, rtol=1e-10)
    assert np.median(np.abs(U1 / U - 1)) < 0.05


def test_neural_inverse_rejects_foreign_files(tmp_path):
    (tmp_path / "x.npz").write_bytes(b"not an npz")
    (tmp_path / "x.json").write_text('{"format": "something else"}')
    with pytest.raises(ModelError, match="format"):
        NeuralInverse.load(tmp_path / "x.npz")
