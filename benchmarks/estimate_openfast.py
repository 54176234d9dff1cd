"""Estimators vs baselines on the shared OpenFAST records (table of docs/estimate.md).

Tower model identified (towerwind.sysid, TTDspFA, decimate=1) on a DIFFERENT record of
the same turbine, sensor noise 1 mm RMS on TTDspFA (seed 0), t >= 60 s, truth RtVAvgxh.
BEM thrust/torque scale calibrated on the identification record. Also runs the
uncalibrated inverse of the TRUE thrust (cost of the aerodynamic inversion alone).

    .venv/bin/python benchmarks/estimate_openfast.py [--out results/estimate_openfast.json]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

from towerwind.estimate import AeroSurface, TableInverse
from towerwind.estimate.metrics import wind_metrics
from towerwind.estimate.pipeline import calibrate, estimate_record, score
from towerwind.io import channel_si, read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "openfast"
# test record -> identification record
CASES = {
    "NREL5MW_U11_TIB_s1101": "NREL5MW_U14_PRBS_s1403",
    "NREL5MW_U14_TIB_s1401": "NREL5MW_U14_PRBS_s1403",
    "NREL5MW_U14_TIB_s1402": "NREL5MW_U14_PRBS_s1403",
    "NREL5MW_U14_PRBS_s1403": "NREL5MW_U14_TIB_s1402",
    "WP1.5MW_U14_TIB_s2401": "WP1.5MW_U18_PRBS_s2803",
    "WP1.5MW_U18_PRBS_s2803": "WP1.5MW_U14_TIB_s2401",
    "WP1.5MW_U25_TI12_s2501": "WP1.5MW_U18_PRBS_s2803",
}
TURBINE = {"NREL5MW": "nrel-5mw", "WP1.5MW": "windpact-1.5mw"}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "results" / "estimate_openfast.json"))
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    records, models, surfaces = {}, {}, {}

    def rec(c):
        if c not in records:
            records[c] = read_record(DATA / c / f"{c}.outb")
        return records[c]

    table = {}
    for case in args.cases:
        train = CASES[case]
        tname = TURBINE[case.split("_")[0]]
        t = load_turbine(tname)
        if tname not in surfaces:
            surfaces[tname] = AeroSurface.from_turbine(t)
        surf = surfaces[tname]
        if train not in models:
            t0 = time.perf_counter()
            models[train] = identify_tower(rec(train), output="TTDspFA", decimate=1,
                                           turbine=tname)
            print(f"identified on {train}: n={models[train].A.shape[0]} "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
        cal = calibrate(surf, rec(train), turbine=t)
        ds = rec(case)
        est = estimate_record(ds, turbine=t, model=models[train],
                              methods=("rls", "augmented", "rotor-ekf", "fused"), surface=surf,
                              calibration=cal, noise={"TTDspFA": 1e-3}, seed=0)
        res = score(est, ds, t_min=60.0)
        keep = ds["time"].values >= 60
        F = channel_si(ds, "RtAeroFxh")
        for lab, k in (("true_thrust_uncalibrated", 1.0),
                       ("true_thrust_calibrated", cal["thrust_scale"])):
            U, _ = TableInverse(surf, thrust_scale=k).wind_speed(F, ds)
            res[lab] = wind_metrics(U[keep], channel_si(ds, "RtVAvgxh")[keep], 0.01)
        res["calibration"] = dict(cal)
        res["identified_on"] = train
        table[case] = res
        f = res["fused"]
        print(f"{case}: fused RMSE {f['wind_rmse_mps']:.3f} corr {f['wind_correlation']:.3f} "
              f"lag {f['wind_lag_s']:+.2f} thrust {f['thrust_mean_abs_error_percent']:.2f} %; "
              f"rls thrust {res['rls']['thrust_mean_abs_error_percent']:.2f} %", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(table, indent=1, default=float))
    print(f"wrote {out}")
    keys = ("wind_rmse_mps", "wind_bias_mps", "wind_correlation", "wind_lag_s", "coherence_low",
            "coherence_mid", "thrust_mean_abs_error_percent")
    print("| record | method | " + " | ".join(keys) + " |")
    print("|" + "---|" * (len(keys) + 2))
    for case, res in table.items():
        for m in ("rls", "augmented", "fused", "rotor-ekf", "hub_anemometer",
                  "true_thrust_uncalibrated", "true_thrust_calibrated"):
            r = res.get(m, {})
            vals = [f"{r[k]:.3f}" if k in r else "" for k in keys]
            print(f"| {case} | {m} | " + " | ".join(vals) + " |")
    _ = np


if __name__ == "__main__":
    main()
