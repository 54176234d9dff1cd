"""Modal truncation of identified tower models for the thesis KF + RLS."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from towerwind.estimate import ThrustEstimator, TowerModel
from towerwind.estimate.tower import reduce_tower_model, tower_modes
from towerwind.exceptions import ModelError

DT = 0.02
TRUE = [(0.30, 0.02, 1.0), (1.9, 0.05, 0.08)]  # (Hz, zeta, static gain) of the tower modes


def _mode(f, zeta, g):
    w = 2 * np.pi * f
    return np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]), np.array([[0.0], [g * w * w]])


def _synthetic() -> TowerModel:
    """2 tower modes + a spurious slow real pole (0.01 Hz) + a near-Nyquist pair (23 Hz)."""
    blocks = [_mode(*t) for t in TRUE]
    blocks.append((np.array([[-2 * np.pi * 0.01]]), np.array([[2 * np.pi * 0.01 * 0.3]])))
    blocks.append(_mode(23.0, 0.2, -0.3))  # spurious static contributions cancel: DC 1.08
    Ac = scipy.linalg.block_diag(*[b[0] for b in blocks])
    Bc = np.vstack([b[1] for b in blocks])
    C = np.array([[1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0]])
    n = Ac.shape[0]
    big = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, n + 1))]]) * DT)
    A, B = big[:n, :n], big[:n, n:]
    rng = np.random.default_rng(3)
    Tr = np.eye(n) + 0.3 * rng.standard_normal((n, n))  # hide the modal structure
    A, B, C = Tr @ A @ np.linalg.inv(Tr), Tr @ B, C @ np.linalg.inv(Tr)
    L = 0.01 * rng.standard_normal((n, 1))
    return TowerModel(A=A, B=B, C=C, D=[[0.0]], dt=DT, output_names=("TTDspFA",),
                      process_cov=L @ L.T + 1e-8 * np.eye(n), innovation_cov=[[1e-4]],
                      K=L)


def _fd(m):
    return sorted((d["frequency_hz"], d["damping_ratio"]) for d in tower_modes(m)
                  if d["oscillatory"])


def test_keeps_true_modes_drops_spurious_and_dc_gain():
    full = _synthetic()
    r = reduce_tower_model(full)
    assert r.n_states == 4
    got = _fd(r)
    for (f, z, _), (fg, zg) in zip(TRUE, got, strict=True):
        assert fg == pytest.approx(f, abs=1e-9)
        assert zg == pytest.approx(z, abs=1e-9)
    dropped = sorted(d["frequency_hz"] for d in r.meta["reduction"]["dropped"])
    assert dropped[0] == pytest.approx(0.01, rel=1e-6) and dropped[1] == pytest.approx(23.0)
    np.testing.assert_allclose(r.static_gain(), full.static_gain(), rtol=1e-10)
    np.testing.assert_allclose(r.static_gain(), 1.08, rtol=1e-8)
    assert float(r.D[0, 0]) == 0.0  # deflection: no feed-through introduced
    assert np.all(np.linalg.eigvalsh(r.process_cov) > -1e-15)
    assert r.K is not None and r.K.shape == (4, 1)
    ff = reduce_tower_model(full, static_gain="feedthrough")
    np.testing.assert_allclose(ff.static_gain(), full.static_gain(), rtol=1e-10)


def test_damping_threshold_keeps_dominant_mode():
    r = reduce_tower_model(_synthetic(), max_damping=0.01)
    # both tower modes fail zeta < 0.01; the dominant (0.3 Hz, gain 1) is kept anyway
    assert r.n_states == 2
    assert _fd(r)[0][0] == pytest.approx(0.30, abs=1e-9)
    np.testing.assert_allclose(r.static_gain(), 1.08, rtol=1e-8)


def test_no_oscillatory_mode_raises_and_auto_keeps_model():
    m = TowerModel(A=[[0.9]], B=[[0.1]], C=[[1.0]], D=[[0.0]], dt=0.01,
                   output_names=("TTDspFA",))
    with pytest.raises(ModelError, match="no oscillatory mode"):
        reduce_tower_model(m)
    est = ThrustEstimator(m).fit()
    assert est.model_ is m
    with pytest.raises(ModelError):
        ThrustEstimator(m, reduce_model=True).fit()


def test_rls_recovers_step_better_with_reduced_model():
    """Data of the full model's tower part (the spurious modes are not in the data, as for
    an identified model whose extra modes are artefacts); estimator given the full model."""
    full = _synthetic()
    tower = reduce_tower_model(full, static_gain="feedthrough")  # exact tower modes, D = 0
    assert abs(float(tower.D[0, 0])) < 1e-9
    rng = np.random.default_rng(0)
    T = 6000
    u = np.where(np.arange(T) * DT >= 30.0, 1.0, 0.4)
    x = np.linalg.solve(np.eye(tower.n_states) - tower.A, tower.B[:, 0] * u[0])
    y = np.empty(T)
    for k in range(T):
        y[k] = tower.C[0] @ x
        x = tower.A @ x + tower.B[:, 0] * u[k]
    y = y + 1e-3 * rng.standard_normal(T)
    errs = {}
    for red in (False, "auto"):
        est = ThrustEstimator(full, reduce_model=red, measurement_noise=1e-3,
                              initial_thrust=0.4).fit()
        F = np.array([est.step(v).thrust for v in y])
        assert est.model_.n_states == (7 if red is False else 4)
        errs[red] = float(np.mean(np.abs(F[2000:] - u[2000:])))
    assert errs["auto"] < 0.5 * errs[False], errs
    assert errs["auto"] < 0.05, errs
