"""The towerwind chain as reusable steps: simulate -> identify -> estimate -> evaluate.

Each step is one function that takes and returns plain objects (records as
``xarray.Dataset`` with OpenFAST channel names, tower models as
:class:`towerwind.sysid.StateSpaceModel`, metric dictionaries with the key names of
``docs/dev/interfaces.md``). ``towerwind demo`` and the campaigns call these; a user
can chain them in a script (a few minutes of computing, so not run as a doctest)::

    from towerwind import pipeline as pl

    field = pl.case_field("windpact-1.5mw", 18.0, 0.16, 330.0, seed=1)
    rec = pl.simulate_case("windpact-1.5mw", 18.0, 0.16, 300.0, 1, field=field,
                           prbs_amplitude_deg=0.5)
    model = pl.identify_tower_model(rec, t_min=30.0, turbine="windpact-1.5mw")
    est = pl.run_estimators(rec, "windpact-1.5mw", model)
    summary = pl.evaluate_estimates(est, "out", field=field, turbine="windpact-1.5mw",
                                    t_min=60.0)

Units: SI inside; channels keep their OpenFAST units (``RtAeroFxh`` N, ``BldPitch1``
deg, ``RotSpeed`` rpm) and :func:`towerwind.io.channel_si` converts them.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.exceptions import ConfigurationError, InputDataError, PlausibilityWarning

__all__ = [
    "ESTIMATION_CHANNELS",
    "IDENTIFICATION_CHANNELS",
    "OPENFAST_REFERENCE_MODES",
    "THESIS_REFERENCE",
    "bem_thrust_comparison",
    "calibrate_aero",
    "case_field",
    "evaluate_estimates",
    "identified_tower_modes",
    "identify_tower_model",
    "record_at_dt",
    "run_estimators",
    "simulate_case",
    "simulator_modes",
    "train_inverse",
    "tower_model_vaf",
]

#: Channels the identification needs (thrust input, tower output; BEM input channels).
IDENTIFICATION_CHANNELS = ("RtAeroFxh", "TTDspFA", "RtVAvgxh", "RotSpeed", "BldPitch1")
#: Channels the estimation and its evaluation need (``Wind1VelX`` is the optional baseline).
ESTIMATION_CHANNELS = ("TTDspFA", "RotSpeed", "BldPitch1", "GenTq", "RtAeroFxh", "RtVAvgxh")

#: OpenFAST v5 tower modes of the built-in turbines (../shared/data/openfast/README.md §4).
OPENFAST_REFERENCE_MODES: dict[str, list[dict[str, Any]]] = {
    "windpact-1.5mw": [
        {"mode": "1st FA", "method": "OpenFAST linearisation, parked", "frequency_hz": 0.4006,
         "damping_ratio": 0.01319},
        {"mode": "1st FA", "method": "OpenFAST free decay, parked", "frequency_hz": 0.4007,
         "damping_ratio": 0.01318},
        {"mode": "1st FA", "method": "OpenFAST operating pluck, 14 m/s", "frequency_hz": 0.3968,
         "damping_ratio": 0.0905},
        {"mode": "1st FA", "method": "OpenFAST operating pluck, 18 m/s", "frequency_hz": 0.3945,
         "damping_ratio": 0.0842},
        {"mode": "2nd FA", "method": "OpenFAST linearisation, parked", "frequency_hz": 2.7898,
         "damping_ratio": 0.03227},
    ],
    "nrel-5mw": [
        {"mode": "1st FA", "method": "OpenFAST linearisation, parked", "frequency_hz": 0.3244,
         "damping_ratio": 0.00352},
        {"mode": "1st FA", "method": "OpenFAST operating pluck, 14 m/s", "frequency_hz": 0.3427,
         "damping_ratio": 0.0766},
        {"mode": "2nd FA", "method": "OpenFAST linearisation, parked", "frequency_hz": 2.9161,
         "damping_ratio": 0.00950},
    ],
}

#: The thesis's numbers (Saberi Nasrabad 2016): Table 3.1, §3.6 VAF, Tables 5.1-5.3.
THESIS_REFERENCE: dict[str, Any] = {
    "tower_modes": [
        {"mode": "1st FA", "fast_frequency_hz": 0.4068, "fast_damping_ratio": 2.89e-2,
         "identified_frequency_hz": 0.3804, "identified_damping_ratio": 3.99e-2},
        {"mode": "2nd FA", "fast_frequency_hz": 2.7301, "fast_damping_ratio": 3.26e-2,
         "identified_frequency_hz": 2.6420, "identified_damping_ratio": 3e-1},
    ],
    "vaf_percent": 97.0,
    "tests": {
        "test1": {"wind_speed": 18.0, "turbulence_intensity": 0.16, "field_size_m": 120.0,
                  "duration_s": 1000.0, "thrust_mean_abs_error_percent": 13.8,
                  "effective_mean_mps": 18.54, "rotor_plane_mean_mps": 18.7,
                  "hub_height_mean_mps": 18.36},
        "test2": {"wind_speed": 25.0, "turbulence_intensity": 0.12, "field_size_m": 120.0,
                  "duration_s": 1000.0, "thrust_mean_abs_error_percent": 7.3,
                  "effective_mean_mps": 24.7, "rotor_plane_mean_mps": 24.4,
                  "hub_height_mean_mps": 25.31},
    },
}


def _check_kwargs(kwargs: Mapping[str, Any], where: str) -> None:
    if kwargs:
        raise TypeError(f"{where} got unrecognized keyword argument(s): "
                        f"{', '.join(sorted(kwargs))}")


def _turbine(turbine: Any):
    from towerwind.turbine import load_turbine

    return load_turbine(turbine)


def _source(ds: xr.Dataset) -> str:
    return str(ds.attrs.get("source", "<dataset>"))


# --------------------------------------------------------------------------- simulation
def case_field(turbine: Any, wind_speed: float, ti: float, duration: float, seed: int, *,
               grid_width: float = 120.0, grid_points: int = 15, dt: float = 0.05,
               shear_exponent: float = 0.2, margin: float = 5.0) -> xr.Dataset:
    """Turbulent wind field for one case, long enough for a simulation of ``duration``.

    Parameters
    ----------
    turbine : Turbine or str
        For the hub height (the grid is centred on the hub).
    wind_speed : float (m/s)
        Mean hub-height wind.
    ti : float (-)
        Turbulence intensity sigma_u / U (thesis Table 5.1: 0.16 and 0.12).
    duration : float (s)
        Simulated time the field must cover (spin-up included).
    seed : int
        Seed of the field.
    grid_width : float (m)
        Square grid side (thesis: 120 m x 120 m).
    grid_points : int
        Points per side.
    dt : float (s)
        Slice time step.
    shear_exponent : float (-)
        Power-law shear exponent.
    margin : float (s)
        Extra time beyond ``duration + grid_width / wind_speed`` (the convection of a
        non-periodic field, as TurbSim adds it).

    Returns
    -------
    xarray.Dataset
        The field (see :mod:`towerwind.wind`).
    """
    from towerwind.wind import generate_field

    t = _turbine(turbine)
    if not (np.isfinite(wind_speed) and wind_speed > 0):
        raise ConfigurationError(f"wind_speed must be > 0 m/s, got {wind_speed!r}")
    length = float(duration) + float(grid_width) / float(wind_speed) + float(margin)
    return generate_field(mean_wind_speed=float(wind_speed), hub_height=t.rotor.hub_height,
                          grid_width=float(grid_width), duration=length, dt=float(dt),
                          ny=int(grid_points), turbulence_intensity=float(ti),
                          shear_exponent=float(shear_exponent), seed=int(seed))


def simulate_case(turbine: Any, wind_speed: float, ti: float, duration: float, seed: int, *,
                  prbs_amplitude_deg: float = 0.0, prbs_clock_s: float = 0.2,
                  prbs_seed: int | None = None, dt: float = 0.01, spinup: float = 30.0,
                  grid_width: float = 120.0, grid_points: int = 15, field_dt: float = 0.05,
                  shear_exponent: float = 0.2, noise: Mapping[str, float] | None = None,
                  field: xr.Dataset | None = None,
                  progress: Callable[[float, float], None] | None = None,
                  **sim_options: Any) -> xr.Dataset:
    """Closed-loop simulation of one turbulent case with the reduced-order simulator.

    Parameters
    ----------
    turbine : Turbine or str
    wind_speed : float (m/s)
        Mean hub-height wind.
    ti : float (-)
        Turbulence intensity.
    duration : float (s)
        Length of the useful record, after the spin-up.
    seed : int
        Seed of the wind field (and of the sensor noise).
    prbs_amplitude_deg : float (deg)
        Amplitude of the random binary pitch perturbation (thesis §3.5.2: 0.5 deg);
        0 runs the unperturbed controller.
    prbs_clock_s : float (s)
        Clock interval of the perturbation.
    prbs_seed : int, optional
        Seed of the perturbation (default ``seed + 1``).
    dt : float (s)
        Simulator and output time step.
    spinup : float (s)
        Simulated before the useful record; the record keeps the full time axis and
        ``attrs["spinup_s"]`` says where the useful part starts.
    grid_width, grid_points, field_dt, shear_exponent
        Field settings when ``field`` is not given (see :func:`case_field`).
    noise : mapping of str to float, optional
        Sensor noise standard deviation per channel in the channel's units; adds
        ``<channel>_meas`` (:class:`towerwind.sim.SensorConfig`).
    field : xarray.Dataset, optional
        Use this field instead of generating one.
    progress : callable, optional
        ``progress(t_done, t_total)`` in simulated seconds.
    **sim_options
        Fields of :class:`towerwind.sim.SimulationOptions` (unknown names raise TypeError).

    Returns
    -------
    xarray.Dataset
        The simulator's record (OpenFAST channel names and units) with attrs
        ``spinup_s``, ``case_wind_speed``, ``case_turbulence_intensity``,
        ``case_seed``, ``hub_height``, ``rotor_radius``, ``n_blades``.
    """
    from towerwind.sim import PitchPerturbation, SensorConfig, simulate

    t = _turbine(turbine)
    total = float(duration) + float(spinup)
    if field is None:
        field = case_field(t, wind_speed, ti, total, seed, grid_width=grid_width,
                           grid_points=grid_points, dt=field_dt, shear_exponent=shear_exponent)
    pert = None
    if prbs_amplitude_deg:
        pert = PitchPerturbation(float(prbs_amplitude_deg), float(prbs_clock_s),
                                 seed=int(seed) + 1 if prbs_seed is None else int(prbs_seed))
    sensors = SensorConfig(noise=dict(noise), seed=int(seed) + 2) if noise else None
    ds = simulate(t, field, duration=total, pitch_perturbation=pert, sensors=sensors,
                  progress=progress, dt=float(dt), **sim_options)
    ds.attrs.update({"spinup_s": float(spinup), "case_wind_speed": float(wind_speed),
                     "case_turbulence_intensity": float(ti), "case_seed": int(seed),
                     "hub_height": float(t.rotor.hub_height),
                     "rotor_radius": float(t.rotor.tip_radius),
                     "n_blades": int(t.rotor.n_blades)})
    return ds


def simulator_modes(turbine: Any, *, rotor_speed_rpm: float | None = None) -> list[dict]:
    """Natural frequencies of the simulator's structural model (towerwind.sim modal analysis).

    Parameters
    ----------
    turbine : Turbine or str
    rotor_speed_rpm : float (rpm), optional
        Rotor speed for the flap's centrifugal stiffening; default the rated speed.

    Returns
    -------
    list of dict
        ``frequency_hz``, ``damping_ratio``, ``dof`` (``fa1``, ``fa2``, ``flap1``...),
        ascending frequency; structure only (no aerodynamic damping).
    """
    from towerwind.sim import build_structure, modal_analysis

    t = _turbine(turbine)
    rpm = t.controller.rated_rotor_speed_rpm if rotor_speed_rpm is None else rotor_speed_rpm
    modes = modal_analysis(build_structure(t, blade_flap=t.blade_structure is not None),
                           rotor_speed=float(rpm) * math.pi / 30.0)
    return [{"frequency_hz": float(m["frequency_hz"]), "damping_ratio": float(m["damping_ratio"]),
             "dof": str(m["dof"])} for m in modes]


# --------------------------------------------------------------------------- aerodynamics
def bem_thrust_comparison(record: xr.Dataset, turbine: Any, *, wind_channel: str = "RtVAvgxh",
                          t_min: float = 60.0, t_max: float | None = None,
                          step_s: float = 0.1) -> tuple[dict[str, float], xr.Dataset]:
    """Steady BEM thrust from a record's wind, rotor speed and pitch against its ``RtAeroFxh``.

    The thesis's Fig. 2.7 / 3.6(d) check: ``F = 1/2 rho pi R^2 C_T(lambda, beta) U^2`` from
    ``towerwind.aero.rotor_loads`` at every ``step_s`` of the record.

    Parameters
    ----------
    record : xarray.Dataset
        With `wind_channel`, ``RotSpeed``, ``BldPitch1``, ``RtAeroFxh``.
    turbine : Turbine or str
    wind_channel : str
        ``RtVAvgxh`` (rotor-averaged relative inflow) or ``Wind1VelX`` (hub point).
    t_min, t_max : float (s)
        Window compared.
    step_s : float (s)
        Sub-sampling of the record for the BEM (the steady BEM has no memory).

    Returns
    -------
    metrics : dict
        ``thrust_mean_abs_error_percent``, ``thrust_rmse_N``, ``thrust_bias_percent``,
        ``correlation``, ``bem_mean_N``, ``record_mean_N``, ``n_samples``,
        ``wind_channel``.
    series : xarray.Dataset
        ``RtAeroFxh`` (N) and ``RtAeroFxh_bem`` (N) on ``time``.
    """
    from towerwind.evaluate import correlation, thrust_metrics
    from towerwind.io import channel_si, require_channels, time_slice
    from towerwind.sysid import bem_thrust_input

    require_channels(record, [wind_channel, "RotSpeed", "BldPitch1", "RtAeroFxh"])
    ds = time_slice(record, t_min, t_max)
    dt = float(np.median(np.diff(ds["time"].values)))
    k = max(1, int(round(step_s / dt)))
    ds = ds.isel(time=slice(None, None, k))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bem = bem_thrust_input(ds, _turbine(turbine), wind_channel)
    true = channel_si(ds, "RtAeroFxh")
    m = thrust_metrics(bem, true)
    m.update({"correlation": correlation(bem, true), "bem_mean_N": float(np.nanmean(bem)),
              "record_mean_N": float(np.mean(true)), "n_samples": int(true.size),
              "wind_channel": wind_channel})
    series = xr.Dataset({"RtAeroFxh": ("time", true, {"units": "N"}),
                         "RtAeroFxh_bem": ("time", bem, {"units": "N"})},
                        coords={"time": ds["time"].values})
    return m, series


def calibrate_aero(record: xr.Dataset, turbine: Any, *, t_min: float = 60.0,
                   wind_channel: str = "RtVAvgxh", model: Any = None,
                   tune: tuple[str, ...] = ()) -> dict[str, Any]:
    """Calibration of the BEM surface (and the fused filter's dynamic correction) on a record.

    Wraps :func:`towerwind.estimate.pipeline.calibrate`; needs the wind channel,
    ``RotSpeed`` and ``BldPitch1`` (and the model's tower channel with `model`), and
    ``RtAeroFxh`` / ``RtAeroMxh`` when present (otherwise the thrust comes from the
    tower model's static gain and the torque from the drivetrain balance with
    ``GenTq``: :func:`towerwind.estimate.inverse_aero.calibrate_scales`).

    Parameters
    ----------
    record : xarray.Dataset
        Training record (e.g. the identification record).
    turbine : Turbine or str
    t_min : float (s)
        Start-up discarded.
    wind_channel : str
        Reference rotor-averaged wind (m/s).
    model : StateSpaceModel, TowerModel or path, optional
        With a tower model the fused filter is run over the record (resampled to the
        model's sample time) and its dynamic correction is fitted (used by the methods
        ``fused`` and ``fused-dyn``).
    tune : tuple of {"rls", "augmented"}
        With `model`, also tune these thrust estimators on the record
        (``<method>_settings``; skipped when the model cannot hold the mean thrust).

    Returns
    -------
    dict
        ``thrust_scale``, ``torque_scale`` (-) and, with `model`,
        ``dynamic_correction`` (JSON-able dict).
    """
    from towerwind.estimate import AeroSurface
    from towerwind.estimate.pipeline import calibrate

    t = _turbine(turbine)
    kw: dict[str, Any] = {}
    if model is not None:
        from towerwind.estimate.tower import TowerModel

        tm = TowerModel.load(model)
        if tm.turbine is None:
            tm.turbine = t.name
        kw["model"] = tm
        record = record_at_dt(record, tm.dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # except what says the record or its calibration looks wrong
        warnings.simplefilter("default", PlausibilityWarning)
        cal = calibrate(AeroSurface.from_turbine(t), record, wind_channel=wind_channel,
                        t_min=t_min, turbine=t, tune=tune if model is not None else (), **kw)
    return dict(cal)


def train_inverse(turbine: Any, *, hidden_layer_sizes: Sequence[int] = (24, 24, 24, 24, 24),
                  max_iter: int = 400, n_samples: int = 40000, seed: int = 0,
                  surface: Any = None, n_check: int = 4000) -> tuple[Any, dict[str, float]]:
    """Train the thesis's neural inverse aerodynamics and check it against the exact inverse.

    Parameters
    ----------
    turbine : Turbine or str
    hidden_layer_sizes : sequence of int
        MLP layers (the thesis uses five hidden layers).
    max_iter : int
        Training epochs (scikit-learn ``MLPRegressor``).
    n_samples : int
        Training samples drawn on the operating branch of C_T/lambda^2.
    seed : int
        Seed of the weights, the samples and the check points.
    surface : towerwind.estimate.AeroSurface, optional
        Default: the BEM surface of the turbine.
    n_check : int
        Random operating points (wind 4-25 m/s, rated rotor speed +-10 %, pitch 0-30 deg)
        at which the network's wind is compared with the exact table inverse.

    Returns
    -------
    inverse : towerwind.estimate.NeuralInverse
    metrics : dict
        ``validation_rmse_tsr`` (-), ``validation_rmse_wind_rel`` (-) on the held-out
        training samples; ``wind_rmse_mps`` and ``wind_max_abs_error_mps`` against
        the exact inverse at the check points; ``train_seconds``.
    """
    from towerwind.estimate import AeroSurface, NeuralInverse, TableInverse

    t = _turbine(turbine)
    surf = surface or AeroSurface.from_turbine(t)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sklearn's ConvergenceWarning at a capped max_iter
        nn = NeuralInverse(tuple(int(h) for h in hidden_layer_sizes), max_iter=int(max_iter),
                           random_state=int(seed)).fit(surf, n_samples=int(n_samples))
    train_s = time.perf_counter() - t0
    exact = TableInverse(surf)
    rng = np.random.default_rng(seed + 1)
    U = rng.uniform(4.0, 25.0, n_check)
    om = t.controller.rated_rotor_speed_rpm * math.pi / 30 * rng.uniform(0.9, 1.1, n_check)
    pitch = rng.uniform(0.0, 30.0, n_check)
    F = surf.thrust(U, om, pitch)
    ok = F > 0
    u_nn, _ = nn.wind_speed_arrays(F[ok], om[ok], np.radians(pitch[ok]))
    u_ex, _ = exact.wind_speed_arrays(F[ok], om[ok], np.radians(pitch[ok]))
    d = u_nn - u_ex
    d = d[np.isfinite(d)]
    metrics = {"validation_rmse_tsr": float(nn.validation_rmse_tsr_),
               "validation_rmse_wind_rel": float(nn.validation_rmse_wind_rel_),
               "wind_rmse_mps": float(np.sqrt(np.mean(d**2))) if d.size else math.nan,
               "wind_max_abs_error_mps": float(np.max(np.abs(d))) if d.size else math.nan,
               "n_check": int(d.size), "train_seconds": train_s}
    return nn, metrics


# --------------------------------------------------------------------------- identification
def identify_tower_model(record: xr.Dataset | str | Path, *, input: str = "RtAeroFxh",
                         output: str = "TTDspFA", method: str = "n4sid",
                         order: int | str = "auto", decimate: int = 2, t_min: float = 60.0,
                         t_max: float | None = None, turbine: Any = None,
                         wind_channel: str = "RtVAvgxh",
                         validation: Sequence[xr.Dataset] = (), **kwargs: Any):
    """Identify the thrust-to-tower model on a record and score it (VAF, thesis eq 3.62).

    Parameters
    ----------
    record : xarray.Dataset or path
        Identification record (closed loop, ideally pitch-perturbed, thesis §3.5.2).
    input : str
        ``RtAeroFxh`` (aerodynamic thrust), ``bem`` or a channel name.
    output : str
        Tower channel (``TTDspFA`` m, ``YawBrTAxp`` m/s^2, ``TwrBsMyt``).
    method : {"n4sid", "pbsid"}
        Default ``"n4sid"``, the thesis's method (the demo and the campaign keep it);
        :func:`towerwind.sysid.identify_tower` and ``towerwind identify`` default to
        ``"pbsid"``, which is consistent in closed loop (docs/sysid.md).
    order : int or "auto"
    decimate : int
        Anti-aliased decimation before identification (the model's dt is
        ``decimate`` record steps).
    t_min, t_max : float (s)
        Window used.
    turbine : Turbine or str, optional
        Recorded in the model (and needed for ``input="bem"``).
    wind_channel : str
        Wind for ``input="bem"``.
    validation : sequence of xarray.Dataset
        Independent records for ``vaf_validation_percent`` (same window rule).
    **kwargs
        Further :func:`towerwind.sysid.identify_tower` arguments (``horizon``,
        ``weighting``, ``n_max``...).

    Returns
    -------
    StateSpaceModel
        ``meta`` gains ``vaf_percent`` (training), ``vaf_validation_percent``
        (mean over `validation`, or None), ``validation`` (per record) and
        ``turbine`` (name).
    """
    from towerwind.io import read_record
    from towerwind.sysid import identify_tower
    ds = read_record(record) if isinstance(record, str | Path) else record
    tobj = _turbine(turbine) if turbine is not None else None
    with warnings.catch_warnings():
        # quiet on purpose: on simulated (noise-free) records every run would say so, and
        # the stable-model search tries candidates it then drops; identify_tower itself
        # (and `towerwind identify`) shows these warnings
        warnings.simplefilter("ignore")
        model = identify_tower(ds, input=input, output=output, method=method, order=order,
                               decimate=decimate, t_min=t_min, t_max=t_max, turbine=tobj,
                               wind_channel=wind_channel, **kwargs)
    score = dict(input=input, output=output, t_min=t_min, t_max=t_max, turbine=tobj,
                 wind_channel=wind_channel)
    model.meta["vaf_percent"] = tower_model_vaf(model, ds, **score)
    val = [{"source": _source(v), "vaf_percent": tower_model_vaf(model, v, **score)}
           for v in validation]
    model.meta["validation"] = val
    model.meta["vaf_validation_percent"] = (float(np.mean([v["vaf_percent"] for v in val]))
                                            if val else None)
    if tobj is not None:
        model.meta["turbine"] = tobj.name
    return model


def tower_model_vaf(model: Any, record: xr.Dataset, *, input: str = "RtAeroFxh",
                    output: str = "TTDspFA", t_min: float = 60.0, t_max: float | None = None,
                    turbine: Any = None, wind_channel: str = "RtVAvgxh") -> float:
    """VAF (%) of the model's simulated output on a record (thesis eq 3.62).

    The record's input and output are resampled to the model's sample time; the
    initial state is estimated from the data (``StateSpaceModel.vaf``).

    Returns
    -------
    float (%)
    """
    from towerwind.sysid import resample_to, tower_signals

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u, y, dt, _ = tower_signals(record, input=input, output=output, t_min=t_min,
                                    t_max=t_max, turbine=turbine, wind_channel=wind_channel)
    u = resample_to(u, dt, model.dt)
    y = resample_to(y, dt, model.dt)
    return float(np.mean(model.vaf(u, y)))


def identified_tower_modes(model: Any, *, near_hz: float | None = None,
                           second_near_hz: float | None = None,
                           tolerance: float = 0.25) -> dict[str, Any]:
    """Underdamped modes of an identified model, and the ones closest to the tower modes.

    Parameters
    ----------
    model : StateSpaceModel
    near_hz : float (Hz), optional
        Expected 1st fore-aft frequency (e.g. the simulator's modal analysis); the
        identified mode nearest to it is reported as ``tower_fa``.
    second_near_hz : float (Hz), optional
        Expected 2nd fore-aft frequency (``tower_fa2``).
    tolerance : float (-)
        A mode further than this relative distance from the expected frequency is not
        taken for it (``None`` instead: e.g. an order too low to hold the 2nd mode, whose
        nearest mode would be a blade or 3P mode).

    Returns
    -------
    dict
        ``modes`` (list of ``frequency_hz``, ``damping_ratio``), ``tower_fa`` and
        ``tower_fa2`` (dict or None).
    """
    modes = [{"frequency_hz": float(d["frequency_hz"]), "damping_ratio": float(d["damping_ratio"])}
             for d in model.modes() if float(d["damping_ratio"]) < 1.0
             and float(d["frequency_hz"]) > 0]

    def nearest(f0):
        if f0 is None or not modes:
            return None
        best = min(modes, key=lambda d: abs(math.log(d["frequency_hz"] / f0)))
        return best if abs(best["frequency_hz"] / f0 - 1.0) <= tolerance else None

    fa = nearest(near_hz)
    fa2 = nearest(second_near_hz)
    if fa2 is not None and fa is not None and fa2 is fa:
        fa2 = None
    return {"modes": modes, "tower_fa": fa, "tower_fa2": fa2}


# --------------------------------------------------------------------------- estimation
def _spectral_radius(model: Any) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(model.A, float)))))


def identify_stable_tower_model(ds: xr.Dataset, *, record: str, decimate: int = 2,
                                order: int | str = "auto",
                                remedy: str = "a longer identification record",
                                **kwargs: Any) -> tuple[Any, str | None]:
    """:func:`identify_tower_model`, but never an unstable model.

    On a short or difficult record the automatic order choice can end unstable: its
    held-out check (last 25 % of the record) finds every candidate unstable and the gap
    order is kept (seen on the quick NREL 5 MW demo, 170 s at 50 Hz, a 0.07-Hz pole
    outside the unit circle, and on a campaign's 600-s 5 MW record). The estimators
    refuse such a model, so it must not be stored: first the other candidate orders the
    held-out check found stable (best first), then a twice coarser decimation (warned),
    else a ModelError naming the record and ``remedy``.

    Parameters
    ----------
    ds : xarray.Dataset
    record : str
        Name of the record for messages.
    decimate, order
        The requested settings (see :func:`identify_tower_model`).
    remedy : str
        What to do when every attempt is unstable, for the message.
    **kwargs
        Passed to :func:`identify_tower_model` (``turbine``, ``t_min``, ``method``,
        ``output``, ``validation``...).

    Returns
    -------
    (model, note)
        ``note`` says which fallback gave the model (None: the requested settings).
    """
    from towerwind.exceptions import ModelError
    from towerwind.sysid import IdentificationWarning

    model = identify_tower_model(ds, decimate=decimate, order=order, **kwargs)
    rho = _spectral_radius(model)
    if rho < 1.0:
        return model, None
    tried = [f"decimate {decimate}, order {order} -> order {model.order}, "
             f"spectral radius {rho:.6f}"]
    attempts: list[tuple[int, Any]] = []
    if order == "auto":
        scores = model.meta.get("order_selection", {}).get("heldout_vaf_percent") or {}
        stable = sorted((float(v), int(k)) for k, v in scores.items()
                        if float(v) > 0 and int(k) != model.order)
        attempts += [(decimate, n) for _, n in reversed(stable)]
        attempts.append((2 * decimate, "auto"))
    for dec, n in attempts:
        try:
            cand = identify_tower_model(ds, decimate=dec, order=n, **kwargs)
        except (InputDataError, ModelError) as exc:
            tried.append(f"decimate {dec}, order {n}: {exc}")
            continue
        rho = _spectral_radius(cand)
        if rho < 1.0:
            note = (f"decimate {decimate}, order {order} gave an unstable model "
                    f"(spectral radius {_spectral_radius(model):.6f}); used decimate {dec}, "
                    f"order {n} -> order {cand.order}")
            warnings.warn(f"identify: {note}", IdentificationWarning, stacklevel=2)
            return cand, note
        tried.append(f"decimate {dec}, order {n} -> order {cand.order}, "
                     f"spectral radius {rho:.6f}")
    raise ModelError(f"identify: every tower model identified on {record} is unstable "
                     f"({'; '.join(tried)}); the estimators cannot use it. Use {remedy}")


def record_at_dt(record: xr.Dataset, dt: float) -> xr.Dataset:
    """The record at sample time ``dt``, an integer multiple of its own (every k-th sample).

    Raises
    ------
    InputDataError
        When ``dt`` is not an integer multiple of the record's step.
    """
    t = np.asarray(record["time"].values, dtype=float)
    dt0 = float(np.median(np.diff(t)))
    k = dt / dt0
    if abs(k - round(k)) > 1e-6 * k or round(k) < 1:
        raise InputDataError(f"{_source(record)}: dt={dt0:g} s cannot be brought to the "
                             f"model's dt={dt:g} s by taking every k-th sample")
    k = int(round(k))
    if k == 1:
        return record
    out = record.isel(time=slice(None, None, k))
    out.attrs = dict(record.attrs, dt=dt0 * k)
    return out


def run_estimators(record: xr.Dataset, turbine: Any, model: Any, *,
                   methods: Sequence[str] = ("rls", "augmented", "rotor-ekf", "fused-ekf",
                                             "fused-dyn"),
                   inverse: Any = None, calibration: Mapping[str, float] | None = None,
                   noise: Mapping[str, float] | None = None, seed: int = 0,
                   **kwargs: Any) -> xr.Dataset:
    """Run the thrust/wind estimators and baselines on a record.

    Parameters
    ----------
    record : xarray.Dataset
        Record with :data:`ESTIMATION_CHANNELS`; resampled to the model's sample time
        when needed (:func:`record_at_dt`).
    turbine : Turbine or str
    model : StateSpaceModel, TowerModel or path
        Identified tower model (input ``RtAeroFxh``).
    methods : sequence of str
        Any of ``rls`` (thesis KF + RLS), ``augmented`` (augmented KF), ``rotor-ekf``
        (ROSCO-style rotor EKF baseline), ``fused-ekf`` (rotor + tower EKF),
        ``fused-dyn`` (the fused EKF with its dynamic correction; needs it in
        `calibration`), ``fused`` (``fused-dyn`` when `calibration` has the correction,
        else ``fused-ekf``). Methods
        this towerwind's estimate module does not offer are left out.
    inverse : towerwind.estimate.InverseAero, optional
        A second inverse (the thesis's neural network) applied to the ``rls`` thrust:
        adds ``RtVAvgxh_rls-nn_est``.
    calibration : mapping, optional
        ``thrust_scale`` / ``torque_scale`` of the BEM surface (:func:`calibrate_aero`).
    noise : mapping of str to float, optional
        Sensor noise standard deviation (SI) per tower channel added before estimation.
    seed : int
        Seed of that noise.
    **kwargs
        ``rls_kwargs``, ``augmented_kwargs``, ``fused_kwargs``: estimator settings.

    Returns
    -------
    xarray.Dataset
        ``RtAeroFxh_<method>_est`` (N), ``RtVAvgxh_<method>_est`` (m/s), the truth and
        baseline channels (``RtAeroFxh``, ``RtVAvgxh``, ``Wind1VelX``...), the true
        rotor-effective wind ``RtVAvgxh_true`` when the record has it; attrs of the
        record that evaluation uses (``hub_height``, ``rotor_radius``, ``n_blades``,
        ``spinup_s``) plus ``samples_per_second_<method>``.
    """
    from towerwind.estimate.pipeline import estimate_record
    from towerwind.estimate.tower import TowerModel
    from towerwind.io import channel_si, require_channels

    allowed = {"rls_kwargs", "augmented_kwargs", "fused_kwargs"}
    _check_kwargs({k: v for k, v in kwargs.items() if k not in allowed}, "run_estimators()")
    t = _turbine(turbine)
    require_channels(record, list(ESTIMATION_CHANNELS))
    from towerwind.estimate.pipeline import METHODS

    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ConfigurationError(f"unknown method(s) {unknown}; choose from {', '.join(METHODS)}")
    methods = list(methods)
    if "fused-dyn" in methods and "dynamic_correction" not in (calibration or {}):
        methods.remove("fused-dyn")
        warnings.warn("fused-dyn (the best method) left out: the calibration has no dynamic "
                      "correction; make it with a tower model, calibrate_aero(record, turbine, "
                      "model=model)", stacklevel=2)
    tm = TowerModel.load(model)
    if tm.turbine is None:
        tm.turbine = t.name
    ds = record_at_dt(record, tm.dt)
    from towerwind.estimate.correction import CalibrationRangeWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # except what says the record or the calibration does not fit (a campaign records
        # these per case; the demo shows them)
        warnings.simplefilter("default", PlausibilityWarning)
        warnings.simplefilter("default", CalibrationRangeWarning)
        out = estimate_record(ds, turbine=t, model=tm, methods=tuple(methods),
                              calibration=dict(calibration) if calibration else {},
                              noise=dict(noise) if noise else None, seed=int(seed), **kwargs)
    if inverse is not None and "RtAeroFxh_rls_est" in out:
        kT = float((calibration or {}).get("thrust_scale", 1.0))
        inv = inverse.with_thrust_scale(kT) if kT != 1.0 else inverse
        U, _ = inv.wind_speed_arrays(out["RtAeroFxh_rls_est"].values, channel_si(ds, "RotSpeed"),
                                     channel_si(ds, "BldPitch1"))
        out["RtVAvgxh_rls-nn_est"] = ("time", U, {"units": "m/s",
                                                  "long_name": "KF+RLS thrust, neural inverse"})
    for ch in ("RtVAvgxh_true", "TTDspFA"):
        if ch in ds and ch not in out:
            out[ch] = ds[ch]
    for key in ("hub_height", "rotor_radius", "n_blades", "spinup_s", "case_wind_speed",
                "case_turbulence_intensity", "case_seed"):
        if key in record.attrs:
            out.attrs[key] = record.attrs[key]
    out.attrs.setdefault("hub_height", float(t.rotor.hub_height))
    out.attrs.setdefault("rotor_radius", float(t.rotor.tip_radius))
    out.attrs.setdefault("n_blades", int(t.rotor.n_blades))
    out.attrs["source"] = _source(record)
    out.attrs["methods"] = ",".join(methods)
    return out


def evaluate_estimates(est_ds: xr.Dataset, out_dir: str | Path, *, field: Any = None,
                       turbine: Any = None, t_min: float = 60.0,
                       tower_fa_hz: float | None = None, blade_hz: float | None = None,
                       title: str | None = None) -> dict[str, Any]:
    """Metrics, figures, ``summary.json`` and ``report.html`` of an estimates record.

    Wraps :func:`towerwind.evaluate.evaluate_record` with the turbine's hub height,
    rotor radius and blade count.

    Parameters
    ----------
    est_ds : xarray.Dataset
        From :func:`run_estimators` (or any record with ``*_est`` variables).
    out_dir : str or pathlib.Path
        Figures and the per-record report go there.
    field : xarray.Dataset or path, optional
        Wind field for the maps and the rotor-plane mean (thesis Table 5.3).
    turbine : Turbine or str, optional
    t_min : float (s)
        Samples before are ignored (start-up / estimator warm-up).
    tower_fa_hz, blade_hz : float (Hz), optional
        Frequencies marked on the spectra.
    title : str, optional

    Returns
    -------
    dict
        The summary of :func:`towerwind.evaluate.evaluate_record` (``estimates`` with
        the metric keys of ``interfaces.md``, ``mean_comparison``, ``correlation_maps``,
        ``frequencies_hz``, ``figures``...).
    """
    from towerwind.evaluate import evaluate_record

    kw: dict[str, Any] = {}
    if turbine is not None:
        t = _turbine(turbine)
        kw = dict(rotor_radius=float(t.rotor.tip_radius), hub_height=float(t.rotor.hub_height),
                  n_blades=int(t.rotor.n_blades))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return evaluate_record(est_ds, out_dir, field=field, t_min=t_min, tower_fa_hz=tower_fa_hz,
                               blade_hz=blade_hz, report_title=title, **kw)
