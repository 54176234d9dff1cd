"""Quality measures of identified models."""

from __future__ import annotations

import numpy as np

from towerwind.exceptions import InputDataError

__all__ = ["fit_percent", "vaf"]


def _pair(y: np.ndarray, y_model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    y = np.asarray(y, dtype=float)
    yh = np.asarray(y_model, dtype=float)
    if y.shape != yh.shape:
        raise InputDataError(f"measured output has shape {y.shape}, model output {yh.shape}")
    if y.ndim == 1:
        y, yh = y[:, None], yh[:, None]
    return y, yh


def vaf(y: np.ndarray, y_model: np.ndarray) -> float | np.ndarray:
    """Variance accounted for, thesis eq 3.62: ``max(0, 1 - var(y - y_model)/var(y)) * 100``.

    Parameters
    ----------
    y : array_like of shape (N,) or (N, l)
        Measured output.
    y_model : array_like, same shape as `y`
        Simulated or predicted output.

    Returns
    -------
    float or ndarray of shape (l,) (%)
        One value per output column; a float for 1-D input. Constant offsets do not
        count (variances).

    Examples
    --------
    >>> round(vaf([1.0, 2.0, 3.0, 4.0], [1.1, 1.9, 3.1, 3.9]), 1)
    99.2
    """
    yy, yh = _pair(y, y_model)
    v = np.var(yy, axis=0)
    out = np.maximum(0.0, 1.0 - np.var(yy - yh, axis=0) / np.where(v > 0, v, np.nan)) * 100
    return float(out[0]) if np.ndim(y) == 1 else out


def fit_percent(y: np.ndarray, y_model: np.ndarray) -> float | np.ndarray:
    """Normalised root-mean-square fit ``100 (1 - ||y - y_model|| / ||y - mean(y)||)``.

    Parameters
    ----------
    y : array_like of shape (N,) or (N, l)
    y_model : array_like, same shape as `y`

    Returns
    -------
    float or ndarray of shape (l,) (%)
        Can be negative; unlike :func:`vaf` an offset error counts.
    """
    yy, yh = _pair(y, y_model)
    den = np.linalg.norm(yy - yy.mean(axis=0), axis=0)
    out = 100.0 * (1.0 - np.linalg.norm(yy - yh, axis=0) / np.where(den > 0, den, np.nan))
    return float(out[0]) if np.ndim(y) == 1 else out
