"""One campaign case: simulate (or load) → estimate → evaluate, as metric rows.

These functions run inside Dask worker processes, so they take and return plain
JSON-able objects (dicts, paths) and import the heavy modules lazily.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from towerwind._cache import atomic_write_text, content_hash, file_digest
from towerwind._json import finite_float
from towerwind.campaign.config import CampaignConfig

__all__ = ["prepare_model", "run_case"]

#: Wind truth the campaign scores against (AeroDyn's rotor-averaged relative wind).
WIND_TRUTH = "RtVAvgxh"


def _noise(cfg: dict[str, Any]) -> dict[str, float]:
    n = cfg["noise"]
    out = {"TTDspFA": n["deflection_m"], "YawBrTAxp": n["acceleration_mps2"],
           "TwrBsMyt": n["moment_Nm"]}
    return {k: float(v) for k, v in out.items() if v}


def prepare_model(cfg: CampaignConfig, model_dir: str | Path, *, progress: bool = False
                  ) -> Path:
    """Identify (once) the tower model and aero calibration every case uses.

    The model is cached in ``model_dir`` under a hash of everything it depends on;
    ``cfg.model`` (an existing model JSON) skips the identification.

    Returns
    -------
    pathlib.Path
        The model JSON; its calibration is in ``<same stem>.calibration.json``.
    """
    from towerwind import __version__, pipeline

    model_dir = Path(model_dir)
    model_dir.mkdir(parents=True, exist_ok=True)
    turbine_token = (file_digest(cfg.turbine) if Path(cfg.turbine).is_file()
                     else cfg.turbine.lower())
    if cfg.model is not None:
        key = content_hash({"model": file_digest(cfg.model), "version": __version__})
    else:
        key = content_hash({
            "identification": cfg.identification.model_dump(mode="json"),
            "identification_file": (file_digest(cfg.identification_file)
                                    if cfg.identification_file else None),
            "turbine": turbine_token, "dt": cfg.dt, "measurement": cfg.measurement,
            "grid_points": cfg.grid_points, "shear": cfg.shear_exponent,
            "version": __version__,
        })
    path = model_dir / f"tower-{key}.json"
    cal_path = model_dir / f"tower-{key}.calibration.json"
    if path.is_file() and cal_path.is_file():
        return path
    t0 = time.perf_counter()
    turbine = pipeline._turbine(cfg.turbine)
    idc = cfg.identification
    if cfg.identification_file is not None:
        from towerwind.io import read_record

        rec = read_record(cfg.identification_file)
        t_min = 60.0
    else:
        rec = pipeline.simulate_case(turbine, idc.wind_speed, idc.turbulence_intensity,
                                     idc.duration, idc.seed,
                                     prbs_amplitude_deg=idc.prbs_amplitude_deg, dt=cfg.dt,
                                     spinup=cfg.spinup, grid_points=cfg.grid_points,
                                     shear_exponent=cfg.shear_exponent)
        t_min = cfg.spinup
    if cfg.model is not None:
        from towerwind.sysid import StateSpaceModel

        model = StateSpaceModel.from_json(cfg.model)
    else:
        model = pipeline.identify_tower_model(rec, output=cfg.measurement, order=idc.order,
                                              decimate=1, t_min=t_min, turbine=turbine)
    model.meta["campaign_identification_seconds"] = time.perf_counter() - t0
    model.to_json(path)
    cal = pipeline.calibrate_aero(rec, turbine, t_min=t_min, model=path)
    atomic_write_text(cal_path, json.dumps(cal, indent=1, default=float))
    if progress:
        from rich import print as rprint

        rprint(f"tower model identified in {time.perf_counter() - t0:.1f} s -> {path}")
    return path


def run_case(spec: dict[str, Any], cfg: dict[str, Any], model_path: str | None, *,
             nc_dir: str | None = None, key: str | None = None) -> list[dict[str, Any]]:
    """Run one case and return one row per method (plus the hub-anemometer baseline).

    Parameters
    ----------
    spec : dict
        :class:`~towerwind.campaign.config.CaseSpec` as JSON.
    cfg : dict
        :class:`~towerwind.campaign.config.CampaignConfig` as JSON.
    model_path : str
        Tower model from :func:`prepare_model` (calibration beside it).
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
    cal_path = Path(model_path).with_suffix("").as_posix() + ".calibration.json"
    calibration = json.loads(Path(cal_path).read_text())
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
                                     shear_exponent=cfg["shear_exponent"])
        t_min = float(cfg["spinup"])
    methods = [m for m in cfg["methods"] if m != "hub"]
    if "fused" in methods and "dynamic_correction" in calibration and "fused-ekf" not in methods:
        # "fused" applies the dynamic correction; the filter without it is the ablation
        methods.append("fused-ekf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = pipeline.run_estimators(rec, turbine, model_path, methods=methods,
                                      calibration=calibration, noise=_noise(cfg), seed=seed)
    t = est["time"].values
    sel = t >= t_min
    dt = float(np.median(np.diff(t)))
    truth_w = est[WIND_TRUTH].values[sel]
    truth_f = est["RtAeroFxh"].values[sel] if "RtAeroFxh" in est else None
    base = {k: v for k, v in spec.items() if v is not None}
    base.update({"turbine": turbine.name, "measurement": cfg["measurement"],
                 "duration_s": float(cfg["duration"]),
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
