"""numba kernels: trilinear sampling of a frozen-turbulence full field.

For the simulator's ``@njit`` time loop (no objects, no validation, SI units). Exact signatures::

    sample_uvw(u, v, w, t0, dt, y0, dy, z0, dz, periodic, t, y, z)
        -> (u_t, v_t, w_t, flag)
    sample_u(u, t0, dt, y0, dy, z0, dz, periodic, t, y, z)
        -> (u_t, flag)
    sample_u_points(u, t0, dt, y0, dy, z0, dz, periodic, t, y, z, out) -> flag_or
    sample_uvw_points(u, v, w, t0, dt, y0, dy, z0, dz, periodic, t, y, z, out) -> flag_or

Arguments:

* ``u, v, w``: C-contiguous float32 or float64 arrays of shape (nt, ny, nz), axes (time, y, z)
  exactly as the Dataset variables (``field.u.values``); ``nt, ny, nz >= 2``.
* ``t0`` (s): time at which slice 0 is sampled, i.e. the field's ``attrs["time_offset_s"]``;
  ``dt`` (s) the slice step. Slice ``k`` is at ``t0 + k dt``.
* ``y0, dy`` (m): first y coordinate and spacing (y positive to the left looking downwind);
  ``z0, dz`` (m): first height above ground and spacing.
* ``periodic``: bool; True wraps time with period ``nt dt`` (InflowWind periodic fields).
* ``t, y, z``: query (scalars for ``sample_*``, equal-length float64 1-D arrays for the
  ``*_points`` variants). Frozen turbulence is the caller's job: for a point at ``x`` (m,
  downwind positive, 0 = tower axis) at simulation time ``t_sim`` pass ``t = t_sim - x / U``.
* ``out``: float64 array (n,) for ``sample_u_points``, (n, 3) for ``sample_uvw_points``,
  overwritten with the velocities (m/s).

Outside the grid every coordinate is clamped to the nearest grid edge (constant extrapolation)
and ``flag`` (int64) reports it bitwise: 1 = time before/after the field (never for periodic
fields), 2 = y outside, 4 = z outside, 8 = NaN in the query (result NaN). The ``*_points``
variants return the bitwise OR of all flags. The public wrapper
:func:`towerwind.wind.sample_field` turns a non-zero flag into an error unless asked to clamp.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OUTSIDE_TIME = 1
OUTSIDE_Y = 2
OUTSIDE_Z = 4
NAN_QUERY = 8


@njit(cache=True, inline="always")
def _locate(q, q0, dq, n, wrap):
    """Lower index, weight of the upper neighbour, upper index and outside flag (0/1)."""
    p = (q - q0) / dq
    if wrap:
        p = p - n * math.floor(p / n)
        i = int(math.floor(p))
        if i >= n:  # rounding of p just below n
            i = n - 1
        f = p - i
        i1 = i + 1
        if i1 == n:
            i1 = 0
        return i, f, i1, 0
    flag = 0
    if p < 0.0:
        p = 0.0
        flag = 1
    elif p > n - 1:
        p = float(n - 1)
        flag = 1
    i = int(math.floor(p))
    if i > n - 2:
        i = n - 2
    return i, p - i, i + 1, flag


@njit(cache=True, inline="always")
def _trilinear(a, it, ft, it1, iy, fy, iz, fz):
    c00 = a[it, iy, iz] * (1.0 - fz) + a[it, iy, iz + 1] * fz
    c01 = a[it, iy + 1, iz] * (1.0 - fz) + a[it, iy + 1, iz + 1] * fz
    c10 = a[it1, iy, iz] * (1.0 - fz) + a[it1, iy, iz + 1] * fz
    c11 = a[it1, iy + 1, iz] * (1.0 - fz) + a[it1, iy + 1, iz + 1] * fz
    c0 = c00 * (1.0 - fy) + c01 * fy
    c1 = c10 * (1.0 - fy) + c11 * fy
    return c0 * (1.0 - ft) + c1 * ft


@njit(cache=True)
def _cell(nt, ny, nz, t0, dt, y0, dy, z0, dz, periodic, t, y, z):
    if t != t or y != y or z != z:
        return 0, 0.0, 0, 0, 0.0, 0, 0.0, NAN_QUERY
    it, ft, it1, ot = _locate(t, t0, dt, nt, periodic)
    iy, fy, _, oy = _locate(y, y0, dy, ny, False)
    iz, fz, _, oz = _locate(z, z0, dz, nz, False)
    flag = ot * OUTSIDE_TIME + oy * OUTSIDE_Y + oz * OUTSIDE_Z
    return it, ft, it1, iy, fy, iz, fz, flag


@njit(cache=True)
def sample_u(u, t0, dt, y0, dy, z0, dz, periodic, t, y, z):
    """Trilinear u (m/s) at one (t, y, z) and the outside flag (see module docstring)."""
    nt, ny, nz = u.shape
    it, ft, it1, iy, fy, iz, fz, flag = _cell(
        nt, ny, nz, t0, dt, y0, dy, z0, dz, periodic, t, y, z
    )
    if flag & NAN_QUERY:
        return np.nan, flag
    return _trilinear(u, it, ft, it1, iy, fy, iz, fz), flag


@njit(cache=True)
def sample_uvw(u, v, w, t0, dt, y0, dy, z0, dz, periodic, t, y, z):
    """Trilinear (u, v, w) (m/s) at one (t, y, z) and the outside flag (see module docstring)."""
    nt, ny, nz = u.shape
    it, ft, it1, iy, fy, iz, fz, flag = _cell(
        nt, ny, nz, t0, dt, y0, dy, z0, dz, periodic, t, y, z
    )
    if flag & NAN_QUERY:
        return np.nan, np.nan, np.nan, flag
    return (
        _trilinear(u, it, ft, it1, iy, fy, iz, fz),
        _trilinear(v, it, ft, it1, iy, fy, iz, fz),
        _trilinear(w, it, ft, it1, iy, fy, iz, fz),
        flag,
    )


@njit(cache=True)
def sample_u_points(u, t0, dt, y0, dy, z0, dz, periodic, t, y, z, out):
    """u at many points into ``out`` (n,); returns the OR of the flags."""
    flags = 0
    for k in range(t.size):
        val, flag = sample_u(u, t0, dt, y0, dy, z0, dz, periodic, t[k], y[k], z[k])
        out[k] = val
        flags |= flag
    return flags


@njit(cache=True)
def sample_uvw_points(u, v, w, t0, dt, y0, dy, z0, dz, periodic, t, y, z, out):
    """(u, v, w) at many points into ``out`` (n, 3); returns the OR of the flags."""
    flags = 0
    for k in range(t.size):
        a, b, c, flag = sample_uvw(u, v, w, t0, dt, y0, dy, z0, dz, periodic, t[k], y[k], z[k])
        out[k, 0] = a
        out[k, 1] = b
        out[k, 2] = c
        flags |= flag
    return flags
