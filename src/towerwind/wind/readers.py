"""Readers of wind-field files into the wind subpackage's Dataset representation.

* TurbSim binary full field ``.bts`` (via openfast-io's ``TurbSimFile``): u, v, w on the grid
  plus the tower points below it.
* The project's ``<case>_wind_u.npz`` files (u only; see ``shared/data/openfast/README.md`` §3.2).

Both give dims (``time``, ``y``, ``z``), float32 velocities in m/s, ``time`` from 0, and the
InflowWind time alignment in ``attrs["time_offset_s"]``: ``0`` for periodic files, else
``-(GridWidth/2) / URef`` with ``GridWidth = (ny - 1) dy`` and ``URef`` the header's mean speed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from towerwind.exceptions import InputDataError

#: TurbSim ``.bts`` file identifiers: 7 = standard (non-periodic), 8 = periodic.
BTS_ID_PERIODIC = 8
BTS_IDS = (7, 8)


def _time_offset(y: np.ndarray, mean_wind_speed: float, periodic: bool) -> float:
    return 0.0 if periodic else -0.5 * float(y[-1] - y[0]) / mean_wind_speed


def _field_dataset(
    components: dict[str, np.ndarray],
    t: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    attrs: dict,
    tower: dict[str, np.ndarray] | None = None,
    z_tower: np.ndarray | None = None,
) -> xr.Dataset:
    data = {
        name: (("time", "y", "z"), np.ascontiguousarray(arr, dtype=np.float32), {"units": "m/s"})
        for name, arr in components.items()
    }
    coords = {
        "time": ("time", np.asarray(t, dtype=float), {"units": "s"}),
        "y": ("y", np.asarray(y, dtype=float), {"units": "m"}),
        "z": ("z", np.asarray(z, dtype=float), {"units": "m"}),
    }
    if tower is not None and z_tower is not None and z_tower.size:
        coords["z_tower"] = ("z_tower", np.asarray(z_tower, dtype=float), {"units": "m"})
        for name, arr in tower.items():
            data[f"{name}_tower"] = (
                ("time", "z_tower"),
                np.ascontiguousarray(arr, dtype=np.float32),
                {"units": "m/s", "long_name": "TurbSim tower point below the grid (y = 0)"},
            )
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _realized_hub_ti(u: np.ndarray, y: np.ndarray, z: np.ndarray, hub_height: float) -> float:
    iy = int(np.argmin(np.abs(y)))
    iz = int(np.argmin(np.abs(z - hub_height)))
    s = u[:, iy, iz].astype(float)
    return float(s.std() / s.mean())


def read_bts(path) -> xr.Dataset:
    """Read a TurbSim binary full-field file (``.bts``).

    Parameters
    ----------
    path : str or path
        The ``.bts`` file.

    Returns
    -------
    xarray.Dataset
        ``u``, ``v``, ``w`` (time, y, z) float32 m/s; ``u_tower``, ``v_tower``, ``w_tower``
        (time, z_tower) when the file has tower points (``z_tower`` descending from the grid
        bottom, at y = 0); attrs ``hub_height`` and ``mean_wind_speed`` from the header (``zHub``,
        ``uHub``), ``turbulence_intensity`` = realised std/mean of u at the grid point nearest the
        hub (the file does not store the target), ``seed = -1`` (not stored), ``shear_exponent``
        = NaN (not stored), ``time_offset_s``, ``periodic`` (file ID 8), ``source``,
        ``description`` (the header text).

    Raises
    ------
    InputDataError
        Missing, empty, truncated or non-TurbSim file.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"TurbSim file {p} does not exist")
    try:
        from openfast_io.turbsim_file import TurbSimFile

        ts = TurbSimFile(str(p))
    except InputDataError:
        raise
    except Exception as exc:
        raise InputDataError(f"TurbSim file {p} could not be read: {exc}") from exc
    file_id = int(ts["ID"])
    if file_id not in BTS_IDS:
        raise InputDataError(f"TurbSim file {p}: file ID {file_id} is not one of {BTS_IDS}")
    uvw = np.asarray(ts["u"])
    y = np.asarray(ts["y"], dtype=float)
    z = np.asarray(ts["z"], dtype=float)
    if uvw.ndim != 4 or uvw.shape[0] != 3 or min(uvw.shape[1:]) < 2:
        raise InputDataError(f"TurbSim file {p}: unusable grid of shape {uvw.shape}")
    if not np.all(np.isfinite(uvw)):
        raise InputDataError(f"TurbSim file {p}: non-finite velocities")
    periodic = file_id == BTS_ID_PERIODIC
    hub_height = float(ts["zRef"])
    u_ref = float(ts["uRef"])
    if not u_ref > 0.0:
        raise InputDataError(f"TurbSim file {p}: header mean wind speed uHub={u_ref!r} <= 0")
    attrs = {
        "hub_height": hub_height,
        "mean_wind_speed": u_ref,
        "turbulence_intensity": _realized_hub_ti(uvw[0], y, z, hub_height),
        "turbulence_intensity_kind": "realized at the grid point nearest the hub",
        "seed": -1,
        "shear_exponent": float("nan"),
        "time_offset_s": _time_offset(y, u_ref, periodic),
        "periodic": int(periodic),
        "components": "uvw",
        "source": str(p),
        "description": str(ts["info"]).strip(),
    }
    tower = None
    z_tower = np.asarray(ts["zTwr"], dtype=float)
    if z_tower.size:
        tw = np.asarray(ts["uTwr"])
        tower = {name: tw[i] for i, name in enumerate("uvw")}
    return _field_dataset(
        {name: uvw[i] for i, name in enumerate("uvw")},
        np.asarray(ts["t"], dtype=float),
        y,
        z,
        attrs,
        tower,
        z_tower,
    )


_NPZ_KEYS = ("u", "y", "z", "dt", "hub_height", "u_hub_mean_header")


def read_wind_npz(path) -> xr.Dataset:
    """Read a project ``<case>_wind_u.npz`` file (u component only).

    Parameters
    ----------
    path : str or path
        The ``.npz`` file (keys ``u`` [time, ny, nz], ``y``, ``z``, ``dt``, ``hub_height``,
        ``u_hub_mean_header``; optional ``periodic``, ``seed``, ``u_tower``,
        ``sim_time_offset_s``, ``description``).

    Returns
    -------
    xarray.Dataset
        Variable ``u`` only (v and w are not stored; they are *absent*, not zero) and
        ``u_tower`` when present; attrs as :func:`read_bts` (``seed`` from the file, ``components
        = "u"``). ``time_offset_s`` is recomputed from the grid and checked against the stored
        ``sim_time_offset_s``.

    Raises
    ------
    InputDataError
        Missing file or key, inconsistent shapes, or a stored time offset that disagrees with
        the grid.
    """
    p = Path(path)
    if not p.is_file():
        raise InputDataError(f"wind npz file {p} does not exist")
    try:
        data = np.load(p, allow_pickle=False)
    except Exception as exc:
        raise InputDataError(f"wind npz file {p} could not be read: {exc}") from exc
    with data:
        missing = [k for k in _NPZ_KEYS if k not in data.files]
        if missing:
            raise InputDataError(f"wind npz file {p} lacks key(s) {missing}")
        u = np.asarray(data["u"], dtype=np.float32)
        y = np.asarray(data["y"], dtype=float)
        z = np.asarray(data["z"], dtype=float)
        dt = float(data["dt"])
        hub_height = float(data["hub_height"])
        u_ref = float(data["u_hub_mean_header"])
        periodic = bool(data["periodic"]) if "periodic" in data.files else False
        seed = int(data["seed"]) if "seed" in data.files else -1
        files = data.files
        stored_offset = float(data["sim_time_offset_s"]) if "sim_time_offset_s" in files else None
        u_tower = np.asarray(data["u_tower"], dtype=np.float32) if "u_tower" in files else None
        description = str(data["description"]) if "description" in files else ""
    if u.ndim != 3 or u.shape[1:] != (y.size, z.size) or min(u.shape) < 2:
        raise InputDataError(
            f"wind npz file {p}: u has shape {u.shape}, expected (time, {y.size}, {z.size})"
        )
    if not np.all(np.isfinite(u)):
        raise InputDataError(f"wind npz file {p}: non-finite values in u")
    if not (dt > 0.0 and u_ref > 0.0):
        raise InputDataError(
            f"wind npz file {p}: dt={dt!r} and u_hub_mean_header={u_ref!r} must be > 0"
        )
    offset = _time_offset(y, u_ref, periodic)
    if stored_offset is not None and abs(stored_offset - offset) > 1e-6 * max(1.0, abs(offset)):
        raise InputDataError(
            f"wind npz file {p}: sim_time_offset_s={stored_offset!r} disagrees with the grid "
            f"(-(GridWidth/2)/URef = {offset!r})"
        )
    attrs = {
        "hub_height": hub_height,
        "mean_wind_speed": u_ref,
        "turbulence_intensity": _realized_hub_ti(u, y, z, hub_height),
        "turbulence_intensity_kind": "realized at the grid point nearest the hub",
        "seed": seed,
        "shear_exponent": float("nan"),
        "time_offset_s": offset,
        "periodic": int(periodic),
        "components": "u",
        "source": str(p),
        "description": description,
    }
    tower = None
    z_tower = np.zeros(0)
    if u_tower is not None and u_tower.ndim == 2 and u_tower.shape[0] == u.shape[0]:
        z_tower = z[0] - (z[1] - z[0]) * np.arange(u_tower.shape[1])
        tower = {"u": u_tower}
    return _field_dataset({"u": u}, np.arange(u.shape[0]) * dt, y, z, attrs, tower, z_tower)


__all__ = ["read_bts", "read_wind_npz"]
