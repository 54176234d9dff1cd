"""Input checks of the aero API: every message names the argument and the bad value."""

from __future__ import annotations

from typing import Any

import numpy as np

from towerwind.exceptions import InputDataError


def _first_bad(a: np.ndarray, bad: np.ndarray) -> str:
    idx = np.unravel_index(int(np.flatnonzero(bad.ravel())[0]), a.shape) if a.ndim else ()
    val = a[idx] if a.ndim else a[()]
    where = f"[{', '.join(str(int(i)) for i in idx)}]" if a.ndim else ""
    try:
        return f"{where}={float(val):g}"
    except (TypeError, ValueError):
        return f"{where}={val!r}"


def as_float_array(value: Any, name: str, *, minimum: float | None = None,
                   strictly: bool = False, unit: str = "") -> np.ndarray:
    """``value`` as a float64 array; finite and (optionally) bounded below.

    Raises
    ------
    InputDataError
        Non-numeric, NaN/inf, or below ``minimum`` (``strictly``: at or below),
        naming ``name``, the index and the value.
    """
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputDataError(f"{name} must be numeric, got {value!r}") from exc
    u = f" {unit}" if unit else ""
    if a.size == 0:
        raise InputDataError(f"{name} is empty")
    bad = ~np.isfinite(a)
    if np.any(bad):
        raise InputDataError(f"{name} must be finite, got {name}{_first_bad(a, bad)}{u}")
    if minimum is not None:
        bad = a <= minimum if strictly else a < minimum
        if np.any(bad):
            cmp = ">" if strictly else ">="
            raise InputDataError(
                f"{name} must be {cmp} {minimum:g}{u}, got {name}{_first_bad(a, bad)}{u}"
            )
    return a


def as_vector(value: Any, name: str, **kw: Any) -> np.ndarray:
    """A 1-D float array (a scalar becomes length 1)."""
    a = np.atleast_1d(as_float_array(value, name, **kw))
    if a.ndim != 1:
        raise InputDataError(f"{name} must be 1-D, got shape {a.shape}")
    return a


#: Largest |pitch| (deg) the BEM accepts. The pitch only enters through the angle of
#: attack, which the polar lookup wraps to [-180, 180) deg, so 400 deg would silently act
#: as 40 deg; real pitch systems travel from a few degrees towards stall (< 0) to feather
#: (~90 deg), so anything beyond +-95 deg is a unit or typing mistake, not a state.
PITCH_LIMIT_DEG = 95.0


def check_pitch_range(pitch_deg: np.ndarray, name: str = "pitch_deg") -> np.ndarray:
    """Refuse pitch angles outside +-:data:`PITCH_LIMIT_DEG` (deg), naming the value."""
    a = np.asarray(pitch_deg, dtype=np.float64)
    bad = np.abs(a) > PITCH_LIMIT_DEG
    if np.any(bad):
        raise InputDataError(
            f"{name} must be within +-{PITCH_LIMIT_DEG:g} deg (fine pitch to feather; the BEM "
            f"would wrap larger angles modulo 360 deg), got {name}{_first_bad(a, bad)} deg"
        )
    return a


def as_grid(value: Any, name: str, **kw: Any) -> np.ndarray:
    """A grid axis: 1-D, finite, each value once, returned sorted ascending.

    Tables indexed by the axis (xarray selection, ROSCO's performance file) need
    unique increasing coordinates; the order a user types the values in carries no
    meaning, so it is sorted rather than refused.

    Raises
    ------
    InputDataError
        As :func:`as_vector`, or a value given twice (naming it).
    """
    a = np.sort(as_vector(value, name, **kw))
    dup = np.flatnonzero(np.diff(a) == 0.0)
    if dup.size:
        u = f" {kw['unit']}" if kw.get("unit") else ""
        raise InputDataError(f"{name} has the value {a[dup[0]]:g}{u} more than once; "
                             "each grid value must appear once")
    return a


def optional_density(value: Any, default: float) -> float:
    """``air_density`` override (kg/m^3) or the turbine's value."""
    if value is None:
        return float(default)
    a = as_float_array(value, "air_density", minimum=0.0, strictly=True, unit="kg/m^3")
    if a.ndim != 0:
        raise InputDataError(f"air_density must be a scalar, got shape {a.shape}")
    return float(a)
