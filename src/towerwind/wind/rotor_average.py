"""Point sampling and rotor-effective wind speeds of a full field (the "truth" for estimators).

Time convention (InflowWind, frozen turbulence): slice ``k`` of a field reaches the plane ``x``
(m, downwind positive, 0 = tower axis) at simulation time
``t_sim = k dt + attrs["time_offset_s"] + x / attrs["mean_wind_speed"]``. Every function here
returns values over *simulation* time, directly comparable with OpenFAST outputs; the rotor apex
of an upwind turbine is at ``x = -overhang``.

Rotor geometry (OpenFAST): azimuth 0 = blade 1 up, rotation clockwise looking downwind, so a
blade at azimuth ``psi`` points to ``(y, z) = (-r sin psi, r cos psi)`` (y positive to the left
looking downwind); blade ``b`` (0-based) is at ``psi + 2 pi b / n_blades``. Precone is positive
downwind, shaft tilt positive nose up (the upper half of the disk moves downwind).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.wind import _checks, _kernels

_METHODS = ("area", "blade_points")
_OUTSIDE = ("raise", "clamp")


def _field_grid(field: xr.Dataset) -> dict:
    if not isinstance(field, xr.Dataset):
        raise InputDataError(f"field must be an xarray.Dataset, got {type(field).__name__}")
    for name in ("u",):
        if name not in field:
            raise InputDataError(f"field has no variable {name!r}")
    if field.u.dims != ("time", "y", "z"):
        raise InputDataError(f"field.u must have dims ('time', 'y', 'z'), got {field.u.dims}")
    for key in ("mean_wind_speed", "time_offset_s"):
        if key not in field.attrs:
            raise InputDataError(f"field.attrs lacks {key!r}")
    src = str(field.attrs.get("source", "field"))
    t0, dt = _checks.uniform_axis(field.time.values, "time", src)
    y0, dy = _checks.uniform_axis(field.y.values, "y", src)
    z0, dz = _checks.uniform_axis(field.z.values, "z", src)
    u_mean = _checks.positive(
        field.attrs["mean_wind_speed"], "field.attrs['mean_wind_speed']", error=InputDataError
    )
    offset = _checks.finite(
        field.attrs["time_offset_s"], "field.attrs['time_offset_s']", error=InputDataError
    )
    return {
        "t0": offset + t0,
        "dt": dt,
        "y0": y0,
        "dy": dy,
        "z0": z0,
        "dz": dz,
        "nt": field.sizes["time"],
        "periodic": bool(int(field.attrs.get("periodic", 0))),
        "mean_wind_speed": u_mean,
        "source": src,
    }


def _array(field: xr.Dataset, name: str) -> np.ndarray:
    if name not in field:
        raise InputDataError(
            f"field {field.attrs.get('source', '')!r} has no component {name!r} "
            f"(components: {field.attrs.get('components', 'u')!r})"
        )
    a = field[name].values
    if a.dtype not in (np.float32, np.float64):
        a = a.astype(np.float64)
    return np.ascontiguousarray(a)


def _outside_message(flags: int, grid: dict, field: xr.Dataset) -> str:
    parts = []
    if flags & _kernels.OUTSIDE_TIME:
        t_end = grid["t0"] + (grid["nt"] - 1) * grid["dt"]
        parts.append(f"time outside [{grid['t0']:.4g}, {t_end:.4g}] s (field time + x/U)")
    if flags & _kernels.OUTSIDE_Y:
        parts.append(f"y outside [{field.y.values[0]:.4g}, {field.y.values[-1]:.4g}] m")
    if flags & _kernels.OUTSIDE_Z:
        parts.append(f"z outside [{field.z.values[0]:.4g}, {field.z.values[-1]:.4g}] m")
    if flags & _kernels.NAN_QUERY:
        parts.append("NaN in the query")
    return "; ".join(parts)


def sample_field(
    field: xr.Dataset,
    time,
    y,
    z,
    *,
    x=0.0,
    components: str = "u",
    outside: str = "raise",
) -> xr.Dataset:
    """Trilinear field velocities at points and simulation times (frozen turbulence).

    Parameters
    ----------
    field : xarray.Dataset
        Field in the wind representation.
    time : array_like (s)
        Simulation times ``t_sim``.
    y, z : array_like (m)
        Lateral (positive left looking downwind) and height above ground; broadcast with
        ``time`` and ``x``.
    x : array_like (m)
        Streamwise position (downwind positive, 0 = tower axis); the field is sampled at
        ``t_sim - x / U``.
    components : {"u", "uvw"}
        Which velocity components.
    outside : {"raise", "clamp"}
        Points outside the grid in y or z, or in time (non-periodic fields): raise, or clamp to the
        nearest edge (constant extrapolation).

    Returns
    -------
    xarray.Dataset
        Variables ``u`` (and ``v``, ``w``) (m/s) with the broadcast shape of the inputs (dims
        ``point_0 ...``), attrs ``units``.

    Raises
    ------
    InputDataError
        Points outside the field with ``outside="raise"``, missing component.
    ConfigurationError
        Unknown ``components`` or ``outside``.
    """
    if components not in ("u", "uvw"):
        raise ConfigurationError(f"components must be 'u' or 'uvw', got {components!r}")
    if outside not in _OUTSIDE:
        raise ConfigurationError(f"outside must be one of {_OUTSIDE}, got {outside!r}")
    grid = _field_grid(field)
    tb, yb, zb, xb = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (time, y, z, x))
    )
    shape = tb.shape
    tq = np.ascontiguousarray((tb - xb / grid["mean_wind_speed"]).ravel())
    yq = np.ascontiguousarray(yb.ravel())
    zq = np.ascontiguousarray(zb.ravel())
    args = (
        grid["t0"], grid["dt"], grid["y0"], grid["dy"], grid["z0"], grid["dz"], grid["periodic"]
    )
    if components == "u":
        out = np.empty(tq.size)
        flags = _kernels.sample_u_points(_array(field, "u"), *args, tq, yq, zq, out)
        values = {"u": out.reshape(shape)}
    else:
        out = np.empty((tq.size, 3))
        arrays = [_array(field, c) for c in "uvw"]
        dtypes = {a.dtype for a in arrays}
        if len(dtypes) > 1:
            arrays = [a.astype(np.float64) for a in arrays]
        flags = _kernels.sample_uvw_points(*arrays, *args, tq, yq, zq, out)
        values = {c: out[:, i].reshape(shape) for i, c in enumerate("uvw")}
    if flags and (outside == "raise" or flags & _kernels.NAN_QUERY):
        raise InputDataError(
            f"field {grid['source']!r}: sample points outside the field: "
            f"{_outside_message(flags, grid, field)}"
        )
    dims = tuple(f"point_{i}" for i in range(len(shape)))
    return xr.Dataset({c: (dims, v, {"units": "m/s"}) for c, v in values.items()})


def check_field_covers_rotor(
    field: xr.Dataset, hub_height: float, tip_radius: float, *, hub_y: float = 0.0
) -> None:
    """Raise unless the field's y–z grid covers the rotor disk.

    Parameters
    ----------
    field : xarray.Dataset
    hub_height : float (m)
        Height of the rotor centre.
    tip_radius : float (m)
        Rotor radius.
    hub_y : float (m)
        Lateral position of the rotor centre.

    Raises
    ------
    ConfigurationError
        The grid does not contain ``y in [hub_y - R, hub_y + R]`` and
        ``z in [hub_height - R, hub_height + R]``; the message names the needed and the
        available extents.
    """
    zh = _checks.positive(hub_height, "hub_height")
    r = _checks.positive(tip_radius, "tip_radius")
    yc = _checks.finite(hub_y, "hub_y")
    y = field.y.values
    z = field.z.values
    need_y = (yc - r, yc + r)
    need_z = (zh - r, zh + r)
    # float32 headers put the outermost points a few 1e-7 relative inside the nominal extent.
    slack = 1e-5 * max(r, 1.0)
    if y[0] - slack > need_y[0] or y[-1] + slack < need_y[1] or z[0] - slack > need_z[0] or (
        z[-1] + slack < need_z[1]
    ):
        raise ConfigurationError(
            f"field {field.attrs.get('source', '')!r} covers y [{y[0]:.4g}, {y[-1]:.4g}] m, "
            f"z [{z[0]:.4g}, {z[-1]:.4g}] m; a rotor of tip_radius={r:g} m at "
            f"hub_height={zh:g} m (hub_y={yc:g} m) needs y [{need_y[0]:.4g}, {need_y[1]:.4g}] m "
            f"and z [{need_z[0]:.4g}, {need_z[1]:.4g}] m (grid width and height >= {2 * r:g} m)"
        )


def disk_average_weights(
    y, z, hub_height: float, tip_radius: float, hub_radius: float = 0.0, *,
    hub_y: float = 0.0, n_radial: int | None = None, n_azimuth: int | None = None,
) -> np.ndarray:
    """Grid weights of the area average of a quantity over the rotor annulus.

    A polar midpoint rule (weights ``r dr dpsi``) on ``hub_radius <= r <= tip_radius`` is sampled
    bilinearly on the grid and accumulated, so ``sum(W * q[iy, iz])`` is the area-weighted mean of
    the bilinear interpolant of ``q`` over the annulus.

    Parameters
    ----------
    y, z : array_like (m)
        Uniform grid coordinates.
    hub_height, tip_radius, hub_radius : float (m)
    hub_y : float (m)
    n_radial, n_azimuth : int, optional
        Quadrature sizes; default: radial step and tip arc length <= 1/4 of the grid spacing.

    Returns
    -------
    ndarray (ny, nz) (-)
        Non-negative weights summing to 1.

    Raises
    ------
    ConfigurationError
        Bad radii, or the annulus outside the grid.
    """
    zh = _checks.positive(hub_height, "hub_height")
    rt = _checks.positive(tip_radius, "tip_radius")
    rh = _checks.positive(hub_radius, "hub_radius", allow_zero=True)
    if rh >= rt:
        raise ConfigurationError(f"hub_radius={rh:g} m must be < tip_radius={rt:g} m")
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    y0, dy = _checks.uniform_axis(y, "y", "grid")
    z0, dz = _checks.uniform_axis(z, "z", "grid")
    h = min(dy, dz)
    nr = n_radial if n_radial is not None else max(8, int(np.ceil(4.0 * (rt - rh) / h)))
    na = n_azimuth if n_azimuth is not None else max(16, int(np.ceil(4.0 * 2.0 * np.pi * rt / h)))
    nr = _checks.count(nr, "n_radial", 1)
    na = _checks.count(na, "n_azimuth", 3)
    edges = np.linspace(rh, rt, nr + 1)
    r = 0.5 * (edges[:-1] + edges[1:])
    psi = (np.arange(na) + 0.5) * (2.0 * np.pi / na)
    rr, pp = np.meshgrid(r, psi, indexing="ij")
    wq = np.broadcast_to((r * np.diff(edges))[:, None], rr.shape).ravel()
    py = (hub_y - rr * np.sin(pp)).ravel()
    pz = (zh + rr * np.cos(pp)).ravel()
    fy = (py - y0) / dy
    fz = (pz - z0) / dz
    tol = 1e-6
    if (
        fy.min() < -tol
        or fy.max() > y.size - 1 + tol
        or fz.min() < -tol
        or fz.max() > z.size - 1 + tol
    ):
        raise ConfigurationError(
            f"rotor annulus (tip_radius={rt:g} m, hub_height={zh:g} m) is not inside the grid "
            f"y [{y[0]:.4g}, {y[-1]:.4g}] m, z [{z[0]:.4g}, {z[-1]:.4g}] m"
        )
    fy = np.clip(fy, 0.0, y.size - 1)
    fz = np.clip(fz, 0.0, z.size - 1)
    iy = np.minimum(np.floor(fy).astype(int), y.size - 2)
    iz = np.minimum(np.floor(fz).astype(int), z.size - 2)
    ay = fy - iy
    az = fz - iz
    weights = np.zeros((y.size, z.size))
    for diy, wy in ((0, 1.0 - ay), (1, ay)):
        for diz, wz in ((0, 1.0 - az), (1, az)):
            np.add.at(weights, (iy + diy, iz + diz), wq * wy * wz)
    return weights / weights.sum()


def _times_out(series: np.ndarray, t_native: np.ndarray, time, grid: dict, outside: str):
    if time is None:
        return t_native, series
    tq = np.asarray(time, dtype=float)
    if tq.ndim != 1:
        raise InputDataError(f"time must be 1-D, got shape {tq.shape}")
    if grid["periodic"]:
        period = grid["nt"] * grid["dt"]
        tt = np.append(t_native, t_native[0] + period)
        ss = np.append(series, series[0])
        return tq, np.interp((tq - t_native[0]) % period + t_native[0], tt, ss)
    lo, hi = t_native[0], t_native[-1]
    eps = 1e-9 * max(1.0, abs(hi))
    if outside == "raise" and (tq.min() < lo - eps or tq.max() > hi + eps):
        raise InputDataError(
            f"field {grid['source']!r} covers simulation times [{lo:.6g}, {hi:.6g}] s at this x; "
            f"requested [{tq.min():.6g}, {tq.max():.6g}] s"
        )
    return tq, np.interp(tq, t_native, series)


def hub_height_wind(
    field: xr.Dataset,
    hub_height: float | None = None,
    *,
    x: float = 0.0,
    hub_y: float = 0.0,
    time=None,
    component: str = "u",
    outside: str = "raise",
) -> xr.DataArray:
    """Undisturbed wind at one point (InflowWind's ``Wind1VelX`` for x = 0, hub height).

    Parameters
    ----------
    field : xarray.Dataset
    hub_height : float (m), optional
        Height of the point; default ``field.attrs["hub_height"]``.
    x : float (m)
        Streamwise position (0 = tower axis, as ``Wind1VelX``).
    hub_y : float (m)
        Lateral position.
    time : array_like (s), optional
        Simulation times to interpolate to (linear in time, as InflowWind); default the field's
        own slices, at ``k dt + time_offset_s + x/U``.
    component : {"u", "v", "w"}
    outside : {"raise", "clamp"}
        Requested times outside the field (non-periodic).

    Returns
    -------
    xarray.DataArray (m/s)
        Over ``time`` (s, simulation time).

    Raises
    ------
    InputDataError
        Point outside the grid; times outside the field; missing component.
    """
    grid = _field_grid(field)
    zh = float(field.attrs["hub_height"]) if hub_height is None else hub_height
    zh = _checks.positive(zh, "hub_height")
    if component not in ("u", "v", "w"):
        raise ConfigurationError(f"component must be 'u', 'v' or 'w', got {component!r}")
    if outside not in _OUTSIDE:
        raise ConfigurationError(f"outside must be one of {_OUTSIDE}, got {outside!r}")
    xs = _checks.finite(x, "x")
    nt = grid["nt"]
    t_native = grid["t0"] + np.arange(nt) * grid["dt"] + xs / grid["mean_wind_speed"]
    arr = _array(field, component)
    # Space first (bilinear, via the kernel on exact slice times), then time.
    slice_t = grid["t0"] + np.arange(nt) * grid["dt"]
    out = np.empty(nt)
    args = (grid["t0"], grid["dt"], grid["y0"], grid["dy"], grid["z0"], grid["dz"], False)
    flags = _kernels.sample_u_points(
        arr, *args, slice_t, np.full(nt, float(hub_y)), np.full(nt, zh), out
    )
    if flags & (_kernels.OUTSIDE_Y | _kernels.OUTSIDE_Z):
        raise InputDataError(
            f"field {grid['source']!r}: point (y={hub_y:g}, z={zh:g}) m: "
            f"{_outside_message(flags, grid, field)}"
        )
    t_out, values = _times_out(out, t_native, time, grid, outside)
    name = {"u": "Wind1VelX", "v": "Wind1VelY", "w": "Wind1VelZ"}[component]
    return xr.DataArray(
        values,
        dims=("time",),
        coords={"time": ("time", t_out, {"units": "s"})},
        name=name,
        attrs={"units": "m/s", "x": xs, "y": float(hub_y), "z": zh, "source": grid["source"]},
    )


def blade_node_positions(
    azimuth_deg,
    node_radii,
    hub_height: float,
    *,
    x_apex: float = 0.0,
    hub_y: float = 0.0,
    n_blades: int = 3,
    precone_deg: float = 0.0,
    shaft_tilt_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inertial positions of the blade nodes of a rigid rotor.

    Parameters
    ----------
    azimuth_deg : array_like (deg), shape (nt,)
        Blade-1 azimuth (0 = up, OpenFAST ``Azimuth``).
    node_radii : array_like (m), shape (nn,)
        Distance of each node from the rotor apex along the (coned) blade axis.
    hub_height : float (m)
        Height of the apex.
    x_apex : float (m)
        Streamwise apex position (``-overhang`` for an upwind rotor).
    hub_y : float (m)
    n_blades : int
    precone_deg : float (deg)
        Positive downwind.
    shaft_tilt_deg : float (deg)
        Positive nose up.

    Returns
    -------
    x, y, z : ndarray (m), shape (nt, n_blades, nn)
    """
    psi = np.deg2rad(np.asarray(azimuth_deg, dtype=float))[:, None, None]
    psi = psi + 2.0 * np.pi * np.arange(n_blades)[None, :, None] / n_blades
    r = np.asarray(node_radii, dtype=float)[None, None, :]
    beta = np.deg2rad(precone_deg)
    tau = np.deg2rad(shaft_tilt_deg)
    # Blade axis in the shaft frame (x along the shaft, downwind), then the tilt rotation that
    # takes the shaft x axis to (cos tau, 0, -sin tau).
    dx = np.sin(beta)
    dy = -np.cos(beta) * np.sin(psi)
    dz = np.cos(beta) * np.cos(psi)
    x = x_apex + r * (dx * np.cos(tau) + dz * np.sin(tau))
    y = hub_y + r * dy
    z = hub_height + r * (-dx * np.sin(tau) + dz * np.cos(tau))
    return x, np.broadcast_to(y, x.shape).copy(), z


def rotor_effective_wind_speed(
    field: xr.Dataset,
    hub_height: float,
    tip_radius: float,
    hub_radius: float = 0.0,
    method: str = "area",
    *,
    x: float = 0.0,
    hub_y: float = 0.0,
    time=None,
    azimuth_deg=None,
    node_radii=None,
    n_blades: int = 3,
    precone_deg: float = 0.0,
    shaft_tilt_deg: float = 0.0,
    along_shaft: bool = False,
    n_radial: int | None = None,
    n_azimuth: int | None = None,
    outside: str = "raise",
) -> xr.DataArray:
    """Rotor-effective wind speed of a field over simulation time.

    Parameters
    ----------
    field : xarray.Dataset
        Field in the wind representation (u needed; w too for ``along_shaft``).
    hub_height : float (m)
        Rotor-centre (apex) height.
    tip_radius, hub_radius : float (m)
        The averaging annulus / the blade extent.
    method : {"area", "blade_points"}
        ``"area"``: area-weighted mean of u over the annulus ``hub_radius <= r <= tip_radius`` in
        the plane ``x`` (:func:`disk_average_weights`). ``"blade_points"``: plain arithmetic mean
        over all ``n_blades x len(node_radii)`` blade nodes at their rotating positions, each
        sampled at its own ``x`` (AeroDyn's ``RtVAvgxh`` weighting, but of the *undisturbed*
        wind, without induction or structural motion).
    x : float (m)
        Disk plane (``"area"``) or apex position (``"blade_points"``), downwind positive from
        the tower axis; use ``-overhang`` for an upwind rotor.
    hub_y : float (m)
        Lateral rotor-centre position.
    time : array_like (s), optional
        Simulation times. ``"area"``: default the field's slices at ``k dt + time_offset_s + x/U``;
        otherwise linear interpolation. ``"blade_points"``: the times of ``azimuth_deg``
        (required, or taken from its ``time`` coordinate when it is a DataArray).
    azimuth_deg : array_like (deg), optional
        Blade-1 azimuth per time (OpenFAST ``Azimuth``); required for ``"blade_points"``.
    node_radii : array_like (m), optional
        Node distances from the apex (AeroDyn: ``hub_radius + BlSpn``); default 19 uniformly
        spaced nodes from ``hub_radius`` to ``tip_radius``.
    n_blades : int
    precone_deg, shaft_tilt_deg : float (deg)
        Blade-node geometry (``"blade_points"``); precone positive downwind, tilt nose up.
    along_shaft : bool
        ``"blade_points"``: average the velocity component along the tilted shaft,
        ``u cos(tilt) - w sin(tilt)`` (hub x axis, as ``RtVAvgxh``), instead of u.
    n_radial, n_azimuth : int, optional
        Quadrature sizes of ``"area"``.
    outside : {"raise", "clamp"}
        Handling of points or times outside the field.

    Returns
    -------
    xarray.DataArray (m/s)
        Named ``rotor_effective_wind_speed`` over ``time`` (s, simulation time).

    Raises
    ------
    ConfigurationError
        Unknown method, bad radii, the rotor not covered by the grid
        (:func:`check_field_covers_rotor`), missing azimuth for ``"blade_points"``.
    InputDataError
        Bad field, times outside the field with ``outside="raise"``.
    """
    if method not in _METHODS:
        raise ConfigurationError(f"method must be one of {_METHODS}, got {method!r}")
    if outside not in _OUTSIDE:
        raise ConfigurationError(f"outside must be one of {_OUTSIDE}, got {outside!r}")
    grid = _field_grid(field)
    zh = _checks.positive(hub_height, "hub_height")
    rt = _checks.positive(tip_radius, "tip_radius")
    rh = _checks.positive(hub_radius, "hub_radius", allow_zero=True)
    if rh >= rt:
        raise ConfigurationError(f"hub_radius={rh:g} m must be < tip_radius={rt:g} m")
    xs = _checks.finite(x, "x")
    check_field_covers_rotor(field, zh, rt, hub_y=hub_y)
    attrs = {
        "units": "m/s",
        "method": method,
        "x": xs,
        "hub_height": zh,
        "tip_radius": rt,
        "hub_radius": rh,
        "source": grid["source"],
    }
    if method == "area":
        w = disk_average_weights(
            field.y.values, field.z.values, zh, rt, rh, hub_y=hub_y,
            n_radial=n_radial, n_azimuth=n_azimuth,
        )
        u = _array(field, "u")
        series = np.tensordot(u, w, axes=([1, 2], [0, 1]))
        t_native = grid["t0"] + np.arange(grid["nt"]) * grid["dt"] + xs / grid["mean_wind_speed"]
        t_out, values = _times_out(series, t_native, time, grid, outside)
    else:
        if azimuth_deg is None:
            raise ConfigurationError("method='blade_points' needs azimuth_deg (deg) per time")
        if time is None:
            if isinstance(azimuth_deg, xr.DataArray) and "time" in azimuth_deg.coords:
                time = azimuth_deg["time"].values
            else:
                raise ConfigurationError(
                    "method='blade_points' needs time (s) or azimuth_deg as a DataArray with a "
                    "'time' coordinate"
                )
        t_out = np.asarray(time, dtype=float)
        az = np.asarray(azimuth_deg, dtype=float)
        if t_out.ndim != 1 or az.shape != t_out.shape:
            raise InputDataError(
                f"azimuth_deg has shape {az.shape}, time has shape {t_out.shape}; need equal 1-D"
            )
        radii = (
            np.linspace(rh, rt, 19) if node_radii is None else np.asarray(node_radii, dtype=float)
        )
        if radii.ndim != 1 or radii.size == 0 or np.any(radii < 0) or np.any(radii > rt * 1.0001):
            raise ConfigurationError(
                f"node_radii must be a non-empty 1-D array inside [0, tip_radius={rt:g}] m"
            )
        n_blades = _checks.count(n_blades, "n_blades", 1)
        px, py, pz = blade_node_positions(
            az, radii, zh, x_apex=xs, hub_y=hub_y, n_blades=n_blades,
            precone_deg=precone_deg, shaft_tilt_deg=shaft_tilt_deg,
        )
        tt = np.broadcast_to(t_out[:, None, None], px.shape)
        comps = "uvw" if along_shaft else "u"
        s = sample_field(field, tt, py, pz, x=px, components=comps, outside=outside)
        if along_shaft:
            tau = np.deg2rad(shaft_tilt_deg)
            vel = s.u.values * np.cos(tau) - s.w.values * np.sin(tau)
        else:
            vel = s.u.values
        values = vel.reshape(t_out.size, -1).mean(axis=1)
        attrs.update(n_blades=n_blades, n_nodes=int(radii.size), precone_deg=float(precone_deg),
                     shaft_tilt_deg=float(shaft_tilt_deg), along_shaft=int(bool(along_shaft)))
    return xr.DataArray(
        values,
        dims=("time",),
        coords={"time": ("time", t_out, {"units": "s"})},
        name="rotor_effective_wind_speed",
        attrs=attrs,
    )


__all__ = [
    "blade_node_positions",
    "check_field_covers_rotor",
    "disk_average_weights",
    "hub_height_wind",
    "rotor_effective_wind_speed",
    "sample_field",
]
