"""The demo's stages: each writes its files into its cache directory and returns JSON.

Every stage function has the signature ``stage(work: Path, **inputs) -> dict``: it
reads what it needs from the directories of upstream stages (passed in ``inputs``),
writes its own files into ``work`` and returns a JSON-able result whose file
entries are names relative to ``work``.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind import pipeline as pl
from towerwind.exceptions import InputDataError

__all__ = [
    "aero_stage",
    "bem_stage",
    "estimate_stage",
    "evaluate_stage",
    "identify_stage",
    "inverse_stage",
    "modal_stage",
    "simulate_stage",
]


def _save(fig, path: Path) -> str:
    from towerwind.evaluate import save_figure

    save_figure(fig, path)
    return path.name


def _record_stats(ds: xr.Dataset, t_min: float) -> dict[str, Any]:
    t = ds["time"].values
    keep = t >= t_min
    out: dict[str, Any] = {"t_start_s": float(t[0]), "t_end_s": float(t[-1]),
                           "samples": int(t.size), "dt_s": float(np.median(np.diff(t)))}
    for ch in ("Wind1VelX", "RtVAvgxh", "RtVAvgxh_true", "RotSpeed", "BldPitch1", "RtAeroFxh",
               "TTDspFA", "GenPwr"):
        if ch in ds:
            v = np.asarray(ds[ch].values, float)[keep]
            out[ch] = {"mean": float(np.mean(v)), "std": float(np.std(v)),
                       "units": str(ds[ch].attrs.get("units", ""))}
    return out


def open_record(path: str | Path, *, t_max: float | None = None) -> xr.Dataset:
    """A record from a file (netCDF directly, else ``towerwind.io.read_record``), cut at t_max."""
    from towerwind.io import read_record

    p = Path(path)
    ds = xr.load_dataset(p) if p.suffix == ".nc" else read_record(p)
    ds.attrs.setdefault("source", str(p))
    if t_max is not None:
        ds = ds.sel(time=slice(None, float(t_max)))
    return ds


# --------------------------------------------------------------------------- aero
def aero_stage(work: Path, *, turbine: Any, tsr: Sequence[float], pitch: Sequence[float]
               ) -> dict[str, Any]:
    """C_P/C_T/C_Q surface of the turbine: NetCDF, ROSCO ``Cp_Ct_Cq.txt`` and two figures."""
    from towerwind.aero import (
        coefficient_surface,
        plot_coefficient_contours,
        plot_tsr_slices,
        write_rosco_cp_ct_cq,
    )

    s = coefficient_surface(turbine, np.asarray(tsr, float), np.asarray(pitch, float))
    s.to_netcdf(work / "cp_ct_cq.nc")
    write_rosco_cp_ct_cq(s, work / "Cp_Ct_Cq.txt", allow_unconverged=True)
    figs = {"contours": _save(plot_coefficient_contours(s), work / "cp_ct_contours.png"),
            "slices": _save(plot_tsr_slices(s), work / "cp_ct_tsr_slices.png")}
    cp = np.asarray(s["CP"].values)
    i, j = np.unravel_index(int(np.nanargmax(cp)), cp.shape)
    return {"max_cp": float(cp[i, j]), "tsr_at_max_cp": float(s.tsr.values[i]),
            "pitch_at_max_cp_deg": float(s.pitch.values[j]),
            "n_tsr": int(s.tsr.size), "n_pitch": int(s.pitch.size),
            "n_not_converged": int(s.attrs.get("n_not_converged", 0)),
            "files": {"surface": "cp_ct_cq.nc", "rosco": "Cp_Ct_Cq.txt"}, "figures": figs}


# --------------------------------------------------------------------------- simulation
def simulate_stage(work: Path, *, turbine: Any, wind_speed: float, ti: float, duration: float,
                   seed: int, spinup: float, prbs_amplitude_deg: float, prbs_clock_s: float,
                   dt: float, grid_width: float, grid_points: int, field_dt: float,
                   shear_exponent: float,
                   progress: Callable[[float, float], None] | None = None) -> dict[str, Any]:
    """Generate the field and simulate one case; writes ``record.nc`` and ``field_u.nc``."""
    from towerwind.io import write_record

    field = pl.case_field(turbine, wind_speed, ti, duration + spinup, seed,
                          grid_width=grid_width, grid_points=grid_points, dt=field_dt,
                          shear_exponent=shear_exponent)
    ds = pl.simulate_case(turbine, wind_speed, ti, duration, seed, field=field, spinup=spinup,
                          prbs_amplitude_deg=prbs_amplitude_deg, prbs_clock_s=prbs_clock_s,
                          dt=dt, progress=progress)
    write_record(ds, work / "record.nc")
    # evaluation needs only u (maps, rotor-plane mean); v and w would triple the file
    field[["u"]].to_netcdf(work / "field_u.nc")
    return {"record": "record.nc", "field": "field_u.nc", "stats": _record_stats(ds, spinup),
            "simulation_wall_s": float(ds.attrs.get("wall_s", math.nan)),
            "field_generation_s": float(field.attrs.get("generation_s", math.nan)),
            "case": {"wind_speed": wind_speed, "turbulence_intensity": ti, "duration_s": duration,
                     "spinup_s": spinup, "seed": seed, "prbs_amplitude_deg": prbs_amplitude_deg,
                     "grid_width_m": grid_width, "grid_points": grid_points}}


# --------------------------------------------------------------------------- identification
def identify_stage(work: Path, *, turbine: Any, record: str, validation: Sequence[str],
                   t_min: float, t_max: float | None, decimate: int, order: Any, method: str,
                   near_hz: float | None, second_near_hz: float | None) -> dict[str, Any]:
    """Identify the thrust-to-TTDspFA model; figures of Figs 3.4 and 3.7; BEM calibration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from towerwind.sysid import bem_thrust_input, resample_to, tower_signals
    from towerwind.sysid.plots import plot_comparison, plot_singular_values

    ds = open_record(record, t_max=t_max)
    vals = [open_record(v, t_max=t_max) for v in validation]
    model, fallback = _identify_stable(ds, vals, record=record, turbine=turbine, t_min=t_min,
                                       decimate=decimate, order=order, method=method)
    model.to_json(work / "model.json")
    modes = pl.identified_tower_modes(model, near_hz=near_hz, second_near_hz=second_near_hz)
    figs: dict[str, str] = {}
    fig = plot_singular_values(model)
    fig.savefig(work / "singular_values.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    figs["singular_values"] = "singular_values.png"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u, y, dt, info = tower_signals(ds, t_min=t_min)
        u, y = resample_to(u, dt, model.dt), resample_to(y, dt, model.dt)
        fig = plot_comparison(model, u, y, title="identification record, input RtAeroFxh",
                              t0=info["t_range"][0])
        fig.savefig(work / "comparison_training.png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        figs["comparison_training"] = "comparison_training.png"
        if vals:
            v = vals[0]
            u, y, dt, info = tower_signals(v, t_min=t_min)
            u, y = resample_to(u, dt, model.dt), resample_to(y, dt, model.dt)
            fig = plot_comparison(model, u, y, title="validation record, input RtAeroFxh "
                                  "(thesis Fig 3.7)", t0=info["t_range"][0])
            fig.savefig(work / "comparison_validation.png", dpi=110, bbox_inches="tight")
            plt.close(fig)
            figs["comparison_validation"] = "comparison_validation.png"
            # thesis Fig 3.7 drives the model with the BEM thrust (aero error included)
            from towerwind.io import time_slice

            # the steady BEM has no memory: evaluate it at the model's rate only
            vv = pl.record_at_dt(time_slice(v, t_min), model.dt)
            ub = bem_thrust_input(vv, turbine, "RtVAvgxh")
            yb = vv["TTDspFA"].values.astype(float)
            fig = plot_comparison(model, ub, yb, title="validation record, input BEM thrust",
                                  t0=float(vv["time"].values[0]))
            fig.savefig(work / "comparison_validation_bem.png", dpi=110, bbox_inches="tight")
            plt.close(fig)
            figs["comparison_validation_bem"] = "comparison_validation_bem.png"
            vaf_bem = float(np.mean(model.vaf(ub, yb)))
        else:
            vaf_bem = None
    try:
        cal = pl.calibrate_aero(ds, turbine, t_min=t_min, model=model)
        cal_note = None
    except Exception as exc:  # the static factors still serve every other method
        cal = pl.calibrate_aero(ds, turbine, t_min=t_min)
        cal_note = f"dynamic correction not fitted ({type(exc).__name__}: {exc})"
    sel = model.meta.get("order_selection", {})
    return {"model": "model.json", "order": int(model.order), "dt_s": float(model.dt),
            "modes": modes["modes"], "tower_fa": modes["tower_fa"],
            "tower_fa2": modes["tower_fa2"], "vaf_percent": model.meta["vaf_percent"],
            "vaf_validation_percent": model.meta["vaf_validation_percent"],
            "vaf_validation_bem_input_percent": vaf_bem, "validation": model.meta["validation"],
            "samples": int(model.meta.get("samples", 0)),
            "singular_values": list(map(float, model.meta.get("singular_values", [])[:12])),
            "order_selection": {k: v for k, v in sel.items() if isinstance(v, int | float | str)},
            "seconds": float(model.meta.get("seconds", math.nan)), "calibration": cal,
            "calibration_note": cal_note, "identification_fallback": fallback,
            "record": str(ds.attrs.get("source", record)), "figures": figs}


def _identify_stable(ds: xr.Dataset, vals: Sequence[xr.Dataset], *, record: str, turbine: Any,
                     t_min: float, decimate: int, order: Any, method: str
                     ) -> tuple[Any, str | None]:
    """:func:`towerwind.pipeline.identify_stable_tower_model` with the demo's remedy."""
    return pl.identify_stable_tower_model(
        ds, record=record, decimate=decimate, order=order, turbine=turbine, t_min=t_min,
        method=method, validation=vals,
        remedy="a longer identification record (the demo without --quick, or an "
               "OpenFAST PRBS record of several hundred seconds)")


def bem_stage(work: Path, *, turbine: Any, record: str, t_min: float, t_max: float | None,
              label: str) -> dict[str, Any]:
    """Steady BEM thrust against the record's RtAeroFxh (thesis Figs 2.7 / 3.6d)."""
    from matplotlib.figure import Figure

    ds = open_record(record, t_max=t_max)
    out: dict[str, Any] = {"record": str(ds.attrs.get("source", record)), "figures": {}}
    series = None
    for wind in ("RtVAvgxh", "Wind1VelX"):
        if wind not in ds:
            continue
        m, s = pl.bem_thrust_comparison(ds, turbine, wind_channel=wind, t_min=t_min)
        out[wind] = m
        if wind == "RtVAvgxh":
            series = s
    if series is None:
        raise InputDataError(f"{record}: neither RtVAvgxh nor Wind1VelX for the BEM thrust")
    t = series["time"].values
    fig = Figure(figsize=(10, 6.5), layout="constrained")
    a1, a2 = fig.subplots(2, 1)
    a1.plot(t, series["RtAeroFxh"].values / 1e3, lw=0.7, label=f"{label} (RtAeroFxh)")
    a1.plot(t, series["RtAeroFxh_bem"].values / 1e3, lw=0.7,
            label="steady BEM from RtVAvgxh, RotSpeed, BldPitch1")
    a1.set_xlabel("time (s)")
    a1.set_ylabel("thrust (kN)")
    a1.legend(loc="upper right")
    a1.set_title(f"Rotor thrust: BEM against {label}")
    lo = float(np.nanmin(series["RtAeroFxh"].values)) / 1e3
    hi = float(np.nanmax(series["RtAeroFxh"].values)) / 1e3
    a2.plot(series["RtAeroFxh"].values / 1e3, series["RtAeroFxh_bem"].values / 1e3, ".", ms=1.5)
    a2.plot([lo, hi], [lo, hi], "k--", lw=1)
    a2.set_xlabel(f"{label} thrust (kN)")
    a2.set_ylabel("BEM thrust (kN)")
    a2.set_aspect("equal", adjustable="datalim")
    out["figures"]["bem_thrust"] = _save(fig, work / "bem_thrust.png")
    return out


def modal_stage(work: Path, *, turbine: Any, reference_turbine: str | None) -> dict[str, Any]:
    """The simulator's modal analysis and the OpenFAST reference values of the turbine."""
    modes = pl.simulator_modes(turbine)
    fa = [m for m in modes if m["dof"] == "fa1"]
    fa2 = [m for m in modes if m["dof"] == "fa2"]
    flap = [m for m in modes if m["dof"].startswith("flap")]
    return {"simulator_modes": modes, "tower_fa": fa[0] if fa else None,
            "tower_fa2": fa2[0] if fa2 else None, "blade_flap": flap[0] if flap else None,
            "openfast_reference": pl.OPENFAST_REFERENCE_MODES.get(reference_turbine or "", [])}


def inverse_stage(work: Path, *, turbine: Any, hidden_layer_sizes: Sequence[int], max_iter: int,
                  n_samples: int, seed: int) -> dict[str, Any]:
    """Train the neural inverse aerodynamics; its validation error against the exact inverse."""
    nn, m = pl.train_inverse(turbine, hidden_layer_sizes=hidden_layer_sizes, max_iter=max_iter,
                             n_samples=n_samples, seed=seed)
    nn.save(work / "inverse.npz")
    return {"inverse": "inverse.npz", **m, "hidden_layer_sizes": list(hidden_layer_sizes),
            "max_iter": int(max_iter), "n_samples": int(n_samples)}


# --------------------------------------------------------------------------- estimation
def estimate_stage(work: Path, *, turbine: Any, record: str, model: str, inverse: str | None,
                   calibration: Mapping[str, float] | None, methods: Sequence[str],
                   t_max: float | None, seed: int) -> dict[str, Any]:
    """Every estimator and baseline on one record -> ``estimates.nc``."""
    import time

    from towerwind.estimate import NeuralInverse

    ds = open_record(record, t_max=t_max)
    inv = NeuralInverse.load(inverse) if inverse else None
    t0 = time.perf_counter()
    est = pl.run_estimators(ds, turbine, model, methods=methods, inverse=inv,
                            calibration=calibration, seed=seed)
    seconds = time.perf_counter() - t0
    est.to_netcdf(work / "estimates.nc")
    return {"estimates": "estimates.nc", "seconds": seconds,
            "variables": sorted(str(v) for v in est.data_vars if str(v).endswith("_est")),
            "samples": int(est.sizes["time"]),
            "samples_per_second": {k[len("samples_per_second_"):]: float(v)
                                   for k, v in est.attrs.items()
                                   if k.startswith("samples_per_second_")}}


def evaluate_stage(work: Path, *, turbine: Any, estimates: str, field: str | None, t_min: float,
                   tower_fa_hz: float | None, blade_hz: float | None, title: str,
                   figure_estimates: Sequence[str] | None = None) -> dict[str, Any]:
    """towerwind.evaluate on one estimates record: metrics, every figure, its own report.

    With ``figure_estimates`` the figures (time series, transfer functions, maps) are
    drawn for those estimates only, to save time; the metrics and the Table 5.3 means
    of every other estimate are computed with the same functions of
    :mod:`towerwind.evaluate` and merged in.
    """
    est = xr.load_dataset(estimates)
    fld = None
    if field:
        from towerwind.evaluate import as_wind_field

        fld = as_wind_field(field)
    shown = est
    if figure_estimates is not None:
        shown = est[[v for v in est.data_vars
                     if not str(v).endswith("_est") or str(v) in figure_estimates]]
    pl.evaluate_estimates(shown, work, field=fld, turbine=turbine, t_min=t_min,
                          tower_fa_hz=tower_fa_hz, blade_hz=blade_hz, title=title)
    summary = json.loads((work / "summary.json").read_text())
    if figure_estimates is not None:
        _merge_metrics(summary, est, fld, turbine, t_min)
    return {k: summary.get(k) for k in ("estimates", "wind_error_by_band", "mean_comparison",
                                        "correlation_maps", "frequencies_hz", "figures",
                                        "skipped", "notes")}


def _merge_metrics(summary: dict[str, Any], est: xr.Dataset, fld: xr.Dataset | None,
                   turbine: Any, t_min: float) -> None:
    """Metrics (and Table 5.3 means) of the estimates evaluate_record was not given."""
    from towerwind.evaluate import (
        band_error_rms,
        estimate_pairs,
        mean_comparison,
        rotor_disk_mean_wind,
        thrust_metrics,
        wind_metrics,
    )
    from towerwind.evaluate.report import to_jsonable

    t = np.asarray(est["time"].values, float)
    sel = t >= t_min
    dt = float(np.median(np.diff(t)))

    def si(name: str) -> np.ndarray:
        scale = 1e3 if str(est[name].attrs.get("units", "")).strip() == "kN" else 1.0
        return np.asarray(est[name].values, float)[sel] * scale

    rotor_plane = None
    if fld is not None:
        tt = pl._turbine(turbine)
        disk = rotor_disk_mean_wind(fld, tt.rotor.hub_height, tt.rotor.tip_radius)
        dtime = disk["time"].values
        rotor_plane = disk.values[(dtime >= t_min) & (dtime <= t[-1])]
    pairs, _ = estimate_pairs(est)
    for p in pairs:
        if p.key in summary["estimates"]:
            continue
        e, tr = si(p.name), si(p.truth)
        m = (wind_metrics(e, tr, dt, short_record="nan") if p.kind == "wind"
             else thrust_metrics(e, tr))
        summary["estimates"][p.key] = to_jsonable({
            "name": p.name, "truth": p.truth, "kind": p.kind, "baseline": p.baseline,
            "n_samples": int(np.sum(np.isfinite(e) & np.isfinite(tr))), **m,
            "figures": "not drawn (quick run)"})
        if p.kind == "wind":
            try:
                summary.setdefault("wind_error_by_band", {})[p.key] = band_error_rms(e, tr, dt)
            except InputDataError:
                pass  # a record too short for the lowest band: the table just lacks it
        if p.kind == "wind" and not p.baseline and "Wind1VelX" in est:
            summary.setdefault("mean_comparison", {})[p.name] = to_jsonable(
                mean_comparison(e, rotor_plane, si("Wind1VelX")))
