"""Preprocessing for identification (thesis §3.5.2): trends, decimation, split, scaling."""

from __future__ import annotations

import numpy as np
from scipy.signal import resample_poly

from towerwind.exceptions import InputDataError

__all__ = ["as_signal_matrix", "decimate_signals", "remove_trend", "resample_to",
           "split_train_validation"]


def as_signal_matrix(x: np.ndarray, name: str) -> np.ndarray:
    """Signals as float64 (N, k), checked finite; names the signal and the first bad sample."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] < 2:
        raise InputDataError(f"{name} must have shape (N,) or (N, k) with N >= 2, "
                             f"got {np.shape(x)}")
    bad = ~np.isfinite(a)
    if bad.any():
        k = int(np.argmax(bad.any(axis=1)))
        raise InputDataError(f"{name} holds {int(bad.sum())} NaN/inf values (first at "
                             f"sample {k}); fill or cut gaps before identification")
    return a


def remove_trend(x: np.ndarray, kind: str = "mean") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Remove the mean or a straight line from each column.

    Parameters
    ----------
    x : ndarray of shape (N, k)
    kind : {"mean", "linear", "none"}

    Returns
    -------
    detrended : ndarray of shape (N, k)
    offset : ndarray of shape (k,)
        Mean of the original columns (``"none"``: zeros), to add back to model outputs.
    slope : ndarray of shape (k,)
        Removed slope per sample (zeros unless ``"linear"``).
    """
    if kind not in ("mean", "linear", "none"):
        raise InputDataError(f"detrend must be 'mean', 'linear' or 'none', got {kind!r}")
    k = x.shape[1]
    if kind == "none":
        return x.copy(), np.zeros(k), np.zeros(k)
    mean = x.mean(axis=0)
    if kind == "mean":
        return x - mean, mean, np.zeros(k)
    t = np.arange(x.shape[0], dtype=float)
    t -= t.mean()
    slope = (t @ (x - mean)) / (t @ t)
    return x - mean - np.outer(t, slope), mean, slope


def check_decimation(factor) -> int:
    """``factor`` as a decimation factor (an integer >= 1), else ``InputDataError``."""
    if isinstance(factor, bool) or not isinstance(factor, int | float | np.integer) \
            or int(factor) != factor or factor < 1:
        raise InputDataError(f"decimate must be a positive integer (1 = none), got {factor!r}")
    return int(factor)


def decimate_signals(x: np.ndarray, factor: int) -> np.ndarray:
    """Anti-aliased decimation by an integer factor (zero-phase polyphase FIR).

    ``scipy.signal.resample_poly`` low-passes at the new Nyquist frequency with a Kaiser
    window FIR and keeps every ``factor``-th sample; the mean is removed first, since
    the filter pads with zeros and would otherwise ring at the record ends.

    Parameters
    ----------
    x : ndarray of shape (N, k)
    factor : int
        Decimation factor (1 = unchanged).

    Returns
    -------
    ndarray of shape (ceil(N / factor), k)
    """
    factor = check_decimation(factor)
    if factor == 1:
        return x
    mean = x.mean(axis=0)
    return resample_poly(x - mean, 1, factor, axis=0) + mean


def split_train_validation(u: np.ndarray, y: np.ndarray, fraction: float = 0.75):
    """Split a record in time: the first `fraction` to identify, the rest to validate.

    Parameters
    ----------
    u, y : ndarray of shape (N, ...)
    fraction : float, optional
        Share of the samples in the training part, in (0, 1).

    Returns
    -------
    (u_train, y_train), (u_validation, y_validation)
    """
    if not 0.0 < fraction < 1.0:
        raise InputDataError(f"fraction must be in (0, 1), got {fraction}")
    if len(u) != len(y):
        raise InputDataError(f"u has {len(u)} samples, y has {len(y)}")
    k = int(round(fraction * len(u)))
    return (u[:k], y[:k]), (u[k:], y[k:])


def resample_to(x: np.ndarray, dt: float, dt_target: float) -> np.ndarray:
    """Decimate signals sampled at `dt` to a model's sample time `dt_target`.

    Parameters
    ----------
    x : array_like of shape (N,) or (N, k)
    dt : float (s)
        Sample time of `x`.
    dt_target : float (s)
        An integer multiple of `dt` (e.g. ``model.dt``).

    Returns
    -------
    ndarray, 1-D for 1-D `x`

    Raises
    ------
    InputDataError
        If `dt_target` is not an integer multiple of `dt`.
    """
    ratio = dt_target / dt
    factor = int(round(ratio))
    if factor < 1 or abs(ratio - factor) > 1e-6 * ratio:
        raise InputDataError(f"model sample time {dt_target:g} s is not an integer multiple of "
                             f"the record's {dt:g} s")
    a = np.asarray(x, dtype=float)
    out = decimate_signals(a[:, None] if a.ndim == 1 else a, factor)
    return out[:, 0] if a.ndim == 1 else out
