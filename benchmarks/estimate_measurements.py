"""Tower measurements other than the deflection (issue #5): the table of docs/estimate.md.

For each measurement (TTDspFA deflection, YawBrTAxp acceleration, TwrBsMyt base moment) a
tower model is identified for that output on NREL5MW_U14_PRBS_s1403
(``identify_tower(..., output=..., decimate=1)``); the BEM scales, the dynamic correction
and the rls / augmented noise settings (``tune_thrust_estimator``, grids of
``estimate_openfast.GRIDS``) are chosen on that record only; scored on s1401 and s1402.
Sensor noise 1 mm / 0.08 m/s^2 / 100 kN m RMS (seed 0 test, seed 1 calibration),
t >= 60 s, truth RtVAvgxh / RtAeroFxh. With the accelerometer alone the tower-only
methods are refused (mean thrust not observable) and reported as such.

    .venv/bin/python benchmarks/estimate_measurements.py [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from towerwind.estimate import AeroSurface
from towerwind.estimate.pipeline import calibrate, estimate_record, score
from towerwind.estimate.tuning import tune_thrust_estimator
from towerwind.exceptions import ModelError
from towerwind.io import read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import DATA, GRIDS, KEYS, ROOT

TRAIN = "NREL5MW_U14_PRBS_s1403"
TESTS = ("NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402")
NOISE = {"TTDspFA": 1e-3, "YawBrTAxp": 0.08, "TwrBsMyt": 1e5}
METHODS = ("fused-dyn", "fused-ekf", "augmented", "rls")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "results" / "estimate_measurements.json"))
    ap.add_argument("--measurements", nargs="*", default=list(NOISE))
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    rec = {c: read_record(DATA / c / f"{c}.outb") for c in (TRAIN, *TESTS)}
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t)
    table = {}
    for meas in args.measurements:
        model = identify_tower(rec[TRAIN], output=meas, decimate=1, turbine="nrel-5mw")
        cal = calibrate(surf, rec[TRAIN], turbine=t, model=model, noise=NOISE, seed=1)
        tuned = {}
        for m, g in GRIDS.items():
            try:
                tuned[m] = tune_thrust_estimator(model, rec[TRAIN], method=m, grid=g, seed=1,
                                                 measurement_noise=NOISE[meas]).best
            except ModelError as e:
                tuned[m] = None
                print(f"{meas} {m}: {str(e)[:90]}...", flush=True)
        print(f"{meas}: n={model.A.shape[0]} tuned {tuned}", flush=True)
        for case in TESTS:
            ds = rec[case]
            meths = tuple(m for m in METHODS if m not in tuned or tuned[m] is not None)
            est = estimate_record(ds, turbine=t, model=model, methods=meths, surface=surf,
                                  calibration=cal, noise=NOISE, seed=0, measurement=meas,
                                  rls_kwargs=tuned.get("rls"),
                                  augmented_kwargs=tuned.get("augmented"))
            sc = score(est, ds, t_min=60.0)
            for m in METHODS:
                table[f"{case}|{meas}|{m}"] = sc.get(m, "mean not observable")
            table[f"{case}|-|hub_anemometer"] = sc["hub_anemometer"]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(table, indent=1, default=float))
    print("| record | measurement | method | " + " | ".join(KEYS) + " |")
    print("|" + "---|" * (len(KEYS) + 3))
    for k, r in table.items():
        case, meas, m = k.split("|")
        vals = ([f"{r[q]:.3f}" if q in r else "" for q in KEYS] if isinstance(r, dict)
                else [r] + [""] * (len(KEYS) - 1))
        print(f"| {case} | {meas} | {m} | " + " | ".join(vals) + " |")


if __name__ == "__main__":
    main()
