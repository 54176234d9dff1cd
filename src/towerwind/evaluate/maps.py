"""Maps over the wind field: mean wind (thesis Fig. 5.2), correlation with a signal (Figs 5.3, 5.6).

A wind field is an ``xarray.Dataset`` with ``u`` (m/s) on dims (``time``, ``y``,
``z``) as written by :mod:`towerwind.wind` (see ``docs/dev/interfaces.md``).
**Time alignment**: slice k of a TurbSim field (coordinate ``time = k dt``)
reaches the tower axis x = 0 at simulation time ``k dt + time_offset_s``
(attribute ``time_offset_s``, the npz key ``sim_time_offset_s``, -(grid width/2)/U).
Signals from the OpenFAST record are interpolated onto these simulation times.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

from towerwind.evaluate._checks import as_series, positive_scalar
from towerwind.exceptions import InputDataError

__all__ = [
    "as_wind_field",
    "correlation_map",
    "correlation_map_summary",
    "field_simulation_time",
    "mean_wind_map",
    "rotor_disk_mask",
    "rotor_disk_mean_wind",
]


def as_wind_field(field) -> xr.Dataset:
    """Return ``field`` as a wind-field Dataset with ``u`` on (``time``, ``y``, ``z``).

    Parameters
    ----------
    field : xarray.Dataset or str or pathlib.Path
        A field Dataset, or a file: ``.npz`` (the shared ``<case>_wind_u.npz``, read
        with ``towerwind.wind.read_wind_npz``), ``.nc`` (a field Dataset saved as
        netCDF) or ``.bts`` (TurbSim, read with ``towerwind.wind.read_bts``).

    Returns
    -------
    xarray.Dataset
        With ``u`` (m/s) transposed to (``time``, ``y``, ``z``); attrs kept.

    Raises
    ------
    InputDataError
        Missing file, unknown suffix, or no ``u`` on dims (time, y, z).
    """
    if isinstance(field, str | Path):
        path = Path(field)
        if not path.is_file():
            raise InputDataError(f"wind field file {path} does not exist")
        suffix = path.suffix.lower()
        if suffix == ".npz":
            from towerwind.wind import read_wind_npz

            ds = read_wind_npz(path)
        elif suffix == ".nc":
            ds = xr.load_dataset(path)
        elif suffix == ".bts":
            from towerwind.wind import read_bts

            ds = read_bts(path)
        else:
            raise InputDataError(
                f"wind field file {path}: unknown suffix {suffix!r} (expected .npz, .nc, .bts)"
            )
    elif isinstance(field, xr.Dataset):
        ds = field
    else:
        raise InputDataError(
            f"field: expected an xarray.Dataset or a file path, got {type(field).__name__}"
        )
    if "u" not in ds.data_vars:
        raise InputDataError(f"wind field {ds.attrs.get('source', '')!s}: no variable 'u'")
    if set(ds["u"].dims) != {"time", "y", "z"}:
        raise InputDataError(
            f"wind field: u has dims {ds['u'].dims}, expected ('time', 'y', 'z')"
        )
    return ds.transpose("time", "y", "z", ...)


def field_simulation_time(field, *, time_offset_s=None) -> np.ndarray:
    """Simulation time (s) at which each field slice reaches the tower axis x = 0.

    Parameters
    ----------
    field : xarray.Dataset
        Wind field (see :func:`as_wind_field`).
    time_offset_s : float (s), optional
        Overrides ``field.attrs["time_offset_s"]`` (0 when that is absent).

    Returns
    -------
    numpy.ndarray of shape (n_time,) (s)
        ``field.time + time_offset_s``.
    """
    if time_offset_s is None:
        time_offset_s = field.attrs.get("time_offset_s", 0.0)
    return np.asarray(field["time"].values, dtype=float) + float(time_offset_s)


def _time_window(sim_time, t_min, t_max):
    keep = np.ones(sim_time.shape, bool)
    if t_min is not None:
        keep &= sim_time >= float(t_min)
    if t_max is not None:
        keep &= sim_time <= float(t_max)
    return keep


def rotor_disk_mask(y, z, hub_height, rotor_radius) -> xr.DataArray:
    """Grid points inside the rotor circle (radius R about y = 0, z = hub height).

    Parameters
    ----------
    y : array_like of shape (ny,) (m)
        Lateral grid coordinates (0 at the hub).
    z : array_like of shape (nz,) (m)
        Heights above ground.
    hub_height : float (m)
        Height of the rotor centre.
    rotor_radius : float (m)
        Rotor (tip) radius R.

    Returns
    -------
    xarray.DataArray of bool, dims (``y``, ``z``)
        True where ``y**2 + (z - hub_height)**2 <= R**2``.

    Raises
    ------
    InputDataError
        Non-positive ``hub_height`` or ``rotor_radius``.
    """
    hub_height = positive_scalar(hub_height, "hub_height")
    rotor_radius = positive_scalar(rotor_radius, "rotor_radius")
    y = as_series(y, "y")
    z = as_series(z, "z")
    inside = y[:, None] ** 2 + (z[None, :] - hub_height) ** 2 <= rotor_radius**2 * (1 + 1e-12)
    return xr.DataArray(inside, coords={"y": y, "z": z}, dims=("y", "z"), name="inside_rotor")


def rotor_disk_mean_wind(field, hub_height, rotor_radius, *, time_offset_s=None) -> xr.DataArray:
    """Mean ``u`` over the grid points inside the rotor circle, per time slice.

    The plain mean of the (uniformly spaced) grid points inside the disk: the
    "wind speed over rotor plane" of thesis Table 5.3.

    Parameters
    ----------
    field : xarray.Dataset or path
        Wind field (see :func:`as_wind_field`).
    hub_height : float (m)
        Height of the rotor centre.
    rotor_radius : float (m)
        Rotor radius R.
    time_offset_s : float (s), optional
        Overrides the field's ``time_offset_s`` attribute.

    Returns
    -------
    xarray.DataArray (m/s), dim ``time``
        On coordinate ``time`` = simulation time (field time + offset).

    Raises
    ------
    InputDataError
        No grid point inside the rotor circle.
    """
    field = as_wind_field(field)
    mask = rotor_disk_mask(field["y"].values, field["z"].values, hub_height, rotor_radius)
    if not bool(mask.any()):
        raise InputDataError(
            f"no wind-field grid point inside the rotor circle (R = {rotor_radius} m, "
            f"hub height {hub_height} m)"
        )
    u = np.asarray(field["u"].values, dtype=float)
    values = u[:, mask.values].mean(axis=1)
    t = field_simulation_time(field, time_offset_s=time_offset_s)
    return xr.DataArray(values, coords={"time": ("time", t, {"units": "s"})}, dims="time",
                        name="rotor_disk_mean_wind",
                        attrs={"units": "m/s", "n_points": int(mask.sum()),
                               "rotor_radius": float(rotor_radius),
                               "hub_height": float(hub_height)})


def mean_wind_map(field, *, t_min=None, t_max=None, time_offset_s=None) -> xr.DataArray:
    """Time-mean streamwise wind at every grid point (thesis Fig. 5.2).

    Parameters
    ----------
    field : xarray.Dataset or path
        Wind field (see :func:`as_wind_field`).
    t_min, t_max : float (s), optional
        Simulation-time window (slices outside are ignored).
    time_offset_s : float (s), optional
        Overrides the field's ``time_offset_s`` attribute.

    Returns
    -------
    xarray.DataArray (m/s), dims (``y``, ``z``)

    Raises
    ------
    InputDataError
        No field slice inside the window.
    """
    field = as_wind_field(field)
    keep = _time_window(field_simulation_time(field, time_offset_s=time_offset_s), t_min, t_max)
    if not keep.any():
        raise InputDataError(f"mean_wind_map: no field slice in t_min={t_min}, t_max={t_max}")
    u = np.asarray(field["u"].values[keep], dtype=float)
    return xr.DataArray(u.mean(axis=0), coords={"y": field["y"].values, "z": field["z"].values},
                        dims=("y", "z"), name="mean_u",
                        attrs={"units": "m/s", "n_samples": int(keep.sum())})


def correlation_map(signal, signal_time, field, *, t_min=None, t_max=None,
                    time_offset_s=None) -> xr.DataArray:
    """Correlation coefficient (thesis eq. 5.1) of a signal with ``u`` at every grid point.

    The signal (e.g. ``Wind1VelX`` or an estimated effective wind speed) is
    linearly interpolated onto the simulation times of the field slices
    (:func:`field_simulation_time`); slices outside the signal's time span, outside
    ``[t_min, t_max]`` or where the interpolated signal is not finite are dropped.

    Parameters
    ----------
    signal : array_like of shape (n,)
        The signal.
    signal_time : array_like of shape (n,) (s)
        Its simulation times, strictly increasing.
    field : xarray.Dataset or path
        Wind field (see :func:`as_wind_field`).
    t_min, t_max : float (s), optional
        Simulation-time window (e.g. ``t_min=60`` to skip the start-up).
    time_offset_s : float (s), optional
        Overrides the field's ``time_offset_s`` attribute.

    Returns
    -------
    xarray.DataArray (-), dims (``y``, ``z``)
        Correlation coefficients; NaN at grid points where ``u`` is constant.
        Attrs ``n_samples``, ``t_first``, ``t_last`` (s).

    Raises
    ------
    InputDataError
        Mismatched lengths, non-increasing time, fewer than 3 common samples or
        a constant signal.
    """
    s = as_series(signal, "signal")
    ts = as_series(signal_time, "signal_time")
    if s.shape != ts.shape:
        raise InputDataError(f"signal has {s.size} samples but signal_time has {ts.size}")
    if ts.size < 2 or np.any(np.diff(ts) <= 0):
        raise InputDataError("signal_time: expected at least 2 strictly increasing times")
    field = as_wind_field(field)
    tf = field_simulation_time(field, time_offset_s=time_offset_s)
    keep = _time_window(tf, t_min, t_max) & (tf >= ts[0]) & (tf <= ts[-1])
    s_on_field = np.full(tf.shape, np.nan)
    s_on_field[keep] = np.interp(tf[keep], ts, s)
    keep &= np.isfinite(s_on_field)
    n = int(keep.sum())
    if n < 3:
        raise InputDataError(
            f"correlation_map: {n} field slices overlap the signal "
            f"(signal {ts[0]:g}-{ts[-1]:g} s, field {tf[0]:g}-{tf[-1]:g} s, "
            f"t_min={t_min}, t_max={t_max}); at least 3 are needed"
        )
    a = s_on_field[keep]
    a = a - a.mean()
    sa = math.sqrt(float(a @ a))
    if sa == 0.0:
        raise InputDataError("correlation_map: the signal is constant over the field times")
    u = np.asarray(field["u"].values[keep], dtype=float)
    u = u - u.mean(axis=0)
    cov = np.tensordot(a, u, axes=(0, 0))
    su = np.sqrt(np.einsum("tij,tij->ij", u, u))
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(su > 0.0, cov / (sa * su), np.nan)
    return xr.DataArray(
        np.clip(rho, -1.0, 1.0), coords={"y": field["y"].values, "z": field["z"].values},
        dims=("y", "z"), name="correlation",
        attrs={"units": "-", "n_samples": n, "t_first": float(tf[keep][0]),
               "t_last": float(tf[keep][-1])},
    )


def correlation_map_summary(cmap, *, hub_height, rotor_radius=None) -> dict[str, float]:
    """Key numbers of a correlation map: peak, hub value, mean inside/outside the rotor.

    Parameters
    ----------
    cmap : xarray.DataArray, dims (``y``, ``z``)
        A map from :func:`correlation_map`.
    hub_height : float (m)
        Height of the rotor centre.
    rotor_radius : float (m), optional
        Rotor radius; without it the inside/outside means are NaN.

    Returns
    -------
    dict of str to float
        ``max`` (-), ``y_at_max``, ``z_at_max`` (m), ``at_hub`` (-, nearest grid
        point to (0, hub height)), ``mean_inside_rotor``, ``mean_outside_rotor`` (-).
    """
    hub_height = positive_scalar(hub_height, "hub_height")
    values = np.asarray(cmap.values, dtype=float)
    y = np.asarray(cmap["y"].values, float)
    z = np.asarray(cmap["z"].values, float)
    if not np.isfinite(values).any():
        raise InputDataError("correlation_map_summary: the map has no finite value")
    i, j = np.unravel_index(int(np.nanargmax(values)), values.shape)
    ih, jh = int(np.argmin(np.abs(y))), int(np.argmin(np.abs(z - hub_height)))
    out = {
        "max": float(values[i, j]), "y_at_max": float(y[i]), "z_at_max": float(z[j]),
        "at_hub": float(values[ih, jh]),
        "mean_inside_rotor": math.nan, "mean_outside_rotor": math.nan,
    }
    if rotor_radius is not None:
        inside = rotor_disk_mask(y, z, hub_height, rotor_radius).values
        if inside.any():
            out["mean_inside_rotor"] = float(np.nanmean(values[inside]))
        if (~inside).any():
            out["mean_outside_rotor"] = float(np.nanmean(values[~inside]))
    return out
