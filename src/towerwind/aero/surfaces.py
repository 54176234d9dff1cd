"""Power, thrust and torque coefficient surfaces C(lambda, beta) and their files.

A surface is an ``xarray.Dataset`` on dims (``tsr``, ``pitch``) (pitch in deg)
with ``CT``, ``CP``, ``CQ`` and ``converged``; it is written to NetCDF with
``surface.to_netcdf(path)`` and to ROSCO's ``Cp_Ct_Cq.txt`` performance file
with :func:`write_rosco_cp_ct_cq`.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.aero._validation import as_grid, check_pitch_range
from towerwind.aero.bem import _default_wind_speed, _turbine, rotor_loads
from towerwind.exceptions import ConvergenceError, InputDataError, PlausibilityWarning
from towerwind.turbine import Turbine

__all__ = ["coefficient_surface", "read_rosco_cp_ct_cq", "write_rosco_cp_ct_cq"]


def coefficient_surface(turbine: Turbine | str, tsr: Any, pitch_deg: Any, *,
                        air_density: float | None = None, wind_speed: float | None = None,
                        include_shaft_tilt: bool = False,
                        quadrature: str = "elements") -> xr.Dataset:
    """Steady BEM C_T, C_P, C_Q on a grid of tip-speed ratios and pitch angles.

    Parameters
    ----------
    turbine : Turbine or str
    tsr : array_like (-), shape (n_tsr,)
        Tip-speed ratios Omega R / U, >= 0, each value once, in any order (the
        surface's ``tsr`` coordinate is sorted ascending).
    pitch_deg : array_like (deg), shape (n_pitch,)
        Collective pitch angles within +-95 deg, each value once, in any order
        (sorted ascending like ``tsr``).
    air_density : float (kg/m^3), optional
        Overrides ``turbine.air_density`` (coefficients do not depend on it).
    wind_speed : float (m/s), optional
        Wind speed at which the grid is evaluated (default: the turbine's rated
        wind speed). Without Reynolds/Mach effects the coefficients do not
        depend on it; it is recorded in the attributes and the ROSCO file.
    include_shaft_tilt : bool, optional
        See :func:`towerwind.aero.rotor_loads`.
    quadrature : {"elements", "trapezoid"}, optional
        See :func:`towerwind.aero.quadrature_weights`.

    Returns
    -------
    xarray.Dataset
        Dims (``tsr``, ``pitch``), coordinates ``tsr`` (-) and ``pitch`` (deg);
        variables ``CT``, ``CP``, ``CQ`` (-), ``converged`` (bool, all
        elements converged at that point) and ``plausible`` (bool: C_T <= 2 and
        C_P <= Betz, :func:`towerwind.aero._plausibility.surface_plausibility`;
        wide grids reach C_T > 2 in their high-TSR, low-pitch corner); attributes:
        turbine name, ``wind_speed``, air density, aero options, ``n_not_converged``,
        ``n_implausible``, ``elapsed_s``.

    Raises
    ------
    InputDataError
        Non-finite, negative or non-1-D ``tsr``; non-finite ``pitch_deg`` or outside
        +-95 deg; a value repeated in either.

    Examples
    --------
    >>> import numpy as np
    >>> from towerwind.aero import coefficient_surface
    >>> s = coefficient_surface("windpact-1.5mw", np.linspace(2, 14, 5), [0.0, 10.0])
    >>> s.CP.dims, bool(s.converged.all())
    (('tsr', 'pitch'), True)
    """
    t = _turbine(turbine)
    lam = as_grid(tsr, "tsr", minimum=0.0)
    beta = check_pitch_range(as_grid(pitch_deg, "pitch_deg", unit="deg"))
    u = _default_wind_speed(t, wind_speed)
    L, Bt = np.meshgrid(lam, beta, indexing="ij")
    rpm = L * (u / t.rotor.tip_radius) * (30.0 / np.pi)
    t0 = time.perf_counter()
    ds = rotor_loads(t, u, rpm, Bt, air_density=air_density,
                     include_shaft_tilt=include_shaft_tilt, quadrature=quadrature)
    elapsed = time.perf_counter() - t0
    dims = ("tsr", "pitch")
    out = xr.Dataset(
        {name: xr.DataArray(ds[name].values, dims=dims, attrs=dict(ds[name].attrs))
         for name in ("CT", "CP", "CQ", "converged")},
        coords={"tsr": ("tsr", lam, {"units": "-", "long_name": "tip-speed ratio"}),
                "pitch": ("pitch", beta, {"units": "deg", "long_name": "collective pitch"})},
        attrs=dict(ds.attrs),
    )
    out.attrs.update(wind_speed=u, n_not_converged=int(np.count_nonzero(~ds.converged.values)),
                     elapsed_s=elapsed)
    from towerwind.aero._plausibility import surface_plausibility

    ok, _ = surface_plausibility(out)
    out["plausible"] = xr.DataArray(
        ok, dims=dims, attrs={"long_name": "physical point: C_T <= 2 and C_P <= Betz "
                              "(aero._plausibility.surface_plausibility)"})
    out.attrs["n_implausible"] = int(np.count_nonzero(~ok))
    return out


def _check_surface(surface: Any) -> xr.Dataset:
    if not isinstance(surface, xr.Dataset):
        raise InputDataError(f"surface must be an xarray.Dataset, got {type(surface).__name__}")
    for name in ("CT", "CP", "CQ"):
        if name not in surface:
            raise InputDataError(f"surface has no variable {name!r} (from coefficient_surface?)")
        if surface[name].dims != ("tsr", "pitch"):
            raise InputDataError(f"surface[{name!r}] must have dims ('tsr', 'pitch'), "
                                 f"got {surface[name].dims}")
    return surface


#: Values per axis the ROSCO toolbox's bicubic spline fit needs.
_ROSCO_SPLINE_MIN = 4


def _rosco_ready(s: xr.Dataset) -> xr.Dataset:
    """``s`` sorted by TSR and pitch, after checking both axes can be interpolated."""
    for dim in ("tsr", "pitch"):
        v = np.asarray(s[dim].values, dtype=float)
        if v.size < 2:
            raise InputDataError(
                f"surface has {v.size} {dim} value(s): a ROSCO performance table needs at "
                "least 2 per axis (ROSCO interpolates in TSR and pitch)")
        if np.unique(v).size != v.size:
            raise InputDataError(f"surface has repeated {dim} values: a ROSCO performance "
                                 "table needs each value once")
        if v.size < _ROSCO_SPLINE_MIN:
            warnings.warn(f"surface has only {v.size} {dim} values: the ROSCO toolbox's "
                          f"spline fit (RotorPerformance) needs at least {_ROSCO_SPLINE_MIN}",
                          PlausibilityWarning, stacklevel=3)
    return s.sortby(["tsr", "pitch"])


def write_rosco_cp_ct_cq(surface: xr.Dataset, path: str | Path, *,
                         allow_unconverged: bool = False) -> Path:
    """Write a surface as ROSCO's rotor-performance file (``Cp_Ct_Cq.txt``).

    Layout (ROSCO toolbox ``write_rotor_performance``, read by ROSCO's
    ``ReadCpFile``): two header lines and a blank line, ``# Pitch angle
    vector, N entries - x axis (matrix columns) (deg)`` and its values, ``# TSR
    vector, M entries - y axis (matrix rows) (-)`` and its values, ``# Wind
    speed vector - z axis (m/s)`` and the wind speed, then the ``Power``,
    ``Thrust`` and ``Torque coefficient`` matrices (rows = TSR, columns = pitch),
    each after a blank line, its title line and a blank line.

    Parameters
    ----------
    surface : xarray.Dataset
        From :func:`coefficient_surface`.
    path : str or path
        File to write (parent directories are created).
    allow_unconverged : bool, optional
        Write even if some points did not converge (default: refuse).

    Returns
    -------
    pathlib.Path

    Notes
    -----
    ROSCO interpolates in both axes, which must increase strictly: the rows and
    columns are written sorted by TSR and pitch, whatever order ``surface`` has. The
    ROSCO toolbox (``RotorPerformance``) fits bicubic splines and needs at least 4
    values per axis; fewer give a :class:`~towerwind.exceptions.PlausibilityWarning`.

    Raises
    ------
    InputDataError
        Not a coefficient surface, a repeated TSR or pitch value, or fewer than 2
        values on an axis.
    ConvergenceError
        Some points did not converge and ``allow_unconverged`` is False.
    """
    s = _rosco_ready(_check_surface(surface))
    if "converged" in s and not allow_unconverged and not bool(s.converged.all()):
        bad = int(np.count_nonzero(~s.converged.values))
        raise ConvergenceError(f"surface: {bad} of {s.converged.size} points did not converge; "
                               "refusing to write a controller table (allow_unconverged=True "
                               "to override)")
    pitch = np.asarray(s.pitch.values, dtype=float)
    tsr = np.asarray(s.tsr.values, dtype=float)
    ws = float(s.attrs.get("wind_speed", np.nan))
    name = s.attrs.get("turbine", "")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)

    def row(values: np.ndarray, fmt: str) -> str:
        return "   ".join(format(float(v), fmt) for v in values) + "   \n"

    lines = [
        f"# ----- Rotor performance tables for the {name} wind turbine ----- \n",
        f"# ------------ Written on {time.strftime('%b-%d-%y')} using towerwind (steady BEM) "
        "------------ \n",
        "\n",
        f"# Pitch angle vector, {pitch.size} entries - x axis (matrix columns) (deg)\n",
        row(pitch, ".6g"),
        f"# TSR vector, {tsr.size} entries - y axis (matrix rows) (-)\n",
        row(tsr, ".6g"),
        "# Wind speed vector - z axis (m/s)\n",
        row(np.array([ws]), ".6g"),
    ]
    for title, var in (("Power coefficient", "CP"), ("Thrust coefficient", "CT"),
                       ("Torque coefficient", "CQ")):
        lines += ["\n", f"# {title}\n", "\n"]
        m = np.asarray(s[var].values, dtype=float)
        lines += [row(m[i], ".6f") for i in range(tsr.size)]
    p.write_text("".join(lines), encoding="utf-8")
    return p


def read_rosco_cp_ct_cq(path: str | Path) -> xr.Dataset:
    """Read a ROSCO ``Cp_Ct_Cq.txt`` file into a surface Dataset.

    Parameters
    ----------
    path : str or path

    Returns
    -------
    xarray.Dataset
        Dims (``tsr``, ``pitch``), variables ``CP``, ``CT``, ``CQ``; attribute
        ``wind_speed`` (m/s) when the file has one.

    Raises
    ------
    InputDataError
        Missing file or a section that does not parse, naming the file and line.
    """
    p = Path(path)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise InputDataError(f"{p}: cannot read ROSCO performance file ({exc})") from exc

    def numbers(k: int) -> np.ndarray:
        try:
            return np.array([float(x) for x in lines[k].split()])
        except (IndexError, ValueError):
            raise InputDataError(f"{p}: line {k + 1} is not a row of numbers") from None

    pitch = tsr = None
    ws = np.array([])
    mats: dict[str, np.ndarray] = {}
    k = 0
    while k < len(lines):
        ln = lines[k]
        if ln.startswith("#") and "Pitch angle vector" in ln:
            pitch = numbers(k + 1)
            k += 2
            continue
        if ln.startswith("#") and "TSR vector" in ln:
            tsr = numbers(k + 1)
            k += 2
            continue
        if ln.startswith("#") and "Wind speed vector" in ln:
            ws = numbers(k + 1) if k + 1 < len(lines) and lines[k + 1].strip() else np.array([])
            k += 2
            continue
        for key, var in (("Power", "CP"), ("Thrust", "CT"), ("Torque", "CQ")):
            if ln.startswith("#") and key in ln:
                if pitch is None or tsr is None:
                    raise InputDataError(f"{p}: {key} matrix before the pitch/TSR vectors")
                j = k + 1
                while j < len(lines) and not lines[j].strip():
                    j += 1
                m = np.array([numbers(j + i) for i in range(tsr.size)])
                if m.shape != (tsr.size, pitch.size):
                    raise InputDataError(f"{p}: {key} matrix has shape {m.shape}, expected "
                                         f"({tsr.size}, {pitch.size})")
                mats[var] = m
                k = j + tsr.size
                break
        else:
            k += 1
    if pitch is None or tsr is None or len(mats) != 3:
        raise InputDataError(f"{p}: not a ROSCO Cp_Ct_Cq file (found sections "
                             f"{sorted(mats)}; pitch/TSR vectors present: "
                             f"{pitch is not None}/{tsr is not None})")
    ds = xr.Dataset({v: (("tsr", "pitch"), m) for v, m in mats.items()},
                    coords={"tsr": tsr, "pitch": ("pitch", pitch, {"units": "deg"})})
    if ws.size:
        ds.attrs["wind_speed"] = float(ws[0])
    return ds
