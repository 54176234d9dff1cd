"""One-mode physical tower fitted by output-error least squares (the baseline to beat)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import csd, welch

from towerwind.exceptions import ConvergenceError, InputDataError
from towerwind.sysid._kernels import simulate_state_space
from towerwind.sysid.model import StateSpaceModel
from towerwind.sysid.preprocess import as_signal_matrix, decimate_signals, remove_trend
from towerwind.sysid.synthetic import modal_tower

__all__ = ["fit_one_mode_oe"]


def _initial_frequency(us: np.ndarray, ys: np.ndarray, dt: float) -> float:
    """Peak of |P_uy / P_uu| (H1 estimate) above 0.05 Hz: the resonance of the tower."""
    nper = min(len(us), max(256, int(round(40.0 / dt))))
    f, puu = welch(us, fs=1 / dt, nperseg=nper)
    _, puy = csd(us, ys, fs=1 / dt, nperseg=nper)
    h = np.abs(puy) / np.where(puu > 0, puu, np.inf)
    band = (f > 0.05) & (f < 0.4 / dt)
    return float(f[band][np.argmax(h[band])]) if band.any() else 0.1 / dt


def fit_one_mode_oe(u: np.ndarray, y: np.ndarray, dt: float, *, decimate: int = 1,
                    detrend: str = "mean", frequency_hz: float | None = None,
                    input_names=("u",), output_names=("y",), input_units=("",),
                    output_units=("",)) -> StateSpaceModel:
    """Fit ``m x'' + c x' + k x = F + offset`` by output-error least squares.

    The parameters (natural frequency, damping ratio, static gain ``1/k``, output offset
    and the two initial states) minimise the *simulated* output error with
    ``scipy.optimize.least_squares``; the model is the exact zero-order-hold
    discretisation. Since ``m``, ``c``, ``k`` appear only through ``w_n``, ``zeta`` and
    ``1/k`` in the force-to-displacement transfer, those are fitted and ``m``, ``c``,
    ``k`` reported in ``meta["physical"]`` from them.

    Parameters
    ----------
    u : array_like of shape (N,)
        Force input (N).
    y : array_like of shape (N,)
        Displacement output (m).
    dt : float (s)
    decimate : int, optional
        Anti-aliased decimation before fitting (speed; the mode is far below Nyquist).
    detrend : {"mean", "linear", "none"}, optional
    frequency_hz : float, optional (Hz)
        Starting frequency; default the peak of the H1 estimate ``|P_uy / P_uu|``.
    input_names, output_names, input_units, output_units : sequence of str, optional

    Returns
    -------
    StateSpaceModel
        Order 2, ``K = 0`` (output error), with ``meta["physical"]``: ``frequency_hz``,
        ``damping_ratio``, ``stiffness`` (N/m), ``mass`` (kg), ``damping`` (N s/m).

    Raises
    ------
    InputDataError
        Bad or constant signals.
    ConvergenceError
        If the least-squares solver fails.
    """
    ua = as_signal_matrix(u, "input u")
    ya = as_signal_matrix(y, "output y")
    if ua.shape[1] != 1 or ya.shape[1] != 1:
        raise InputDataError(f"one-mode baseline is SISO; got {ua.shape[1]} inputs, "
                             f"{ya.shape[1]} outputs")
    if ua.shape[0] != ya.shape[0]:
        raise InputDataError(f"u has {ua.shape[0]} samples, y has {ya.shape[0]}")
    ud, u_off, _ = remove_trend(ua, detrend)
    yd, y_off, _ = remove_trend(ya, detrend)
    ud = decimate_signals(ud, decimate)[:, 0]
    yd = decimate_signals(yd, decimate)[:, 0]
    dt_id = dt * decimate
    su, sy = ud.std(), yd.std()
    if su == 0 or sy == 0:
        raise InputDataError("input or output is constant: nothing to fit")
    us, ys = ud / su, yd / sy
    f0 = frequency_hz or _initial_frequency(us, ys, dt_id)
    g0 = float(np.dot(us, ys) / np.dot(us, us))  # quasi-static gain
    g0 = g0 if g0 > 0 else 1.0

    def simulate(theta):
        fn, zeta, g = np.exp(theta[0]), np.exp(theta[1]), theta[2]
        a, b, c, d = modal_tower([fn], [zeta], [g], dt_id)
        yy, _ = simulate_state_space(a, b, c, d, us[:, None], theta[4:6].copy())
        return yy[:, 0] + theta[3], (a, b, c, d)

    def resid(theta):
        return simulate(theta)[0] - ys

    best = None
    for zeta0 in (0.02, 0.1):
        theta0 = np.array([np.log(f0), np.log(zeta0), g0, 0.0, 0.0, 0.0])
        sol = least_squares(resid, theta0, x_scale="jac", max_nfev=400)
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None or not np.all(np.isfinite(best.x)):
        raise ConvergenceError("one-mode output-error fit failed (non-finite parameters)")
    fn, zeta, g = float(np.exp(best.x[0])), float(np.exp(best.x[1])), float(best.x[2])
    _, (a, b, c, d) = simulate(best.x)
    k_phys = su / (g * sy) if g != 0 else np.inf        # N/m
    wn = 2 * np.pi * fn
    mass = k_phys / wn ** 2
    meta = {
        "settings": {"method": "one-mode output error", "decimate": int(decimate),
                     "detrend": detrend, "solver": "scipy.optimize.least_squares",
                     "status": int(best.status), "nfev": int(best.nfev)},
        "physical": {"frequency_hz": fn, "damping_ratio": zeta, "stiffness": k_phys,
                     "mass": mass, "damping": 2 * zeta * np.sqrt(k_phys * mass)},
        "offset_normalised": float(best.x[3]),
        "samples": int(ua.shape[0]),
        "sample_rate_hz": 1.0 / dt_id,
    }
    return StateSpaceModel(
        A=a, B=b, C=c, D=d, K=np.zeros((2, 1)), dt=dt_id,
        innovation_cov=np.array([[2 * best.cost / len(ys)]]), process_cov=np.zeros((2, 2)),
        input_names=tuple(input_names), output_names=tuple(output_names),
        input_units=tuple(input_units), output_units=tuple(output_units),
        input_scale=[su], output_scale=[sy], input_offset=u_off,
        output_offset=y_off + best.x[3] * sy, meta=meta,
    )
