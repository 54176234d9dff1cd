"""Recursions of towerwind.estimate against NumPy twins and batch least squares."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerwind.estimate import ThrustEstimator, TowerModel
from towerwind.estimate import _kernels as kn


def _model(seed=0, n=2, D=0.0, dt=0.01):
    """A small stable model built from a damped mode (continuous -> ZOH)."""
    import scipy.linalg

    w, z = 2 * np.pi * 0.4, 0.05
    Ac = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    Bc = np.array([[0.0], [w * w]])
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, 3))]]) * dt)
    A, B = M[:2, :2], M[:2, 2:]
    C = np.array([[1.0, 0.0]])
    return TowerModel(A=A, B=B, C=C, D=[[D]], dt=dt, output_names=("TTDspFA",),
                      process_cov=1e-6 * np.eye(2))


def _rls_twin(A, B, C, Q, R, gam, Y, P0, F0=0.0, Pr0=1e2):
    """Thesis eqs 4.45-4.56 literally, with the n x n matrix M_k (D = 0)."""
    n = A.shape[0]
    x = np.zeros(n)
    P = P0.copy()
    M = np.zeros((n, n))
    F, Pr = F0, Pr0
    out, lams, ss, zs = [], [], [], []
    for y in Y:
        xp = A @ x                                   # 4.45
        Pp = A @ P @ A.T + Q                         # 4.46
        S = C @ Pp @ C.T + R                         # 4.47
        K = Pp @ C.T @ np.linalg.inv(S)              # 4.48
        P = (np.eye(n) - K @ C) @ Pp                 # 4.49
        z = y - C @ xp                               # 4.50
        x = xp + K @ z                               # 4.51
        Lam = C @ (A @ M + np.eye(n)) @ B            # 4.52
        M = (np.eye(n) - K @ C) @ (A @ M + np.eye(n))  # 4.53
        Kr = Pr / gam * Lam.T @ np.linalg.inv(Lam * Pr / gam @ Lam.T + S)  # 4.54
        Pr = ((1 - Kr @ Lam) * Pr / gam).item()      # 4.55
        F = (F + Kr @ (z - Lam * F)).item()          # 4.56
        out.append(F)
        lams.append(float(Lam[0, 0]))
        ss.append(float(S[0, 0]))
        zs.append(float(z[0]))
    return np.array(out), np.array(lams), np.array(ss), np.array(zs)


def _simulate(m, F, rng, sigma):
    x = np.zeros(m.n_states)
    Y = np.empty(F.size)
    for k, f in enumerate(F):
        Y[k] = (m.C @ x)[0] + m.D[0, 0] * f + rng.normal(0, sigma)
        x = m.A @ x + m.B[:, 0] * f
    return Y


@pytest.mark.parametrize("gam", [1.0, 0.98])
def test_rls_kernel_matches_thesis_twin_and_batch_least_squares(gam):
    m = _model()
    rng = np.random.default_rng(1)
    F = np.full(600, 0.7)
    Y = _simulate(m, F, rng, 1e-3)
    est = ThrustEstimator(m, forgetting_factor=gam, measurement_noise=1e-3).fit()
    Fk = np.array([est.step(y).thrust for y in Y])
    P0 = est._initial_covariance()
    Ft, lam, s, z = _rls_twin(m.A, m.B, m.C, est.Q_, est.R_, gam, Y[:, None], P0)
    np.testing.assert_allclose(Fk, Ft, rtol=1e-9, atol=1e-12)
    # batch weighted least squares of eq 4.34 with the RLS prior (P_RLS(0), F(0) = 0)
    N = Y.size
    w = gam ** (N - 1 - np.arange(N)) / s
    num = np.sum(w * lam * z)
    den = np.sum(w * lam * lam) + gam**N / 1e2
    assert Ft[-1] == pytest.approx(num / den, rel=1e-9)
    assert Fk[-1] == pytest.approx(0.7, rel=0.02)


def test_rls_with_feedthrough_matches_generalised_twin():
    """With D != 0 (acceleration/moment outputs) Lambda_k = C (A G + B) + D, G_k = M_k B - ..."""
    m = _model(D=0.3)
    rng = np.random.default_rng(2)
    F = np.full(400, -0.4)
    Y = _simulate(m, F, rng, 1e-3)
    est = ThrustEstimator(m, forgetting_factor=0.99, measurement_noise=1e-3).fit()
    Fk = np.array([est.step(y).thrust for y in Y])
    # twin: filter with and without the input, difference of innovations per unit input
    n = 2
    A, B, C, D = m.A, m.B[:, 0], m.C, m.D[0, 0]
    P = est._initial_covariance()
    x = np.zeros(n)
    G = np.zeros(n)
    Fh, Pr = 0.0, 1e2
    for y in Y:
        xp = A @ x
        Pp = A @ P @ A.T + est.Q_
        S = (C @ Pp @ C.T + est.R_).item()
        K = (Pp @ C.T)[:, 0] / S
        P = (np.eye(n) - np.outer(K, C[0])) @ Pp
        z = y - (C @ xp).item()
        x = xp + K * z
        AG = A @ G + B
        lam = (C @ AG).item() + D
        G = AG - K * lam
        Pr = Pr / 0.99
        kr = Pr * lam / (lam * Pr * lam + S)
        Fh = Fh + kr * (z - lam * Fh)
        Pr = (1 - kr * lam) * Pr
    assert Fk[-1] == pytest.approx(Fh, rel=1e-9)
    assert Fk[-1] == pytest.approx(-0.4, rel=0.03)


def _akf_twin(Aa, Ca, Qa, R, Y, x0, P0):
    x, P = x0.copy(), P0.copy()
    out = []
    for y in Y:
        S = Ca @ P @ Ca.T + R
        K = P @ Ca.T @ np.linalg.inv(S)
        xu = x + K @ (y - Ca @ x)
        Pu = P - K @ Ca @ P
        out.append(xu[-1])
        x = Aa @ xu
        P = Aa @ Pu @ Aa.T + Qa
    return np.array(out), xu, Pu


def test_augmented_kf_matches_twin_and_batch_least_squares():
    m = _model()
    rng = np.random.default_rng(3)
    F = np.full(300, 0.25)
    Y = _simulate(m, F, rng, 2e-3)
    est = ThrustEstimator(m, method="augmented", thrust_noise=0.0, process_noise_scale=0.0,
                          measurement_noise=2e-3, initial_thrust=0.0).fit()
    Fk = np.array([est.step(y).thrust for y in Y])
    n = 2
    x0 = np.zeros(n + 1)
    P0 = np.zeros((n + 1, n + 1))
    P0[:n, :n] = est._initial_covariance()
    P0[n, n] = 1.0
    Ft, _, _ = _akf_twin(est._Aa, est._Ca, est._Qa, est.R_, Y[:, None], x0, P0)
    np.testing.assert_allclose(Fk, Ft, rtol=1e-8, atol=1e-12)
    # without process noise the filter equals batch LS of the initial augmented state
    Phi = np.empty((Y.size, n + 1))
    Ak = np.eye(n + 1)
    for k in range(Y.size):
        Phi[k] = est._Ca[0] @ Ak
        Ak = est._Aa @ Ak
    W = 1.0 / est.R_[0, 0]
    H = Phi.T @ Phi * W + np.linalg.inv(P0 + 1e-15 * np.eye(n + 1))
    theta = np.linalg.solve(H, Phi.T @ Y * W)
    assert Ft[-1] == pytest.approx(theta[-1], rel=1e-6)


@pytest.mark.parametrize("gam", [0.95, 0.99])
def test_rls_step_settles_as_the_fading_factor_says(gam):
    """After a thrust step the error decays like gamma^k once the filter has converged."""
    m = _model()
    rng = np.random.default_rng(4)
    k0 = 3000
    F = np.where(np.arange(8000) < k0, 0.0, 1.0)
    Y = _simulate(m, F, rng, 1e-4)
    est = ThrustEstimator(m, forgetting_factor=gam, measurement_noise=1e-4).fit()
    Fk = np.array([est.step(y).thrust for y in Y])
    tau = 1.0 / (1.0 - gam)  # samples
    assert abs(Fk[k0 - 1]) < 0.02
    err_late = abs(Fk[k0 + int(8 * tau) + 400] - 1.0)
    assert err_late < 0.02
    # and not earlier than the fading memory allows
    assert abs(Fk[k0 + int(0.3 * tau)] - 1.0) > 0.15


def test_rls_settling_is_faster_with_smaller_fading_factor():
    m = _model()
    rng = np.random.default_rng(5)
    F = np.where(np.arange(6000) < 2000, 0.0, 1.0)
    Y = _simulate(m, F, rng, 1e-4)

    def settle(g):
        est = ThrustEstimator(m, forgetting_factor=g, measurement_noise=1e-4).fit()
        Fk = np.array([est.step(y).thrust for y in Y])
        return int(np.argmax(np.abs(Fk[2000:] - 1.0) < 0.05))

    assert settle(0.95) < settle(0.995)


def test_run_equals_repeated_steps():
    m = _model()
    rng = np.random.default_rng(6)
    Y = _simulate(m, rng.normal(0.5, 0.1, 500), rng, 1e-3)
    import xarray as xr

    ds = xr.Dataset({"TTDspFA": ("time", Y, {"units": "m"})},
                    coords={"time": np.arange(Y.size) * 0.01})
    for meth in ("rls", "augmented"):
        est = ThrustEstimator(m, method=meth).fit()
        steps = np.array([est.step(y).thrust for y in Y])
        run = est.run(ds)["RtAeroFxh_est"].values
        np.testing.assert_allclose(run, steps, rtol=1e-12)


def test_small_inverse_matches_numpy():
    rng = np.random.default_rng(7)
    for p in (1, 2, 3, 5):
        X = rng.normal(size=(p, p))
        S = X @ X.T + p * np.eye(p)
        out = np.empty((p, p))
        kn._inv_ws(S, out, np.empty_like(S), p)
        np.testing.assert_allclose(out, np.linalg.inv(S), rtol=1e-10)


def test_rotor_ekf_kernel_matches_numpy_twin():
    """One ROSCO-style EKF step against its NumPy twin on a synthetic C_Q table."""
    lam = np.linspace(2, 12, 21)
    bet = np.radians(np.linspace(0, 20, 11))
    cq = 0.05 + 0.01 * lam[None, :] - 0.001 * lam[None, :] ** 2 - 0.05 * bet[:, None]
    ct = 0.5 + 0.0 * cq
    tab = lambda v: np.concatenate([[bet[0], bet[1] - bet[0], bet.size, lam[0],  # noqa: E731
                                     lam[1] - lam[0], lam.size], v.ravel()])
    R, rho, J, Ng, eta = 60.0, 1.2, 4e7, 97.0, 1.0
    ab = np.concatenate([[R, rho, J, Ng, eta, 1.0, 1.0], tab(ct), tab(cq)])
    dt, L, TI, Rm, q11, q33 = 0.01, 6 * R, 0.18, 0.02, 1e-5, 4 / 600
    const = np.concatenate([[dt, L, TI, Rm, q11, q33], ab])
    work = np.zeros(13)
    work[0], work[1], work[2] = 1.2, 0.3, 11.0
    work[3:12] = np.diag([0.01, 1.0, 1.0]).ravel()
    w0 = work.copy()
    kn.rotor_ekf_step(const, work, 1.21, math.radians(5.0), 4e4)
    # twin
    om, vt, vm = w0[0], w0[1], w0[2]
    P = w0[3:12].reshape(3, 3)
    v = vt + vm
    F, Qa, _, _, dQdU, dQdom = kn._aero(ab, v, om, math.radians(5.0))
    a22 = -math.pi * vm / (2 * L)
    Fj = np.array([[dQdom / J, dQdU / J, dQdU / J], [0, a22, 0], [0, 0, 0]])
    A = np.eye(3) + dt * Fj
    Qc = np.diag([q11, math.pi * vm**3 * TI**2 / L, q33])
    xp = np.array([om + dt * (Qa - Ng * 4e4 / eta) / J, vt + dt * a22 * vt, vm])
    Pp = A @ P @ A.T + dt * Qc
    H = np.array([[1.0, 0, 0]])
    K = Pp @ H.T / (Pp[0, 0] + Rm)
    x = xp + K[:, 0] * (1.21 - xp[0])
    np.testing.assert_allclose(work[:3], x, rtol=1e-12)
    np.testing.assert_allclose(work[3:12].reshape(3, 3), (np.eye(3) - K @ H) @ Pp, rtol=1e-10)
