"""Fused rotor + tower EKF kernel vs a NumPy twin; allocation-free step; dynamic correction."""

from __future__ import annotations

import time

import numpy as np
import pytest
import scipy.linalg
import xarray as xr
from _tower_models import one_mode_tower_model

from towerwind.estimate import AeroSurface, DynamicCorrection, TowerModel
from towerwind.estimate import _kernels as kn
from towerwind.estimate.fused import FusedEstimator, _row_ranges
from towerwind.exceptions import ConfigurationError

_model = one_mode_tower_model


def _dense_model(dt=0.01, seed=3):
    """Three tower-like modes seen through a random similarity: A is dense."""
    rng = np.random.default_rng(seed)
    n = 6
    Ac = np.zeros((n, n))
    Bc = np.zeros((n, 1))
    for i, (f, z) in enumerate(((0.34, 0.05), (1.1, 0.1), (2.9, 0.02))):
        w = 2 * np.pi * f
        Ac[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[0.0, 1.0], [-w * w, -2 * z * w]]
        Bc[2 * i + 1] = w * w / (i + 1)
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, n + 1))]]) * dt)
    T = np.eye(n) + 0.3 * rng.normal(size=(n, n))
    Ti = np.linalg.inv(T)
    C = np.array([[1.0, 0.0, 1.0, 0.0, 1.0, 0.0]])
    return TowerModel(A=Ti @ M[:n, :n] @ T, B=Ti @ M[:n, n:], C=C @ T, D=[[0.0]], dt=dt,
                      output_names=("TTDspFA",), input_scale=1e5, input_offset=4.5e5,
                      output_scale=[0.05], output_offset=[0.27],
                      process_cov=Ti @ (1e-5 * np.eye(n)) @ Ti.T, turbine="nrel-5mw")


@pytest.fixture(scope="module")
def fe():
    surf = AeroSurface.from_turbine("nrel-5mw")
    return FusedEstimator(_model(), "nrel-5mw", surface=surf).fit()


def _twin_step(const, work, om_meas, y, pit, qgen):
    """NumPy twin of one fused EKF step (aero loads from the shared ``_aero``)."""
    dt, n, p = const[0], int(const[1]), int(const[2])
    qom, qU, qb, rom, u_off, u_sc = const[3:9]
    o = 9
    A = const[o:o + n * n].reshape(n, n)
    o += n * n
    B = const[o:o + n]
    o += n
    C = const[o:o + p * n].reshape(p, n)
    o += p * n
    D = const[o:o + p]
    o += p
    Qx = const[o:o + n * n].reshape(n, n)
    o += n * n
    Ry = const[o:o + p * p].reshape(p, p)
    o += p * p
    o += 2 * n  # nonzero column ranges of A's rows (the twin uses A densely)
    ab = const[o:]
    J, Ng, eta = ab[2], ab[3], ab[4]
    N = n + 3
    s = work[:N].copy()
    P = work[N:N + N * N].reshape(N, N).copy()
    iU, ib = n + 1, n + 2
    F, Qa, dF_dU, dF_dom, dQ_dU, dQ_dom = kn._aero(ab, s[iU], s[0], pit)
    Fs = (F - u_off) / u_sc + s[ib]
    H = np.zeros((p + 1, N))
    H[0, 0] = 1.0
    H[1:, 1:1 + n] = C
    H[1:, 0] = D * dF_dom / u_sc
    H[1:, iU] = D * dF_dU / u_sc
    H[1:, ib] = D
    yhat = np.r_[s[0], C @ s[1:1 + n] + D * Fs]
    R = scipy.linalg.block_diag([[rom]], Ry)
    z = np.r_[om_meas, y] - yhat
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    s = s + K @ z
    IKH = np.eye(N) - K @ H
    P = IKH @ P @ IKH.T + K @ R @ K.T
    s[iU] = max(s[iU], 0.5)
    if s[0] > 1e-3:  # operating branch: lambda >= STALL_MARGIN * stall-side tip-speed ratio
        s[iU] = min(s[iU], s[0] * ab[0] / (kn.STALL_MARGIN * kn.stall_tsr(ab, pit)))
    F, Qa, dF_dU, dF_dom, dQ_dU, dQ_dom = kn._aero(ab, s[iU], s[0], pit)
    Fs = (F - u_off) / u_sc + s[ib]
    Aj = np.eye(N)
    Aj[0, 0] = 1 + dt * dQ_dom / J
    Aj[0, iU] = dt * dQ_dU / J
    Aj[1:1 + n, 1:1 + n] = A
    Aj[1:1 + n, 0] = B * dF_dom / u_sc
    Aj[1:1 + n, iU] = B * dF_dU / u_sc
    Aj[1:1 + n, ib] = B
    Qf = scipy.linalg.block_diag([[qom]], Qx, [[qU]], [[qb]])
    s_new = s.copy()
    s_new[0] = s[0] + dt * (Qa - Ng * qgen / eta) / J
    s_new[1:1 + n] = A @ s[1:1 + n] + B * Fs
    return s_new, Aj @ P @ Aj.T + Qf, s[iU]


@pytest.fixture(scope="module")
def fe_dense():
    return FusedEstimator(_dense_model(), "nrel-5mw",
                          surface=AeroSurface.from_turbine("nrel-5mw")).fit()


def test_fused_runs_in_modal_coordinates_with_a_block_diagonal_a(fe_dense):
    # the dense identified A becomes 2x2 blocks: each row touches at most 2 columns
    n = fe_dense.model_.n_states
    lo, hi = _row_ranges(fe_dense._A, fe_dense.model_.A)
    assert np.all(hi - lo <= 2)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fe_dense._A)),
                               np.sort_complex(np.linalg.eigvals(fe_dense.model_.A)),
                               atol=1e-12)
    assert n == 6


def test_modal_coordinates_do_not_change_the_estimates(fe_dense):
    # the Kalman filter is invariant to a state similarity: the modal (sparse) run must
    # equal the run in the model's own dense coordinates
    rng = np.random.default_rng(5)
    T = 4000
    t = np.arange(T) * 0.01
    ds = xr.Dataset({"TTDspFA": ("time", 0.27 + 0.02 * rng.normal(size=T), {"units": "m"}),
                     "RotSpeed": ("time", 12.1 + 0.1 * rng.normal(size=T), {"units": "rpm"}),
                     "BldPitch1": ("time", 8.0 + 0.5 * np.sin(t), {"units": "deg"}),
                     "GenTq": ("time", np.full(T, 43.09), {"units": "kN-m"})},
                    coords={"time": t})
    dense = FusedEstimator(_dense_model(), "nrel-5mw", surface=fe_dense.surface_)
    dense._modal = False
    dense.fit()
    assert np.count_nonzero(dense._A) == 36
    a = fe_dense.run(ds)["RtVAvgxh_fused_est"].values
    b = dense.run(ds)["RtVAvgxh_fused_est"].values
    np.testing.assert_allclose(a, b, rtol=1e-9)


def _step_matches_twin(fe, om, y, pit, qg):
    """One kernel step of ``fe`` against the dense NumPy twin from the same state."""
    N = fe.model_.n_states + 3
    s_ref, P_ref, U_ref = _twin_step(fe._const, fe._work.copy(), om, y, pit, qg)
    U = kn.fused_step(fe._const, fe._work, om, y, pit, qg)
    assert U == pytest.approx(U_ref, rel=1e-10, abs=1e-10)
    np.testing.assert_allclose(fe._work[:N], s_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fe._work[N:N + N * N].reshape(N, N), P_ref, rtol=1e-8,
                               atol=1e-14)


def test_fused_kernel_matches_numpy_twin_dense_model(fe_dense):
    # the sparse row loops of the kernel against the dense NumPy twin, 6 tower states
    rng = np.random.default_rng(1)
    om0 = 12.1 * np.pi / 30
    fe_dense.reset(rotor_speed=om0, wind=13.0, pitch=np.radians(6.0))
    for _ in range(100):
        _step_matches_twin(fe_dense, om0, np.array([rng.normal()]), 0.1, 4.2e4)


def test_fused_kernel_matches_numpy_twin(fe):
    rng = np.random.default_rng(0)
    om0 = 12.1 * np.pi / 30
    fe.reset(rotor_speed=om0, wind=13.0, pitch=np.radians(6.0))
    for _ in range(200):
        om = om0 + 0.01 * rng.normal()
        y = np.array([rng.normal()])
        pit = np.radians(6.0 + rng.normal())
        qg = 4.2e4 + 500 * rng.normal()
        _step_matches_twin(fe, om, y, pit, qg)


def test_fused_dropout_row_is_skipped(fe):
    om0 = 12.1 * np.pi / 30
    fe.reset(rotor_speed=om0, wind=13.0, pitch=0.1)
    N = fe.model_.n_states + 3
    before = fe._work[N + N * N]
    kn.fused_step(fe._const, fe._work, om0, np.array([np.nan]), 0.1, 4.2e4)
    assert fe._work[N + N * N] == before + 1
    assert np.all(np.isfinite(fe._work[:N + N * N]))


def test_fused_step_beats_a_numpy_kf_loop(fe):
    # relative speed (the machine is shared): the numba step vs the NumPy twin step
    om0 = 12.1 * np.pi / 30
    fe.reset(rotor_speed=om0, wind=13.0, pitch=0.1)
    fe.step(0.27, 12.1, 6.0, 4.2e4)
    n = 3000
    t0 = time.perf_counter()
    for _ in range(n):
        fe.step(0.27, 12.1, 6.0, 4.2e4)
    t_step = (time.perf_counter() - t0) / n
    w = fe._work.copy()
    t0 = time.perf_counter()
    for _ in range(300):
        _twin_step(fe._const, w, om0, np.array([0.0]), 0.1, 4.2e4)
    t_ref = (time.perf_counter() - t0) / 300
    assert t_step < t_ref / 5, (t_step, t_ref)


def test_fused_with_correction_contract(fe):
    m = _model()
    with pytest.raises(ConfigurationError, match="sample time"):
        dc = DynamicCorrection(lags_s=(0.02, 0.04)).fit(
            np.ones(5000), np.random.default_rng(0).normal(size=(5000, 3)), np.ones(5000),
            0.02)
        FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=dc).fit()
    with pytest.raises(ConfigurationError, match="DynamicCorrection"):
        FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=3.0).fit()
    X = np.random.default_rng(1).normal(size=(5000, 3))
    dc = DynamicCorrection().fit(X[:, 0], X, X[:, 0] + 0.1 * X[:, 1], 0.01)
    f2 = FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=dc.to_dict()).fit()
    assert f2.correction_ is not None
    u = f2.step(0.27, 12.1, 6.0, 4.2e4)
    assert np.isfinite(u)


def test_hold_dropouts_keeps_the_last_finite_value():
    from towerwind.estimate.fused import _hold_dropouts

    Y = np.array([[np.nan, np.nan], [1.0, np.nan], [np.nan, np.nan], [3.0, np.nan]])
    H = _hold_dropouts(Y)
    np.testing.assert_array_equal(H[:, 0], [1.0, 1.0, 1.0, 3.0])
    np.testing.assert_array_equal(H[:, 1], 0.0)
    assert np.isnan(Y[0, 0])  # the input is not modified


def _thrust_correction(m, fe):
    rng = np.random.default_rng(2)
    y = 0.27 + 0.01 * rng.normal(size=6000)
    return DynamicCorrection(lags_s=(0.02, 0.1), inputs=tuple(m.output_names)).fit(
        np.full(6000, 4.5e5), y, 4.5e5 + 1e6 * (y - np.roll(y, 2)), 0.01)


def test_thrust_correction_contract(fe):
    m = _model()
    X = np.random.default_rng(1).normal(size=(5000, 3))
    dc = DynamicCorrection().fit(X[:, 0], X, X[:, 0] + 0.1 * X[:, 1], 0.01)
    tc = _thrust_correction(m, fe)
    with pytest.raises(ConfigurationError, match="needs the wind correction"):
        FusedEstimator(m, "nrel-5mw", surface=fe.surface_, thrust_correction=tc).fit()
    bad = DynamicCorrection(lags_s=(0.02,), inputs=("TwrBsMyt",)).fit(
        np.zeros(5000), X[:, 0], X[:, 1], 0.01)
    with pytest.raises(ConfigurationError, match="tower model measures"):
        FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=dc,
                       thrust_correction=bad).fit()
    with pytest.raises(ConfigurationError, match="thrust_correction must be"):
        FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=dc,
                       thrust_correction=1.0).fit()


def test_thrust_correction_changes_the_thrust_only(fe):
    m = _model()
    T = 4000
    t = np.arange(T) * 0.01
    rng = np.random.default_rng(4)
    y = 0.27 + 0.02 * np.sin(2 * np.pi * 0.34 * t) + 1e-3 * rng.normal(size=T)
    y[1500:1520] = np.nan  # a dropout: held, so the thrust stays finite
    ds = xr.Dataset({"TTDspFA": ("time", y, {"units": "m"}),
                     "RotSpeed": ("time", np.full(T, 12.1), {"units": "rpm"}),
                     "BldPitch1": ("time", np.full(T, 6.0), {"units": "deg"}),
                     "GenTq": ("time", np.full(T, 43.09), {"units": "kN-m"})},
                    coords={"time": t})
    X = np.random.default_rng(1).normal(size=(5000, 3))
    dc = DynamicCorrection().fit(X[:, 0], X, X[:, 0] + 0.1 * X[:, 1], 0.01)
    tc = _thrust_correction(m, fe)
    a = FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=dc).fit().run(ds)
    b = FusedEstimator(m, "nrel-5mw", surface=fe.surface_, correction=dc,
                       thrust_correction=tc.to_dict()).fit().run(ds)
    np.testing.assert_array_equal(a["RtVAvgxh_fused_est"].values,
                                  b["RtVAvgxh_fused_est"].values)
    Fa, Fb = a["RtAeroFxh_fused_est"].values, b["RtAeroFxh_fused_est"].values
    assert np.all(np.isfinite(Fb))
    # the correction is the fitted filter of the deflection increments (lags 2, 10)
    yh = y.copy()
    yh[1500:1520] = y[1499]
    Z = DynamicCorrection.increments(yh[:, None], tc.lags_)
    np.testing.assert_allclose(Fb - Fa, Z @ tc.coef_.ravel(), rtol=1e-9, atol=1e-6)


def test_a_stop_restarts_the_filter_as_a_fresh_start(fe):
    """After a parked stretch the filter restarts from the steady torque balance of the
    first operating sample: the same as a run started there (no stale pre-stop state)."""
    m = _model()
    T = 3000
    t = np.arange(T) * 0.01
    rng = np.random.default_rng(7)
    om = 12.1 + 0.2 * np.sin(2 * np.pi * 0.05 * t)
    om[1000:1500] = 0.0  # parked for 5 s
    ds = xr.Dataset({"TTDspFA": ("time", 0.27 + 0.01 * rng.normal(size=T), {"units": "m"}),
                     "RotSpeed": ("time", om, {"units": "rpm"}),
                     "BldPitch1": ("time", np.full(T, 6.0), {"units": "deg"}),
                     "GenTq": ("time", np.full(T, 43.09), {"units": "kN-m"})},
                    coords={"time": t})
    est = FusedEstimator(m, "nrel-5mw", surface=fe.surface_).fit()
    run = est.run(ds)
    full = run["RtVAvgxh_fused_est"].values
    tail = est.run(ds.isel(time=slice(1500, None)))["RtVAvgxh_fused_est"].values
    assert np.all(np.isnan(full[1000:1500]))
    # the thrust (BEM at the estimated wind) is NaN while stopped too, finite elsewhere
    F = run["RtAeroFxh_fused_est"].values
    assert np.all(np.isnan(F[1000:1500]))
    assert np.all(np.isfinite(F[:1000])) and np.all(np.isfinite(F[1500:]))
    np.testing.assert_array_equal(full[1500:], tail)
    # online: a NotOperatingError, then the next operating step restarts the same way
    from towerwind.exceptions import NotOperatingError

    est.reset()
    y = ds["TTDspFA"].values
    for k in range(1000):
        est.step(y[k], om[k], 6.0, 43.09e3)
    with pytest.raises(NotOperatingError):
        est.step(y[1000], 0.0, 6.0, 43.09e3)
    fresh = FusedEstimator(m, "nrel-5mw", surface=fe.surface_).fit()
    a = [est.step(y[k], om[k], 6.0, 43.09e3) for k in range(1500, 1600)]
    b = [fresh.step(y[k], om[k], 6.0, 43.09e3) for k in range(1500, 1600)]
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_step_refuses_an_impossible_rotor_speed_and_a_wrong_measurement_size(fe):
    from towerwind.exceptions import InputDataError

    est = FusedEstimator(_model(), "nrel-5mw", surface=fe.surface_).fit()
    assert 5.0 < est.step(0.27, 12.1, 6.0, 43.09e3) < 30.0
    with pytest.raises(InputDataError, match="rotor_speed_rpm=1000.* above 3x the rated 12.1"):
        est.step(0.27, 1000.0, 6.0, 43.09e3)
    with pytest.raises(InputDataError, match=r"shape \(2,\).*need 1 value"):
        est.step(np.array([0.27, 0.28]), 12.1, 6.0, 43.09e3)
    # a 1-element array is the same as the float
    assert np.isfinite(est.step(np.array([0.27]), 12.1, 6.0, 43.09e3))
