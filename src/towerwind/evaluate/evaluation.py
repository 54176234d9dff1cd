"""Evaluate every estimate in a record against its truth: metrics, figures, summary.json, report.

A record (``xarray.Dataset`` on ``time``) holds estimates (variables ending in
``_est``) next to their truth channels. Pairing rule (:func:`estimate_pairs`):
``X_est`` is compared with ``X`` when the record has it; otherwise a wind
estimate (units m/s) with ``rotor_effective_wind`` or else ``RtVAvgxh``, and a
thrust estimate (N or kN) with ``RtAeroFxh``. The hub anemometer ``Wind1VelX``
is evaluated as a baseline against every wind truth used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.evaluate.maps import (
    as_wind_field,
    correlation_map,
    correlation_map_summary,
    field_simulation_time,
    mean_wind_map,
    rotor_disk_mean_wind,
)
from towerwind.evaluate.metrics import (
    COHERENCE_BANDS_HZ,
    band_error_rms,
    mean_comparison,
    thrust_metrics,
    transfer_function_estimate,
    wind_metrics,
)
from towerwind.evaluate.plots import (
    plot_band_errors,
    plot_correlation_map,
    plot_mean_wind_map,
    plot_spectra,
    plot_time_series,
    plot_transfer_function,
    save_figure,
)
from towerwind.evaluate.report import Report
from towerwind.evaluate.spectra import signal_spectra, turbine_frequencies
from towerwind.exceptions import InputDataError

__all__ = ["EstimatePair", "estimate_pairs", "evaluate_record", "read_estimates"]

HUB_WIND = "Wind1VelX"
_WIND_TRUTHS = ("rotor_effective_wind", "RtVAvgxh")
_THRUST_TRUTHS = ("RtAeroFxh",)
_TO_SI = {"N": 1.0, "kN": 1e3, "MN": 1e6, "m/s": 1.0}
#: below this correlation of Wind1VelX with the field's hub u, the field is another
#: simulation's (the field a record was simulated with gives 0.9998 on the shared cases,
#: another seed or wind speed about 0)
_FIELD_MIN_HUB_CORRELATION = 0.5
#: fewest samples in the scored window (the Welch and lag estimates need a few segments)
_MIN_WINDOW_SAMPLES = 16


@dataclass(frozen=True)
class EstimatePair:
    """One comparison: an estimate (or the hub baseline) and its truth.

    Attributes
    ----------
    name : str
        Variable of the estimate (or ``Wind1VelX`` for the baseline).
    truth : str
        Variable of the truth.
    kind : str
        ``"wind"`` or ``"thrust"``.
    baseline : bool
        True for the hub-anemometer baseline.
    """

    name: str
    truth: str
    kind: str
    baseline: bool = False

    @property
    def key(self) -> str:
        """Entry name in ``summary.json``: the name, ``Wind1VelX_vs_<truth>`` for baselines."""
        return f"{self.name}_vs_{self.truth}" if self.baseline else self.name


def _units(ds: xr.Dataset, name: str) -> str:
    return str(ds[name].attrs.get("units", "")).strip()


def _kind(ds: xr.Dataset, name: str) -> str | None:
    base = name[:-4] if name.endswith("_est") else name
    units = _units(ds, name)
    if base in _THRUST_TRUTHS or units in ("N", "kN", "MN"):
        return "thrust"
    if base in (*_WIND_TRUTHS, HUB_WIND, "wind") or units == "m/s":
        return "wind"
    return None


def estimate_pairs(ds: xr.Dataset) -> tuple[list[EstimatePair], dict[str, str]]:
    """Pair every ``*_est`` variable of ``ds`` with its truth (rule in the module docstring).

    Parameters
    ----------
    ds : xarray.Dataset
        Record with estimates and truth channels.

    Returns
    -------
    pairs : list of EstimatePair
        Estimates first, then one ``Wind1VelX`` baseline per wind truth used.
    skipped : dict of str to str
        Estimate name -> reason it could not be paired.
    """
    pairs: list[EstimatePair] = []
    skipped: dict[str, str] = {}
    for name in ds.data_vars:
        name = str(name)
        if not name.endswith("_est"):
            continue
        kind = _kind(ds, name)
        base = name[:-4]
        if kind is None:
            skipped[name] = f"units {_units(ds, name)!r} are neither wind (m/s) nor thrust (N)"
            continue
        if base in ds.data_vars:
            truth = base
        else:
            options = _WIND_TRUTHS if kind == "wind" else _THRUST_TRUTHS
            truth = next((t for t in options if t in ds.data_vars), None)
        if truth is None:
            skipped[name] = (f"no truth channel in the record (looked for "
                             f"{', '.join((base, *options))})")
            continue
        pairs.append(EstimatePair(name, truth, kind))
    if HUB_WIND in ds.data_vars:
        for truth in dict.fromkeys(p.truth for p in pairs if p.kind == "wind"):
            if truth != HUB_WIND:
                pairs.append(EstimatePair(HUB_WIND, truth, "wind", baseline=True))
    return pairs, skipped


def _si(ds: xr.Dataset, name: str) -> np.ndarray:
    units = _units(ds, name)
    return np.asarray(ds[name].values, dtype=float) * _TO_SI.get(units, 1.0)


def read_estimates(path) -> xr.Dataset:
    """Read a record of estimates: ``.nc`` directly, other formats by ``towerwind.io.read_record``.

    netCDF is opened without the record checks of :mod:`towerwind.io`, since
    estimates may hold NaN (e.g. during an estimator's warm-up), which the metrics
    handle.

    Parameters
    ----------
    path : str or pathlib.Path
        ``.nc``, or any format ``towerwind.io.read_record`` reads (``.outb``...).

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    InputDataError
        Missing file or no ``time`` coordinate.
    """
    path = Path(path)
    if not path.is_file():
        raise InputDataError(f"estimate record {path} does not exist")
    if path.suffix.lower() == ".nc":
        ds = xr.load_dataset(path)
    else:
        from towerwind.io import read_record

        ds = read_record(path, nan="keep")  # estimates are NaN where not operating
    if "time" not in ds.coords:
        raise InputDataError(f"{path}: no 'time' coordinate")
    _name_file_read(ds, path)
    return ds


def _name_file_read(ds: xr.Dataset, path: Path) -> None:
    """Make ``attrs["source"]`` the file read; keep the record it was estimated from.

    ``towerwind estimate`` copies its input record's ``source`` into the estimate file,
    so without this every message would name that record instead of the file the user
    passed. The original goes to ``attrs["estimated_from"]`` (when the file holds
    estimates and does not name it already).
    """
    original = ds.attrs.get("source")
    ds.attrs["source"] = str(path)
    has_estimates = any(str(n).endswith("_est") for n in ds.data_vars)
    if original and str(original) != str(path) and has_estimates:
        ds.attrs.setdefault("estimated_from", str(original))


def _record_label(ds: xr.Dataset) -> str:
    """The record for messages: its file, and the record its estimates were made from."""
    src = str(ds.attrs.get("source") or "<dataset>")
    origin = ds.attrs.get("estimated_from")
    if origin and str(origin) != src:
        return f"{src} (estimated from {origin})"
    return src


def _record_dt(ds: xr.Dataset) -> float:
    t = np.asarray(ds["time"].values, dtype=float)
    if t.size < 3:
        raise InputDataError(f"{_record_label(ds)}: only {t.size} time samples")
    d = np.diff(t)
    dt = float(np.median(d))
    if dt <= 0 or np.max(np.abs(d - dt)) > 1e-6 * max(dt, 1e-12) + 1e-9:
        raise InputDataError(
            f"{_record_label(ds)}: time is not uniform "
            f"(steps {d.min():g}..{d.max():g} s)"
        )
    return dt


def _check_window(ds: xr.Dataset, t_all: np.ndarray, sel: np.ndarray, t_min) -> None:
    """Refuse a scored window (t >= t_min) too short for the metrics."""
    n = int(sel.sum())
    if n >= _MIN_WINDOW_SAMPLES:
        return
    kept = "no sample" if n == 0 else f"only {n} samples"
    raise InputDataError(
        f"{_record_label(ds)}: {kept} at t >= t_min = {float(t_min):g} s (at least "
        f"{_MIN_WINDOW_SAMPLES} are needed; the record spans {t_all[0]:g}-{t_all[-1]:g} s): "
        "lower t_min (--t-min)")


def _no_pairs_message(ds: xr.Dataset, skipped: dict[str, str]) -> str:
    """Why nothing in ``ds`` can be scored, and what to pass instead."""
    label = _record_label(ds)
    if not skipped:
        return (f"{label} holds no estimate (no variable ending in '_est'; it has "
                f"{len(ds.data_vars)} channels): pass the output of `towerwind estimate` "
                "(its --out file), which holds the estimates next to the record's channels")
    kinds = {_kind(ds, name) for name in skipped}
    lacks = [text for kind, text in (
        ("wind", f"no wind truth ({' or '.join(_WIND_TRUTHS)})"),
        ("thrust", f"no thrust truth ({' or '.join(_THRUST_TRUTHS)})")) if kind in kinds]
    why = [f"it has {' and '.join(lacks)}"] if lacks else []
    why += [f"{n}: {skipped[n]}" for n in skipped if _kind(ds, n) is None]
    hint = (" (nor had the record they were estimated from, so there is nothing to score "
            "them against)" if lacks else "")
    return (f"{label}: none of its {len(skipped)} estimate(s) ({', '.join(skipped)}) can be "
            f"compared with a truth: {'; '.join(why)}{hint}")


@dataclass
class _Context:
    hub_height: float | None = None
    rotor_radius: float | None = None
    frequencies: dict[str, float] = dc_field(default_factory=dict)
    notes: list[str] = dc_field(default_factory=list)


def _first_finite(*values):
    for v in values:
        if v is None:
            continue
        try:
            f = float(v)
        except (TypeError, ValueError):
            continue
        if math.isfinite(f) and f > 0:
            return f
    return None


def estimate_file_rotor(ds: xr.Dataset) -> dict[str, float | None]:
    """Rotor radius (m), hub height (m) and blade count an estimate file gives: its attrs
    (``rotor_radius`` or ``tip_radius``, ``hub_height``, ``n_blades``), then the
    ``turbine_fingerprint`` that ``towerwind estimate`` writes; None where neither does."""
    from towerwind.turbine.identity import parse_fingerprint

    fp = parse_fingerprint(ds.attrs.get("turbine_fingerprint")) or {}
    a = ds.attrs
    return {"rotor_radius": _first_finite(a.get("rotor_radius"), a.get("tip_radius"),
                                          fp.get("tip_radius")),
            "hub_height": _first_finite(a.get("hub_height"), fp.get("hub_height")),
            "n_blades": _first_finite(a.get("n_blades"), fp.get("n_blades"))}


def evaluate_record(ds: xr.Dataset, out_dir, *, field=None, rotor_radius=None, hub_height=None,
                    t_min=60.0, rotor_speed_rpm=None, n_blades=None, tower_fa_hz=None,
                    blade_hz=None, report_title=None) -> dict[str, Any]:
    """Metrics and figures of every estimate in ``ds``; writes PNGs, summary.json, report.html.

    Parameters
    ----------
    ds : xarray.Dataset
        Record on ``time`` (s) with ``*_est`` variables and truth channels
        (OpenFAST names; thrust in N or kN, wind in m/s).
    out_dir : str or pathlib.Path
        Output directory (created if needed).
    field : xarray.Dataset or path, optional
        Wind field (``.npz``, ``.nc``, ``.bts``; see
        :func:`towerwind.evaluate.as_wind_field`) for the mean-wind map, the
        correlation maps and the rotor-plane mean of thesis Table 5.3.
    rotor_radius : float (m), optional
        Rotor radius; default ``ds.attrs["rotor_radius"]`` or ``["tip_radius"]``, then the
        tip radius of the file's ``turbine_fingerprint`` (``towerwind estimate`` writes it).
    hub_height : float (m), optional
        Hub height; default ``ds.attrs["hub_height"]``, then the fingerprint's, then the
        field's.
    t_min : float (s), optional
        Samples before ``t_min`` are ignored (default 60 s, the start-up).
    rotor_speed_rpm : float (rpm), optional
        For the 1P/3P marks; default the mean of ``RotSpeed`` over ``t >= t_min``,
        then ``ds.attrs["rotor_speed_rpm"]``.
    n_blades : int, optional
        Default ``ds.attrs["n_blades"]``, the fingerprint's, or 3.
    tower_fa_hz : float (Hz), optional
        1st tower FA frequency to mark; default ``ds.attrs["tower_fa_frequency_hz"]``.
    blade_hz : float (Hz), optional
        Blade frequency to mark; default ``ds.attrs["blade_frequency_hz"]``.
    report_title : str, optional
        Title of ``report.html``.

    Returns
    -------
    dict
        The content of ``summary.json``: ``estimates`` (key -> ``truth``,
        ``kind``, ``baseline``, ``n_samples`` and the metric keys of
        ``interfaces.md``), ``mean_comparison`` (per wind estimate, thesis Table
        5.3), ``correlation_maps`` (per signal: peak, hub value, mean
        inside/outside the rotor), ``frequencies_hz``, ``figures``, ``skipped``,
        ``notes``.

    Raises
    ------
    InputDataError
        No ``time`` coordinate, non-uniform time, no pairable estimate, or a
        metric failing (e.g. too few valid samples).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if "time" not in ds.coords:
        raise InputDataError(f"{_record_label(ds)}: no 'time' coordinate")
    dt = _record_dt(ds)
    t_all = np.asarray(ds["time"].values, dtype=float)
    sel = t_all >= float(t_min)
    _check_window(ds, t_all, sel, t_min)
    t = t_all[sel]
    pairs, skipped = estimate_pairs(ds)
    if not [p for p in pairs if not p.baseline]:
        raise InputDataError(_no_pairs_message(ds, skipped))

    ctx = _Context()
    wind_field = as_wind_field(field) if field is not None else None
    geo = estimate_file_rotor(ds)
    ctx.hub_height = _first_finite(hub_height, geo["hub_height"],
                                   wind_field.attrs.get("hub_height") if wind_field else None)
    ctx.rotor_radius = _first_finite(rotor_radius, geo["rotor_radius"])
    if n_blades is None:
        n_blades = geo["n_blades"]
    if rotor_speed_rpm is None and "RotSpeed" in ds.data_vars:
        rotor_speed_rpm = float(np.nanmean(np.asarray(ds["RotSpeed"].values, float)[sel]))
    rotor_speed_rpm = _first_finite(rotor_speed_rpm, ds.attrs.get("rotor_speed_rpm"))
    ctx.frequencies = turbine_frequencies(
        rotor_speed_rpm,
        n_blades=int(n_blades if n_blades is not None else 3),
        tower_fa_hz=_first_finite(tower_fa_hz, ds.attrs.get("tower_fa_frequency_hz")),
        blade_hz=_first_finite(blade_hz, ds.attrs.get("blade_frequency_hz")),
    )

    values = {name: _si(ds, name)[sel] for name in
              dict.fromkeys([p.name for p in pairs] + [p.truth for p in pairs])}
    estimates: dict[str, dict[str, Any]] = {}
    figures: dict[str, str] = {}
    report = Report(report_title or f"towerwind evaluation: {ds.attrs.get('source', 'record')}")
    report.add_settings({
        "record": str(ds.attrs.get("source", "")),
        "estimated_from": ds.attrs.get("estimated_from"), "t_min_s": float(t_min), "dt_s": dt,
        "field": str(wind_field.attrs.get("source", "dataset")) if wind_field else None,
        "hub_height_m": ctx.hub_height, "rotor_radius_m": ctx.rotor_radius,
        "rotor_speed_rpm": rotor_speed_rpm, "frequencies_hz": ctx.frequencies,
    })

    for p in pairs:
        e, tr = values[p.name], values[p.truth]
        n_valid = int(np.sum(np.isfinite(e) & np.isfinite(tr)))
        m = _pair_metrics(ds, p, e, tr, dt)
        unresolved = [k for k in COHERENCE_BANDS_HZ if k in m and not np.isfinite(m[k])]
        if unresolved:
            ctx.notes.append(f"{p.key}: {', '.join(unresolved)} not computed (null): the "
                             f"{t.size}-sample record is too short for "
                             + ", ".join(f"{lo:g}-{hi:g} Hz" for k, (lo, hi)
                                         in COHERENCE_BANDS_HZ.items() if k in unresolved))
        estimates[p.key] = {"name": p.name, "truth": p.truth, "kind": p.kind,
                            "baseline": p.baseline, "n_samples": n_valid, **m}

    sec = report.add_section("Metrics")
    sec.add_paragraph(
        f"Estimates against their truth over t >= {t_min:g} s ({t.size} samples, dt = {dt:g} s). "
        "Wind: RMSE, bias (est - true), correlation (thesis eq. 5.1), lag (positive when the "
        "estimate lags), mean Welch coherence in 0.02-0.1 Hz and 0.1-0.5 Hz. Thrust: mean "
        "absolute error relative to the mean thrust (thesis Table 5.2)."
    )
    for kind in ("thrust", "wind"):
        rows = [{"entry": k, "truth": v["truth"],
                 **{mk: mv for mk, mv in v.items()
                    if mk not in ("name", "truth", "kind", "baseline")}}
                for k, v in estimates.items() if v["kind"] == kind]
        if rows:
            sec.add_table(rows, caption=f"{kind} metrics")

    # Where in the spectrum each wind estimate loses (the squares add up to the error
    # variance; the bias is in the table above).
    band_errors: dict[str, dict[str, float]] = {}
    for p in [q for q in pairs if q.kind == "wind"]:
        try:
            band_errors[p.key] = band_error_rms(values[p.name], values[p.truth], dt)
        except InputDataError as exc:
            ctx.notes.append(f"{p.key}: no error-by-band table ({exc})")
    if band_errors:
        sec.add_table([{"entry": k, **v} for k, v in band_errors.items()],
                      caption="wind error RMS (m/s) by frequency band (Hz), mean removed; "
                              "'total' is the error standard deviation")
        fig = plot_band_errors(band_errors, title="Wind error by frequency band")
        figures["wind_error_bands"] = _save(fig, out_dir, "wind_error_bands.png", sec,
                                            "Wind error RMS per frequency band")

    # Time series (Figs 5.4-5.5) and frequency responses.
    sec = report.add_section("Time series")
    for p in [q for q in pairs if not q.baseline]:
        series = {}
        if p.kind == "wind" and HUB_WIND in ds.data_vars and p.name != HUB_WIND:
            series[f"hub height ({HUB_WIND})"] = _si(ds, HUB_WIND)[sel]
        series[f"truth ({p.truth})"] = values[p.truth]
        series[f"estimate ({p.name})"] = values[p.name]
        mid = 0.5 * (t[0] + t[-1])
        fig = plot_time_series(
            t, series, ylabel="thrust (kN)" if p.kind == "thrust" else "wind speed (m/s)",
            scale=1e-3 if p.kind == "thrust" else 1.0, title=f"{p.name} against {p.truth}",
            zoom=(max(t[0], mid - 30.0), min(t[-1], mid + 30.0)))
        figures[f"timeseries_{p.name}"] = _save(fig, out_dir, f"timeseries_{p.name}.png", sec,
                                                f"{p.name} against {p.truth}")
    sec = report.add_section("Frequency response")
    for p in [q for q in pairs if not q.baseline]:
        tf = transfer_function_estimate(values[p.name], values[p.truth], dt)
        fig = plot_transfer_function(tf, title=f"{p.name} / {p.truth} (Welch H1)")
        figures[f"transfer_{p.name}"] = _save(fig, out_dir, f"transfer_{p.name}.png", sec,
                                              f"Frequency response {p.truth} -> {p.name}")

    # Spectra (Figs 5.7-5.8).
    wind_names = list(dict.fromkeys(
        ([HUB_WIND] if HUB_WIND in values else [])
        + [q.truth for q in pairs if q.kind == "wind"]
        + [q.name for q in pairs if q.kind == "wind" and not q.baseline]))
    if wind_names:
        sec = report.add_section("Wind spectra")
        spectra = signal_spectra({n: values[n] for n in wind_names}, dt)
        fig = plot_spectra(spectra, frequencies=ctx.frequencies, f_max=min(5.0, 0.5 / dt),
                           title="Wind speed PSD (hub height, truth, estimates)")
        figures["wind_spectra"] = _save(fig, out_dir, "wind_spectra.png", sec,
                                        "Welch PSD with 1P/3P, tower and blade frequencies")

    summary: dict[str, Any] = {"estimates": estimates, "wind_error_by_band": band_errors,
                               "mean_comparison": {},
                               "correlation_maps": {}}
    if wind_field is not None:
        _field_part(ds, sel, t, t_min, wind_field, pairs, values, ctx, report, figures,
                    summary, out_dir)
    elif [p for p in pairs if p.kind == "wind"]:
        ctx.notes.append("no wind field given: no maps and no rotor-plane mean (Table 5.3)")
        hub = values.get(HUB_WIND)
        for p in [q for q in pairs if q.kind == "wind" and not q.baseline]:
            if hub is not None:
                summary["mean_comparison"][p.name] = mean_comparison(values[p.name], None, hub)

    summary.update({"frequencies_hz": ctx.frequencies, "figures": figures,
                    "skipped": skipped, "notes": ctx.notes})
    if summary["mean_comparison"]:
        sec = report.add_section("Mean wind speeds (thesis Table 5.3)")
        sec.add_table([{"estimate": k, **v} for k, v in summary["mean_comparison"].items()])
    for note in ctx.notes:
        report.add_paragraph(f"Note: {note}")
    report.summary.update(summary)
    report.write_json(out_dir / "summary.json")
    report.write_html(out_dir / "report.html")
    return report.to_dict()


def _pair_metrics(ds: xr.Dataset, p: EstimatePair, e: np.ndarray, tr: np.ndarray,
                  dt: float) -> dict[str, Any]:
    """Metrics of one pair; a failure names the file and the pair (the metric cannot).

    A coherence band the record is too short to resolve is NaN (null in summary.json),
    as in ``towerwind estimate``'s scores: the other metrics of a short record still
    mean something. Fewer than 16 samples is still refused (by the metrics).
    """
    try:
        return (wind_metrics(e, tr, dt, short_record="nan") if p.kind == "wind"
                else thrust_metrics(e, tr))
    except InputDataError as exc:
        raise InputDataError(f"{_record_label(ds)}: {p.name} against {p.truth}: {exc}") from None


def _save(fig, out_dir: Path, name: str, section, caption: str) -> str:
    path = save_figure(fig, out_dir / name)
    section.add_figure(path, caption=caption)
    return name


def _check_field_matches(ds, values, t, t_min, wind_field, ctx):
    """Refuse a field of another simulation: its u at the hub must follow Wind1VelX.

    The grid may cover the rotor and still belong to another seed or wind speed; the
    maps and the rotor-plane mean would then be computed without complaint and be
    meaningless. Returns the Wind1VelX correlation map (or None when not checkable).
    """
    if HUB_WIND not in values or ctx.hub_height is None:
        return None
    cmap = correlation_map(values[HUB_WIND], t, wind_field, t_min=t_min)
    rho = correlation_map_summary(cmap, hub_height=ctx.hub_height)["at_hub"]
    if rho >= _FIELD_MIN_HUB_CORRELATION:
        return cmap
    raise InputDataError(
        f"wind field {wind_field.attrs.get('source', '<dataset>')} does not match "
        f"{_record_label(ds)}: its u at the hub correlates with the record's {HUB_WIND} at "
        f"rho = {rho:.2f} (the field a record was simulated with gives about 1; at least "
        f"{_FIELD_MIN_HUB_CORRELATION} is required). Is it the field of this record's "
        "simulation (same seed and wind speed)?")


def _field_part(ds, sel, t, t_min, wind_field, pairs, values, ctx, report, figures, summary,
                out_dir) -> None:
    tf = field_simulation_time(wind_field)
    t_max = float(t[-1])
    sec = report.add_section("Wind field maps (thesis Figs 5.2, 5.3, 5.6)")
    if ctx.hub_height is None:
        ctx.notes.append("hub height unknown: maps drawn without the rotor circle")
    if ctx.rotor_radius is None:
        ctx.notes.append("rotor radius unknown (--rotor-radius): no rotor circle, no "
                         "inside/outside means, no rotor-plane mean")
    mean_u = mean_wind_map(wind_field, t_min=t_min, t_max=t_max)
    fig = plot_mean_wind_map(mean_u, hub_height=ctx.hub_height, rotor_radius=ctx.rotor_radius,
                             title=f"Mean wind speed, {max(t_min, tf[0]):.0f}-{t_max:.0f} s")
    figures["mean_wind_map"] = _save(fig, out_dir, "mean_wind_map.png", sec,
                                     "Time-mean u over the field; circle: rotor")
    names = list(dict.fromkeys(
        ([HUB_WIND] if HUB_WIND in values else [])
        + [q.name for q in pairs if q.kind == "wind" and not q.baseline]
        + [q.truth for q in pairs if q.kind == "wind"]))
    cmaps = {HUB_WIND: _check_field_matches(ds, values, t, t_min, wind_field, ctx)}
    for name in names:
        cmap = cmaps.get(name)
        if cmap is None:
            cmap = correlation_map(values[name], t, wind_field, t_min=t_min)
        fig = plot_correlation_map(cmap, hub_height=ctx.hub_height,
                                   rotor_radius=ctx.rotor_radius,
                                   title=f"Correlation of {name} with u")
        figures[f"correlation_{name}"] = _save(fig, out_dir, f"correlation_{name}.png", sec,
                                               f"Correlation coefficient of {name} with u")
        if ctx.hub_height is not None:
            summary["correlation_maps"][name] = {
                **correlation_map_summary(cmap, hub_height=ctx.hub_height,
                                          rotor_radius=ctx.rotor_radius),
                "n_samples": cmap.attrs["n_samples"]}
    rotor_plane = None
    if ctx.hub_height is not None and ctx.rotor_radius is not None:
        disk = rotor_disk_mean_wind(wind_field, ctx.hub_height, ctx.rotor_radius)
        within = (disk["time"].values >= t_min) & (disk["time"].values <= t_max)
        rotor_plane = disk.values[within]
    hub = values.get(HUB_WIND)
    for p in [q for q in pairs if q.kind == "wind" and not q.baseline]:
        if hub is not None:
            summary["mean_comparison"][p.name] = mean_comparison(values[p.name], rotor_plane, hub)

