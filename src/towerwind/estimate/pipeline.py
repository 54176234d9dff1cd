"""Run several estimators and the baselines over one record and score them.

Used by ``towerwind estimate`` and ``benchmarks/estimate_openfast.py``.
"""

from __future__ import annotations

import json
import time
import warnings
from typing import Any

import numpy as np
import xarray as xr

from towerwind.estimate.fused import FusedEstimator, _hold_dropouts
from towerwind.estimate.inverse_aero import AeroSurface, TableInverse
from towerwind.estimate.rotor import RotorEKF
from towerwind.estimate.thrust import ThrustEstimator
from towerwind.estimate.tower import TowerModel, _norm, default_measurement_noise
from towerwind.estimate.tuning import add_sensor_noise
from towerwind.evaluate.metrics import thrust_metrics, wind_metrics
from towerwind.exceptions import (
    ConfigurationError,
    InputDataError,
    ModelError,
    NotOperatingError,
    PlausibilityWarning,
    TurbineError,
)

__all__ = ["BEST_METHOD", "FUSED_METHODS", "METHODS", "Calibration", "calibrate",
           "estimate_record", "model_calibration", "score", "store_calibration"]

METHODS = ("rls", "augmented", "rotor-ekf", "fused", "fused-dyn", "fused-ekf")
#: The best method. It applies the calibration's ``dynamic_correction`` when there is
#: one; ``fused-dyn`` is the same estimator but demands the correction, ``fused-ekf``
#: the filter without it (the ablation).
BEST_METHOD = "fused"
#: The fused-estimator family (rotor + tower EKF).
FUSED_METHODS = ("fused", "fused-dyn", "fused-ekf")


class Calibration(dict):
    """``{"thrust_scale": k_T, "torque_scale": k_Q, "thrust_scale_source": ...,
    "torque_scale_source": ..., "wind_reference": ...[, "dynamic_correction": {...},
    "thrust_correction": {...}]}``.

    Fitted on a training record; ``dynamic_correction`` (the fused filter's wind) and
    ``thrust_correction`` (its thrust, only when the record has ``RtAeroFxh``) are the
    :meth:`~towerwind.estimate.correction.DynamicCorrection.to_dict` form (JSON-able).
    """


def calibrate(surface: AeroSurface, ds: xr.Dataset, *, wind_channel: str = "RtVAvgxh",
              t_min: float = 60.0, turbine: Any = None, model: Any = None,
              noise: dict[str, float] | None = None, seed: int = 1,
              fused_kwargs: dict | None = None, tune: tuple[str, ...] = ()) -> Calibration:
    """Calibrate the BEM surface (and, with a tower model, the dynamic correction).

    Parameters
    ----------
    surface : AeroSurface
    ds : xarray.Dataset
        Training record with a known rotor-averaged wind (``wind_channel``) and the
        operating channels; the aerodynamic thrust and torque when available, else they
        come from the tower model and the drivetrain balance
        (:func:`~towerwind.estimate.inverse_aero.calibrate_scales`).
    wind_channel : str
        Reference wind (m/s): ``RtVAvgxh`` in simulation, a lidar rotor average otherwise.
    t_min : float (s)
        Start-up samples discarded.
    turbine : Turbine or str
    model : TowerModel, StateSpaceModel or path, optional
        When given, the fused filter with this model is run over ``ds`` (with seeded
        sensor noise) and its :class:`DynamicCorrection` is fitted.
    noise : dict, optional
        Sensor noise sigma per tower channel (SI); default per channel.
    seed : int
        Seed of that noise (default 1, different from the evaluation default 0).
    fused_kwargs : dict, optional
        Tuning of the fused filter (must match the one used in :func:`estimate_record`).
    tune : tuple of {"rls", "augmented"}
        Also pick these estimators' settings on ``ds``
        (:func:`~towerwind.estimate.tuning.tune_thrust_estimator`, its default grids,
        same seeded sensor noise); stored as ``"<method>_settings"`` with
        ``"<method>_tuning_error_percent"`` and used by :func:`estimate_record`. Needs
        ``RtAeroFxh`` and a model whose mean thrust is observable; otherwise the method
        is left at its defaults and ``"<method>_settings"`` is not set.

    Returns
    -------
    Calibration
    """
    used = [wind_channel, "RtAeroFxh", "RtAeroMxh", "RotSpeed", "BldPitch1", "GenTq"]
    if model is not None:
        used += list(TowerModel.load(model).output_names)
    t_rec = np.asarray(ds["time"].values, float)
    for ch in dict.fromkeys(used):
        if ch in ds and np.issubdtype(ds[ch].dtype, np.floating):
            bad = ~np.isfinite(ds[ch].values)
            if bad.any():
                raise InputDataError(
                    f"{ds.attrs.get('source', 'record')}: calibration needs gap-free channels; "
                    f"{ch} has {int(bad.sum())} NaN samples (first at t = "
                    f"{t_rec[int(np.argmax(bad))]:.6g} s): cut the record to a gap-free stretch")
    if turbine is not None:
        from towerwind.turbine import Turbine, load_turbine

        # a warning is enough for an estimate, not for a calibration: its scales and
        # correction would carry the unit mistake into every later estimate, silently
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", PlausibilityWarning)
            check_record_plausibility(
                ds, turbine if isinstance(turbine, Turbine) else load_turbine(turbine), model)
        for w in caught:
            if issubclass(w.category, PlausibilityWarning):
                raise InputDataError(f"calibration refused: {w.message}")
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if model is None:
        from towerwind.estimate.inverse_aero import calibrate_scales

        return Calibration(calibrate_scales(surface, ds, turbine=turbine,
                                            wind_channel=wind_channel, t_min=t_min))
    tm = TowerModel.load(model)
    fe = FusedEstimator(tm, turbine, surface=surface, **(fused_kwargs or {}))
    fe.calibrate(ds, wind_channel=wind_channel, t_min=t_min, dynamic=True, noise=noise,
                 seed=seed)
    cal = Calibration(thrust_scale=fe.thrust_scale, torque_scale=fe.torque_scale,
                      **fe.calibration_sources_, dynamic_correction=fe.correction.to_dict())
    if fe.thrust_correction is not None:
        cal["thrust_correction"] = fe.thrust_correction.to_dict()
    bad = [m for m in tune if m not in ("rls", "augmented")]
    if bad:
        raise ConfigurationError(f"tune: {bad} cannot be tuned; choose from rls, augmented")
    if tune and "RtAeroFxh" in ds and bool(np.all(tm.mean_observable())):
        from towerwind.estimate.tuning import tune_thrust_estimator

        sig = [(noise or {}).get(ch, default_measurement_noise(ch)) for ch in tm.output_names]
        for m in tune:
            res = tune_thrust_estimator(tm, ds, method=m, seed=seed, t_min=t_min,
                                        measurement_noise=sig)
            cal[f"{m}_settings"] = res.best
            cal[f"{m}_tuning_error_percent"] = res.best_error_percent
    return cal


_STORED_KEYS = ("record", "turbine", "turbine_fingerprint", "wind_reference_channel",
                "aero_polars", "aero_signature")


def store_calibration(model: Any, calibration: dict, *, record: str, turbine: str) -> None:
    """Keep ``calibration`` in the model's ``meta["calibration"]`` (saved with the model).

    The model file then carries everything a calibrated estimator needs, and
    :func:`model_calibration` finds it again.

    Parameters
    ----------
    model : StateSpaceModel or TowerModel
        Model whose ``meta`` receives the calibration (its sample time must be the one
        the dynamic correction was fitted at).
    calibration : dict
        From :func:`calibrate`.
    record : str
        The calibration record (path or name), for provenance.
    turbine : Turbine or str
        Turbine the BEM scales belong to; a :class:`~towerwind.turbine.Turbine` also
        stores its physical fingerprint, so that any deck or YAML of the same turbine
        finds the calibration again. The BEM polars the scales were made with are stored
        too (``"aero_polars"``); :func:`model_calibration` warns when the turbine's differ.
    """
    from towerwind._json import to_jsonable
    from towerwind.aero.bem import polar_description
    from towerwind.turbine import Turbine, load_turbine

    extra = {"turbine": str(getattr(turbine, "name", turbine))}
    if isinstance(turbine, Turbine):
        extra["turbine_fingerprint"] = turbine.fingerprint()
    else:
        try:
            turbine = load_turbine(turbine)
        except TurbineError:  # a label only: no polars to record
            turbine = None
    if turbine is not None:
        extra["aero_polars"] = polar_description(turbine)
        extra["aero_signature"] = aero_signature(turbine)
    model.meta["calibration"] = to_jsonable({**dict(calibration), "record": str(record),
                                             **extra})


#: (tip-speed ratio, pitch deg) points of :func:`aero_signature`: inside every rotor's
#: operating surface
_SIGNATURE_TSR = (5.0, 7.0, 9.0)
_SIGNATURE_PITCH_DEG = (0.0, 5.0, 10.0)
#: a calibration's BEM scales fit another description of the rotor when its C_T and C_Q
#: differ by more than this share of their largest value
SIGNATURE_RTOL = 0.01


def aero_signature(turbine: Any) -> dict[str, list[float]]:
    """C_T and C_Q of the turbine's steady BEM at nine (tip-speed ratio, pitch) points.

    Stored with a calibration: two descriptions of the same turbine (a deck and a built-in
    YAML) can share fingerprint and polars and still differ in their rotor stations, which
    shifts the BEM loads by several percent, and with them the right scales.
    """
    from towerwind import aero

    lam = np.asarray(_SIGNATURE_TSR)[:, None]
    bet = np.asarray(_SIGNATURE_PITCH_DEG)[None, :]
    ct = np.asarray(aero.thrust_coefficient(turbine, lam, bet).values, float).ravel()
    cq = np.asarray(aero.torque_coefficient(turbine, lam, bet).values, float).ravel()
    return {"ct": [round(float(x), 6) for x in ct], "cq": [round(float(x), 6) for x in cq]}


def _signature_difference(stored: Any, turbine: Any) -> str | None:
    """How the turbine's BEM differs from the one a calibration was made with (None: same)."""
    if not isinstance(stored, dict) or "ct" not in stored or "cq" not in stored:
        return None  # calibrations made before round 13 carry none
    now = aero_signature(turbine)
    for key, label in (("ct", "C_T"), ("cq", "C_Q")):
        a = np.asarray(stored[key], float)
        b = np.asarray(now[key], float)
        if a.shape != b.shape:
            return f"{label} signature of another size"
        d = float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(a))), 1e-9))
        if d > SIGNATURE_RTOL:
            return f"its {label} differs by up to {100 * d:.1f} % of its largest value"
    return None


def model_calibration(model: Any, turbine: Any, *, wind_channel: str = "RtVAvgxh",
                      from_source: bool = True, noise: dict[str, float] | None = None,
                      seed: int = 1, surface: AeroSurface | None = None,
                      tune: tuple[str, ...] = ()) -> tuple[Calibration | None, str]:
    """The calibration that comes with a tower model, and where it came from.

    In this order:

    1. the calibration stored in the model file (``towerwind identify`` stores one when
       it knows the turbine and the identification record has ``wind_channel``);
    2. with ``from_source``, a calibration made now on the record the model was
       identified on (``meta["provenance"]["source"]``), when that record can still be
       read and has ``wind_channel``;
    3. none: ``(None, "none")``.

    Parameters
    ----------
    model : TowerModel, StateSpaceModel or path
    turbine : Turbine or str
        The turbine the estimator runs for.
    wind_channel : str
        Reference rotor-averaged wind of the identification record (m/s), for 2.
    from_source : bool
        Allow step 2.
    noise, seed
        Sensor noise added to the identification record for step 2 (see
        :func:`calibrate`).
    surface : AeroSurface, optional
        BEM surface for step 2 (default: computed for the turbine).
    tune : tuple of {"rls", "augmented"}
        Thrust estimators also tuned in step 2 (a stored calibration carries the
        settings ``towerwind identify`` tuned).

    Returns
    -------
    (Calibration or None, str)
        The calibration and a one-line description of its source.

    Raises
    ------
    ConfigurationError
        The stored calibration belongs to another turbine.
    """
    from pathlib import Path

    from towerwind.turbine import Turbine, load_turbine

    tm = TowerModel.load(model)
    t = turbine if isinstance(turbine, Turbine) else load_turbine(turbine)
    stored = tm.meta.get("calibration")
    fallback: tuple[Calibration | None, str] = (None, "none")
    if isinstance(stored, dict) and stored:
        owner = stored.get("turbine")
        if owner:
            from towerwind.turbine.identity import same_turbine

            prov = tm.meta.get("provenance") or {}
            fp = stored.get("turbine_fingerprint") or (
                prov.get("turbine_fingerprint")
                if _norm(prov.get("turbine") or "") == _norm(owner) else None)
            same, why = same_turbine(owner, t, fingerprint_a=fp)
            if not same:
                raise ConfigurationError(
                    f"{tm.source or 'tower model'} carries a calibration for turbine "
                    f"{owner!r}, not {t.name!r}" + (f": {why}" if why else ""))
        _check_calibration_polars(stored, t, tm.source or "tower model")
        why = _signature_difference(stored.get("aero_signature"), t)
        if why is None:
            cal = Calibration({k: v for k, v in stored.items() if k not in _STORED_KEYS})
            return cal, f"stored in the model file (calibrated on {stored.get('record', '?')})"
        msg = (f"{tm.source or 'tower model'}: its calibration (k_T = "
               f"{stored.get('thrust_scale', '?')}, k_Q = {stored.get('torque_scale', '?')}) was "
               f"made with another description of this turbine: the steady BEM of "
               f"{t.name!r} ({t.source or 'built-in'}) is not the one it was made with "
               f"({why}), so its scales do not fit")
        prov = tm.meta.get("provenance")
        src = prov.get("source") if isinstance(prov, dict) else None
        # kept when no new calibration can be made: mismatched scales beat none (warned)
        fallback = (Calibration({k: v for k, v in stored.items() if k not in _STORED_KEYS}),
                    f"stored in the model file (calibrated on {stored.get('record', '?')}; "
                    "made with another description of the turbine)")
        if not (from_source and src and Path(str(src)).is_file()):
            warnings.warn(msg + "; give --calibration-record, or run `towerwind identify` "
                          "with this --turbine", PlausibilityWarning, stacklevel=2)
            return fallback
        warnings.warn(msg + f"; recalibrating on the identification record {src} (else the "
                      "stored scales are kept)", PlausibilityWarning, stacklevel=2)
    prov = tm.meta.get("provenance")
    src = prov.get("source") if isinstance(prov, dict) else None
    if from_source and src and not Path(str(src)).is_file() and fallback[0] is None \
            and not str(src).startswith("<"):
        # "<memory>"-style sources were never files; a named file that is gone (moved, or
        # named relative to another directory by a model written before round 14) would
        # otherwise leave the estimate uncalibrated without a word
        warnings.warn(f"{tm.source or 'tower model'}: its identification record {src!r} "
                      "is not found, so no calibration can be made from it and the estimate "
                      "runs uncalibrated; give --calibration-record, or identify with "
                      "--turbine to store one in the model file", PlausibilityWarning,
                      stacklevel=2)
    if from_source and src and Path(str(src)).is_file():
        from towerwind.io import read_record
        from towerwind.pipeline import record_at_dt

        try:
            ds = read_record(src, nan="keep")
        except Exception:
            return fallback
        if wind_channel not in ds or any(ch not in ds for ch in tm.output_names):
            return fallback
        ds = record_at_dt(ds, tm.dt)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                cal = calibrate(surface or AeroSurface.from_turbine(t), ds, turbine=t, model=tm,
                                wind_channel=wind_channel, noise=noise, seed=seed, tune=tune)
        except (InputDataError, ConfigurationError, ModelError) as exc:
            warnings.warn(f"no calibration from the identification record {src}: {exc}",
                          stacklevel=2)
            return fallback
        return cal, f"made on the model's identification record {src}"
    return fallback


def _check_calibration_polars(stored: dict, turbine: Any, source: str) -> None:
    """Warn when a stored calibration was made with other BEM polars than the turbine's.

    Calibrations stored before the polars were recorded (before round 10) were all made
    with the static tables.
    """
    from towerwind.aero.bem import polar_description

    then = str(stored.get("aero_polars", "static tables"))
    now = polar_description(turbine)
    if then != now:
        warnings.warn(
            f"{source}: its calibration (k_T = {stored.get('thrust_scale', '?')}, k_Q = "
            f"{stored.get('torque_scale', '?')}) was made with the BEM on '{then}', but the "
            f"turbine's BEM now uses '{now}' (docs/aero.md, 'Airfoil polars'): the scales can be "
            "off by several percent. Recalibrate: run `towerwind identify` again, or give "
            "`--calibration-record`", PlausibilityWarning, stacklevel=3)


def check_record_plausibility(ds: xr.Dataset, turbine: Any, model: Any = None) -> None:
    """Refuse a record that cannot be this turbine's, or whose units are wrong.

    Unit mistakes and another turbine's record otherwise give estimates that are wrong
    by factors, silently. Errors (``InputDataError``): rotor speed averaging above 1.3x
    or reaching 3x the rated rotor speed; generator power or torque averaging above 1.5x
    their rated values; a pitch beyond 95 deg; a tower channel of the model that is
    constant, or whose mean is far outside (or of the opposite sign to) the model's
    identification record; a rotor speed that contradicts the generator speed (gearbox
    ratio) or the generator load (rad/s labelled rpm). A warning
    (:class:`~towerwind.exceptions.PlausibilityWarning`; :func:`calibrate` makes it an
    error): a pitch that stays below 1 deg while the turbine runs at rated speed and
    torque (radians labelled deg?).

    Parameters
    ----------
    ds : xarray.Dataset
        The record (OpenFAST channel names and units).
    turbine : Turbine
    model : TowerModel, optional
        Its tower channels are checked too.
    """
    from towerwind.io import channel_si

    src = ds.attrs.get("source", "record")
    c = turbine.controller
    rated_om = c.rated_rotor_speed_rpm * np.pi / 30.0

    def stat(name):
        if name not in ds:
            return None
        v = channel_si(ds, name)
        v = v[np.isfinite(v)]
        return v if v.size else None

    om = stat("RotSpeed")
    operating = None
    if om is not None:
        operating = om > 0.05 * rated_om
        if operating.any():
            mean = float(om[operating].mean())
            if mean > 1.3 * rated_om or float(om.max()) > 3.0 * rated_om:
                raise InputDataError(
                    f"{src}: RotSpeed averages {mean * 30 / np.pi:.3g} rpm (max "
                    f"{float(om.max()) * 30 / np.pi:.3g}) in operation, against the rated "
                    f"{c.rated_rotor_speed_rpm:g} rpm of turbine {turbine.name!r}: a record of "
                    "another turbine, or wrong units (RotSpeed is in rpm)?")
        _check_rotor_speed_units(ds, turbine, om, operating, src)
        _check_generator_load_units(ds, turbine, om, operating, src)
    _check_truth_units(ds, turbine, src)
    for name, rated, unit, scale in (("GenPwr", c.rated_power, "kW", 1e-3),
                                     ("GenTq", c.rated_generator_torque, "kN m", 1e-3)):
        v = stat(name)
        if v is not None and rated > 0 and float(np.mean(v)) > 1.5 * rated:
            raise InputDataError(
                f"{src}: {name} averages {float(np.mean(v)) * scale:.4g} {unit}, "
                f"{float(np.mean(v)) / rated:.1f}x the rated {rated * scale:.4g} {unit} of "
                f"turbine {turbine.name!r}: a record of another turbine, or wrong units?")
    pit = stat("BldPitch1")
    if pit is not None:
        if float(np.max(np.abs(pit))) > np.radians(95.0):
            raise InputDataError(
                f"{src}: BldPitch1 reaches {np.degrees(float(np.max(np.abs(pit)))):.4g} deg: "
                "pitch beyond 95 deg is not a blade pitch (degrees labelled rad?)")
        q = stat("GenTq")
        if (om is not None and q is not None and operating.any()
                and float(np.median(om[operating])) > 0.97 * rated_om
                and float(np.median(q)) > 0.9 * c.rated_generator_torque
                and float(np.max(pit)) < np.radians(1.0)):
            warnings.warn(
                f"{src}: the turbine runs at rated speed and torque (above rated wind) but "
                f"BldPitch1 never exceeds {np.degrees(float(np.max(pit))):.2g} deg: is the "
                "pitch in radians but labelled deg?", PlausibilityWarning, stacklevel=2)
    if model is None:
        return
    tm = TowerModel.load(model)
    for i, ch in enumerate(tm.output_names):
        v = stat(ch)
        if v is None:
            continue
        if float(np.ptp(v)) == 0.0:
            raise InputDataError(f"{src}: {ch} is constant ({float(v[0]):.6g}) over the "
                                 "record: a dead or disconnected sensor?")
        o = float(tm.output_offset[i])
        sc = float(tm.output_scale[i])
        m = float(np.mean(v))
        if abs(o) > 3.0 * sc:  # a channel with a clear static level (deflection, moment)
            if m * o < 0 and abs(m) > 0.5 * abs(o):
                raise InputDataError(
                    f"{src}: {ch} averages {m:.4g} (SI), the opposite sign of the model's "
                    f"identification record ({o:.4g}): the sensor's sign convention differs "
                    "(OpenFAST: positive downwind)?")
            if abs(m) > 5.0 * abs(o) + 5.0 * sc:
                raise InputDataError(
                    f"{src}: {ch} averages {m:.4g} (SI), {abs(m / o):.3g}x the model's "
                    f"identification record ({o:.4g}): wrong units (e.g. mm labelled m)?")
            if (abs(m) < 0.01 * abs(o) and float(np.std(v)) < 0.01 * sc
                    and om is not None and operating is not None
                    and float(np.median(om)) > 0.5 * rated_om):
                # an operating rotor whose tower level and motion are both 100x below the
                # identification record's: not a light load (idling keeps a few %), but a
                # factor of 1000 in the units (m labelled mm)
                raise InputDataError(
                    f"{src}: {ch} averages {m:.4g} (SI) with a standard deviation of "
                    f"{float(np.std(v)):.3g}, against {o:.4g} and {sc:.3g} on the model's "
                    "identification record: wrong units (e.g. m labelled mm)?")


def _check_rotor_speed_units(ds: xr.Dataset, turbine: Any, om: np.ndarray,
                             operating: np.ndarray, src: str) -> None:
    """Refuse a rotor speed that contradicts the generator channels (rad/s labelled rpm).

    A rotor speed read 30/pi too low still looks like a slow rotor, so the rated-speed
    check cannot see it; the generator speed (gearbox ratio) and the generator load can.
    """
    from towerwind.io import channel_si

    c = turbine.controller
    n_gb = float(turbine.drivetrain.gearbox_ratio)
    if not operating.any():
        return
    om_med = float(np.median(om[operating]))
    if "GenSpeed" in ds:
        gs = channel_si(ds, "GenSpeed")
        rs = channel_si(ds, "RotSpeed")
        ok = np.isfinite(gs) & np.isfinite(rs) & (rs > 0.05 * c.rated_rotor_speed_rpm * np.pi / 30)
        if ok.sum() >= 10:
            ratio = float(np.median(gs[ok] / rs[ok]))
            if not 0.8 * n_gb < ratio < 1.25 * n_gb:
                r = ratio / n_gb
                if 0.8 < r * np.pi / 30 < 1.25:
                    hint = "RotSpeed in rad/s labelled rpm?"
                elif 0.8 < r * 30 / np.pi < 1.25:
                    hint = "GenSpeed in rad/s labelled rpm?"
                else:
                    hint = "wrong units of RotSpeed or GenSpeed (both rpm), or another turbine?"
                raise InputDataError(
                    f"{src}: GenSpeed / RotSpeed is {ratio:.4g} in operation, against the "
                    f"gearbox ratio {n_gb:g} of turbine {turbine.name!r}: {hint}")
    load = []
    for name, rated in (("GenPwr", c.rated_power), ("GenTq", c.rated_generator_torque)):
        if name in ds and rated > 0:
            v = channel_si(ds, name)
            v = v[np.isfinite(v)]
            if v.size:
                load.append((name, float(np.median(v)) / rated))
    rated_om = c.rated_rotor_speed_rpm * np.pi / 30.0
    heavy = [(n, f) for n, f in load if f > 0.3]
    if heavy and om_med < 0.25 * rated_om:
        name, frac = heavy[0]
        raise InputDataError(
            f"{src}: RotSpeed runs at {om_med * 30 / np.pi:.3g} rpm ({om_med / rated_om:.0%} "
            f"of the rated {c.rated_rotor_speed_rpm:g} rpm) while {name} is at {frac:.0%} of "
            f"rated: no rotor turns that slowly under that load (RotSpeed in rad/s labelled "
            "rpm?)")


def _check_generator_load_units(ds: xr.Dataset, turbine: Any, om: np.ndarray,
                                operating: np.ndarray, src: str) -> None:
    """Refuse a generator torque or power whose units are off by a factor (kN m as N m).

    Too large a load is refused by the rated check; too small a torque only shows against
    the power (GenPwr = GenTq GenSpeed times the generator efficiency: 0.944 / 0.950 on the
    shared records) or against a rotor that runs near rated speed.
    """
    from towerwind.io import channel_si

    c = turbine.controller
    if not operating.any() or "GenTq" not in ds:
        return
    q = channel_si(ds, "GenTq")
    if "GenSpeed" in ds:
        wg = channel_si(ds, "GenSpeed")
    else:
        wg = channel_si(ds, "RotSpeed") * float(turbine.drivetrain.gearbox_ratio)
    units = {n: ds[n].attrs.get("units", "?") for n in ("GenTq", "GenPwr") if n in ds}
    if "GenPwr" in ds:
        p = channel_si(ds, "GenPwr")
        ok = np.isfinite(p) & np.isfinite(q) & np.isfinite(wg) & (q * wg > 0) & (p > 0)
        if ok.sum() >= 10:
            ratio = float(np.median(p[ok]) / np.median((q * wg)[ok]))
            if not 0.3 < ratio < 3.0:
                q_frac = float(np.median(q[ok])) / c.rated_generator_torque
                culprit = ("GenTq" if q_frac < 0.05 else "GenPwr" if q_frac > 0.3 else
                           "GenTq or GenPwr")
                raise InputDataError(
                    f"{src}: GenPwr is {ratio:.4g}x GenTq times the generator speed (the "
                    f"generator efficiency, about 0.95, expected): {culprit} is in other "
                    f"units than its label says (GenTq [{units['GenTq']}], GenPwr "
                    f"[{units['GenPwr']}]; e.g. kN m labelled N m)")
            return
    om_med = float(np.median(om[operating]))
    q_op = q[operating & np.isfinite(q)] if q.shape == operating.shape else q[np.isfinite(q)]
    q_med = float(np.median(q_op)) if q_op.size else np.nan
    rated_om = c.rated_rotor_speed_rpm * np.pi / 30.0
    if om_med > 0.75 * rated_om and q_med < 0.02 * c.rated_generator_torque:
        warnings.warn(
            f"{src}: GenTq averages {q_med:.4g} N m while the rotor runs at "
            f"{om_med / rated_om:.0%} of its rated speed, under 2 % of the rated "
            f"{c.rated_generator_torque:.4g} N m: wrong units (GenTq [{units['GenTq']}]; "
            "kN m labelled N m?)", PlausibilityWarning, stacklevel=3)


def _check_truth_units(ds: xr.Dataset, turbine: Any, src: str) -> None:
    """Refuse truth channels (RtAeroFxh, RtAeroMxh, the winds) in the wrong units.

    They only score the estimates, but scored in the wrong units the scores are nonsense
    (a thrust in kN labelled N gave a thrust error of 101 031 %). Against the rotor's
    scale F_ref = 0.5 rho pi R^2 U_rated^2 an operating rotor's thrust lies within
    0.01-5 F_ref even at cut-in (5 %); its torque can be near zero (region 1.5, a
    free-wheeling rotor), so only a rotor near rated speed bounds it from below, and only
    with a warning. A wind averaging over twice cut-out on an operating rotor is refused;
    the hub wind against the disk average only warns (a yawed rotor or another
    propagation direction moves their ratio, km/h labelled m/s makes it 3.6).
    """
    from towerwind.io import channel_si

    c = turbine.controller
    R = float(turbine.rotor.tip_radius)
    rho = float(getattr(turbine, "air_density", 1.225) or 1.225)
    f_ref = 0.5 * rho * np.pi * R**2 * float(c.rated_wind_speed) ** 2
    q_ref = f_ref * R / 7.0
    rated_om = c.rated_rotor_speed_rpm * np.pi / 30.0
    om = channel_si(ds, "RotSpeed") if "RotSpeed" in ds else None
    om_med = (float(np.nanmedian(om)) if om is not None and np.isfinite(om).any()
              else 0.0)
    # a parked or idling rotor carries next to no load: only an operating one is bounded
    loaded = om_med > 0.25 * rated_om

    def median_abs(name):
        v = channel_si(ds, name)
        v = v[np.isfinite(v)]
        return float(np.median(np.abs(v))) if v.size >= 10 else None

    def label(name):
        return ds[name].attrs.get("units", "?")

    if loaded and "RtAeroFxh" in ds:
        med = median_abs("RtAeroFxh")
        if med is not None and med > 0 and not 1e-2 * f_ref < med < 5.0 * f_ref:
            raise InputDataError(
                f"{src}: RtAeroFxh averages {med:.4g} N (label {label('RtAeroFxh')!r}), "
                f"{med / f_ref:.3g}x the scale {f_ref:.4g} N of turbine {turbine.name!r}'s "
                "rotor at rated wind: wrong units (kN labelled N?) or another turbine")
    if loaded and "RtAeroMxh" in ds:
        med = median_abs("RtAeroMxh")
        if med is not None and med > 5.0 * q_ref:
            raise InputDataError(
                f"{src}: RtAeroMxh averages {med:.4g} N m (label {label('RtAeroMxh')!r}), "
                f"{med / q_ref:.3g}x the scale {q_ref:.4g} N m of turbine {turbine.name!r}'s "
                "rotor: wrong units (N m labelled kN m?) or another turbine")
        if med is not None and om_med > 0.75 * rated_om and med < 1e-2 * q_ref:
            warnings.warn(
                f"{src}: RtAeroMxh averages {med:.4g} N m (label {label('RtAeroMxh')!r}) on a "
                f"rotor at {om_med / rated_om:.0%} of its rated speed, under 1 % of the scale "
                f"{q_ref:.4g} N m: wrong units (kN m labelled N m?)", PlausibilityWarning,
                stacklevel=3)
    winds = {}
    for name in ("RtVAvgxh", "Wind1VelX"):
        if name in ds:
            v = channel_si(ds, name)
            v = v[np.isfinite(v)]
            if v.size >= 10:
                winds[name] = float(np.median(v))
    for name, med in winds.items():
        if loaded and abs(med) > 2.0 * float(c.cut_out_wind_speed):
            raise InputDataError(
                f"{src}: {name} averages {med:.4g} m/s on an operating rotor, over twice the "
                f"cut-out {c.cut_out_wind_speed:g} m/s of turbine {turbine.name!r}: wrong "
                f"units (label {label(name)!r}; km/h labelled m/s?)")
    if len(winds) == 2 and winds["RtVAvgxh"] > 0:
        r = winds["Wind1VelX"] / winds["RtVAvgxh"]
        if 3.06 < r < 4.14 or 0.24 < r < 0.33:  # 3.6 (km/h) within 15 %
            warnings.warn(
                f"{src}: Wind1VelX is {r:.3g}x RtVAvgxh (the hub wind and the disk average "
                "agree within a few % on an aligned rotor): is one of them in km/h labelled "
                "m/s?", UserWarning, stacklevel=3)


#: Tolerance of :func:`check_tower_level`: the tower channel's mean thrust against the
#: rotor's. On the shared OpenFAST records the two agree within 3 % (models and scales
#: from another record), while a sensor offset or a 20 % gain error moves it by 20-40 %.
TOWER_LEVEL_TOLERANCE = 0.15


def check_tower_level(ds: xr.Dataset, turbine: Any, model: Any, *,
                      surface: AeroSurface | None = None, thrust_scale: float = 1.0,
                      torque_scale: float = 1.0) -> dict | None:
    """Compare the mean thrust the tower channel implies with the rotor's; warn if apart.

    The thesis KF + RLS and the augmented KF take the mean thrust from the tower
    channel's level, so a sensor offset or gain error biases their wind by metres per
    second with no other sign. The rotor gives an independent mean: the steady torque
    balance (measured rotor speed, pitch, generator torque) gives the wind, the
    calibrated BEM its thrust. The tower model's static gain turns the channel's mean
    into a thrust. Channels without a static level (an accelerometer) are skipped.

    Returns
    -------
    dict or None
        ``{"channel", "tower_thrust_N", "rotor_thrust_N", "ratio"}`` for the first
        channel with a static level; None when it cannot be checked (no such channel, no
        operating samples, or a model without its turbine's rotor channels in ``ds``).
        Warns (:class:`~towerwind.exceptions.PlausibilityWarning`) when the ratio is
        off 1 by more than :data:`TOWER_LEVEL_TOLERANCE`.
    """
    from towerwind.io import channel_si

    tm = TowerModel.load(model)
    if not all(ch in ds for ch in ("RotSpeed", "BldPitch1", "GenTq")):
        return None
    surf = surface or AeroSurface.from_turbine(turbine)
    fe = FusedEstimator(tm, turbine, surface=surf, thrust_scale=thrust_scale,
                        torque_scale=torque_scale).fit()
    t = np.asarray(ds["time"].values, float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    # about one sample per second is plenty for a mean, and keeps this cheap
    k = np.arange(0, t.size, max(1, int(round(1.0 / dt))))
    om = channel_si(ds, "RotSpeed")[k]
    pit = channel_si(ds, "BldPitch1")[k]
    qg = channel_si(ds, "GenTq")[k]
    U = np.array([fe.steady_wind(a, b, q) or np.nan for a, b, q in zip(om, pit, qg, strict=True)])
    ok = np.isfinite(U)
    if ok.sum() < 10:
        return None
    F_rot = float(np.mean(thrust_scale * surf.thrust(U[ok], om[ok], np.degrees(pit[ok]))))
    G = np.asarray(tm.static_gain(), float).reshape(tm.n_outputs, -1)[:, 0]
    for i, ch in enumerate(tm.output_names):
        sc, o = float(tm.output_scale[i]), float(tm.output_offset[i])
        if ch not in ds or abs(o) <= 3.0 * sc or abs(G[i]) < 1e-6:
            continue  # no static level to compare (an accelerometer)
        y = channel_si(ds, ch)[k][ok]
        y = y[np.isfinite(y)]
        if y.size < 10:
            continue
        F_tow = float(tm.input_offset + tm.input_scale * (np.mean(y) - o) / (sc * G[i]))
        ratio = F_tow / F_rot
        if abs(ratio - 1.0) > TOWER_LEVEL_TOLERANCE:
            warnings.warn(
                f"{ds.attrs.get('source', 'record')}: the mean of {ch} ({float(np.mean(y)):.4g}, "
                f"SI) means a mean thrust of {F_tow / 1e3:.4g} kN through the tower model, "
                f"the rotor's torque balance {F_rot / 1e3:.4g} kN ({ratio - 1:+.0%}): an "
                f"offset or gain error of the {ch} sensor, or a model identified for other "
                "conditions? rls and augmented take their mean thrust, and so their wind, "
                "from the tower channel", PlausibilityWarning, stacklevel=2)
        return {"channel": ch, "tower_thrust_N": F_tow, "rotor_thrust_N": F_rot,
                "ratio": ratio}
    return None


#: Operating inputs whose dropouts (NaN) an estimate bridges by holding the last value.
HELD_INPUTS: tuple[str, ...] = ("RotSpeed", "BldPitch1", "GenTq")


def bridge_input_dropouts(ds: xr.Dataset, *, hold: tuple[str, ...] = HELD_INPUTS,
                          keep: tuple[str, ...] = ()) -> xr.Dataset:
    """A record with NaN dropouts made ready for estimation (read with ``nan="keep"``).

    The operating inputs ``hold`` (rotor speed, pitch, generator torque) are held at
    their last finite value (the first one before it), and the samples are flagged in
    ``input_dropout``. The tower channels ``keep`` keep their NaN: the estimators bridge
    them by prediction and flag them (``dropout_<method>``). Truth channels keep theirs
    (the metrics skip them). Any other channel with NaN is dropped: it is not used.

    Raises
    ------
    InputDataError
        A held input or a tower channel without a single finite sample.
    """
    src = ds.attrs.get("source", "record")
    out = ds.copy()
    flag = np.zeros(ds.sizes["time"], bool)
    notes = []
    truth = ("RtAeroFxh", "RtAeroMxh", "RtVAvgxh", "Wind1VelX")
    for name in list(out.data_vars):
        v = out[name]
        if v.dims != ("time",) or not np.issubdtype(v.dtype, np.floating):
            continue
        bad = ~np.isfinite(v.values)
        if not bad.any():
            continue
        if name in hold or name in keep:
            if bad.all():
                raise InputDataError(f"{src}: channel {name!r} has no finite sample")
            notes.append(f"{name} {int(bad.sum())}")
        if name in hold:
            out[name] = ("time", _hold_dropouts(v.values)[:, 0], v.attrs)
            flag |= bad
        elif name not in keep and name not in truth:
            out = out.drop_vars(name)
    if notes:
        warnings.warn(f"{src}: dropouts (NaN samples) in {', '.join(notes)}: the operating "
                      "inputs are held at their last value, the tower channels bridged by "
                      "prediction; both are flagged", stacklevel=2)
    if flag.any():
        out["input_dropout"] = ("time", flag, {"long_name": "operating input held (NaN)"})
    out.attrs.pop("nan_counts", None)
    return out


def _tower_fa_frequency(tm: TowerModel) -> float | None:
    """The identified first fore-aft frequency (Hz): the lightly damped oscillatory mode
    that carries most of the thrust's response, or None."""
    from towerwind.estimate.tower import tower_modes
    from towerwind.sysid.modal import STRUCTURAL_DAMPING_MAX

    try:
        modes = [m for m in tower_modes(tm) if m["oscillatory"]
                 and m["damping_ratio"] < STRUCTURAL_DAMPING_MAX
                 and m["frequency_hz"] < 0.98 * 0.5 / tm.dt]
    except (ValueError, np.linalg.LinAlgError):
        return None
    if not modes:
        return None
    return float(max(modes, key=lambda m: m["peak_gain"])["frequency_hz"])


def check_scoring_window(ds: xr.Dataset, t_min: float, *, wind_truth: str = "RtVAvgxh",
                         min_seconds: float = 10.0) -> None:
    """Refuse a scored window t >= ``t_min`` too short to score (only with truth channels).

    Raises
    ------
    InputDataError
        Fewer than ``min_seconds`` of record at or after ``t_min`` while the record has
        a truth channel (``wind_truth`` or ``RtAeroFxh``) to score against.
    """
    if wind_truth not in ds and "RtAeroFxh" not in ds:
        return
    t = np.asarray(ds["time"].values, float)
    if t_min > 0 and t.size and t[0] >= t_min:
        # t_min is absolute time: on a record cut from a longer one (or stamped in epoch
        # seconds) it discards nothing, and the estimators start at the first sample
        warnings.warn(
            f"{ds.attrs.get('source', 'record')}: the record starts at t = {t[0]:.10g} s, "
            f"at or after t_min = {t_min:g} s, so nothing is discarded and the estimators' "
            f"own start-up is scored; pass t_min = {t[0] + 60:.10g} (--t-min) to skip its "
            "first 60 s", stacklevel=2)
    k = t >= t_min
    span = float(t[k][-1] - t[k][0]) if k.sum() >= 2 else 0.0
    if span < min_seconds:
        src = ds.attrs.get("source", "record")
        clock = ds.attrs.get("clock_offset_s")
        note = (f"; its clock times are counted from the first sample (clock_offset_s = "
                f"{clock:.10g} s), so give t_min in seconds from the start"
                if clock is not None else "")
        raise InputDataError(
            f"{src}: the scored window t >= {t_min:g} s holds {span:.3g} s of record "
            f"(it spans {t[0]:.6g}-{t[-1]:.6g} s){note}; at least {min_seconds:g} s are "
            "needed: lower --t-min (the start-up transient of a simulation lasts about 60 s)")


def score(out: xr.Dataset, ds: xr.Dataset, *, t_min: float = 60.0,
          wind_truth: str = "RtVAvgxh",
          window_checked: bool = False) -> dict[str, dict[str, float]]:
    """Metrics per estimate in ``out`` (``RtVAvgxh*_est`` / ``RtAeroFxh*_est``).

    A window too short for a coherence band gives NaN for that band (warned), not an
    error; a window shorter than 10 s is refused (:func:`check_scoring_window`; pass
    ``window_checked=True`` when the caller has already run it on ``ds``, so that its
    warnings are not repeated).
    """
    from towerwind.io import channel_si

    if not window_checked:
        check_scoring_window(ds, t_min, wind_truth=wind_truth)
    t = ds["time"].values
    keep = t >= t_min
    dt = float(np.median(np.diff(t)))
    res: dict[str, dict[str, float]] = {}
    Ut = channel_si(ds, wind_truth) if wind_truth in ds else None
    Ft = channel_si(ds, "RtAeroFxh") if "RtAeroFxh" in ds else None
    unresolved: set[str] = set()

    def wind_scores(est, true, name):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            r = wind_metrics(est, true, dt, short_record="nan")
        flat = [w for w in caught if "is constant" in str(w.message)]
        for w in caught:
            if w in flat:
                # a steady anemometer or reference: undefined, not too short
                warnings.warn(f"{name}: {w.message}", UserWarning, stacklevel=3)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if not flat:
            unresolved.update(k for k in ("coherence_low", "coherence_mid")
                              if not np.isfinite(r[k]))
        return r

    for name in out.data_vars:
        name = str(name)
        if not name.endswith("_est"):
            continue
        if name.startswith("RtVAvgxh"):
            key = name[len("RtVAvgxh"):-4].lstrip("_") or "estimate"
            if Ut is not None:
                res.setdefault(key, {}).update(wind_scores(out[name].values[keep], Ut[keep],
                                                           key))
        elif name.startswith("RtAeroFxh"):
            key = name[len("RtAeroFxh"):-4].lstrip("_") or "estimate"
            if Ft is not None:
                res.setdefault(key, {}).update(thrust_metrics(out[name].values[keep], Ft[keep]))
    if Ut is not None and "Wind1VelX" in ds:
        res["hub_anemometer"] = wind_scores(channel_si(ds, "Wind1VelX")[keep], Ut[keep],
                                            "hub_anemometer (Wind1VelX)")
    for k, v in out.attrs.items():
        if k.startswith("samples_per_second_"):
            m = k[len("samples_per_second_"):]
            res.setdefault(m, {})["samples_per_second"] = float(v)
    span = float(t[keep][-1] - t[keep][0])
    if unresolved:
        warnings.warn(f"the scored window ({span:.0f} s) is too short for "
                      f"{', '.join(sorted(unresolved))}: NaN (the 0.02-0.1 Hz band needs "
                      "about 40 s for one Welch bin)", stacklevel=2)
    elif Ut is not None and span < FEW_BINS_WINDOW_S:
        # Welch segments of a quarter of the window: below 200 s the 0.02-0.1 Hz band
        # rests on a few bins, and the lowest one catches the mean's leakage
        from towerwind.evaluate.metrics import COHERENCE_BANDS_HZ, _default_nperseg

        lo, hi = COHERENCE_BANDS_HZ["coherence_low"]
        df = 1.0 / (_default_nperseg(int(keep.sum()), dt, lo) * dt)
        bins = int(np.floor(hi / df + 1e-9) - np.ceil(lo / df - 1e-9) + 1)
        warnings.warn(f"the scored window ({span:.0f} s) is under {FEW_BINS_WINDOW_S:.0f} s: "
                      f"coherence_low rests on {bins} Welch bin(s), treat it as indicative",
                      stacklevel=2)
    return res


#: scored windows shorter than this give a coherence_low from one or two Welch bins
FEW_BINS_WINDOW_S = 200.0


def estimate_record(ds: xr.Dataset, *, turbine: Any, model: Any = None,
                    methods: tuple[str, ...] = ("fused",), surface: AeroSurface | None = None,
                    calibration: dict | None = None, noise: dict[str, float] | None = None,
                    seed: int = 0, rls_kwargs: dict | None = None,
                    augmented_kwargs: dict | None = None, fused_kwargs: dict | None = None,
                    rotor_speed_noise_rpm: float = 0.0,
                    measurement: str | None = None) -> xr.Dataset:
    """Run the named methods on a record (with seeded sensor noise) -> estimates dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        Record (OpenFAST channel names).
    turbine : Turbine or str
    model : TowerModel, StateSpaceModel or path, optional
        Needed by ``rls``, ``augmented`` and ``fused``.
    methods : tuple of str
        Any of :data:`METHODS`: ``rls`` (thesis KF + RLS), ``augmented`` (augmented
        KF), ``rotor-ekf`` (ROSCO-style rotor EKF), ``fused`` (rotor + tower EKF with
        every part of ``calibration``, its dynamic correction included when present),
        ``fused-dyn`` (the same, but the dynamic correction is required) and
        ``fused-ekf`` (the filter alone: scale factors only, no dynamic correction).
    surface : AeroSurface, optional
        Default: BEM surface of the turbine.
    calibration : dict, optional
        ``thrust_scale``/``torque_scale`` (see :func:`calibrate`); default 1 (none).
        Method ``fused-dyn`` needs its ``dynamic_correction``; ``fused`` uses it when
        present. A calibration stored in the model file is not applied here (warned
        when None is given): :func:`model_calibration` returns it; ``{}`` runs
        uncalibrated on purpose.
    noise : dict, optional
        Sensor noise sigma per tower channel (SI) added before estimation.
    seed : int
        Seed of the sensor noise.
    rotor_speed_noise_rpm : float (rpm)
        Optional rotor-speed sensor noise.
    measurement : {"TTDspFA", "YawBrTAxp", "TwrBsMyt"}, optional
        Tower measurement used by the tower-based methods: tower-top fore-aft
        deflection (m), tower-top fore-aft acceleration (m/s^2) or tower-base
        fore-aft moment (N m). It must be the output of ``model`` (identify the model
        for it: ``identify_tower(..., output=measurement)``); default the model's
        output(s). Default sensor noise: 1 mm, 0.08 m/s^2, 100 kN m RMS. With the
        accelerometer alone the mean thrust is not observable: ``rls`` and
        ``augmented`` then raise :class:`~towerwind.exceptions.ModelError` (pass
        ``allow_unobservable_mean=True`` in their kwargs to hold the initial thrust
        as the mean, warned); ``fused`` / ``fused-dyn`` take the mean from the rotor
        (torque balance).

    Returns
    -------
    xarray.Dataset
        Inputs used plus ``RtAeroFxh_<method>_est`` (N) and ``RtVAvgxh_<method>_est`` (m/s);
        attrs ``samples_per_second_<method>``.
    """
    from towerwind.io import channel_si
    from towerwind.turbine import Turbine, load_turbine

    if isinstance(methods, str):
        methods = (methods,)  # "fused", not the letters f, u, s, e, d
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ConfigurationError(f"unknown method(s) {bad}; choose from {list(METHODS)}")
    if "RotSpeed" in ds:
        om = channel_si(ds, "RotSpeed")
        if not np.any(om[np.isfinite(om)] > 1e-3):
            # before asking for the operating channels a parked record may not have
            raise NotOperatingError(f"{ds.attrs.get('source', 'record')}: RotSpeed <= 0 "
                                    "throughout: the turbine is not operating (parked or "
                                    "idling), there is no wind to estimate from the rotor")
    t = turbine if isinstance(turbine, Turbine) else load_turbine(turbine)
    surf = surface or AeroSurface.from_turbine(t)
    cal = calibration or {}
    # settings tuned on the calibration record, unless given explicitly
    if rls_kwargs is None and "rls_settings" in cal:
        rls_kwargs = dict(cal["rls_settings"])
    if augmented_kwargs is None and "augmented_settings" in cal:
        augmented_kwargs = dict(cal["augmented_settings"])
    kT = float(cal.get("thrust_scale", 1.0))
    kQ = float(cal.get("torque_scale", 1.0))
    inv = TableInverse(surf, thrust_scale=kT)
    tm = None
    Y = None
    if "fused-dyn" in methods and "dynamic_correction" not in cal:
        raise ConfigurationError("method 'fused-dyn' needs a calibration with a dynamic "
                                 "correction: calibrate(..., model=...) on a training record "
                                 "(CLI: --calibration-record)")
    if any(m in methods for m in ("rls", "augmented", *FUSED_METHODS)):
        if model is None:
            need = [m for m in methods if m in ("rls", "augmented", *FUSED_METHODS)]
            raise ConfigurationError(f"method(s) {', '.join(need)} need a tower model "
                                     "(--model; rotor-ekf runs without one)")
        tm = TowerModel.load(model)
        tm.check_compatible(turbine=t, source=f"turbine {t.name!r}")
        stored = tm.meta.get("calibration") if isinstance(tm.meta, dict) else None
        if calibration is None and isinstance(stored, dict) and stored:
            warnings.warn(
                "the tower model carries a calibration that estimate_record does not apply "
                "(calibration=None): pass calibration=model_calibration(model, turbine)[0] "
                "to use it, or calibration={} to run uncalibrated without this warning",
                UserWarning, stacklevel=2)
        if measurement is not None and tuple(tm.output_names) != (measurement,):
            raise ConfigurationError(
                f"measurement {measurement!r} but the tower model has output(s) "
                f"{list(tm.output_names)}: identify a model for it "
                f"(identify_tower(..., output={measurement!r}))")
        Y = add_sensor_noise(ds, list(tm.output_names), seed=seed, noise=noise)
    check_record_plausibility(ds, t, tm)
    om = channel_si(ds, "RotSpeed")
    if rotor_speed_noise_rpm > 0:
        rng = np.random.default_rng(seed + 1)
        om = om + rng.normal(0, rotor_speed_noise_rpm * np.pi / 30, om.size)
    out = xr.Dataset(coords={"time": ds["time"].values})
    out["time"].attrs["units"] = "s"
    if Y is not None:
        for i, ch in enumerate(tm.output_names):
            out[f"{ch}_measured"] = ("time", Y[:, i], {"units": {"TTDspFA": "m",
                                                                 "YawBrTAxp": "m/s^2",
                                                                 "TwrBsMyt": "N m"}.get(ch, "")})
    for ch in ("RotSpeed", "BldPitch1", "GenTq", "RtAeroFxh", "RtVAvgxh", "Wind1VelX",
               "input_dropout"):
        if ch in ds:
            out[ch] = ds[ch]
    if tm is not None and any(m in ("rls", "augmented") for m in methods):
        check_tower_level(ds, t, tm, surface=surf, thrust_scale=kT, torque_scale=kQ)
    for meth in methods:
        t0 = time.perf_counter()
        if meth in ("rls", "augmented"):
            kw = dict(rls_kwargs or {}) if meth == "rls" else dict(augmented_kwargs or {})
            est = ThrustEstimator(tm, method=meth, inverse=inv, turbine=t.name, **kw).fit(ds)
            r = est.run(ds, measurements=Y, prefix=f"_{meth}")
            F = r[f"RtAeroFxh_{meth}_est"].values
            U, fl = inv.wind_speed_arrays(F, om, channel_si(ds, "BldPitch1"))
            out[f"RtAeroFxh_{meth}_est"] = r[f"RtAeroFxh_{meth}_est"]
            out[f"RtVAvgxh_{meth}_est"] = ("time", U, {"units": "m/s"})
            out[f"dropout_{meth}"] = r[f"dropout_{meth}"]
            out[f"not_operating_{meth}"] = ("time", fl == 1)
        elif meth == "rotor-ekf":
            r = RotorEKF(t, surface=surf, torque_scale=kQ).fit(ds).run(ds, rotor_speed=om,
                                                                       prefix="_rotor-ekf")
            out["RtVAvgxh_rotor-ekf_est"] = r["RtVAvgxh_rotor-ekf_est"]
        else:
            corr = cal.get("dynamic_correction") if meth != "fused-ekf" else None
            tcorr = cal.get("thrust_correction") if corr is not None else None
            fe = FusedEstimator(tm, t, surface=surf, thrust_scale=kT, torque_scale=kQ,
                                correction=corr, thrust_correction=tcorr,
                                **(fused_kwargs or {})).fit(ds)
            r = fe.run(ds, measurements=Y, rotor_speed=om, prefix=f"_{meth}")
            for name in (f"RtVAvgxh_{meth}_est", f"RtAeroFxh_{meth}_est", f"dropout_{meth}"):
                out[name] = r[name]
        el = time.perf_counter() - t0
        out.attrs[f"samples_per_second_{meth}"] = ds.sizes["time"] / el if el > 0 else np.inf
        if meth in FUSED_METHODS:
            out.attrs[f"dynamic_correction_{meth}"] = int(corr is not None)
    if not out.data_vars:
        raise InputDataError("nothing estimated")
    out.attrs["turbine"] = t.name
    out.attrs["turbine_fingerprint"] = json.dumps(t.fingerprint())
    out.attrs["seed"] = seed
    out.attrs["thrust_scale"] = kT
    for k in ("clock_offset_s", "time_origin"):  # the estimates can go back on the clock
        if k in ds.attrs:
            out.attrs[k] = ds.attrs[k]
    if tm is not None and "tower_fa_frequency_hz" not in out.attrs:
        f_fa = _tower_fa_frequency(tm)
        if f_fa is not None:  # `towerwind evaluate` marks it in the spectra
            out.attrs["tower_fa_frequency_hz"] = f_fa
    out.attrs["torque_scale"] = kQ
    out.attrs["dynamic_correction"] = int("dynamic_correction" in cal)
    out.attrs["source"] = str(ds.attrs.get("source", ""))
    if tm is not None:
        out.attrs["measurement"] = ",".join(tm.output_names)
    return out
