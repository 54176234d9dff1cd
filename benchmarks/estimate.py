"""Speed of the estimators: one online step from Python, whole-record runs, inverses.

Prints figures and ratios (no asserts; timings on a shared 2-core machine are noisy).

    .venv/bin/python benchmarks/estimate.py
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg
import xarray as xr

from towerwind.estimate import (
    AeroSurface,
    ExactInverse,
    NeuralInverse,
    TableInverse,
    ThrustEstimator,
    TowerModel,
)
from towerwind.estimate.correction import THRUST_CORRECTION_LAGS_S, DynamicCorrection
from towerwind.estimate.fused import FusedEstimator


def modal_model(n_modes: int, dt: float = 0.01) -> TowerModel:
    f = [0.34, 0.9, 2.9, 5.0, 7.0][:n_modes]
    n = 2 * n_modes
    Ac = np.zeros((n, n))
    Bc = np.zeros((n, 1))
    C = np.zeros((1, n))
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        Ac[2 * i, 2 * i + 1] = 1
        Ac[2 * i + 1, 2 * i] = -w * w
        Ac[2 * i + 1, 2 * i + 1] = -0.04 * w
        Bc[2 * i + 1] = w * w / (i + 1)
        C[0, 2 * i] = 1
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, n + 1))]]) * dt)
    return TowerModel(A=M[:n, :n], B=M[:n, n:], C=C, D=[[0.0]], dt=dt,
                      output_names=("TTDspFA",), input_scale=1e5, input_offset=4e5,
                      output_offset=[0.27], process_cov=1e-6 * np.eye(n), turbine="nrel-5mw")


def numpy_kf_loop(m: TowerModel, Y: np.ndarray) -> float:
    """Plain NumPy Kalman filter (predict + update) per step, for reference."""
    n = m.n_states
    A, C = m.A, m.C
    Q = 1e-6 * np.eye(n)
    R = np.eye(1) * 1e-6
    x = np.zeros(n)
    P = np.eye(n)
    t0 = time.perf_counter()
    for y in Y:
        x = A @ x
        P = A @ P @ A.T + Q
        S = C @ P @ C.T + R
        K = P @ C.T @ np.linalg.inv(S)
        x = x + K @ (y - C @ x)
        P = (np.eye(n) - K @ C) @ P
    return (time.perf_counter() - t0) / Y.size


def correction(rng) -> DynamicCorrection:
    """A fitted dynamic correction of the default size (its values do not matter here)."""
    X = np.column_stack([np.full(5000, 12.0), np.full(5000, 1.27), np.full(5000, 0.14)])
    X += 0.01 * rng.standard_normal(X.shape)
    return DynamicCorrection().fit(X[:, 0], X, X[:, 0] + 0.01 * X[:, 1], 0.01)


def thrust_correction(rng) -> DynamicCorrection:
    """A fitted thrust correction of the calibrated default's size (one tower channel, the
    lags of THRUST_CORRECTION_LAGS_S)."""
    y = 0.27 + 0.01 * rng.standard_normal(20000)  # the 6.4-s lag needs > 64 s
    return DynamicCorrection(lags_s=THRUST_CORRECTION_LAGS_S, inputs=("TTDspFA",)).fit(
        np.full(20000, 4e5), y, 4e5 + 1e6 * (y - 0.27), 0.01)


def per_step(fn, values, repeat=3) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for v in values:
            fn(v)
        best = min(best, (time.perf_counter() - t0) / len(values))
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    surf = AeroSurface.from_turbine("nrel-5mw")
    inv = TableInverse(surf)
    print("== online step from Python (best of 3, 100k calls) ==")
    for modes in (2, 5):
        m = modal_model(modes)
        Y = list(0.27 + 0.05 * rng.standard_normal(100_000))
        npk = numpy_kf_loop(m, np.asarray(Y[:20000])[:, None])
        print(f"n = {m.n_states} states: NumPy KF loop {npk * 1e6:.1f} us/step")
        for meth in ("rls", "augmented"):
            est = ThrustEstimator(m, method=meth).fit()
            s = per_step(est.step, Y)
            est2 = ThrustEstimator(m, method=meth, inverse=inv).fit()
            s2 = per_step(lambda v, e=est2: e.step(v, 12.0, 8.0), Y)
            print(f"  {meth:9s} step {s * 1e6:5.2f} us  (with wind inverse {s2 * 1e6:5.2f} us); "
                  f"NumPy loop / step = {npk / s:.1f}x")
        fe = FusedEstimator(m, "nrel-5mw", surface=surf).fit()
        s = per_step(lambda v, f=fe: f.step(v, 12.0, 8.0, 4.3e4), Y[:50000])
        print(f"  fused-ekf step {s * 1e6:5.2f} us  (NumPy loop / step = {npk / s:.1f}x)")
        # the calibrated best method: the same filter + the dynamic correction
        fd = FusedEstimator(m, "nrel-5mw", surface=surf, correction=correction(rng)).fit()
        s = per_step(lambda v, f=fd: f.step(v, 12.0, 8.0, 4.3e4), Y[:50000])
        print(f"  fused     step {s * 1e6:5.2f} us  (NumPy loop / step = {npk / s:.1f}x)")
    print("== whole-record run, 10^6 samples ==")
    m = modal_model(5)
    T = 1_000_000
    ds = xr.Dataset({"TTDspFA": ("time", 0.27 + 0.05 * rng.standard_normal(T), {"units": "m"})},
                    coords={"time": np.arange(T) * 0.01})
    for meth in ("rls", "augmented"):
        est = ThrustEstimator(m, method=meth).fit()
        est.run(ds.isel(time=slice(0, 1000)))
        t0 = time.perf_counter()
        est.run(ds)
        el = time.perf_counter() - t0
        print(f"  {meth:9s} n={m.n_states}: {el:.2f} s  ({T / el / 1e6:.2f} M samples/s)")
    ds["RotSpeed"] = ("time", np.full(T, 12.1), {"units": "rpm"})
    ds["BldPitch1"] = ("time", np.full(T, 8.0), {"units": "deg"})
    ds["GenTq"] = ("time", np.full(T, 43.09), {"units": "kN-m"})
    # the identified 5 MW deflection models have n = 6-8 states, the WindPACT ones 4-6
    dc = correction(rng)
    tc = thrust_correction(rng)  # the calibrated "fused" also corrects its thrust (round 7)
    for modes in (3, 4, 5):
        mm = modal_model(modes)
        for name, corr in (("fused-ekf", None), ("fused", dc)):
            fe = FusedEstimator(mm, "nrel-5mw", surface=surf, correction=corr,
                                thrust_correction=tc if corr is not None else None).fit()
            fe.run(ds.isel(time=slice(0, 1000)))
            el = np.inf
            for _ in range(2):  # best of 2: the machine is shared
                t0 = time.perf_counter()
                fe.run(ds)
                el = min(el, time.perf_counter() - t0)
            print(f"  {name:9s} n={mm.n_states}: {el:.2f} s  ({T / el / 1e6:.2f} M samples/s)")
    print("== inverse thrust -> wind, per sample ==")
    n = 200_000
    U = rng.uniform(8, 24, n)
    om = np.full(n, 12.1 * np.pi / 30)
    bet = np.clip((U - 11.4) * 1.8, 0, 25)
    F = surf.thrust(U, om, bet)
    pit = np.radians(bet)
    inv.wind_speed_arrays(F[:10], om[:10], pit[:10])
    t0 = time.perf_counter()
    Ut, _ = inv.wind_speed_arrays(F, om, pit)
    tt = (time.perf_counter() - t0) / n
    ex = ExactInverse(surf)
    k = 2000
    t0 = time.perf_counter()
    Ue, _ = ex.wind_speed_arrays(F[:k], om[:k], pit[:k])
    te = (time.perf_counter() - t0) / k
    t0 = time.perf_counter()
    net = NeuralInverse(max_iter=300, random_state=0).fit(surf, tsr_range=(2.0, 14.0))
    tfit = time.perf_counter() - t0
    net.wind_speed_arrays(F[:10], om[:10], pit[:10])
    t0 = time.perf_counter()
    Un, _ = net.wind_speed_arrays(F, om, pit)
    tn = (time.perf_counter() - t0) / n
    et = np.sqrt(np.mean((Ut - U) ** 2))
    print(f"  table  {tt * 1e9:7.0f} ns/sample, |U - U_true| rms {et:.2e}"
          f" max {np.max(np.abs(Ut - U)):.2e} m/s")
    print(f"  exact  {te * 1e6:7.1f} us/sample, |U - U_true| rms "
          f"{np.sqrt(np.mean((Ue - U[:k])**2)):.2e} m/s  (table is {te / tt:.0f}x faster)")
    en = np.sqrt(np.nanmean((Un - U) ** 2))
    print(f"  neural {tn * 1e9:7.0f} ns/sample, |U - U_true| rms {en:.2e}"
          f" max {np.nanmax(np.abs(Un - U)):.2e} m/s; trained in {tfit:.0f} s, validation "
          f"RMS lambda error {net.validation_rmse_tsr_:.3g}")


if __name__ == "__main__":
    main()
