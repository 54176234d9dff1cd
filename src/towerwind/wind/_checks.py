"""Private validation helpers of the wind subpackage (messages name parameter and value)."""

from __future__ import annotations

import numpy as np

from towerwind.exceptions import ConfigurationError, InputDataError


def finite(value, name: str, *, error=ConfigurationError) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise error(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(x):
        raise error(f"{name} must be finite, got {value!r}")
    return x


def positive(value, name: str, *, allow_zero: bool = False, error=ConfigurationError) -> float:
    x = finite(value, name, error=error)
    if x < 0.0 or (x == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise error(f"{name} must be {bound}, got {value!r}")
    return x


def count(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigurationError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ConfigurationError(f"{name} must be >= {minimum}, got {value!r}")
    return int(value)


def uniform_axis(values: np.ndarray, name: str, source: str) -> tuple[float, float]:
    """Start and spacing of a uniformly spaced, increasing coordinate."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise InputDataError(
            f"{source}: coordinate {name!r} needs >= 2 values, got shape {v.shape}"
        )
    d = np.diff(v)
    step = (v[-1] - v[0]) / (v.size - 1)
    if not np.all(np.isfinite(v)) or step <= 0.0:
        raise InputDataError(f"{source}: coordinate {name!r} must be finite and increasing")
    if np.max(np.abs(d - step)) > 1e-4 * step:
        raise InputDataError(
            f"{source}: coordinate {name!r} is not uniformly spaced "
            f"(steps {d.min():.6g}..{d.max():.6g})"
        )
    return float(v[0]), float(step)
