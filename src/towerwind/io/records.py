"""Time-series records: OpenFAST ``.outb``/``.out``, netCDF, Parquet and CSV as ``xarray.Dataset``.

A *record* is an ``xarray.Dataset`` with one coordinate ``time`` (s, uniform) and
data variables named by OpenFAST channel (``RtAeroFxh``, ``TTDspFA``...) whose
``attrs["units"]`` are the unit strings OpenFAST writes (``"kN"``, ``"kN-m"``,
``"m/s^2"``...). Dataset attrs: ``source`` (file) and ``dt`` (s).
"""

from __future__ import annotations

import csv
import json
import math
import re
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.io.channels import CHANNELS, si_conversion

__all__ = [
    "RecordWarning",
    "channel_si",
    "check_record",
    "read_record",
    "record_from_arrays",
    "require_channels",
    "time_slice",
    "write_record",
]

_FORMAT_VERSION = 1
_ATTRS_KEY = "towerwind_attrs_json"
_PARQUET_KEY = b"towerwind"
_TIME_NAMES = ("Time", "time", "TIME")
# "Name_[unit]" (openfast-io DataFrame), "Name [unit]", "Name (unit)"
_HEADER_UNIT = re.compile(r"^\s*(?P<name>[^\[\(]+?)[_\s]*[\[\(](?P<unit>[^\]\)]*)[\]\)]\s*$")

# Relative tolerance on the sample interval. Binary/netCDF/Parquet times are exact to
# rounding; text formats print time with few decimals (0.00625 s as 0.0063), so they get a
# looser check (a missing sample is a 100 % deviation, still caught) and are re-gridded.
_DT_RTOL_EXACT = 1e-6
_DT_RTOL_TEXT = 0.02
# |t| beyond this is not a time in seconds (~3200 years): integer epoch ms/us/ns taken as s
_T_ABS_MAX = 1e11

_NAN_POLICIES = ("raise", "keep")

# time units accepted for a Time column/coordinate: factor to s and pandas' unit name
_TIME_UNITS: dict[str, tuple[float, str]] = {
    "s": (1.0, "s"), "sec": (1.0, "s"), "secs": (1.0, "s"), "second": (1.0, "s"),
    "seconds": (1.0, "s"),
    "ms": (1e-3, "ms"), "msec": (1e-3, "ms"), "millisecond": (1e-3, "ms"),
    "milliseconds": (1e-3, "ms"),
    "us": (1e-6, "us"), "microsecond": (1e-6, "us"), "microseconds": (1e-6, "us"),
    "ns": (1e-9, "ns"), "nanosecond": (1e-9, "ns"), "nanoseconds": (1e-9, "ns"),
    "min": (60.0, "min"), "minute": (60.0, "min"), "minutes": (60.0, "min"),
    "h": (3600.0, "h"), "hr": (3600.0, "h"), "hour": (3600.0, "h"), "hours": (3600.0, "h"),
    "d": (86400.0, "D"), "day": (86400.0, "D"), "days": (86400.0, "D"),
}
# CF convention: "<unit> since <reference date>"
_CF_SINCE = re.compile(r"^\s*(?P<unit>[A-Za-z]+)\s+since\s+(?P<ref>\S.*?)\s*$")
_ISO_DATE = re.compile(r"^\s*\d{4}-\d{1,2}-\d{1,2}([ T]|$)")
# Number spellings that decide a table's decimal separator: "0,01" / "-1,5e-3" (decimal
# comma), "0.01" / ".5" (decimal point), "1.234,5" (points grouping thousands, comma decimal)
_COMMA_NUMBER = re.compile(r"^\s*[+-]?\d*,(?P<frac>\d+)(?P<exp>[eE][+-]?\d+)?\s*$")
_POINT_NUMBER = re.compile(r"^\s*[+-]?(\d+\.\d*|\.\d+)([eE][+-]?\d+)?\s*$")
_GROUPED_NUMBER = re.compile(r"^\s*[+-]?\d{1,3}(\.\d{3})+,\d*\s*$")
# data lines sampled to decide the decimal separator (the first rows suffice for a
# machine-written table; reading a whole 100-MB file twice does not)
_DECIMAL_SAMPLE_LINES = 200
_JUNK_NAME = re.compile(r"^\s*(Unnamed: \d+.*)?\s*$")


class RecordWarning(UserWarning):
    """A record was readable but something in it was ignored (e.g. a text column)."""


def _nan_policy(nan: str) -> str:
    if not isinstance(nan, str) or nan not in _NAN_POLICIES:
        raise ConfigurationError(
            f"nan={nan!r} is not a NaN policy; use one of "
            f"{', '.join(map(repr, _NAN_POLICIES))}")
    return nan


def _ft(x: float) -> str:
    """Format a time for messages (epoch seconds need more than 6 digits)."""
    return f"{x:.6g}" if abs(x) < 1e5 else f"{x:.4f}"


def _resolution(values: np.ndarray) -> float:
    """Spacing of adjacent representable values at the largest |value| (0 for non-floats)."""
    v = np.asarray(values)
    if v.dtype.kind != "f" or v.size == 0:
        return 0.0
    a = np.abs(v[np.isfinite(v)])
    return float(np.spacing(a.max())) if a.size else 0.0


# --------------------------------------------------------------------------- validation
def _check_time(t: np.ndarray, source: str, rtol: float, res: float = 0.0) -> float:
    """Validate a time vector (finite, strictly increasing, uniform) and return dt (s).

    `res` (s) is the resolution of the stored times (float spacing at the largest |t|):
    the intervals may deviate from the mean by ``rtol * dt + 2 * res``.
    """
    name = "Time"
    if t.ndim != 1 or t.size < 2:
        raise InputDataError(f"{source}: channel {name!r} must hold at least 2 samples, "
                             f"got shape {t.shape}")
    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        raise InputDataError(f"{source}: channel {name!r} has {int(bad.sum())} non-finite "
                             f"values (first at sample {k})")
    res = max(res, _resolution(np.asarray(t, dtype=float)))
    tmax = float(np.max(np.abs(t)))
    if tmax > _T_ABS_MAX:
        raise InputDataError(
            f"{source}: channel {name!r} reaches |t| = {tmax:.6g} s (> {_T_ABS_MAX:.0e} s): "
            "not seconds (integer epoch ms/us/ns?); store it as datetime64, or give its "
            "unit (e.g. 'nanoseconds since 1970-01-01')")
    tr = np.asarray(t, dtype=float) - float(t[0])
    d = np.diff(tr)
    if (d == 0).any():
        k = int(np.argmax(d == 0))
        n_dup = int((d == 0).sum())
        raise InputDataError(f"{source}: channel {name!r} has {n_dup} duplicate "
                             f"time{'s' if n_dup > 1 else ''} (first t = {_ft(t[k])} s at "
                             f"samples {k} and {k + 1}; a row written twice?)")
    if (d < 0).any():
        k = int(np.argmax(d < 0))
        raise InputDataError(f"{source}: channel {name!r} is not increasing "
                             f"(t = {_ft(t[k])} s then {_ft(t[k + 1])} s at sample {k + 1})")
    dt = float(tr[-1] / (t.size - 1))
    if 2.0 * res > 0.5 * dt:
        raise InputDataError(
            f"{source}: channel {name!r} is stored with a resolution of {res:.3g} s at "
            f"|t| = {_ft(tmax)} s, too coarse for the interval {dt:.6g} s (store time in "
            "float64 or relative to the start)")
    dev = np.abs(d - dt)
    k = int(np.argmax(dev))
    if dev[k] > rtol * dt + 2.0 * res:
        raise InputDataError(
            f"{source}: channel {name!r} is not uniformly sampled: interval {d[k]:.6g} s at "
            f"t = {_ft(t[k])} s against the mean {dt:.6g} s (gap or jitter; resample first)")
    return dt


# Times whose first sample lies beyond this (s; 11.6 days) are clock times, not times
# since the start of a run (epoch seconds): they are stored relative to the first sample,
# where float64 resolves them to 1e-13 s instead of 2.4e-7 s at 1.7e9 s
_REBASE_ABOVE_S = 1e6


def _is_clock(t: np.ndarray) -> bool:
    return t.size > 0 and bool(np.isfinite(t[0])) and abs(float(t[0])) > _REBASE_ABOVE_S


def _nice_interval(dt: float, tol: float) -> float:
    """A decimal (0.01 s) or whole-rate (1/60 s) interval within ``tol`` of ``dt``, or dt."""
    cands = [round(dt, 9)]
    if dt > 0 and round(1.0 / dt):
        cands.append(1.0 / round(1.0 / dt))
    best = min(cands, key=lambda c: abs(dt - c))  # the nearer of the two readings
    return float(best) if abs(dt - best) <= tol else dt


def _rebase_clock(t: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
    """Clock times (first sample beyond :data:`_REBASE_ABOVE_S`) counted from the first.

    Returns the times and ``{"clock_offset_s": t0}`` (empty for times since a start).
    The clock's zero is not guessed (Unix, GPS and LabVIEW seconds all look alike), so
    no date is set; a datetime or a CF "since" unit gives ``time_origin`` instead.
    """
    t = np.asarray(t, dtype=float)
    if not _is_clock(t):
        return t, {}
    t0 = float(t[0])
    return t - t0, {"clock_offset_s": t0}


def _regrid(t: np.ndarray) -> tuple[np.ndarray, float, dict[str, Any]]:
    """Least-squares uniform grid ``t0 + k dt`` through the given times.

    Returns the grid, dt and the attributes to add. Clock times are re-based to start
    at 0 (:func:`_rebase_clock`); their fitted dt still carries the clock's rounding (the
    float spacing at |t| over the record's span), so a decimal or whole-rate interval
    within that is restored, as the times cannot tell them apart. Otherwise every
    interval would carry the float spacing at |t| (2.4e-7 s at 1.7e9 s), and a sample
    time compared with another record's (a model's, a calibration's) would differ by it.
    """
    t = np.asarray(t, dtype=float)
    k = np.arange(t.size, dtype=float)
    # fit on t - t[0]: exact for epoch times, where a fit on t itself loses digits
    dt, a = np.polyfit(k, t - t[0], 1)
    # the fit's round-off (a = -3e-14 s for a record printed from 0) must not move
    # the first sample across a t_min boundary: snap the start to the stored one
    if abs(a) < 1e-6 * abs(dt):
        a = 0.0
    t0 = float(t[0])
    if _is_clock(t):
        tol = max(1e-9 * abs(dt), 4.0 * _resolution(t) / max(t.size - 1, 1))
        dt = _nice_interval(float(dt), tol)
        return dt * k, float(dt), {"clock_offset_s": t0 + a}
    return t0 + (a + dt * k), float(dt), {}


def _needs_regrid(dt: float, res: float, rtol: float) -> bool:
    """Times whose float resolution is not negligible against the tolerance."""
    return res > 0.01 * rtol * dt


def _check_values(name: str, v: np.ndarray, t: np.ndarray, source: str,
                  nan: str = "raise") -> tuple[np.ndarray, int]:
    """Check one channel; return it (inf -> NaN under ``nan="keep"``) and its NaN count."""
    if not np.issubdtype(v.dtype, np.number) and v.dtype != bool:
        raise InputDataError(f"{source}: channel {name!r} is not numeric (dtype {v.dtype})")
    if np.issubdtype(v.dtype, np.floating) or np.issubdtype(v.dtype, np.complexfloating):
        bad = ~np.isfinite(v)
        if bad.any():
            if nan == "raise":
                k = int(np.argmax(bad))
                raise InputDataError(
                    f"{source}: channel {name!r} has {int(bad.sum())} NaN/inf values "
                    f"(first at t = {_ft(t[k])} s, sample {k}; read with nan='keep' to "
                    "keep them)")
            inf = bad & ~np.isnan(v)
            if inf.any():
                v = v.copy()
                v[inf] = np.nan
            return v, int(bad.sum())
    return v, 0


def _time_values_s(values: np.ndarray, source: str) -> np.ndarray:
    """Time coordinate values as float seconds (datetime64 -> seconds since the first)."""
    v = np.asarray(values)
    if v.dtype.kind == "M":
        return _datetime_seconds(v, source)[0]
    if v.dtype.kind == "m":
        return v / np.timedelta64(1, "s")
    return np.asarray(v, dtype=float)


def _check_record(ds: xr.Dataset, src: str, nan: str) -> tuple[float, dict[str, int]]:
    if "time" not in ds.coords:
        raise InputDataError(f"{src}: no 'time' coordinate (have {list(ds.coords)})")
    raw = np.asarray(ds["time"].values)
    t = _time_values_s(raw, src)
    dt = _check_time(t, src, _DT_RTOL_EXACT, _resolution(raw))
    counts: dict[str, int] = {}
    for name, var in ds.data_vars.items():
        if var.dims == ("time",):
            _, n = _check_values(str(name), np.asarray(var.values), t, src, nan)
            if n:
                counts[str(name)] = n
    return dt, counts


def check_record(ds: xr.Dataset, *, source: str | None = None, nan: str = "raise") -> float:
    """Check that a dataset is a valid record and return its sample interval.

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset with a ``time`` coordinate (s, or datetime64).
    source : str, optional
        Name used in error messages; default ``ds.attrs["source"]``.
    nan : {"raise", "keep"}, optional
        ``"raise"`` (default): NaN/inf in a channel is an error. ``"keep"``: NaN/inf
        are accepted (``ds`` is not modified).

    Returns
    -------
    dt : float (s)
        Mean sample interval.

    Raises
    ------
    InputDataError
        No ``time`` coordinate; time non-finite, duplicated, decreasing or non-uniform;
        (``nan="raise"``) a channel on ``time`` holding NaN/inf.
    ConfigurationError
        `nan` is not ``"raise"`` or ``"keep"``.
    """
    _nan_policy(nan)
    src = source or str(ds.attrs.get("source", "<dataset>"))
    dt, _ = _check_record(ds, src, nan)
    return dt


# --------------------------------------------------------------------------- time axis
def _datetime_seconds(values: Any, source: str) -> tuple[np.ndarray, str]:
    """datetime64 (or tz-aware pandas) times -> (seconds since the first, ISO origin).

    NaT become NaN (refused later by :func:`_check_time`).
    """
    import pandas as pd

    idx = pd.DatetimeIndex(values)
    tz = idx.tz
    naive = idx.tz_convert(None) if tz is not None else idx  # UTC for tz-aware times
    arr = naive.to_numpy()
    bad = np.isnat(arr)
    if bad.all():
        raise InputDataError(f"{source}: channel 'Time' has {arr.size} non-finite values "
                             "(all NaT)")
    first = arr[~bad][0]
    t = np.full(arr.shape, np.nan)
    # integer nanoseconds since the first sample: exact (never the raw epoch count as s)
    t[~bad] = (arr[~bad] - first).astype("timedelta64[ns]").astype(np.int64) * 1e-9
    origin = pd.Timestamp(first)
    if tz is not None:
        origin = origin.tz_localize("UTC").tz_convert(tz)
    return t, origin.isoformat()


def _time_unit(unit: str | None, source: str, what: str) -> tuple[float, str, str | None]:
    """Parse a time unit: (factor to s, pandas unit, CF reference date or None)."""
    u = (unit or "").strip().strip("()[]").strip()
    if u == "":
        return 1.0, "s", None
    ref = None
    m = _CF_SINCE.match(u)
    if m:
        u, ref = m.group("unit"), m.group("ref")
    key = u if u in _TIME_UNITS else u.lower()
    if key not in _TIME_UNITS:
        raise InputDataError(
            f"{source}: {what} has unit {unit!r}, which is not a time unit (s, ms, min, h, "
            "or CF '<unit> since <date>')")
    factor, pdu = _TIME_UNITS[key]
    return factor, pdu, ref


def _numeric_time(raw: np.ndarray, unit: str | None, source: str,
                  what: str) -> tuple[np.ndarray, float, str | None]:
    """Numeric times with a unit -> (seconds, resolution (s), ISO origin or None)."""
    import pandas as pd

    factor, pdu, ref = _time_unit(unit, source, what)
    raw = np.asarray(raw)
    if raw.dtype.kind not in "iuf":
        raise InputDataError(f"{source}: {what} is not numeric (dtype {raw.dtype})")
    res = _resolution(raw) * factor
    if ref is None:
        t = raw.astype(float)
        if factor != 1.0:
            t = t * factor
        return t, max(res, _resolution(t)), None
    ok = np.flatnonzero(np.isfinite(raw)) if raw.dtype.kind == "f" else np.arange(raw.size)
    if ok.size == 0:
        return raw.astype(float), res, None  # refused as non-finite by _check_time
    if raw.dtype.kind == "u":
        raw = raw.astype(np.int64)  # differences of unsigned times must not wrap around
    first = raw[ok[0]]
    t = (raw - first).astype(float) * factor  # offsets from the first sample: exact for ints
    try:
        origin = pd.Timestamp(ref) + pd.to_timedelta(first.item(), unit=pdu)
    except (ValueError, TypeError, OverflowError) as exc:
        raise InputDataError(f"{source}: {what} has unit {unit!r} with an unreadable "
                             f"reference date: {exc}") from None
    return t, max(res, _resolution(t)), origin.isoformat()


def _any_time(raw: Any, unit: str | None, source: str,
              what: str) -> tuple[np.ndarray, float, str | None]:
    """Times of any storage (numeric + unit, datetime64, timedelta64, ISO strings)."""
    import pandas as pd

    if isinstance(raw, pd.DatetimeIndex | pd.Series) and isinstance(
            raw.dtype, pd.DatetimeTZDtype):
        t, origin = _datetime_seconds(raw, source)
        return t, 0.0, origin
    raw = np.asarray(raw)
    kind = raw.dtype.kind
    if kind == "M":
        t, origin = _datetime_seconds(raw, source)
        return t, 0.0, origin
    if kind == "m":
        return raw / np.timedelta64(1, "s"), 0.0, None
    if kind in "OUST":
        s = pd.Series(raw)
        first = next((x for x in s if isinstance(x, str) and x.strip()), None)
        if first is not None and _ISO_DATE.match(first):
            try:
                parsed = pd.to_datetime(s, format="ISO8601")
            except (ValueError, TypeError):
                try:  # mixed UTC offsets
                    parsed = pd.to_datetime(s, format="ISO8601", utc=True)
                except (ValueError, TypeError) as exc:
                    raise InputDataError(f"{source}: {what} holds unreadable datetimes: "
                                         f"{exc}") from None
            t, origin = _datetime_seconds(parsed, source)
            return t, 0.0, origin
        try:
            raw = raw.astype(float)
        except (ValueError, TypeError):
            raise InputDataError(f"{source}: {what} is not numeric and not ISO 8601 "
                                 f"datetimes (first value {first!r}){_comma_hint(first)}"
                                 ) from None
    return _numeric_time(raw, unit, source, what)


# --------------------------------------------------------------------------- construction
def _wanted(channels: Iterable[str] | str | None) -> list[str] | None:
    if channels is None:
        return None
    wanted = [channels] if isinstance(channels, str) else list(channels)
    return [c for c in wanted if c not in _TIME_NAMES]


def _build(time: np.ndarray, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
           source: str, attrs: Mapping[str, Any] | None, channels: Iterable[str] | None,
           rtol: float, regrid: bool, *, res: float = 0.0, nan: str = "raise",
           origin: str | None = None) -> xr.Dataset:
    time = np.asarray(time)
    res = max(res, _resolution(time))
    time = time.astype(float)
    dt = _check_time(time, source, rtol, res)
    if regrid or _needs_regrid(dt, res, rtol):
        # least squares through all stored times: rounding of the endpoints alone would bias dt
        time, dt, rebased = _regrid(time)
    else:
        time, rebased = _rebase_clock(time)
    names = list(columns)
    wanted = _wanted(channels)
    if wanted is not None:
        missing = [c for c in wanted if c not in columns]
        if missing:
            raise InputDataError(
                f"{source}: missing channel(s) {', '.join(map(repr, missing))} "
                f"(available: {', '.join(names)})")
        names = wanted
    data_vars = {}
    counts: dict[str, int] = {}
    for n in names:
        v = np.asarray(columns[n])
        if v.shape != time.shape:
            raise InputDataError(f"{source}: channel {n!r} has {v.size} samples, "
                                 f"'Time' has {time.size}")
        v, count = _check_values(n, v, time, source, nan)
        if count:
            counts[n] = count
        data_vars[n] = xr.Variable(("time",), v, {"units": str(units.get(n, ""))})
    all_attrs: dict[str, Any] = {"source": source, "dt": dt, **rebased}
    if origin is not None:
        all_attrs["time_origin"] = origin
    if attrs:
        all_attrs.update(attrs)
    if nan == "keep":
        all_attrs["nan_counts"] = counts
    return xr.Dataset(data_vars, coords={"time": ("time", time, {"units": "s"})},
                      attrs=all_attrs)


def record_from_arrays(time: np.ndarray, data: Mapping[str, np.ndarray],
                       units: Mapping[str, str] | None = None, *, source: str = "<memory>",
                       attrs: Mapping[str, Any] | None = None,
                       nan: str = "raise") -> xr.Dataset:
    """Build a validated record from arrays.

    Parameters
    ----------
    time : array_like of shape (n,) (s)
        Uniformly spaced sample times. Times whose float resolution matters (epoch
        seconds, float32) are re-gridded to the least-squares ``t0 + k dt``; clock times
        (first sample beyond 1e6 s) start at 0, the subtracted value in
        ``attrs["clock_offset_s"]``.
    data : mapping of str to array_like of shape (n,)
        Channel name -> values in the units given by `units`.
    units : mapping of str to str, optional
        Channel name -> OpenFAST unit string. Channels not given here take the unit
        of towerwind's channel table (:data:`towerwind.io.CHANNELS`), else ``""``.
    source : str, optional
        Provenance written to ``attrs["source"]``.
    attrs : mapping, optional
        Extra dataset attributes.
    nan : {"raise", "keep"}, optional
        NaN policy, as in :func:`read_record`.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    InputDataError
        Non-uniform/duplicate time, NaNs (``nan="raise"``), length mismatch.
    ConfigurationError
        Unknown `nan` policy.

    Examples
    --------
    >>> ds = record_from_arrays([0.0, 0.1, 0.2], {"TTDspFA": [0.1, 0.2, 0.1]})
    >>> ds["TTDspFA"].attrs["units"], ds.attrs["dt"]
    ('m', 0.1)
    """
    _nan_policy(nan)
    u = {n: (units or {}).get(n, CHANNELS[n].units if n in CHANNELS else "") for n in data}
    cols = {n: np.asarray(v) for n, v in data.items()}
    return _build(np.asarray(time), cols, u, source, attrs, None,
                  _DT_RTOL_EXACT, regrid=False, nan=nan)


# --------------------------------------------------------------------------- readers
def _split_header(col: str) -> tuple[str, str | None]:
    m = _HEADER_UNIT.match(col)
    if m:
        return m.group("name").strip(), m.group("unit").strip()
    return col.strip(), None


def _is_empty(v: Any) -> bool:
    """True for a column holding only missing values (NaN, None, empty strings)."""
    v = np.asarray(v)
    if v.dtype.kind == "f":
        return bool(np.isnan(v).all())
    if v.dtype.kind in "OUST":
        return all(x is None or (isinstance(x, float) and math.isnan(x))
                   or (isinstance(x, str) and x.strip() == "") for x in v.ravel())
    return False


def _as_channel(v: Any) -> np.ndarray | None:
    """A column as a numeric array, or None if it is text, datetime or timedelta."""
    v = np.asarray(v)
    if v.dtype.kind in "biufc":
        return v
    if v.dtype.kind == "O":
        try:  # numbers stored as objects (None for missing values)
            return v.astype(float)
        except (ValueError, TypeError):
            return None
    return None


def _columns_from_table(names: list[str], arrays: list[Any], unit_row: list[str] | None,
                        source: str, channels: Iterable[str] | str | None = None,
                        ) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str], float,
                                   str | None]:
    """Split named columns into time, channels and units (header or unit-row units).

    Returns time (s), channels, units, the time resolution (s) and the ISO time origin
    (datetime times) or None. Empty unnamed columns are dropped; text/datetime columns
    are dropped with a :class:`RecordWarning` unless requested in `channels`.
    """
    keep = [i for i, (n, a) in enumerate(zip(names, arrays, strict=True))
            if not (_JUNK_NAME.match(n) and _is_empty(a))]
    names = [names[i] for i in keep]
    arrays = [arrays[i] for i in keep]
    if unit_row is not None:
        unit_row = [unit_row[i] for i in keep]
    parsed = [_split_header(c) for c in names]
    clean = [p[0] for p in parsed]
    dup = sorted({c for c in clean if clean.count(c) > 1})
    if dup:
        raise InputDataError(f"{source}: duplicate channel name(s) {', '.join(map(repr, dup))}")
    tcol = next((i for i, c in enumerate(clean) if c in _TIME_NAMES), None)
    if tcol is None:
        raise InputDataError(f"{source}: no 'Time' column (columns: {', '.join(clean)})")
    tunit = parsed[tcol][1]
    if unit_row is not None:
        tunit = unit_row[tcol].strip().strip("()[]").strip()
    t, res, origin = _any_time(arrays[tcol], tunit, source, f"column {clean[tcol]!r}")
    wanted = _wanted(channels)
    cols: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for i, (name, unit) in enumerate(parsed):
        if i == tcol:
            continue
        v = _as_channel(arrays[i])
        if v is None:
            dtype = getattr(arrays[i], "dtype", type(arrays[i]))
            if wanted is not None:
                if name in wanted:
                    raise InputDataError(f"{source}: column {name!r} is not numeric "
                                         f"(dtype {dtype})")
                continue  # not asked for: nothing to warn about
            first = next((x for x in np.asarray(arrays[i]).ravel()
                          if isinstance(x, str) and x.strip()), None)
            warnings.warn(f"{source}: column {name!r} is not numeric (dtype {dtype}); "
                          f"dropped{_comma_hint(first)}", RecordWarning, stacklevel=4)
            continue
        if unit_row is not None:
            unit = unit_row[i].strip().strip("()[]").strip()
        if unit is None or unit == "":
            unit = CHANNELS[name].units if name in CHANNELS else ""
        cols[name] = v
        units[name] = unit
    return t, cols, units, res, origin


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _is_units_row(row: list[str]) -> bool:
    """A second line is a units row if it holds no number and no date (data rows do).

    Decimal-comma numbers count as numbers: otherwise the first data row of a European
    table ("0,01;0,39") would be taken for units and silently dropped.
    """
    fields = [c for c in row if c.strip() != ""]
    return bool(fields) and not any(_is_number(c) or _COMMA_NUMBER.match(c)
                                    or _ISO_DATE.match(c) for c in fields)


_DECIMAL_POINT_ADVICE = ("; write the file with decimal points (e.g. pandas.read_csv(path, "
                         "sep=';', decimal=',').to_csv(new_path, index=False))")


def _comma_hint(value: Any) -> str:
    """Advice for a text value that is a decimal-comma number ("" for anything else)."""
    if not (isinstance(value, str) and _COMMA_NUMBER.match(value)):
        return ""
    return (f"; {value!r} looks like a number with a decimal comma, which is read only "
            "from a ';'-, tab- or space-separated CSV whose numbers all use it"
            + _DECIMAL_POINT_ADVICE)


def _sample_fields(path: Path, delim: str | None, skip: int) -> list[str]:
    """Non-empty fields of the first data lines (after `skip` header lines)."""
    fields: list[str] = []
    with path.open(newline="") as f:
        for k, line in enumerate(f):
            if k < skip:
                continue
            if k >= skip + _DECIMAL_SAMPLE_LINES:
                break
            row = line.split() if delim is None else next(csv.reader([line], delimiter=delim),
                                                            [])
            fields.extend(c.strip() for c in row if c.strip())
    return fields


def _decimal_separator(path: Path, delim: str | None, skip: int, source: str) -> str:
    """``","`` when the table's numbers unambiguously use decimal commas, else ``"."``.

    Decimal commas are read when the separator is not a comma and no sampled number
    has a decimal point or could be a thousands grouping ("1,500"); every other mix
    is refused, since guessing would scale values by 1000 without a word.
    """
    fields = _sample_fields(path, delim, skip)
    commas = [c for c in fields if _COMMA_NUMBER.match(c)]
    if not commas:
        return "."
    found = f"{source}: numbers with a decimal comma (e.g. {commas[0]!r})"
    convert = _DECIMAL_POINT_ADVICE
    if delim == ",":
        raise InputDataError(f"{found} in a comma-separated file: the comma cannot be both "
                             f"the separator and the decimal mark{convert}")
    grouped = next((c for c in fields if _GROUPED_NUMBER.match(c)), None)
    if grouped is not None:
        raise InputDataError(f"{found} and points grouping thousands (e.g. {grouped!r}) "
                             f"are not read{convert}")
    points = next((c for c in fields if _POINT_NUMBER.match(c)), None)
    if points is not None:
        raise InputDataError(f"{found} and with a decimal point (e.g. {points!r}): the "
                             f"decimal separator is ambiguous{convert}")
    if all(len(m["frac"]) == 3 and not m["exp"] for m in map(_COMMA_NUMBER.match, commas)):
        raise InputDataError(f"{found}, but every such number has exactly 3 digits after "
                             "the comma, so it may as well be a thousands separator "
                             f"(1,500 = 1500): the decimal separator is ambiguous{convert}")
    return ","


def _read_csv(path: Path, channels, source: str, nan: str = "raise") -> xr.Dataset:
    import pandas as pd

    with path.open(newline="") as f:
        head = f.readline()
        second = f.readline()
    delim = "\t" if "\t" in head else ";" if ";" in head else "," if "," in head else None
    if delim is None:
        header = head.split()
        row2 = second.split()
    else:
        header = next(csv.reader([head], delimiter=delim))
        row2 = next(csv.reader([second], delimiter=delim)) if second.strip() else []
    unit_row = None
    if row2 and _is_units_row(row2):
        if len(row2) != len(header):
            raise InputDataError(f"{source}: units row has {len(row2)} fields, header "
                                 f"{len(header)}")
        unit_row = row2
    decimal = _decimal_separator(path, delim, 1 if unit_row is None else 2, source)
    try:
        # index_col=False: a trailing separator on the data lines must not turn Time
        # into the index
        df = pd.read_csv(path, sep=delim if delim else r"\s+", header=0, index_col=False,
                         skiprows=[1] if unit_row is not None else None, decimal=decimal)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputDataError(f"{source}: cannot parse as CSV: {exc}") from None
    arrays: list[Any] = []
    for c in df.columns:
        try:
            arrays.append(df[c].to_numpy(dtype=float))
        except (ValueError, TypeError):
            arrays.append(df[c].to_numpy())  # text or datetimes: sorted out below
    t, cols, units, res, origin = _columns_from_table(
        [str(c) for c in df.columns], arrays, unit_row, source, channels)
    return _build(t, cols, units, source, None, channels, _DT_RTOL_TEXT,
                  regrid=True, res=res, nan=nan, origin=origin)


def _read_openfast(path: Path, channels, source: str, nan: str = "raise") -> xr.Dataset:
    from openfast_io.FAST_output_reader import FASTOutputFile, load_binary_output

    try:
        if path.suffix.lower() == ".out" and _looks_binary(path):
            # openfast-io falls through to its ASCII parser for binary .out files
            data, info, _ = load_binary_output(str(path))
        else:
            f = FASTOutputFile(str(path))
            data, info = f.data, f.info
    except Exception as exc:  # openfast-io raises bare Exception/AssertionError on bad files
        raise InputDataError(f"{source}: cannot read as OpenFAST output: {exc}") from None
    names = [str(n).strip() for n in info["attribute_names"]]
    units = [str(u).strip() for u in (info.get("attribute_units") or [""] * len(names))]
    data = np.asarray(data, dtype=float)
    if data.ndim != 2 or data.shape[1] != len(names):
        raise InputDataError(f"{source}: {len(names)} channel names but data of shape "
                             f"{data.shape}")
    arrays = [data[:, i] for i in range(data.shape[1])]
    t, cols, u, res, origin = _columns_from_table(names, arrays, units, source, channels)
    binary = path.suffix.lower() == ".outb" or _looks_binary(path)
    attrs: dict[str, Any] = {}
    if info.get("description"):
        attrs["description"] = str(info["description"]).strip()
    return _build(t, cols, u, source, attrs, channels,
                  _DT_RTOL_EXACT if binary else _DT_RTOL_TEXT, regrid=not binary,
                  res=res, nan=nan, origin=origin)


def _looks_binary(path: Path) -> bool:
    with path.open("rb") as f:
        chunk = f.read(512)
    return b"\x00" in chunk


def _decode_attrs(raw: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in raw.items()
           if k != _ATTRS_KEY}
    if _ATTRS_KEY in raw:
        out.update(json.loads(raw[_ATTRS_KEY]))
    return out


def _set_time(ds: xr.Dataset, source: str) -> xr.Dataset:
    """Convert the ``time`` coordinate to float seconds (unit, CF 'since', datetime64).

    Times that are already float seconds are kept as stored (dtype included) unless
    their float resolution matters (epoch seconds, float32), in which case they are
    re-gridded to ``t0 + k dt``; clock times (first sample beyond 1e6 s) start at 0
    (``attrs["clock_offset_s"]``).
    """
    tvar = ds["time"]
    raw = np.asarray(tvar.values)
    unit = tvar.attrs.get("units")
    t, res, origin = _any_time(raw, None if unit is None else str(unit), source,
                               "variable 'time'")
    res = max(res, _resolution(raw))
    dt = _check_time(t, source, _DT_RTOL_EXACT, res)
    converted = (origin is not None or raw.dtype.kind not in "iuf"
                 or not np.array_equal(t, raw))
    if _needs_regrid(dt, res, _DT_RTOL_EXACT):
        t, dt, rebased = _regrid(t)
        converted = True
    else:
        t, rebased = _rebase_clock(t)
        converted = converted or bool(rebased)
    if converted:
        attrs = {k: v for k, v in tvar.attrs.items() if k not in ("units", "calendar")}
        attrs["units"] = "s"
        ds = ds.assign_coords(time=("time", t, attrs))
    ds.attrs.update(rebased)
    if origin is not None:
        ds.attrs["time_origin"] = origin
    return ds


def _finish(ds: xr.Dataset, channels, source: str, nan: str) -> xr.Dataset:
    """Select channels, apply the NaN policy and set ``source``/``dt``/``nan_counts``."""
    ds = _set_time(ds, source)
    if channels is not None:
        wanted = [channels] if isinstance(channels, str) else list(channels)
        require_channels(ds, wanted, source=source)
        ds = ds[wanted]
    t = np.asarray(ds["time"].values, dtype=float)
    dt = _check_time(t, source, _DT_RTOL_EXACT, _resolution(ds["time"].values))
    counts: dict[str, int] = {}
    cleaned: dict[Any, np.ndarray] = {}
    for name, var in ds.data_vars.items():
        if var.dims == ("time",):
            values = np.asarray(var.values)
            v, n = _check_values(str(name), values, t, source, nan)
            if n:
                counts[str(name)] = n
            if v is not values:
                cleaned[name] = v
    for name, v in cleaned.items():
        ds[name] = ds[name].copy(data=v)
    ds.attrs["source"] = source
    ds.attrs["dt"] = dt
    ds.attrs.pop("nan_counts", None)
    if nan == "keep":
        ds.attrs["nan_counts"] = counts
    return ds


def _read_netcdf(path: Path, channels, source: str, nan: str = "raise") -> xr.Dataset:
    try:
        with xr.open_dataset(path, engine="h5netcdf", decode_times=False,
                             decode_timedelta=False) as f:
            ds = f.load()
    except (OSError, ValueError) as exc:
        raise InputDataError(f"{source}: cannot read as netCDF: {exc}") from None
    if "time" not in ds.coords:
        tname = next((n for n in _TIME_NAMES if n in ds.variables), None)
        if tname is None:
            raise InputDataError(f"{source}: no 'time' coordinate or 'Time' variable")
        ds = ds.set_coords(tname).swap_dims({ds[tname].dims[0]: tname}).rename({tname: "time"})
    ds.attrs = _decode_attrs(ds.attrs)
    for v in ds.variables.values():
        v.attrs = _decode_attrs(v.attrs)
        v.encoding = {}
    return _finish(ds, channels, source, nan)


#: Arrow field-metadata keys that carry a column's unit (pandas/pyarrow writers' custom
#: metadata; the header's "Name [unit]" takes precedence when both agree)
_ARROW_UNIT_KEYS = (b"units", b"unit")


def _same_unit(a: str, b: str) -> bool:
    """Whether two unit spellings mean the same ("kNm" and "kN-m", "RPM" and "rpm")."""
    if a.strip() == b.strip():
        return True
    from towerwind.io.channels import si_conversion

    try:
        return si_conversion(a) == si_conversion(b)
    except InputDataError:
        return False


def _parquet_field_units(schema: Any, names: list[str], source: str,
                         channels: Iterable[str] | str | None = None) -> list[str] | None:
    """Units per column from the Arrow field metadata (``{"units": "rad/s"}``), or None.

    A unit in the column name ("RotSpeed [rpm]") and a different one in the metadata are
    refused: one of them is wrong, and which one cannot be told (spellings of the same
    unit agree; only the time and the requested `channels` are checked).
    """
    found = {}
    for i, field in enumerate(schema):
        md = field.metadata or {}
        u = next((md[k] for k in _ARROW_UNIT_KEYS if k in md), None)
        if u is not None:
            found[i] = u.decode("utf-8", "replace").strip()
    if not found:
        return None
    wanted = _wanted(channels)
    row = []
    for i, name in enumerate(names):
        clean, header = _split_header(name)
        meta_u = found.get(i)
        checked = wanted is None or clean in wanted or clean in _TIME_NAMES
        if (checked and header and meta_u
                and not _same_unit(header.strip("()[]").strip(), meta_u)):
            raise InputDataError(
                f"{source}: column {name!r} names the unit {header!r} but its Parquet field "
                f"metadata says {meta_u!r}; give one of them")
        row.append(header or meta_u or "")
    return row


def _read_parquet(path: Path, channels, source: str, nan: str = "raise") -> xr.Dataset:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{source}: cannot read as Parquet: {exc}") from None

    def column(i: int | str) -> Any:
        col = table.column(i)
        if pa.types.is_timestamp(col.type) and col.type.tz is not None:
            return col.to_pandas()  # keeps the time zone for time_origin
        return col.to_numpy()

    meta = (table.schema.metadata or {}).get(_PARQUET_KEY)
    if meta is None:
        names = [str(n) for n in table.column_names]
        arrays = [column(i) for i in range(table.num_columns)]
        t, cols, units, res, origin = _columns_from_table(
            names, arrays, _parquet_field_units(table.schema, names, source, channels),
            source, channels)
        return _build(t, cols, units, source, None, channels,
                      _DT_RTOL_EXACT, regrid=False, res=res, nan=nan, origin=origin)
    info = json.loads(meta)
    tcol = info["time_column"]
    t = column(tcol)
    if not isinstance(t, np.ndarray):  # tz-aware timestamps
        t = t.dt.tz_convert("UTC").dt.tz_localize(None).to_numpy()
    cols = {n: table.column(n).to_numpy() for n in table.column_names if n != tcol}
    ds = xr.Dataset(
        {n: xr.Variable(("time",), v, info["var_attrs"].get(n, {})) for n, v in cols.items()},
        coords={"time": ("time", t, info.get("time_attrs", {"units": "s"}))},
        attrs=info["attrs"],
    )
    return _finish(ds, channels, source, nan)


_READERS = {
    ".outb": _read_openfast,
    ".out": _read_openfast,
    ".nc": _read_netcdf,
    ".parquet": _read_parquet,
    ".csv": _read_csv,
    ".txt": _read_csv,
}


def read_record(path: str | Path, *, channels: Iterable[str] | str | None = None,
                nan: str = "raise") -> xr.Dataset:
    """Read a time-series record (OpenFAST output, netCDF, Parquet or CSV).

    Parameters
    ----------
    path : str or pathlib.Path
        ``.outb``/``.out`` (OpenFAST, via openfast-io), ``.nc`` (h5netcdf), ``.parquet``
        or ``.csv`` (header row of channel names plus an optional units row, or
        ``Name_[unit]`` headers as openfast-io's DataFrame writes them; a ``Time``
        column is required; separated by ``,``, ``;``, tabs or spaces; decimal commas
        are read in a file not separated by commas when no number is ambiguous, see
        Notes).
    channels : str or iterable of str, optional
        Channels to keep (default: all). ``Time`` is always read.
    nan : {"raise", "keep"}, optional
        ``"raise"`` (default): a NaN/inf in a (kept) channel is an error. ``"keep"``:
        NaN are kept, ±inf in float channels become NaN, and ``attrs["nan_counts"]``
        gives ``{channel: number of NaN samples}`` for the channels that have any.
        A non-finite time is an error either way.

    Returns
    -------
    xarray.Dataset
        Variables named by OpenFAST channel with ``attrs["units"]`` as OpenFAST writes
        them; coordinate ``time`` (s); attrs ``source`` (the path), ``dt`` (s) and, for
        OpenFAST files, ``description``. Values in the file's units (use
        :func:`channel_si` for SI).

    Notes
    -----
    Time may be stored in s, ms, min, h (header ``Time_[ms]``, units row, netCDF
    ``units``), as CF ``"<unit> since <date>"``, as datetime64 (Parquet) or as ISO 8601
    strings (CSV): datetimes and CF times become seconds since the first sample, whose
    date is kept in ``attrs["time_origin"]`` (ISO 8601). Times whose float resolution
    matters (epoch seconds, float32) are checked against that resolution and
    re-gridded to the least-squares ``t0 + k dt``. Clock times (a first sample beyond
    1e6 s, e.g. epoch seconds) are counted from the first sample too, the subtracted
    value in ``attrs["clock_offset_s"]``. In tables, empty unnamed columns
    (trailing separators) are dropped silently, and text or datetime columns other
    than the time are dropped with a :class:`RecordWarning` (unless requested in
    `channels`: then they are an error).

    A CSV's decimal separator is decided on its first 200 data lines: decimal commas
    (``0,01``) are read when the separator is not a comma, no number has a decimal
    point or a thousands grouping (``401.086,5``), and not every comma has exactly 3
    digits after it (``1,500`` may mean 1500). Other mixes are refused, naming an
    example value.

    Raises
    ------
    FileNotFoundError
        If `path` does not exist.
    InputDataError
        Unknown extension, unreadable file, missing requested channel, NaN/inf in a
        channel (``nan="raise"``), non-uniform, duplicate or decreasing time, a time
        unit that is not a time, a requested channel that is not numeric, an ambiguous
        decimal separator.
    ConfigurationError
        `nan` is not ``"raise"`` or ``"keep"``.

    Examples
    --------
    >>> ds = read_record("NREL5MW_U14_TIB_s1401.outb",
    ...                  channels=["RtAeroFxh", "TTDspFA"])  # doctest: +SKIP
    >>> ds["RtAeroFxh"].attrs["units"]  # doctest: +SKIP
    'N'
    """
    _nan_policy(nan)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"record file not found: {p}")
    reader = _READERS.get(p.suffix.lower())
    if reader is None:
        raise InputDataError(f"{p}: unknown record format {p.suffix!r}; expected one of "
                             f"{', '.join(sorted(_READERS))}")
    return reader(p, channels, str(p), nan)


# --------------------------------------------------------------------------- writer
def _nc_native(v: Any) -> bool:
    if isinstance(v, bool | np.bool_):
        return False
    if isinstance(v, str | int | float | np.integer | np.floating):
        return not (isinstance(v, float) and not math.isfinite(v))
    if isinstance(v, np.ndarray):
        return v.ndim == 1 and v.size > 1 and np.issubdtype(v.dtype, np.number)
    return False


def _split_attrs(attrs: Mapping[str, Any], where: str) -> dict[str, Any]:
    plain = {k: v for k, v in attrs.items() if _nc_native(v)}
    extra = {k: v for k, v in attrs.items() if not _nc_native(v)}
    if extra:
        try:
            plain[_ATTRS_KEY] = json.dumps(extra, allow_nan=True)
        except TypeError as exc:
            raise InputDataError(f"{where}: attribute not JSON-serialisable: {exc}") from None
    return plain


def _jsonable_attrs(attrs: Mapping[str, Any], where: str) -> dict[str, Any]:
    def conv(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
        return v

    out = {k: conv(v) for k, v in attrs.items()}
    try:
        json.dumps(out)
    except TypeError as exc:
        raise InputDataError(f"{where}: attribute not JSON-serialisable: {exc}") from None
    return out


def write_record(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a record to ``.nc`` (h5netcdf) or ``.parquet`` with a lossless round trip.

    Values (dtype included), ``units`` and the other variable and dataset attributes
    come back unchanged from :func:`read_record` (``source`` is reset to the new path;
    in Parquet, array-valued attributes come back as lists). NaN/inf in channels are
    written as they are (read them back with ``read_record(..., nan="keep")``); the
    time axis must be valid.

    Parameters
    ----------
    ds : xarray.Dataset
        A record (``time`` coordinate, variables on ``time``).
    path : str or pathlib.Path
        Target file; the extension selects the format.

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    InputDataError
        Unsupported extension, invalid time axis, a non-numeric channel, or (Parquet) a
        variable not on ``time``.
    """
    p = Path(path)
    ext = p.suffix.lower()
    src = str(ds.attrs.get("source", "<dataset>"))
    _check_record(ds, src, "keep")  # the time axis must be valid; NaN in channels is stored
    p.parent.mkdir(parents=True, exist_ok=True)
    if ext == ".nc":
        out = ds.copy()
        out.attrs = _split_attrs(ds.attrs, f"{p}: dataset")
        for name, v in out.variables.items():
            v.attrs = _split_attrs(ds[name].attrs, f"{p}: variable {name!r}")
        encoding = {n: {"_FillValue": None} for n in out.variables}
        out.to_netcdf(p, engine="h5netcdf", encoding=encoding)
        return p
    if ext == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        bad = [str(n) for n, v in ds.data_vars.items() if v.dims != ("time",)]
        if bad:
            raise InputDataError(f"{p}: Parquet records hold only variables on 'time'; "
                                 f"{', '.join(bad)} are not")
        tcol = "Time" if "Time" not in ds.data_vars else "time"
        arrays = {tcol: ds["time"].values}
        arrays.update({str(n): v.values for n, v in ds.data_vars.items()})
        info = {
            "format_version": _FORMAT_VERSION,
            "time_column": tcol,
            "time_attrs": _jsonable_attrs(ds["time"].attrs, f"{p}: time"),
            "attrs": _jsonable_attrs(ds.attrs, f"{p}: dataset"),
            "var_attrs": {str(n): _jsonable_attrs(v.attrs, f"{p}: variable {n!r}")
                          for n, v in ds.data_vars.items()},
        }
        table = pa.table(arrays)
        table = table.replace_schema_metadata({_PARQUET_KEY: json.dumps(info).encode()})
        pq.write_table(table, p)
        return p
    raise InputDataError(f"{p}: cannot write records as {p.suffix!r}; use .nc or .parquet")


# --------------------------------------------------------------------------- helpers
def require_channels(ds: xr.Dataset, names: Iterable[str] | str, *,
                     source: str | None = None) -> None:
    """Raise unless every named channel is in the record.

    Parameters
    ----------
    ds : xarray.Dataset
        Record.
    names : str or iterable of str
        Required channel names.
    source : str, optional
        File named in the message; default ``ds.attrs["source"]``.

    Raises
    ------
    InputDataError
        Naming the missing channel(s), the file and the channels available.
    """
    wanted = [names] if isinstance(names, str) else list(names)
    missing = [n for n in wanted if n not in ds.data_vars]
    if missing:
        src = source or str(ds.attrs.get("source", "<dataset>"))
        raise InputDataError(
            f"{src}: missing channel(s) {', '.join(map(repr, missing))} "
            f"(available: {', '.join(map(str, ds.data_vars))})")


def channel_si(ds: xr.Dataset, name: str) -> np.ndarray:
    """Values of a channel in SI units.

    kN -> N, kN-m -> N m, kW -> W, deg -> rad, rpm -> rad/s, deg/s -> rad/s; m, m/s,
    m/s^2, N, N-m, s and ``-`` are returned unchanged. A channel without a ``units``
    attribute takes the unit of towerwind's channel table.

    Parameters
    ----------
    ds : xarray.Dataset
        Record.
    name : str
        Channel name.

    Returns
    -------
    numpy.ndarray of float64
        Values in SI.

    Raises
    ------
    InputDataError
        Missing channel, or a unit that is unknown or absent.

    Examples
    --------
    >>> ds = record_from_arrays([0.0, 0.1], {"RotSpeed": [12.0, 12.0]})
    >>> float(channel_si(ds, "RotSpeed")[0])  # rad/s
    1.2566370614359172
    """
    require_channels(ds, [name])
    units = ds[name].attrs.get("units")
    if not units:
        if name not in CHANNELS:
            src = str(ds.attrs.get("source", "<dataset>"))
            raise InputDataError(f"{src}: channel {name!r} has no 'units' attribute and is "
                                 f"not in towerwind's channel table")
        units = CHANNELS[name].units
    try:
        _, factor = si_conversion(str(units), channel=name)
    except InputDataError as exc:
        raise InputDataError(f"{ds.attrs.get('source', '<dataset>')}: {exc}") from None
    values = np.asarray(ds[name].values, dtype=np.float64)
    return values * factor if factor != 1.0 else values.copy()


def time_slice(ds: xr.Dataset, t_min: float = 60.0, t_max: float | None = None) -> xr.Dataset:
    """Samples with ``t_min <= time <= t_max`` (default: discard the 60-s start-up).

    Parameters
    ----------
    ds : xarray.Dataset
        Record.
    t_min : float, optional (s)
        First time kept (default 60 s: OpenFAST start-up transients).
    t_max : float, optional (s)
        Last time kept (default: end of record).

    Returns
    -------
    xarray.Dataset
        The slice, attrs kept.

    Raises
    ------
    InputDataError
        If fewer than 2 samples remain.
    """
    out = ds.sel(time=slice(t_min, t_max))
    if out.sizes.get("time", 0) < 2:
        raise InputDataError(_slice_message(ds, t_min, t_max, out.sizes.get("time", 0)))
    return out


def _slice_message(ds: xr.Dataset, t_min: float, t_max: float | None, kept: int) -> str:
    """Why a time slice is (nearly) empty, in the record's own time span."""
    src = str(ds.attrs.get("source", "<dataset>"))
    t = ds["time"].values
    span = f"the record spans {_ft(t[0])}..{_ft(t[-1])} s"
    if t_max is not None and t_max < t_min:
        return (f"{src}: time slice t_min = {_ft(t_min)} s to t_max = {_ft(t_max)} s is "
                f"empty: t_max is before t_min ({span})")
    window = (f"t >= {_ft(t_min)} s" if t_max is None
              else f"{_ft(t_min)} s <= t <= {_ft(t_max)} s")
    what = "no sample" if kept == 0 else f"only {kept} sample"
    return f"{src}: time slice {window} keeps {what} (at least 2 are needed; {span})"
