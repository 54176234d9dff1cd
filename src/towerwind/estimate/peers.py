"""Public peer estimators run side by side on the same record (optional packages).

* :func:`rosco_wind_estimate`: ROSCO's own compiled extended Kalman filter
  (``WE_Mode = 2``), through the ``rosco`` wheel's ``libdiscon`` and its Python
  ``ControllerInterface`` (``pip install rosco``).
* :func:`welib_wind_estimate`: welib's tower-nacelle Kalman filter
  (``welib.kalman.TN``, Branlard et al. 2020: tower-top acceleration + rotor), run
  through welib's own API with its published settings (``pip install welib==4.2.0``;
  the 4.2.1 sdist does not build, it lacks its ``requirements.txt``).

Neither is imported by towerwind itself: both raise :class:`PeerUnavailable` (an
``ImportError``) naming what is missing. They read OpenFAST channels (units as in
``.outb`` files) and return the wind per sample of the record (m/s). Peers' code is
called, never copied.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shutil
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.exceptions import ConfigurationError, InputDataError

__all__ = ["PEERS", "PeerUnavailable", "WELIB_SIGMA_MEASUREMENT", "WELIB_SIGMA_STATE",
           "WELIB_START_TIME",
           "discon_turbine_mismatch", "find_openfast_deck", "rosco_files",
           "rosco_performance_file", "rosco_wind_estimate",
           "welib_accelerometer", "welib_inputs", "welib_wind_estimate"]

#: Peer names as the CLI's ``--baseline`` takes them.
PEERS = ("rosco", "welib")


class PeerUnavailable(ImportError):
    """A peer estimator cannot run here (package, shared library or input deck missing)."""


#: welib's TN-KF process standard deviations (its NREL 5MW example scripts; SI, rad).
WELIB_SIGMA_STATE = {"ut1": 1.0, "psi": 0.1, "ut1dot": 0.1, "omega": 0.1, "Thrust": 1e6,
                     "Qaero": 8e6, "Qgen": 1e6, "WS": 1.0}
#: ... and measurement standard deviations: tower-top accelerometer 0.08 m/s^2 (the
#: issue's realistic sensor), rotor speed 0.05 rad/s, generator torque 1 MN m, pitch.
WELIB_SIGMA_MEASUREMENT = {"TTacc": 0.08, "omega": 0.05, "Qgen": 1e6, "pitch": 2.0}


def _require(ds: xr.Dataset, channels: tuple[str, ...], who: str) -> None:
    missing = [c for c in channels if c not in ds]
    if missing:
        raise InputDataError(f"{ds.attrs.get('source', 'record')}: {who} needs the "
                             f"channel(s) {', '.join(missing)}, which the record lacks")
    # the peers have no dropout handling: a NaN would propagate through their filters
    bad = [c for c in channels if not np.all(np.isfinite(ds[c].values))]
    if bad:
        raise InputDataError(f"{who}: channel(s) {bad} contain NaN/inf samples (the peer "
                             "cannot bridge dropouts; fill or cut the record)")


def _dt(ds: xr.Dataset) -> float:
    t = ds["time"].values
    d = np.diff(t)
    if d.size == 0 or not np.allclose(d, d[0], rtol=1e-6, atol=1e-9):
        raise InputDataError("peer estimators need a uniformly sampled record")
    return float(d[0])


def _flush_stdio() -> None:
    """Flush Python's and C's buffered stdout, so that nothing written before a switch
    of file descriptor 1 lands after it (or the other way round)."""
    import ctypes
    import sys

    for stream in (sys.stdout, sys.__stdout__):
        with contextlib.suppress(Exception):  # a closed or fd-less stream has nothing to flush
            stream.flush()
    with contextlib.suppress(Exception):  # no C library to ask (not a POSIX libc)
        ctypes.CDLL(None).fflush(None)


def _flush_fortran(lib: Any) -> None:
    """Flush every unit of the gfortran runtime a ctypes library is linked with.

    gfortran buffers unit 6 when stdout is not a terminal (a pipe, a file) and writes it
    out only when the runtime exits, i.e. after towerwind has printed its report: it
    must be flushed while file descriptor 1 still points elsewhere.
    """
    flush = getattr(lib, "_gfortran_flush_i4", None)  # None: not linked with gfortran
    if flush is not None:
        flush(None)  # a NULL unit flushes all units


@contextlib.contextmanager
def _stdout_to_stderr():
    """Point file descriptor 1 at stderr while a peer's compiled code runs.

    ROSCO's Fortran library writes its status lines and warnings to file descriptor 1
    itself, whatever ``sys.stdout`` is, so swapping ``sys.stdout`` alone would let them
    into a ``--json`` report on stdout. They go to stderr instead (its warnings are
    worth seeing), and so does the peers' Python-level printing. Flushing before and
    after keeps towerwind's own stdout output in order; callers flush the Fortran
    runtime (:func:`_flush_fortran`) before the context ends.
    """
    import sys

    _flush_stdio()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 at all: nothing to protect
        saved = None
    target = None
    try:
        if saved is not None:
            try:
                target = os.dup(2)
            except OSError:  # no stderr either: drop the peer's chatter
                target = os.open(os.devnull, os.O_WRONLY)
            os.dup2(target, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _flush_stdio()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)
        if target is not None:
            os.close(target)


# --------------------------------------------------------------------------- ROSCO
def _set_discon(text: str, key: str, value: str) -> str:
    """Replace the value of ``key`` in a DISCON.IN text (``value  ! key ...`` lines)."""
    new, n = re.subn(rf"^.*?(\s+! {re.escape(key)}\b)", lambda m: value + m.group(1), text,
                     count=1, flags=re.M)
    if n != 1:
        raise InputDataError(f"DISCON.IN has no '{key}' entry")
    return new


#: Relative tolerance of the DISCON.IN-vs-turbine check (as the turbine fingerprints').
DISCON_RTOL = 0.02


def discon_turbine_mismatch(discon: str | Path, turbine: Any) -> str | None:
    """How a ROSCO ``DISCON.IN`` disagrees with ``turbine``, as text; None if it agrees.

    ROSCO's EKF models the rotor with the DISCON's ``WE_BladeRadius`` (the tip radius),
    ``WE_GearboxRatio`` and its Cp table: another turbine's values give a biased wind
    (the NREL-5MW DISCON on the WindPACT 1.5 MW: bias +3.6 m/s). Entries the file
    lacks are not compared.
    """
    from towerwind.turbine.rosco import read_discon

    values = read_discon(discon)
    checks = (("WE_BladeRadius", "tip radius", "m", turbine.rotor.tip_radius),
              ("WE_GearboxRatio", "gearbox ratio", "", turbine.drivetrain.gearbox_ratio))
    for key, label, unit, want in checks:
        got = values.get(key)
        got = got if isinstance(got, float) else None
        if got is not None and abs(got - want) > DISCON_RTOL * max(abs(got), abs(want)):
            return (f"its {key} is {got:g}{' ' + unit if unit else ''}, the turbine's "
                    f"{label} is {want:g}{' ' + unit if unit else ''}")
    return None


def _rosco_package() -> tuple[Path, Path]:
    """(package folder, libdiscon) of the installed rosco wheel."""
    try:
        import rosco
        from rosco.toolbox.control_interface import ControllerInterface  # noqa: F401
    except Exception as e:  # any failure to import means "not available"
        raise PeerUnavailable(f"ROSCO's EKF needs the rosco package (pip install rosco): {e}"
                              ) from e
    root = Path(rosco.__file__).resolve().parent
    lib = next(iter(sorted((root / "lib").glob("libdiscon*"))), None)
    if lib is None:
        raise PeerUnavailable(f"the rosco package has no compiled libdiscon in {root / 'lib'}")
    return root, lib


def _check_discon_turbine(discon: Path, turbine: Any, default: bool) -> None:
    """Refuse a DISCON.IN made for another turbine than ``turbine`` (None: not checked)."""
    if turbine is None:
        return
    why = discon_turbine_mismatch(discon, turbine)
    if why is None:
        return
    name = getattr(turbine, "name", "the turbine")
    if default:
        # ROSCO's DISCON is tuned per turbine (its EKF poles come from ROSCO's tuning of
        # the full rotor model) and towerwind has no such tuning: refuse, do not guess
        raise PeerUnavailable(
            f"the rosco package's default DISCON.IN ({discon}) is the NREL 5MW's, not "
            f"{name}'s ({why}); give a ROSCO DISCON.IN tuned for {name}, with its Cp/Ct/Cq "
            "table as PerfFileName (CLI: --rosco-discon PATH; API: discon=PATH)")
    raise ConfigurationError(f"--rosco-discon {discon} is not a DISCON.IN of {name}: {why}")


def rosco_files(discon: str | Path | None = None, turbine: Any = None
                ) -> tuple[Path, Path, Path]:
    """(libdiscon, DISCON.IN, performance file) ROSCO's EKF will run with.

    ``discon`` None takes the DISCON.IN the turbine's controller was read from (a deck
    running ROSCO), else the rosco wheel's NREL-5MW ``DISCON.IN``. With ``turbine``,
    a DISCON.IN whose rotor radius or gearbox ratio is not the turbine's is refused
    (:func:`discon_turbine_mismatch`): the default one with :class:`PeerUnavailable`,
    a given one with :class:`ConfigurationError`.
    """
    root, lib = _rosco_package()
    if discon is None and turbine is not None:
        from towerwind.turbine.rosco import discon_of

        discon = discon_of(turbine)
    default = discon is None
    if default:
        discon = root.parent / "Examples" / "Test_Cases" / "NREL-5MW" / "DISCON.IN"
        if not discon.exists():
            raise PeerUnavailable(f"the rosco package ships no NREL-5MW DISCON.IN ({discon})")
    discon = Path(discon)
    if not discon.is_file():
        raise PeerUnavailable(f"no DISCON.IN at {discon}")
    from towerwind.turbine.rosco import read_discon

    perf_name = read_discon(discon).get("PerfFileName")
    if not isinstance(perf_name, str) or not perf_name:
        raise InputDataError(f"{discon}: no PerfFileName entry (not a ROSCO DISCON.IN?)")
    _check_discon_turbine(discon, turbine, default)
    perf = (discon.parent / perf_name).resolve()
    if not perf.exists():
        raise PeerUnavailable(f"{discon}: its performance file {perf} does not exist")
    return lib, discon, perf


def rosco_wind_estimate(ds: xr.Dataset, *, discon: str | Path | None = None,
                        turbine: Any = None,
                        generator_efficiency: float | None = None) -> np.ndarray:
    """ROSCO's compiled EKF (``WE_Mode = 2``) fed the record sample by sample.

    Uses the ``rosco`` wheel's ``libdiscon`` through its ``ControllerInterface`` and a
    ROSCO ``DISCON.IN`` (default: the wheel's NREL-5MW one and its
    ``Cp_Ct_Cq.NREL5MW.txt``; refused when ``turbine`` is another turbine, see
    :func:`rosco_files`). Only these entries are changed: ``LoggingLevel 1`` and
    open-loop mode (``OL_Mode 1``) with the record's pitch and generator torque as the
    open-loop table. Open loop is needed because ROSCO's EKF takes its pitch and torque
    inputs from the controller's OWN previous commands, not from the measurements: with
    closed-loop commands its PI pitch would wind up and the EKF would see a wrong pitch.
    The table is shifted by one sample, so that the EKF at step k sees the record's
    pitch and torque at k. Rotor and generator speed (and the hub wind, used by ROSCO
    only for its initialisation) come from the record. The estimate ``WE_Vw`` is read
    from ROSCO's ``.RO.dbg`` output.

    Parameters
    ----------
    ds : xarray.Dataset
        Record with ``BldPitch1`` (deg), ``RotSpeed`` (rpm), ``GenSpeed`` (rpm),
        ``GenTq`` (kN m) and ``Wind1VelX`` (m/s), uniform time (s).
    discon : path, optional
        A ROSCO ``DISCON.IN`` of the turbine (its ``PerfFileName`` relative to it).
    turbine : towerwind.turbine.Turbine, optional
        The record's turbine: the DISCON.IN must agree with it (rotor radius, gearbox
        ratio). Without it the DISCON.IN is taken as it is.
    generator_efficiency : float (-), optional
        Default: the turbine's, else the NREL 5MW's 0.944.

    Returns
    -------
    ndarray (m/s)
        ROSCO's wind estimate at the record's times.

    Raises
    ------
    PeerUnavailable
        rosco not installed, or no DISCON.IN for the turbine (the default one is the
        NREL 5MW's).
    ConfigurationError
        A given DISCON.IN is not the turbine's.
    InputDataError
        Missing channels or a non-uniform record.
    """
    from towerwind.io import channel_si

    _require(ds, ("BldPitch1", "RotSpeed", "GenSpeed", "GenTq", "Wind1VelX"), "ROSCO's EKF")
    lib, discon, perf = rosco_files(discon, turbine)
    from rosco.toolbox.control_interface import ControllerInterface

    if generator_efficiency is None:
        generator_efficiency = (turbine.drivetrain.generator_efficiency if turbine is not None
                                else 0.944)
    t = ds["time"].values
    dt = _dt(ds)
    pit = channel_si(ds, "BldPitch1")
    om = channel_si(ds, "RotSpeed")
    gs = channel_si(ds, "GenSpeed")
    tq = channel_si(ds, "GenTq")
    ws = channel_si(ds, "Wind1VelX")
    tmp = Path(tempfile.mkdtemp(prefix="towerwind_rosco_"))
    cwd = Path.cwd()
    try:
        txt = discon.read_text()
        for k, v in (("LoggingLevel", "1"), ("OL_Mode", "1"), ("OL_Filename", '"ol.dat"'),
                     ("Ind_Breakpoint", "1"), ("Ind_BldPitch", "2 2 2"), ("Ind_GenTq", "3"),
                     ("PerfFileName", f'"{perf}"')):
            txt = _set_discon(txt, k, v)
        (tmp / "DISCON.IN").write_text(txt)
        nxt = lambda a: np.r_[a[1:], a[-1]]  # noqa: E731
        np.savetxt(tmp / "ol.dat", np.column_stack([t, nxt(pit), nxt(tq)]),
                   header="Time BldPitch GenTq\n(s) (rad) (N m)", comments="! ")
        # ROSCO writes its outputs and reads OL_Filename relative to the working folder
        os.chdir(tmp)
        with _stdout_to_stderr():
            ci = ControllerInterface(str(lib), param_filename="DISCON.IN", DT=dt,
                                     sim_name="wse", pitch=float(np.degrees(pit[0])))
            try:
                for k in range(t.size):
                    ci.call_controller(dict(iStatus=1, t=t[k], dt=dt, bld_pitch=pit[k],
                                            gen_torque=tq[k], gen_speed=gs[k],
                                            gen_eff=generator_efficiency, rot_speed=om[k],
                                            Y_MeasErr=0.0, ws=ws[k], Yaw_fromNorth=0.0))
            finally:
                # before the library is unloaded and fd 1 restored (see _flush_fortran)
                _flush_fortran(ci.discon)
                ci.kill_discon()
        lines = (tmp / "wse.RO.dbg").read_text().splitlines()
        names = lines[1].split()
        data = np.loadtxt(lines[3:])
    finally:
        os.chdir(cwd)
        shutil.rmtree(tmp, ignore_errors=True)
    est = np.interp(t, data[:, 0], data[:, names.index("WE_Vw")])
    if "WE_Cp" in names:
        # the rosco interface starts ROSCO at 10 m/s and 1 rad/s whatever the record; far
        # above rated that start can sit where ROSCO's Cp table gives C_P <= 0, and its
        # EKF then never leaves it: a constant, not an estimate
        cp = np.interp(t, data[:, 0], data[:, names.index("WE_Cp")])
        stuck = float(np.mean(cp[t >= t[0] + 10.0] <= 0.0))
        if stuck > 0.5:
            raise PeerUnavailable(
                f"ROSCO's EKF stayed at C_P <= 0 on {stuck:.0%} of the record and its wind did "
                f"not move from {np.nanmedian(est):.1f} m/s (the rosco interface starts it at "
                "10 m/s; at this record's pitch, up to "
                f"{np.degrees(np.nanmax(pit)):.1f} deg, its Cp table gives no torque there): "
                "no estimate to compare")
    return est


def rosco_performance_file(turbine: Any) -> Path | None:
    """ROSCO's shipped ``Cp_Ct_Cq.NREL5MW.txt`` for the NREL 5MW (None otherwise, or
    without the rosco package): the aerodynamic map a welib user of that turbine takes."""
    name = str(getattr(turbine, "name", turbine)).lower().replace("_", "-")
    if "5mw" not in name.replace("-", "") or "nrel" not in name:
        return None
    try:
        import rosco
    except Exception:  # any failure to import means "not available"
        return None
    p = (Path(rosco.__file__).resolve().parents[1] / "Examples" / "Test_Cases" / "NREL-5MW"
         / "Cp_Ct_Cq.NREL5MW.txt")
    return p if p.exists() else None


# --------------------------------------------------------------------------- welib
def find_openfast_deck(record_path: str | Path | None, turbine: Any = None) -> Path | None:
    """The OpenFAST ``.fst`` of a record: the turbine given as an ``.fst``, else one in
    the record's folder or its ``input_deck/`` (the shared OpenFAST layout)."""
    if turbine is not None and str(turbine).lower().endswith(".fst") and Path(turbine).exists():
        return Path(turbine)
    if record_path is None:
        return None
    p = Path(record_path)
    for folder in (p.parent, p.parent / "input_deck"):
        same = folder / f"{p.stem}.fst"
        if same.exists():
            return same
        found = sorted(folder.glob("*.fst"))
        if len(found) == 1:
            return found[0]
    return None


def _operating_table(surface: Any, turbine: Any) -> np.ndarray:
    """Steady operating curve (U m/s, pitch deg, rpm, aero torque N m) from the BEM surface.

    Region 2 at the C_P-optimal tip-speed ratio (pitch 0) up to the rated rotor speed,
    region 3 at the pitch giving the rated power. welib uses it only below 40 % of the
    rated rotor speed (its start-up guess).
    """
    c = turbine.controller
    om_r = c.rated_rotor_speed_rpm * np.pi / 30
    lam = np.linspace(3.0, 12.0, 181)
    lam_opt = lam[np.argmax(surface.torque_coefficient(lam, 0.0) * lam)]
    bs = np.linspace(0.0, 30.0, 1201)
    rows = []
    for U in np.arange(3.0, 25.01, 0.5):
        om = min(lam_opt * U / surface.tip_radius, om_r)
        pitch = 0.0
        if float(surface.torque(U, om, 0.0)) * om > c.rated_power:
            P = surface.torque(np.full(bs.size, U), om, bs) * om
            pitch = float(bs[np.argmin(np.abs(P - c.rated_power))])
        rows.append((U, pitch, om * 30 / np.pi, float(surface.torque(U, om, pitch))))
    return np.asarray(rows)


def welib_accelerometer(ds: xr.Dataset) -> str:
    """The accelerometer channel welib's TN-KF is fed: ``NcIMUTAxs``, else ``YawBrTAxp``.

    welib reads the nacelle IMU's fore-aft acceleration (OpenFAST ``NcIMUTAxs``, along
    the tilted shaft). Records without it (towerwind's simulator, field data with a
    tower-top accelerometer) give the tower-top fore-aft acceleration ``YawBrTAxp``
    instead, with a warning. On the shared OpenFAST records the two agree to 0.032 m/s^2
    RMS (5 MW, correlation 0.978: the IMU sits above the yaw bearing on the rotating
    nacelle) and 0.0006 m/s^2 (WindPACT), below the 0.08 m/s^2 sensor noise added.
    Returns ``"NcIMUTAxs"`` when neither is present (the missing-channel error names it).
    """
    if "NcIMUTAxs" in ds or "YawBrTAxp" not in ds:
        return "NcIMUTAxs"
    warnings.warn(f"{ds.attrs.get('source', 'record')}: no NcIMUTAxs (nacelle IMU) for "
                  "welib's TN-KF; it is fed the tower-top acceleration YawBrTAxp instead",
                  UserWarning, stacklevel=3)
    return "YawBrTAxp"


def welib_inputs(ds: xr.Dataset, folder: str | Path, surface: Any, turbine: Any, *,
                 accel_noise: float = 0.08, seed: int = 0,
                 performance_file: str | Path | None = None) -> tuple[Path, Path]:
    """Write welib's TN-KF inputs; returns (basename of the tables, measurement file).

    * ``<base>_CPCTCQ.txt``: the aerodynamic map in ROSCO's format, ``performance_file``
      when given (e.g. ROSCO's shipped ``Cp_Ct_Cq.NREL5MW.txt``), else the BEM surface
      of ``turbine``;
    * ``<base>_Oper.csv``: a steady operating table (:func:`_operating_table`);
    * ``meas.csv``: the record's channels (OpenFAST names and units) plus what welib
      reads but the records lack: ``NcIMUTVxs`` from the deflection rate (used for its
      initial state only) and ``NcIMUTAxs`` (or ``YawBrTAxp``,
      :func:`welib_accelerometer`) with ``accel_noise`` (m/s^2 RMS) of seeded sensor
      noise added; ``BldPitch1`` is written in RADIANS because welib's data path
      converts it from degrees twice.
    """
    import pandas as pd

    from towerwind.aero import coefficient_surface, write_rosco_cp_ct_cq
    from towerwind.io import channel_si

    accel = welib_accelerometer(ds)
    _require(ds, ("TTDspFA", accel, "RotSpeed", "GenTq", "BldPitch1", "Azimuth"),
             "welib's TN-KF")
    _dt(ds)  # welib discretises at one time step
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    base = folder / "wt"
    if performance_file is not None:
        shutil.copy(performance_file, f"{base}_CPCTCQ.txt")
    else:
        write_rosco_cp_ct_cq(coefficient_surface(turbine, surface.tsr, surface.pitch_deg),
                             f"{base}_CPCTCQ.txt", allow_unconverged=True)
    pd.DataFrame(_operating_table(surface, turbine),
                 columns=["WS_[m/s]", "Pitch_[deg]", "RotSpeed_[rpm]", "RtAeroMxh_[N-m]"]
                 ).to_csv(f"{base}_Oper.csv", index=False)
    rng = np.random.default_rng(seed)
    t = ds["time"].values
    cols: dict[str, np.ndarray] = {"Time_[s]": t}
    for ch in ds.data_vars:
        if ds[ch].dims == ("time",):
            cols[f"{ch}_[{ds[ch].attrs.get('units', '-')}]"] = ds[ch].values
    cols["NcIMUTVxs_[m/s]"] = np.gradient(channel_si(ds, "TTDspFA"), t)
    cols["NcIMUTAxs_[m/s^2]"] = channel_si(ds, accel) + rng.normal(0.0, accel_noise, t.size)
    cols["BldPitch1_[deg]"] = channel_si(ds, "BldPitch1")  # radians, see above
    for ch, unit in (("RotTorq", "kN-m"), ("RotThrust", "kN"), ("GenSpeed", "rpm")):
        if f"{ch}_[{unit}]" not in cols:  # read (not used) by welib's loader
            cols[f"{ch}_[{unit}]"] = np.zeros(t.size)
    meas = folder / "meas.csv"
    pd.DataFrame(cols).to_csv(meas, index=False)
    return base, meas


#: Time (s after the record's first sample) at which welib's TN-KF is started.
WELIB_START_TIME = 30.0


def welib_wind_estimate(ds: xr.Dataset, fst: str | Path, surface: Any, turbine: Any, *,
                        accel_noise: float = 0.08, seed: int = 0,
                        performance_file: str | Path | None = None,
                        start_time: float = WELIB_START_TIME
                        ) -> tuple[np.ndarray, np.ndarray, float]:
    """welib's tower-nacelle Kalman filter over a record.

    Calls welib's ``KalmanFilterTN`` (the OpenFAST deck ``fst`` gives its one-mode
    tower-nacelle-shaft model) with ``loadMeasurements``, ``prepareTimeStepping``,
    ``prepareMeasurements`` and ``timeLoop``, and the published sigmas
    (:data:`WELIB_SIGMA_STATE`, :data:`WELIB_SIGMA_MEASUREMENT`). As in welib's
    examples it starts from the record's true states (``initFromClean``), so score
    after the start-up. Inputs: :func:`welib_inputs`.

    It is started ``start_time`` seconds into the record (default
    :data:`WELIB_START_TIME`, 30 s), after OpenFAST's start-up transient, as welib's
    own examples cut their records (``tRange``); the samples before are NaN. Started at
    the first sample instead, its wind search (a bounded minimisation within 1 m/s of
    the last estimate on a map whose negative C_P it clips to zero) can be caught on
    the flat C_P = 0 part during the start-up pitch ramp: on WindPACT U25 it then
    reads about half the wind for the whole record (bias -5.9 m/s). A record shorter
    than ``start_time`` + 1 s is run from its first sample.

    Returns
    -------
    wind : ndarray (m/s)
        welib's ``WS`` state.
    thrust : ndarray (N)
        welib's tabulated thrust at that wind (its own ``Thrust`` state holds the
        tower generalized force).
    seconds_per_step : float (s)
        Wall time of welib's time loop per sample.

    Raises
    ------
    PeerUnavailable
        welib not importable or no deck.
    """
    if not np.isfinite(start_time) or start_time < 0:
        raise ValueError(f"start_time must be a finite time >= 0 s, got {start_time!r}")
    try:
        # welib prints at import and its CSV reader warns (pandas deprecations)
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            from welib.kalman.TN import KalmanFilterTN
    except Exception as e:  # any failure to import means "not available"
        raise PeerUnavailable(f"welib's TN-KF needs welib (see towerwind.estimate.peers): {e}"
                              ) from e
    if fst is None or not Path(fst).exists():
        raise PeerUnavailable(
            f"welib's TN-KF needs the record's OpenFAST deck (.fst), got {fst!r}: pass its "
            "path as fst (find_openfast_deck finds one next to the record or in its "
            "input_deck/; CLI: --deck PATH, or --turbine PATH.fst)")
    t_all = ds["time"].values
    i0 = int(np.searchsorted(t_all, t_all[0] + start_time - 1e-9))
    if t_all[-1] - t_all[min(i0, t_all.size - 1)] < 1.0:
        i0 = 0
    ds = ds.isel(time=slice(i0, None))
    tmp = Path(tempfile.mkdtemp(prefix="towerwind_welib_"))
    try:
        base, meas = welib_inputs(ds, tmp, surface, turbine, accel_noise=accel_noise,
                                  seed=seed, performance_file=performance_file)
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kf = KalmanFilterTN(str(fst), str(base), bThrustInStates=True, nShapes_twr=1)
            kf.loadMeasurements(str(meas))
            kf.sigX = dict(WELIB_SIGMA_STATE)
            kf.sigY = dict(WELIB_SIGMA_MEASUREMENT)
            kf.prepareTimeStepping()
            kf.prepareMeasurements(NoiseRFactor=0)
            t0 = time.perf_counter()
            kf.timeLoop()
            el = time.perf_counter() - t0
        U = np.asarray(kf.X_hat["WS"].values, float)
        om = np.asarray(kf.X_hat["omega"].values, float)
        pit_deg = np.degrees(np.asarray(kf.Y["pitch"].values, float))
        F = np.asarray(kf.wse.Thrust(U, pit_deg, om), float)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    sps = el / max(U.size - 1, 1)
    pad = np.full(i0, np.nan)
    return np.concatenate([pad, U]), np.concatenate([pad, F]), sps
