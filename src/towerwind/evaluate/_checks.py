"""Input checks shared by the evaluation metrics (private)."""

from __future__ import annotations

import math

import numpy as np

from towerwind.exceptions import InputDataError


def as_series(x, name: str) -> np.ndarray:
    """Return ``x`` as a 1-D float64 array or raise naming ``name``."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise InputDataError(
            f"{name}: expected a 1-D numeric array, got {type(x).__name__}"
        ) from None
    if a.ndim != 1:
        raise InputDataError(f"{name}: expected a 1-D array, got shape {a.shape}")
    return a


def positive_scalar(value, name: str) -> float:
    """Return ``value`` as a finite float > 0 or raise naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputDataError(f"{name} = {value!r}: expected a positive number") from None
    if not math.isfinite(v) or v <= 0.0:
        raise InputDataError(f"{name} = {value!r}: expected a finite number > 0")
    return v


def paired_valid(est, true, *, min_samples: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of samples where both ``est`` and ``true`` are finite.

    Used by the point-wise metrics (RMSE, bias, correlation...), whose value does
    not depend on the order of the samples, so dropping NaN pairs is harmless.
    """
    e = as_series(est, "est")
    t = as_series(true, "true")
    if e.shape != t.shape:
        raise InputDataError(f"{what}: est has {e.size} samples but true has {t.size}")
    ok = np.isfinite(e) & np.isfinite(t)
    n = int(ok.sum())
    if n < min_samples:
        raise InputDataError(
            f"{what}: {n} valid (finite in both est and true) samples of {e.size}; "
            f"at least {min_samples} are needed"
        )
    return e[ok], t[ok]


def contiguous_valid(est, true, *, min_samples: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Longest run of consecutive samples finite in both ``est`` and ``true``.

    Lag, coherence and transfer-function estimates need equally spaced samples, so
    NaN pairs cannot simply be dropped; the longest gap-free stretch is used instead
    (for an estimator this is usually everything after its warm-up).
    """
    e = as_series(est, "est")
    t = as_series(true, "true")
    if e.shape != t.shape:
        raise InputDataError(f"{what}: est has {e.size} samples but true has {t.size}")
    ok = np.isfinite(e) & np.isfinite(t)
    if ok.all():
        start, stop = 0, ok.size
    else:
        # Run boundaries from the edges of the finite mask padded with False.
        edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.astype(np.int8), [0]))))
        starts, stops = edges[0::2], edges[1::2]
        if starts.size == 0:
            start = stop = 0
        else:
            i = int(np.argmax(stops - starts))
            start, stop = int(starts[i]), int(stops[i])
    n = stop - start
    if n < min_samples:
        raise InputDataError(
            f"{what}: the longest gap-free stretch (finite in both est and true) has {n} "
            f"samples of {e.size}; at least {min_samples} are needed"
        )
    return e[start:stop], t[start:stop]
