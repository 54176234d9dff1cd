"""The best estimator across operating regions: simulated records and OpenFAST steady points.

The shared OpenFAST turbulent records are at 11-25 m/s; this covers region 2 (below
rated) and 18 m/s for the NREL 5 MW with the project's simulator, and the OpenFAST steady
"pluck" points at 11 / 14 / 18 m/s (docs/estimate.md, "Operating branch and start-up").

* 5 MW, simulated (TI 0.14, 660 s, no sensor noise in the record; 1 mm added by the
  estimators): model and calibration from a simulated 14 m/s record with a +-0.5 deg PRBS
  pitch perturbation, scored on 8 (two seeds), 11, 14 and 18 m/s;
* WindPACT, simulated at 8 and 11 m/s: model and calibration from OpenFAST's
  WP1.5MW_U18_PRBS_s2803;
* 5 MW, the same simulated records (8, 11, 18 m/s) with the model and calibration of
  OpenFAST's NREL5MW_U14_PRBS_s1403 (cross-domain: simulator records, OpenFAST calibration);
* 5 MW OpenFAST steady points: mean wind and thrust error of fused-dyn with the model and
  calibration of NREL5MW_U14_PRBS_s1403 (t >= 90 s, after the pluck decay).

    .venv/bin/python benchmarks/estimate_regions.py
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from towerwind.estimate import AeroSurface
from towerwind.estimate.pipeline import calibrate, estimate_record, score
from towerwind.io import read_record
from towerwind.sim import PitchPerturbation, simulate
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine
from towerwind.wind import generate_field

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import DATA

METHODS = ("fused-ekf", "fused-dyn", "rotor-ekf")


def sim_record(turbine, U: float, seed: int, prbs: bool = False):
    field = generate_field(mean_wind_speed=U, hub_height=turbine.rotor.hub_height,
                           grid_width=2.2 * turbine.rotor.tip_radius, duration=680.0, dt=0.05,
                           turbulence_intensity=0.14, seed=seed)
    pert = PitchPerturbation(0.5, 0.2, seed=seed) if prbs else None
    return simulate(turbine, field, duration=660.0, pitch_perturbation=pert)


def row(label: str, ds, turbine, model, cal, surf) -> None:
    est = estimate_record(ds, turbine=turbine, model=model, methods=METHODS, surface=surf,
                          calibration=cal, seed=0)
    sc = score(est, ds, t_min=60.0)
    cells = []
    for m in (*METHODS, "hub_anemometer"):
        r = sc[m]
        cells.append(f"{r['wind_rmse_mps']:.3f} / {r['wind_bias_mps']:+.3f} / "
                     f"{r['wind_lag_s']:+.2f}")
    print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


def main() -> None:
    warnings.simplefilter("ignore")
    print("wind RMSE / bias (m/s) / lag (s), t >= 60 s")
    print("| record | " + " | ".join((*METHODS, "hub anemometer")) + " |")
    print("|---|" + "---|" * (len(METHODS) + 1))
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t)
    ident = sim_record(t, 14.0, 1403, prbs=True)
    model = identify_tower(ident, output="TTDspFA", decimate=1, turbine=t.name)
    cal = calibrate(surf, ident, turbine=t, model=model, seed=1)
    for U, seed in ((8.0, 81), (8.0, 82), (11.0, 111), (14.0, 141), (18.0, 181)):
        row(f"5 MW simulated {U:g} m/s (seed {seed})", sim_record(t, U, seed), t, model, cal,
            surf)
    wp = load_turbine("windpact-1.5mw")
    wsurf = AeroSurface.from_turbine(wp)
    case = "WP1.5MW_U18_PRBS_s2803"
    tr = read_record(DATA / case / f"{case}.outb")
    wmodel = identify_tower(tr, output="TTDspFA", decimate=1, turbine=wp.name)
    wcal = calibrate(wsurf, tr, turbine=wp, model=wmodel, seed=1)
    for U, seed in ((8.0, 81), (11.0, 111)):
        row(f"WindPACT simulated {U:g} m/s (seed {seed})", sim_record(wp, U, seed), wp,
            wmodel, wcal, wsurf)

    case = "NREL5MW_U14_PRBS_s1403"
    tr = read_record(DATA / case / f"{case}.outb")
    model = identify_tower(tr, output="TTDspFA", decimate=1, turbine=t.name)
    cal = calibrate(surf, tr, turbine=t, model=model, seed=1)
    # cross-domain: OpenFAST's model and calibration on the simulator's records (the
    # BEM scales and the correction carry AeroDyn's dynamics, which the simulator lacks)
    for U, seed in ((8.0, 81), (8.0, 82), (11.0, 111), (18.0, 181), (18.0, 182)):
        row(f"5 MW simulated {U:g} m/s (seed {seed}), model and calibration: OpenFAST s1403",
            sim_record(t, U, seed), t, model, cal, surf)
    print("\nOpenFAST steady points (pluck runs, t >= 90 s), fused-dyn: mean wind error (m/s), "
          "mean thrust error (%)")
    for U in (11, 14, 18):
        name = f"NREL5MW_pluck_U{U}"
        ds = read_record(DATA / "modal" / name / f"{name}.outb")
        est = estimate_record(ds, turbine=t, model=model, methods=("fused-dyn",),
                              surface=surf, calibration=cal, seed=0)
        k = ds["time"].values >= 90.0
        dU = float(np.mean(est["RtVAvgxh_fused-dyn_est"].values[k]) - ds["RtVAvgxh"].values[k]
                   .mean())
        F = est["RtAeroFxh_fused-dyn_est"].values[k].mean()
        dF = 100.0 * (F / ds["RtAeroFxh"].values[k].mean() - 1.0)
        print(f"  {U} m/s: {dU:+.3f} m/s, {dF:+.2f} %")


if __name__ == "__main__":
    main()
