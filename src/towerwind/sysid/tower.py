"""Hammerstein tower identification from OpenFAST-style records (thesis §3.2, §3.4).

The static nonlinearity (aerodynamics) gives the thrust input, either recorded
(``RtAeroFxh``) or computed by the BEM from wind, rotor speed and pitch; the LTI part
(tower) is identified from thrust to a tower channel.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.exceptions import InputDataError
from towerwind.io import channel_si, read_record, require_channels, si_conversion, time_slice
from towerwind.sysid.identify import (
    IdentificationWarning,
    _slowest_oscillation,
    identify_n4sid,
    identify_pbsid,
)
from towerwind.sysid.model import StateSpaceModel
from towerwind.sysid.preprocess import check_decimation

__all__ = ["OUTPUT_CHANNELS", "TILT_INPUT", "bem_thrust_input", "identify_tower",
           "operating_modes", "rotor_tilt_moment", "tower_signals"]

#: tower channels the identification is meant for
OUTPUT_CHANNELS = ("TTDspFA", "YawBrTAxp", "TwrBsMyt")
#: input name of the rotor tilt moment synthesised from the blade-root moments
TILT_INPUT = "rotor_tilt"
#: Shortest usable stretch (s, after the start-up cut and --t-max) identify_tower accepts.
#: Measured on four OpenFAST records cut to 15-600 s (docs/sysid.md, "Record length"): below
#: 120 s most 5 MW fits put the first fore-aft mode 25-45 % off (0.17-0.46 Hz) or made a
#: 25-Hz artefact the dominant mode (the 90-s record with the 60-s cut: 0.237 Hz).
MIN_IDENTIFICATION_SECONDS = 120.0
#: Below this (s) the fit is kept but warned about: at 120-150 s one or two of three 5 MW
#: U11 windows were still off; from 180 s all 12 windows were within 5 %. The shortest
#: legitimate users are 140 s (a unit test's synthetic record) and 200 s (demo --quick).
RELIABLE_IDENTIFICATION_SECONDS = 180.0
#: ... and at least this many periods of the identified model's slowest lightly damped
#: mode: a fit on too little data can put that mode far below the tower's (0.24 Hz on 30 s
#: of a 0.33-Hz tower), which the duration alone cannot see.
MIN_IDENTIFICATION_PERIODS = 50.0


def rotor_tilt_moment(ds: xr.Dataset) -> np.ndarray:
    """Rotor tilt (nodding) moment from the blade-root out-of-plane moments (N m).

    ``M_tilt = sum_i RootMyc_i cos(psi_i)`` with ``psi_i = Azimuth + (i - 1) 120 deg``
    (blade 1 at ``Azimuth``, 0 = up): the out-of-plane root moments projected on the
    rotor's vertical axis, i.e. the aerodynamic (plus gravity/inertial) moment the rotor
    puts on the tower top about the lateral axis. Real turbines measure the root moments
    (strain gauges, individual pitch control) and the azimuth, so this input is
    available in operation. Positive when the upper blade's root bends downwind
    (positive ``RootMyc``).

    Parameters
    ----------
    ds : xarray.Dataset
        Record with ``RootMyc1``, ``RootMyc2``, ``RootMyc3`` (kN m) and ``Azimuth`` (deg).

    Returns
    -------
    ndarray of shape (N,) (N m)

    Raises
    ------
    InputDataError
        If a channel is missing.
    """
    names = ["RootMyc1", "RootMyc2", "RootMyc3"]
    require_channels(ds, [*names, "Azimuth"])
    psi = channel_si(ds, "Azimuth")
    return sum(channel_si(ds, nm) * np.cos(psi + np.deg2rad(120.0 * i))
               for i, nm in enumerate(names))


def _turbine(turbine: Any):
    if turbine is None:
        raise InputDataError("input 'bem' needs a turbine (name, .yaml or .fst)")
    if isinstance(turbine, str | Path):
        from towerwind.turbine import load_turbine

        return load_turbine(turbine)
    return turbine


def bem_thrust_input(ds: xr.Dataset, turbine: Any, wind_channel: str = "RtVAvgxh",
                     ) -> np.ndarray:
    """Rotor thrust from the BEM for the wind, rotor speed and pitch of a record (N).

    The thesis's input (eq 3.58): ``F_T = 0.5 rho pi R^2 C_T(lambda, beta) U^2`` from
    ``towerwind.aero.rotor_loads`` on the channels `wind_channel` (m/s), ``RotSpeed``
    (rpm) and ``BldPitch1`` (deg).

    Parameters
    ----------
    ds : xarray.Dataset
        Record (see :func:`towerwind.io.read_record`).
    turbine : Turbine or str or pathlib.Path
        Turbine description or a name/path for ``towerwind.turbine.load_turbine``.
    wind_channel : {"RtVAvgxh", "Wind1VelX"} or str, optional
        ``RtVAvgxh``: AeroDyn's node-averaged relative inflow (contains the tower
        velocity, so aerodynamic damping enters the thrust); ``Wind1VelX``: undisturbed
        hub-height wind.

    Returns
    -------
    ndarray of shape (N,) (N)

    Raises
    ------
    InputDataError
        Missing channels or no turbine.
    """
    require_channels(ds, [wind_channel, "RotSpeed", "BldPitch1"])
    from towerwind.aero import rotor_loads

    wind = channel_si(ds, wind_channel)
    rpm = channel_si(ds, "RotSpeed") * 30.0 / np.pi
    pitch = np.degrees(channel_si(ds, "BldPitch1"))
    loads = rotor_loads(_turbine(turbine), wind, rpm, pitch)
    thrust = np.asarray(loads["thrust"].values, dtype=float).ravel()
    if "converged" in loads and not bool(np.all(loads["converged"].values)):
        warnings.warn("BEM did not converge at every sample of the record",
                      IdentificationWarning, stacklevel=2)
    return thrust


def _require_finite(ds: xr.Dataset, name: Any, values: np.ndarray, t: np.ndarray,
                    role: str, scored: Sequence[str]) -> None:
    """Refuse NaN/inf in a scored channel, saying which record and what to do.

    A subspace fit and a simulated VAF both run over one contiguous stretch: a gap can
    neither be skipped nor interpolated without inventing tower dynamics.
    """
    bad = ~np.isfinite(np.asarray(values, float))
    if bad.ndim > 1:
        bad = bad.any(axis=1)
    if not bad.any():
        return
    k = int(np.argmax(bad))
    src = ds.attrs.get("source", "<dataset>")
    where = (f"{name} has {int(bad.sum())} NaN samples in {t[0]:.6g}-{t[-1]:.6g} s "
             f"(first at t = {t[k]:.6g} s)")
    if role == "validation":
        raise InputDataError(
            f"validation record {src}: {where}. The validation VAF simulates the model over "
            f"the whole window, so a validation record must be gap-free in the scored "
            f"channels ({', '.join(map(str, scored))}) within --t-min/--t-max (the same "
            "window as the training record); cut a gap-free stretch into its own file or "
            "leave this record out of --validate")
    raise InputDataError(f"{src}: {where}: identification needs a gap-free stretch; pick "
                         "one with --t-min/--t-max")


def tower_signals(ds: xr.Dataset, *, input: str | Sequence[str] = "RtAeroFxh",
                  output: str = "TTDspFA",
                  t_min: float = 60.0, t_max: float | None = None, turbine: Any = None,
                  wind_channel: str = "RtVAvgxh", role: str = "identification",
                  ) -> tuple[np.ndarray, np.ndarray, float, dict]:
    """Thrust input and tower output of a record in SI, start-up discarded.

    Parameters
    ----------
    ds : xarray.Dataset
        Record with OpenFAST channel names.
    input : str or sequence of str, optional
        ``"RtAeroFxh"`` (aerodynamic thrust, N), ``"bem"`` (BEM thrust from
        `wind_channel`, ``RotSpeed``, ``BldPitch1``), ``"rotor_tilt"`` (tilt moment
        from the blade-root moments, N m, see :func:`rotor_tilt_moment`) or any channel
        name; a sequence gives a multi-input model (e.g.
        ``["RtAeroFxh", "rotor_tilt"]``).
    output : str, optional
        ``"TTDspFA"`` (m), ``"YawBrTAxp"`` (m/s^2), ``"TwrBsMyt"`` (kN-m, returned in N m)...
    t_min, t_max : float, optional (s)
        Time window (default: discard the first 60 s).
    turbine : optional
        Needed for ``input="bem"``.
    wind_channel : str, optional
    role : {"identification", "validation"}, optional
        What the signals are for; only changes the advice of the NaN error (a validation
        record is scored by simulating the model over the whole window, so it must be
        gap-free in the scored channels too).

    Returns
    -------
    u : ndarray of shape (N,), or (N, m) for a sequence `input` (SI units)
    y : ndarray (SI)
    dt : float (s)
    info : dict
        ``source``, ``input``, ``output``, ``input_units``, ``output_units`` (SI; lists
        for a sequence `input`),
        ``t_range`` (s), ``samples``.
    """
    ds = time_slice(ds, t_min, t_max)
    require_channels(ds, [output])
    if input == "RotThrust":
        warnings.warn("RotThrust is the shaft force incl. rotor weight along the tilted shaft "
                      "and inertial loads, not the aerodynamic thrust: use RtAeroFxh",
                      IdentificationWarning, stacklevel=2)
    names = [input] if isinstance(input, str) else list(input)
    if not names:
        raise InputDataError("no input channel given")
    cols, u_units, in_names = [], [], []
    for nm in names:
        if nm == "bem":
            cols.append(bem_thrust_input(ds, turbine, wind_channel))
            u_units.append("N")
            in_names.append(f"bem({wind_channel})")
        elif nm == TILT_INPUT:
            cols.append(rotor_tilt_moment(ds))
            u_units.append("N-m")
            in_names.append(TILT_INPUT)
        else:
            require_channels(ds, [nm])
            cols.append(channel_si(ds, nm))
            u_units.append(si_conversion(ds[nm].attrs.get("units", "-"), channel=nm)[0])
            in_names.append(nm)
    single = isinstance(input, str)
    u = cols[0] if single else np.column_stack(cols)
    u_units = u_units[0] if single else u_units
    in_name = in_names[0] if single else in_names
    y = channel_si(ds, output)
    y_units = si_conversion(ds[output].attrs.get("units", "-"), channel=output)[0]
    t = ds["time"].values
    for nm, v in ((in_name, u), (output, y)):
        _require_finite(ds, nm, v, t, role, scored=[*in_names, output])
    info = {"source": str(ds.attrs.get("source", "<dataset>")), "input": in_name,
            "output": output, "input_units": u_units, "output_units": y_units,
            "t_range": [float(t[0]), float(t[-1])], "samples": int(t.size)}
    if "bem" in names:
        info["wind_channel"] = wind_channel
    return u, y, float(ds.attrs.get("dt", t[1] - t[0])), info


def identify_tower(data: str | Path | xr.Dataset, *, input: str | Sequence[str] = "RtAeroFxh",
                   output: str = "TTDspFA", method: str = "pbsid", order: int | str = "auto",
                   horizon: int | None = None, decimate: int = 2, t_min: float = 60.0,
                   t_max: float | None = None, turbine: Any = None,
                   wind_channel: str = "RtVAvgxh", weighting: str | None = None,
                   factorization: str = "gram", refine: str = "bd",
                   feedthrough: bool | None = None, detrend: str = "mean",
                   n_max: int = 12) -> StateSpaceModel:
    """Identify the thrust-to-tower model of a record (file or dataset).

    Parameters
    ----------
    data : str, pathlib.Path or xarray.Dataset
        ``.outb``/``.out``/``.nc``/``.parquet``/``.csv`` with OpenFAST channel names, or a
        record already read.
    input, output, t_min, t_max, turbine, wind_channel
        See :func:`tower_signals`.
    method : {"pbsid", "n4sid"}, optional
        Default ``"pbsid"``: consistent under the aerodynamic-damping feedback.
    order, horizon, decimate, factorization, refine, detrend, n_max
        See :func:`identify_n4sid`.
    weighting : str, optional
        Default ``"n4sid"`` for N4SID, ``"none"`` for PBSID.
    feedthrough : bool, optional
        Default: ``False`` for a displacement output (unit m: force to displacement is
        strictly proper, and the thrust reacts to the tower velocity within the sample),
        ``True`` otherwise (acceleration and bending moment respond at once).

    Returns
    -------
    StateSpaceModel
        With provenance in ``meta``: ``source``, ``channels``, ``t_range``, ``decimate``,
        ``turbine``, ``sample_rate_hz``.

    Raises
    ------
    InputDataError
        Missing channels, NaN in the window, or too little data: fewer than
        ``MIN_IDENTIFICATION_SECONDS`` (120 s) in the window, or fewer than
        ``MIN_IDENTIFICATION_PERIODS`` (50) periods of the identified model's slowest
        lightly damped mode (docs/sysid.md, "Record length").
    """
    ds = read_record(data) if isinstance(data, str | Path) else data
    decimate = check_decimation(decimate)  # before the provenance divides by it
    u, y, dt, info = tower_signals(ds, input=input, output=output, t_min=t_min, t_max=t_max,
                                   turbine=turbine, wind_channel=wind_channel)
    from towerwind.turbine.identity import turbine_identity

    # the loaded turbine's name and physical fingerprint (not the --turbine string, a
    # path): an estimator refuses the model for a physically different turbine and
    # accepts any deck/YAML/built-in of the same one
    tname, tfp = turbine_identity(turbine)
    if turbine is None and ds.attrs.get("turbine"):
        # records written by towerwind.sim name their turbine: keep it, so an estimator
        # for another turbine refuses the model
        # (a name only: a built-in's or a description file's fingerprint, see
        # towerwind.turbine.identity.candidate_fingerprints)
        from towerwind.turbine.identity import candidate_fingerprints

        tname = str(ds.attrs["turbine"])
        cands = candidate_fingerprints(tname)
        tfp = cands[0] if len(cands) == 1 else None
    meta = {"provenance": {"source": _absolute_source(info["source"]), "channels":
                           {"input": info["input"], "output": info["output"]},
                           "t_range": info["t_range"], "decimate": int(decimate),
                           "turbine": str(tname) if tname is not None else None,
                           "record_dt": dt, "sample_rate_hz": 1.0 / (dt * decimate)}}
    if tfp is not None:
        meta["provenance"]["turbine_fingerprint"] = tfp
    usable = _usable_stretch(info, dt, decimate)
    _require_duration(usable, MIN_IDENTIFICATION_SECONDS,
                      f"the minimum is {MIN_IDENTIFICATION_SECONDS:g} s (shorter fits of "
                      "the OpenFAST records put the first tower mode up to 45 % off, "
                      "docs/sysid.md \"Record length\")")
    if usable["seconds"] < RELIABLE_IDENTIFICATION_SECONDS:
        warnings.warn(f"{info['source']}: only {usable['seconds']:.0f} s to identify on; below "
                      f"{RELIABLE_IDENTIFICATION_SECONDS:g} s the first tower mode of the "
                      "OpenFAST records came out up to 45 % off in some windows (docs/sysid.md "
                      "\"Record length\"): check it against the expected frequency",
                      IdentificationWarning, stacklevel=2)
    if feedthrough is None:
        feedthrough = info["output_units"] != "m"
    in_names = [info["input"]] if isinstance(info["input"], str) else info["input"]
    in_units = ([info["input_units"]] if isinstance(info["input_units"], str)
                else info["input_units"])
    kw = dict(order=order, horizon=horizon, factorization=factorization, refine=refine,
              feedthrough=feedthrough,
              detrend=detrend,
              decimate=decimate, n_max=n_max, input_names=in_names,
              output_names=[output], input_units=in_units,
              output_units=[info["output_units"]], meta=meta)
    if method == "n4sid":
        model = identify_n4sid(u, y, dt, weighting=weighting or "n4sid", **kw)
    elif method == "pbsid":
        model = identify_pbsid(u, y, dt, weighting=weighting or "none", **kw)
    else:
        raise InputDataError(f"method must be 'n4sid' or 'pbsid', got {method!r}")
    _require_periods(model, usable, turbine)
    return model


def _usable_stretch(info: dict, dt: float, decimate: int) -> dict:
    """Duration and sample counts of the window identify_tower actually fits."""
    n = int(info["samples"])
    return {"source": info["source"], "t_range": info["t_range"], "samples": n,
            "seconds": n * dt, "decimate": int(decimate),
            "samples_decimated": -(-n // int(decimate)), "rate_hz": 1.0 / (dt * decimate)}


def _require_duration(usable: dict, need_s: float, why: str) -> None:
    """Refuse a fit on less than `need_s` seconds of usable data (InputDataError)."""
    if usable["seconds"] >= need_s:
        return
    t0, t1 = usable["t_range"]
    raise InputDataError(
        f"{usable['source']}: too little data to identify the tower: {usable['seconds']:.0f} s "
        f"usable (t = {t0:.6g}-{t1:.6g} s after --t-min/--t-max; {usable['samples']} samples, "
        f"{usable['samples_decimated']} at {usable['rate_hz']:.3g} Hz after --decimate "
        f"{usable['decimate']}); {why}. Use a longer record (one reaching t = "
        f"{t0 + need_s:.0f} s with this --t-min), or widen the window (--t-min lower, "
        "--t-max higher) if the start-up transient allows")


def _built_tower_fa_hz(turbine: Any) -> float | None:
    """First fore-aft frequency (Hz) of the turbine's own structural model, or None."""
    if turbine is None:
        return None
    try:
        from towerwind.pipeline import simulator_modes

        modes = simulator_modes(turbine)
    except Exception:  # a description the simulator cannot build: no comparison
        return None
    fa = [m["frequency_hz"] for m in modes if str(m["dof"]).startswith("fa")]
    return float(min(fa)) if fa else None


def _require_periods(model: StateSpaceModel, usable: dict, turbine: Any = None) -> None:
    """Refuse a model whose slowest lightly damped mode the data cover too few periods of.

    Only below :data:`RELIABLE_IDENTIFICATION_SECONDS`: there such a mode is the sign of
    a fit on too little data. On a longer window the tower mode itself is reliable
    (docs/sysid.md, "Record length"), and a slow extra mode is warned, not refused: a
    600-s simulated 5 MW record fitted at 100 Hz carries a spurious 0.08-Hz one.
    """
    f_slow = _slowest_oscillation(model.A, model.B, model.C, model.dt)
    if f_slow is None:
        return
    need = MIN_IDENTIFICATION_PERIODS / f_slow
    if usable["seconds"] >= RELIABLE_IDENTIFICATION_SECONDS:
        f_fa = _built_tower_fa_hz(turbine) if usable["seconds"] < need else None
        if f_fa is not None and abs(f_slow - f_fa) <= 0.15 * f_fa:
            # a slow tower (BAR_10, 0.153 Hz: 47 periods in 300 s) is the tower, not a
            # spurious mode: the turbine's own modes say so
            return
        if usable["seconds"] < need:
            warnings.warn(
                f"{usable['source']}: the identified model's slowest lightly damped mode "
                f"({f_slow:.3g} Hz) has only {usable['seconds'] * f_slow:.0f} periods in the "
                f"{usable['seconds']:.0f}-s window: probably not a tower mode",
                IdentificationWarning, stacklevel=3)
        return
    _require_duration(usable, need,
                      f"the identified model's slowest lightly damped mode ({f_slow:.3g} Hz) "
                      f"needs at least {MIN_IDENTIFICATION_PERIODS:g} periods, i.e. "
                      f"{need:.0f} s (a mode far below the tower's is typical of too short a "
                      "fit)")


def operating_modes(data: str | Path | xr.Dataset, structural: StateSpaceModel, *,
                    wind_channel: str = "Wind1VelX", output: str = "TTDspFA",
                    decimate: int = 2, t_min: float = 60.0, t_max: float | None = None,
                    band: tuple[float, float] = (0.8, 1.25)) -> dict | None:
    """Operating (aero-damped) first tower mode from undisturbed wind to the tower channel.

    The thrust input of :func:`identify_tower` contains the aerodynamic damping force
    (the thrust reacts to the tower velocity), so its model shows the structural mode.
    With the undisturbed wind (``Wind1VelX``) as input the aerodynamic damping is inside
    the identified dynamics: an N4SID model from wind to `output` gives the closed-loop,
    aero-damped mode. Its dominant mode within `band` times the structural model's
    dominant frequency is returned. ``Wind1VelX`` is a single point, not the
    rotor-effective wind, so the estimate is rough (on the OpenFAST references: frequency
    within 2 %, damping within about 25 % of the operating pluck decays).

    Parameters
    ----------
    data : str, pathlib.Path or xarray.Dataset
        Record.
    structural : StateSpaceModel
        Thrust-input model whose dominant mode sets the search band.
    wind_channel : str, optional
        Undisturbed wind channel (m/s).
    output : str, optional
    decimate : int, optional
    t_min, t_max : float, optional (s)
    band : (float, float), optional
        Relative frequency band around the structural mode.

    Returns
    -------
    dict or None
        ``frequency_hz`` (Hz), ``damping_ratio`` (-), ``participation``, ``input``,
        ``method``, ``order``; None if no lightly damped mode lies in the band or the
        identification fails.
    """
    from towerwind.exceptions import ModelError

    f_ref = max(structural.modes(), key=lambda d: d["participation"])["frequency_hz"]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            model = identify_tower(data, input=wind_channel, output=output, method="n4sid",
                                   decimate=decimate, t_min=t_min, t_max=t_max)
    except (InputDataError, ModelError, np.linalg.LinAlgError):
        return None
    cand = [d for d in model.modes() if band[0] * f_ref <= d["frequency_hz"] <= band[1] * f_ref
            and 0.0 < d["damping_ratio"] < 0.5]
    if not cand:
        return None
    d = max(cand, key=lambda x: x["participation"])
    return {"frequency_hz": d["frequency_hz"], "damping_ratio": d["damping_ratio"],
            "participation": d["participation"], "input": wind_channel, "method": "n4sid",
            "order": model.order}


def _absolute_source(source: str) -> str:
    """A record's source as an absolute path when it names a file (else as given).

    The model file outlives the working directory it was made in: ``towerwind estimate``
    finds the identification record by this path to calibrate on it.
    """
    from pathlib import Path

    p = Path(source)
    try:
        # absolute, not resolved: a symlinked data folder keeps the path the user gave
        return str(p.absolute()) if p.is_file() else source
    except OSError:
        return source
