"""Small pure metric functions of an estimate against its truth (keys of docs/dev/interfaces.md).

Samples where either series is not finite are dropped (the spectral metrics and the
lag use the finite samples as one series, which is right for isolated dropouts).
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from towerwind.exceptions import InputDataError

__all__ = [
    "band_coherence",
    "bias",
    "correlation",
    "lag_seconds",
    "rmse",
    "thrust_mean_abs_error_percent",
    "wind_metrics",
]


def _pair(est, true) -> tuple[np.ndarray, np.ndarray]:
    e = np.asarray(est, dtype=np.float64).ravel()
    t = np.asarray(true, dtype=np.float64).ravel()
    if e.shape != t.shape:
        raise InputDataError(f"estimate has {e.size} samples, truth {t.size}")
    ok = np.isfinite(e) & np.isfinite(t)
    if ok.sum() < 2:
        raise InputDataError("fewer than 2 finite (estimate, truth) pairs")
    return e[ok], t[ok]


def thrust_mean_abs_error_percent(est, true) -> float:
    """mean|est - true| / mean|true| x 100 (%) (thesis Table 5.2 reading)."""
    e, t = _pair(est, true)
    d = np.mean(np.abs(t))
    if d == 0:
        raise InputDataError("true thrust is zero throughout")
    return float(100.0 * np.mean(np.abs(e - t)) / d)


def rmse(est, true) -> float:
    """Root-mean-square error (units of the inputs)."""
    e, t = _pair(est, true)
    return float(np.sqrt(np.mean((e - t) ** 2)))


def bias(est, true) -> float:
    """Mean error est - true (units of the inputs)."""
    e, t = _pair(est, true)
    return float(np.mean(e - t))


def correlation(est, true) -> float:
    """Pearson correlation coefficient (thesis eq 5.1)."""
    e, t = _pair(est, true)
    return float(np.corrcoef(e, t)[0, 1])


def lag_seconds(est, true, dt: float, *, max_lag_s: float = 10.0) -> float:
    """Lag (s) of the estimate behind the truth from the cross-correlation peak.

    Positive when the estimate lags. Sub-sample precision by a parabola through the
    peak and its neighbours.
    """
    e, t = _pair(est, true)
    e = e - e.mean()
    t = t - t.mean()
    n = e.size
    m = int(min(max_lag_s / dt, n - 1))
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    c = np.fft.irfft(np.fft.rfft(e, nfft) * np.conj(np.fft.rfft(t, nfft)), nfft)
    lags = np.arange(-m, m + 1)
    cc = c[lags % nfft]
    i = int(np.argmax(cc))
    shift = 0.0
    if 0 < i < cc.size - 1:
        y0, y1, y2 = cc[i - 1], cc[i], cc[i + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            shift = 0.5 * (y0 - y2) / den
    return float((lags[i] + shift) * dt)


def band_coherence(est, true, dt: float, band: tuple[float, float], *,
                   nperseg: int | None = None) -> float:
    """Mean magnitude-squared coherence (scipy.signal.coherence) in a band (Hz)."""
    e, t = _pair(est, true)
    fs = 1.0 / dt
    if nperseg is None:
        # ~0.005 Hz resolution: several bins inside the 0.02-0.1 Hz band
        nperseg = min(e.size, int(round(200.0 * fs)))
    f, C = scipy.signal.coherence(e, t, fs=fs, nperseg=nperseg)
    s = (f >= band[0]) & (f <= band[1])
    if not s.any():
        raise InputDataError(f"no frequency bin in {band} Hz (record too short)")
    return float(np.mean(C[s]))


def wind_metrics(est, true, dt: float) -> dict[str, float]:
    """``wind_rmse_mps``, ``wind_bias_mps``, ``wind_correlation``, ``wind_lag_s``,
    ``coherence_low`` (0.02-0.1 Hz) and ``coherence_mid`` (0.1-0.5 Hz)."""
    return {"wind_rmse_mps": rmse(est, true), "wind_bias_mps": bias(est, true),
            "wind_correlation": correlation(est, true),
            "wind_lag_s": lag_seconds(est, true, dt),
            "coherence_low": band_coherence(est, true, dt, (0.02, 0.1)),
            "coherence_mid": band_coherence(est, true, dt, (0.1, 0.5))}
