"""One campaign case: simulate (or load) → estimate → evaluate, as metric rows.

These functions run inside Dask worker processes, so they take and return plain
JSON-able objects (dicts, paths) and import the heavy modules lazily.
"""

from __future__ import annotations

import json
import math
import re
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from towerwind._cache import content_hash, file_digest
from towerwind._json import finite_float
from towerwind.campaign.config import CampaignConfig, resolve_grid_width, rotor_grid_width
from towerwind.exceptions import InputDataError, ModelError

__all__ = ["load_calibration", "prepare_model", "run_case"]

#: Wind truth the campaign scores against (AeroDyn's rotor-averaged relative wind).
WIND_TRUTH = "RtVAvgxh"


def _noise(cfg: dict[str, Any]) -> dict[str, float]:
    n = cfg["noise"]
    out = {"TTDspFA": n["deflection_m"], "YawBrTAxp": n["acceleration_mps2"],
           "TwrBsMyt": n["moment_Nm"]}
    return {k: float(v) for k, v in out.items() if v}


def _model_key(cfg: CampaignConfig) -> str:
    """Hash of everything the campaign's tower model and calibration depend on."""
    from towerwind import __version__

    if cfg.model is not None:
        return content_hash({"model": file_digest(cfg.model), "version": __version__})
    turbine_token = (file_digest(cfg.turbine) if Path(cfg.turbine).is_file()
                     else cfg.turbine.lower())
    return content_hash({
        "identification": cfg.identification.model_dump(mode="json"),
        "identification_file": (file_digest(cfg.identification_file)
                                if cfg.identification_file else None),
        "turbine": turbine_token, "dt": cfg.dt, "measurement": cfg.measurement,
        "grid_points": cfg.grid_points, "grid_width": cfg.grid_width,
        "shear": cfg.shear_exponent, "version": __version__,
    })


def _sidecar(model_path: str | Path) -> Path:
    """Where campaigns before the calibration moved into the model file kept it."""
    return Path(Path(model_path).with_suffix("").as_posix() + ".calibration.json")


def _is_prepared(path: Path) -> bool:
    """A finished model: calibration inside (current) or beside it (older folders)."""
    if not path.is_file():
        return False
    if _sidecar(path).is_file():
        return True
    meta = json.loads(path.read_text()).get("meta") or {}
    return bool(meta.get("calibration"))


def _identification_record(cfg: CampaignConfig, turbine: Any) -> tuple[Any, float, str]:
    """The record the model and calibration are made on, its start-up cut, its name."""
    from towerwind import pipeline

    if cfg.identification_file is not None:
        from towerwind.io import read_record

        return read_record(cfg.identification_file), 60.0, str(cfg.identification_file)
    idc = cfg.identification
    rec = pipeline.simulate_case(turbine, idc.wind_speed, idc.turbulence_intensity,
                                 idc.duration, idc.seed,
                                 prbs_amplitude_deg=idc.prbs_amplitude_deg, dt=cfg.dt,
                                 spinup=cfg.spinup, grid_points=cfg.grid_points,
                                 grid_width=cfg.grid_width,
                                 shear_exponent=cfg.shear_exponent)
    name = (f"campaign identification record ({idc.wind_speed:g} m/s, TI "
            f"{100 * idc.turbulence_intensity:g} %, {idc.duration:g} s, seed {idc.seed})")
    return rec, cfg.spinup, name


def _identify(cfg: CampaignConfig, rec: Any, t_min: float, turbine: Any) -> Any:
    """The campaign's tower model: stable, and "too short" named by the campaign's key."""
    from towerwind import pipeline

    try:
        # never an unstable model (other orders, then coarser decimation): the automatic
        # order of a simulated 5 MW record can end unstable, as in the demo
        model, note = pipeline.identify_stable_tower_model(
            rec, record=str(rec.attrs.get("source", "identification record")),
            output=cfg.measurement, order=cfg.identification.order, decimate=1,
            t_min=t_min, turbine=turbine,
            remedy="a longer identification record (identification.duration, or "
                   "identification_file)")
    except InputDataError as exc:
        if "too little data" not in str(exc) or cfg.identification_file is not None:
            raise
        # identify_tower's advice names its CLI options (--t-min, ...); a campaign user
        # sets the record length with identification.duration
        raise InputDataError(_too_short_message(cfg, turbine, str(exc))) from exc
    if note:
        model.meta["identification_fallback"] = note
    return model


def _too_short_message(cfg: CampaignConfig, turbine: Any, detail: str) -> str:
    dur = cfg.identification.duration
    why = re.search(r"the identified model's slowest lightly damped mode \([^)]*\) needs at "
                    r"least \S+ periods, i\.e\. (\d+) s", detail)
    if why is None:
        return (f"identification.duration {dur:g} s is too short to identify the tower "
                f"model of {turbine.name} ({detail}); set identification.duration longer "
                "(default 600 s)")
    need = 10 * math.ceil(int(why.group(1)) / 10 + 1)  # with a little margin, round 10 s
    return (f"identification.duration {dur:g} s is too short to identify the tower model "
            f"of {turbine.name}: {why.group(0)}; set identification.duration to at least "
            f"{need:g} s (default 600 s)")


def prepare_model(cfg: CampaignConfig, model_dir: str | Path, *, progress: bool = False
                  ) -> Path:
    """Identify (once) the tower model and aero calibration every case uses.

    The model is cached in ``model_dir`` under a hash of everything it depends on;
    ``cfg.model`` (an existing model JSON) skips the identification.

    Returns
    -------
    pathlib.Path
        The model JSON, carrying its calibration in ``meta["calibration"]`` (as
        ``towerwind identify`` stores it), so that ``towerwind estimate --model`` on it
        runs calibrated.
    """
    from towerwind import pipeline
    from towerwind.estimate.pipeline import store_calibration

    cfg = resolve_grid_width(cfg)
    model_dir = Path(model_dir)
    model_dir.mkdir(parents=True, exist_ok=True)
    path = model_dir / f"tower-{_model_key(cfg)}.json"
    if _is_prepared(path):
        return path
    t0 = time.perf_counter()
    turbine = _quiet_turbine(cfg.turbine)
    rec, t_min, record_name = _identification_record(cfg, turbine)
    if cfg.model is not None:
        from towerwind.sysid import StateSpaceModel

        model = StateSpaceModel.from_json(cfg.model)
    else:
        model = _identify(cfg, rec, t_min, turbine)
    cal = pipeline.calibrate_aero(rec, turbine, t_min=t_min, model=model)
    # in the model file, not beside it: the file alone is then a calibrated estimator
    store_calibration(model, cal, record=record_name, turbine=turbine)
    model.meta["campaign_identification_seconds"] = time.perf_counter() - t0
    model.to_json(path)
    if progress:
        from rich import print as rprint

        rprint(f"tower model identified in {time.perf_counter() - t0:.1f} s -> {path}")
    return path


def load_calibration(model_path: str | Path, turbine: Any) -> dict[str, Any]:
    """The calibration of a campaign's tower model: stored in it, or beside it (older)."""
    from towerwind.estimate.pipeline import model_calibration

    sidecar = _sidecar(model_path)
    if sidecar.is_file():
        return json.loads(sidecar.read_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cal, _ = model_calibration(model_path, turbine, from_source=False)
    if cal is None:
        raise ModelError(f"{model_path}: the campaign's tower model carries no calibration "
                         "(meta.calibration) and has no .calibration.json beside it; delete "
                         "it to have the campaign identify it again")
    return dict(cal)


def _grid_width(cfg: dict[str, Any], turbine: Any) -> float:
    """The config's field side (m), or the rotor-sized default when it has none."""
    width = cfg.get("grid_width")
    return float(width) if width is not None else rotor_grid_width(turbine.rotor.tip_radius)


def _quiet_turbine(turbine: Any):
    """The campaign's turbine, without repeating the deck's warnings: the config load has
    shown them once."""
    from towerwind import pipeline
    from towerwind.turbine.openfast import TurbineWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TurbineWarning)
        return pipeline._turbine(turbine)


def _scored_seconds(t: np.ndarray, dt: float, configured: float | None) -> float:
    """Seconds scored of a record: the configured window when it fits, else the span."""
    span = float(t[-1] - t[0] + dt) if t.size else 0.0
    if configured is not None and span >= float(configured) - 1.5 * dt:
        return float(configured)
    return round(span, 6)


def run_case(spec: dict[str, Any], cfg: dict[str, Any], model_path: str | None, *,
             nc_dir: str | None = None, key: str | None = None) -> list[dict[str, Any]]:
    """Run one case and return one row per method (plus the hub-anemometer baseline).

    ``cfg["turbine"]`` may be the loaded :class:`~towerwind.turbine.Turbine` (the runner
    passes it so: a deck is read once, and its warnings are not repeated by every worker).

    Parameters
    ----------
    spec : dict
        :class:`~towerwind.campaign.config.CaseSpec` as JSON.
    cfg : dict
        :class:`~towerwind.campaign.config.CampaignConfig` as JSON.
    model_path : str
        Tower model from :func:`prepare_model` (its calibration in it).
    nc_dir : str, optional
        Write the case's estimates dataset there as ``<key>.nc``.

    Returns
    -------
    list of dict
        Columns: the case parameters, ``method``, the thrust and wind metrics of
        :mod:`towerwind.evaluate.metrics` (``thrust_mean_abs_error_percent``,
        ``wind_rmse_mps``, ``wind_bias_mps``, ``wind_correlation``, ``wind_lag_s``,
        ``coherence_low``, ``coherence_mid``, ...), ``samples_per_second`` and
        ``mean_wind_mps`` of the truth.
    """
    from towerwind import pipeline
    from towerwind.evaluate.metrics import thrust_metrics, wind_metrics

    turbine = pipeline._turbine(cfg["turbine"])
    calibration = load_calibration(model_path, turbine)
    if spec.get("openfast_file"):
        from towerwind.io import read_record

        rec = read_record(spec["openfast_file"])
        t_min = 60.0
        seed = int(content_hash(spec["openfast_file"], 8), 16) % (2**31)
    else:
        seed = int(spec["seed"])
        rec = pipeline.simulate_case(turbine, spec["wind_speed"], spec["turbulence_intensity"],
                                     cfg["duration"], seed, dt=cfg["dt"], spinup=cfg["spinup"],
                                     grid_points=cfg["grid_points"],
                                     grid_width=_grid_width(cfg, turbine),
                                     shear_exponent=cfg["shear_exponent"])
        t_min = float(cfg["spinup"])
    methods = [m for m in cfg["methods"] if m != "hub"]
    if "fused" in methods and "dynamic_correction" in calibration and "fused-ekf" not in methods:
        # "fused" applies the dynamic correction; the filter without it is the ablation
        methods.append("fused-ekf")
    # warnings are not silenced here: the runner records them per case and reports
    # each distinct one once (a worker's own output would be lost or unformatted)
    est = pipeline.run_estimators(rec, turbine, model_path, methods=methods,
                                  calibration=calibration, noise=_noise(cfg), seed=seed)
    t = est["time"].values
    sel = t >= t_min
    if spec.get("openfast_file") and cfg.get("duration") is not None:
        sel &= t <= t_min + float(cfg["duration"])  # the configured window of the record
    dt = float(np.median(np.diff(t)))
    truth_w = est[WIND_TRUTH].values[sel]
    truth_f = est["RtAeroFxh"].values[sel] if "RtAeroFxh" in est else None
    base = {k: v for k, v in spec.items() if v is not None}
    base.update({"turbine": turbine.name, "measurement": cfg["measurement"],
                 # what was scored: a record shorter than the configured window says so
                 "duration_s": (float(cfg["duration"]) if not spec.get("openfast_file")
                                else _scored_seconds(t[sel], dt, cfg.get("duration"))),
                 "mean_wind_mps": float(np.mean(truth_w))})
    rows = []
    for m in methods:
        wname, fname = f"RtVAvgxh_{m}_est", f"RtAeroFxh_{m}_est"
        if wname not in est:
            continue
        row = dict(base, method=m)
        row.update(wind_metrics(est[wname].values[sel], truth_w, dt, short_record="nan"))
        if fname in est and truth_f is not None:
            row.update(thrust_metrics(est[fname].values[sel], truth_f))
        sps = est.attrs.get(f"samples_per_second_{m}")
        row["samples_per_second"] = finite_float(sps)
        rows.append(row)
    if "Wind1VelX" in est:
        row = dict(base, method="hub")
        row.update(wind_metrics(est["Wind1VelX"].values[sel], truth_w, dt,
                                short_record="nan"))
        rows.append(row)
    for r in rows:
        for k, v in list(r.items()):
            if isinstance(v, np.generic):
                r[k] = v.item()
            if isinstance(r[k], float) and not math.isfinite(r[k]):  # NaN -> null
                r[k] = None
    if nc_dir is not None and key is not None:
        from towerwind.io import write_record

        write_record(est, Path(nc_dir) / f"{key}.nc")
    return rows
