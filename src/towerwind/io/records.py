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
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.exceptions import InputDataError
from towerwind.io.channels import CHANNELS, si_conversion

__all__ = [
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


# --------------------------------------------------------------------------- validation
def _check_time(t: np.ndarray, source: str, rtol: float) -> float:
    """Validate a time vector (finite, strictly increasing, uniform) and return dt (s)."""
    name = "Time"
    if t.ndim != 1 or t.size < 2:
        raise InputDataError(f"{source}: channel {name!r} must hold at least 2 samples, "
                             f"got shape {t.shape}")
    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        raise InputDataError(f"{source}: channel {name!r} has {int(bad.sum())} non-finite "
                             f"values (first at sample {k})")
    d = np.diff(t)
    if (d == 0).any():
        k = int(np.argmax(d == 0))
        raise InputDataError(f"{source}: channel {name!r} has {int((d == 0).sum())} duplicate "
                             f"times (first t = {t[k]:.6g} s at samples {k} and {k + 1})")
    if (d < 0).any():
        k = int(np.argmax(d < 0))
        raise InputDataError(f"{source}: channel {name!r} is not increasing "
                             f"(t = {t[k]:.6g} s then {t[k + 1]:.6g} s at sample {k + 1})")
    dt = float((t[-1] - t[0]) / (t.size - 1))
    dev = np.abs(d - dt)
    k = int(np.argmax(dev))
    if dev[k] > rtol * dt:
        raise InputDataError(
            f"{source}: channel {name!r} is not uniformly sampled: interval {d[k]:.6g} s at "
            f"t = {t[k]:.6g} s against the mean {dt:.6g} s (gap or jitter; resample first)")
    return dt


def _check_values(name: str, v: np.ndarray, t: np.ndarray, source: str) -> None:
    if not np.issubdtype(v.dtype, np.number) and v.dtype != bool:
        raise InputDataError(f"{source}: channel {name!r} is not numeric (dtype {v.dtype})")
    if np.issubdtype(v.dtype, np.floating) or np.issubdtype(v.dtype, np.complexfloating):
        bad = ~np.isfinite(v)
        if bad.any():
            k = int(np.argmax(bad))
            raise InputDataError(
                f"{source}: channel {name!r} has {int(bad.sum())} NaN/inf values "
                f"(first at t = {t[k]:.6g} s, sample {k})")


def check_record(ds: xr.Dataset, *, source: str | None = None) -> float:
    """Check that a dataset is a valid record and return its sample interval.

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset with a ``time`` coordinate (s).
    source : str, optional
        Name used in error messages; default ``ds.attrs["source"]``.

    Returns
    -------
    dt : float (s)
        Mean sample interval.

    Raises
    ------
    InputDataError
        No ``time`` coordinate; time non-finite, duplicated, decreasing or non-uniform;
        a channel on ``time`` holding NaN/inf.
    """
    src = source or str(ds.attrs.get("source", "<dataset>"))
    if "time" not in ds.coords:
        raise InputDataError(f"{src}: no 'time' coordinate (have {list(ds.coords)})")
    t = np.asarray(ds["time"].values, dtype=float)
    dt = _check_time(t, src, _DT_RTOL_EXACT)
    for name, var in ds.data_vars.items():
        if var.dims == ("time",):
            _check_values(str(name), np.asarray(var.values), t, src)
    return dt


# --------------------------------------------------------------------------- construction
def _build(time: np.ndarray, columns: Mapping[str, np.ndarray], units: Mapping[str, str],
           source: str, attrs: Mapping[str, Any] | None, channels: Iterable[str] | None,
           rtol: float, regrid: bool) -> xr.Dataset:
    time = np.asarray(time, dtype=float)
    dt = _check_time(time, source, rtol)
    if regrid:
        # least squares through all printed times: rounding of the endpoints alone would bias dt
        k = np.arange(time.size, dtype=float)
        dt, t0 = np.polyfit(k, time, 1)
        # the fit's round-off (t0 = -3e-14 s for a record printed from 0) must not move
        # the first sample across a t_min boundary: snap t0 to the printed start
        if abs(t0 - time[0]) < 1e-6 * abs(dt):
            t0 = time[0]
        time = t0 + dt * k
        dt = float(dt)
    names = list(columns)
    if channels is not None:
        wanted = [channels] if isinstance(channels, str) else list(channels)
        wanted = [c for c in wanted if c not in _TIME_NAMES]
        missing = [c for c in wanted if c not in columns]
        if missing:
            raise InputDataError(
                f"{source}: missing channel(s) {', '.join(map(repr, missing))} "
                f"(available: {', '.join(names)})")
        names = wanted
    data_vars = {}
    for n in names:
        v = np.asarray(columns[n])
        if v.shape != time.shape:
            raise InputDataError(f"{source}: channel {n!r} has {v.size} samples, "
                                 f"'Time' has {time.size}")
        _check_values(n, v, time, source)
        data_vars[n] = xr.Variable(("time",), v, {"units": str(units.get(n, ""))})
    all_attrs: dict[str, Any] = {"source": source, "dt": dt}
    if attrs:
        all_attrs.update(attrs)
    return xr.Dataset(data_vars, coords={"time": ("time", time, {"units": "s"})},
                      attrs=all_attrs)


def record_from_arrays(time: np.ndarray, data: Mapping[str, np.ndarray],
                       units: Mapping[str, str] | None = None, *, source: str = "<memory>",
                       attrs: Mapping[str, Any] | None = None) -> xr.Dataset:
    """Build a validated record from arrays.

    Parameters
    ----------
    time : array_like of shape (n,) (s)
        Uniformly spaced sample times.
    data : mapping of str to array_like of shape (n,)
        Channel name -> values in the units given by `units`.
    units : mapping of str to str, optional
        Channel name -> OpenFAST unit string. Channels not given here take the unit
        of towerwind's channel table (:data:`towerwind.io.CHANNELS`), else ``""``.
    source : str, optional
        Provenance written to ``attrs["source"]``.
    attrs : mapping, optional
        Extra dataset attributes.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    InputDataError
        Non-uniform/duplicate time, NaNs, length mismatch.

    Examples
    --------
    >>> ds = record_from_arrays([0.0, 0.1, 0.2], {"TTDspFA": [0.1, 0.2, 0.1]})
    >>> ds["TTDspFA"].attrs["units"], ds.attrs["dt"]
    ('m', 0.1)
    """
    u = {n: (units or {}).get(n, CHANNELS[n].units if n in CHANNELS else "") for n in data}
    cols = {n: np.asarray(v) for n, v in data.items()}
    return _build(np.asarray(time, dtype=float), cols, u, source, attrs, None,
                  _DT_RTOL_EXACT, regrid=False)


# --------------------------------------------------------------------------- readers
def _split_header(col: str) -> tuple[str, str | None]:
    m = _HEADER_UNIT.match(col)
    if m:
        return m.group("name").strip(), m.group("unit").strip()
    return col.strip(), None


def _columns_from_table(names: list[str], arrays: list[np.ndarray], unit_row: list[str] | None,
                        source: str) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, str]]:
    """Split named columns into time, channels and units (header or unit-row units)."""
    parsed = [_split_header(c) for c in names]
    clean = [p[0] for p in parsed]
    dup = sorted({c for c in clean if clean.count(c) > 1})
    if dup:
        raise InputDataError(f"{source}: duplicate channel name(s) {', '.join(map(repr, dup))}")
    tcol = next((i for i, c in enumerate(clean) if c in _TIME_NAMES), None)
    if tcol is None:
        raise InputDataError(f"{source}: no 'Time' column (columns: {', '.join(clean)})")
    cols: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    tunit = parsed[tcol][1]
    if unit_row is not None:
        tunit = unit_row[tcol].strip().strip("()[]").strip()
    tscale = 1.0
    if tunit:
        si, tscale = si_conversion(tunit, channel=clean[tcol])
        if si != "s":
            raise InputDataError(f"{source}: column {clean[tcol]!r} has unit {tunit!r}, "
                                 "which is not a time unit (s, ms, min)")
    for i, (name, unit) in enumerate(parsed):
        if i == tcol:
            continue
        if unit_row is not None:
            unit = unit_row[i].strip().strip("()[]").strip()
        if unit is None or unit == "":
            unit = CHANNELS[name].units if name in CHANNELS else ""
        cols[name] = arrays[i]
        units[name] = unit
    return tscale * np.asarray(arrays[tcol], dtype=float), cols, units


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _read_csv(path: Path, channels, source: str) -> xr.Dataset:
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
    if row2 and not all(_is_number(c) for c in row2 if c.strip() != ""):
        if len(row2) != len(header):
            raise InputDataError(f"{source}: units row has {len(row2)} fields, header "
                                 f"{len(header)}")
        unit_row = row2
    try:
        df = pd.read_csv(path, sep=delim if delim else r"\s+", header=0,
                         skiprows=[1] if unit_row is not None else None)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputDataError(f"{source}: cannot parse as CSV: {exc}") from None
    arrays = []
    for c in df.columns:
        try:
            arrays.append(df[c].to_numpy(dtype=float))
        except (ValueError, TypeError):
            raise InputDataError(f"{source}: column {c!r} is not numeric") from None
    t, cols, units = _columns_from_table([str(c) for c in df.columns], arrays, unit_row, source)
    return _build(t, cols, units, source, None, channels, _DT_RTOL_TEXT,
                  regrid=True)


def _read_openfast(path: Path, channels, source: str) -> xr.Dataset:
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
    t, cols, u = _columns_from_table(names, arrays, units, source)
    binary = path.suffix.lower() == ".outb" or _looks_binary(path)
    attrs: dict[str, Any] = {}
    if info.get("description"):
        attrs["description"] = str(info["description"]).strip()
    return _build(t, cols, u, source, attrs, channels,
                  _DT_RTOL_EXACT if binary else _DT_RTOL_TEXT, regrid=not binary)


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


def _read_netcdf(path: Path, channels, source: str) -> xr.Dataset:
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
    if channels is not None:
        wanted = [channels] if isinstance(channels, str) else list(channels)
        require_channels(ds, wanted, source=source)
        ds = ds[wanted]
    ds.attrs["source"] = source
    ds.attrs["dt"] = check_record(ds, source=source)
    return ds


def _read_parquet(path: Path, channels, source: str) -> xr.Dataset:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise InputDataError(f"{source}: cannot read as Parquet: {exc}") from None
    meta = (table.schema.metadata or {}).get(_PARQUET_KEY)
    if meta is None:
        names = [str(n) for n in table.column_names]
        arrays = [table.column(i).to_numpy() for i in range(table.num_columns)]
        t, cols, units = _columns_from_table(names, arrays, None, source)
        return _build(t, cols, units, source, None, channels,
                      _DT_RTOL_EXACT, regrid=False)
    info = json.loads(meta)
    tcol = info["time_column"]
    t = table.column(tcol).to_numpy()
    cols = {n: table.column(n).to_numpy() for n in table.column_names if n != tcol}
    ds = xr.Dataset(
        {n: xr.Variable(("time",), v, info["var_attrs"].get(n, {})) for n, v in cols.items()},
        coords={"time": ("time", t, info.get("time_attrs", {"units": "s"}))},
        attrs=info["attrs"],
    )
    if channels is not None:
        wanted = [channels] if isinstance(channels, str) else list(channels)
        require_channels(ds, wanted, source=source)
        ds = ds[wanted]
    ds.attrs["source"] = source
    ds.attrs["dt"] = check_record(ds, source=source)
    return ds


_READERS = {
    ".outb": _read_openfast,
    ".out": _read_openfast,
    ".nc": _read_netcdf,
    ".parquet": _read_parquet,
    ".csv": _read_csv,
    ".txt": _read_csv,
}


def read_record(path: str | Path, *, channels: Iterable[str] | str | None = None) -> xr.Dataset:
    """Read a time-series record (OpenFAST output, netCDF, Parquet or CSV).

    Parameters
    ----------
    path : str or pathlib.Path
        ``.outb``/``.out`` (OpenFAST, via openfast-io), ``.nc`` (h5netcdf), ``.parquet``
        or ``.csv`` (header row of channel names plus an optional units row, or
        ``Name_[unit]`` headers as openfast-io's DataFrame writes them; a ``Time``
        column is required).
    channels : str or iterable of str, optional
        Channels to keep (default: all). ``Time`` is always read.

    Returns
    -------
    xarray.Dataset
        Variables named by OpenFAST channel with ``attrs["units"]`` as OpenFAST writes
        them; coordinate ``time`` (s); attrs ``source`` (the path), ``dt`` (s) and, for
        OpenFAST files, ``description``. Values in the file's units (use
        :func:`channel_si` for SI).

    Raises
    ------
    FileNotFoundError
        If `path` does not exist.
    InputDataError
        Unknown extension, unreadable file, missing requested channel, NaN/inf in a
        channel, non-uniform, duplicate or decreasing time.

    Examples
    --------
    >>> ds = read_record("NREL5MW_U14_TIB_s1401.outb",
    ...                  channels=["RtAeroFxh", "TTDspFA"])  # doctest: +SKIP
    >>> ds["RtAeroFxh"].attrs["units"]  # doctest: +SKIP
    'N'
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"record file not found: {p}")
    reader = _READERS.get(p.suffix.lower())
    if reader is None:
        raise InputDataError(f"{p}: unknown record format {p.suffix!r}; expected one of "
                             f"{', '.join(sorted(_READERS))}")
    return reader(p, channels, str(p))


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
    in Parquet, array-valued attributes come back as lists).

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
        Unsupported extension, invalid record, or (Parquet) a variable not on ``time``.
    """
    p = Path(path)
    ext = p.suffix.lower()
    src = str(ds.attrs.get("source", "<dataset>"))
    check_record(ds, source=src)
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
    _, factor = si_conversion(str(units), channel=name)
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
        src = str(ds.attrs.get("source", "<dataset>"))
        t = ds["time"].values
        raise InputDataError(
            f"{src}: time slice [{t_min}, {t_max}] s keeps {out.sizes.get('time', 0)} samples "
            f"(record spans {t[0]:.6g}..{t[-1]:.6g} s)")
    return out
