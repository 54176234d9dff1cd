"""What does the tower channel contribute to ``fused``? An ablation on the shared records.

``fused`` is an EKF on [rotor speed, tower states, wind, thrust bias] with the rotor
speed and the tower channel as measurements, followed by the calibrated corrections
(docs/estimate.md). This script runs the protocol of ``estimate_openfast.py``
(tower model identified and everything calibrated on the calibration record, 1 mm
deflection noise, t >= 60 s) three times per test record:

* ``tower``: the record's own TTDspFA (what the tables report);
* ``unrelated``: TTDspFA circularly shifted by 200 s, a tower signal with the right
  level and spectrum that says nothing about this stretch of wind;
* ``withheld``: no tower measurement at all (every tower sample a dropout: the filter
  predicts the tower states from the thrust, and the thrust correction sees no
  increments), i.e. the same filter and calibration on the rotor alone.

If the tower carried part of the wind estimate, ``unrelated`` and ``withheld`` would
be worse than ``tower`` in wind. It prints the wind RMSE, lag, 0.1-0.5 Hz coherence,
the error RMS per band and the thrust error.

    .venv/bin/python benchmarks/estimate_tower_contribution.py [--cases ...]

About 30 s on 2 cores.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

from towerwind.estimate import AeroSurface, FusedEstimator
from towerwind.estimate.pipeline import calibrate
from towerwind.estimate.tuning import add_sensor_noise
from towerwind.evaluate import band_error_rms
from towerwind.evaluate.metrics import thrust_metrics, wind_metrics
from towerwind.io import channel_si, read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import CASES, DATA, NOISE, TURBINE  # test record -> calibration

T_MIN = 60.0
SHIFT_S = 200.0
VARIANTS = ("tower", "unrelated", "withheld")


def fused_run(model, turbine, surf, cal, ds, y):
    """``fused`` (as ``towerwind estimate`` runs it) on ``ds`` with tower samples ``y``."""
    fe = FusedEstimator(model, turbine, surface=surf, thrust_scale=cal["thrust_scale"],
                        torque_scale=cal["torque_scale"],
                        correction=cal.get("dynamic_correction"),
                        thrust_correction=cal.get("thrust_correction")).fit(ds)
    out = fe.run(ds, measurements=y[:, None])
    return out["RtVAvgxh_fused_est"].values, out["RtAeroFxh_fused_est"].values


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    records, trained, turbines = {}, {}, {}

    def rec(c):
        if c not in records:
            records[c] = read_record(DATA / c / f"{c}.outb")
        return records[c]

    print(f"fused with the record's tower channel, an unrelated one (shifted {SHIFT_S:g} s) "
          f"and none, t >= {T_MIN:g} s")
    print("| record (calibrated on) | tower channel | wind RMSE m/s | lag s | coh 0.1-0.5 Hz "
          "| error RMS per band 0-0.02 / 0.02-0.1 / 0.1-0.5 / 0.5-1 / >1 Hz | thrust error % |")
    print("|---|---|---|---|---|---|---|")
    for case in args.cases:
        cal_case = CASES[case]
        tname = TURBINE[case.split("_")[0]]
        if tname not in turbines:
            t = load_turbine(tname)
            turbines[tname] = (t, AeroSurface.from_turbine(t))
        t, surf = turbines[tname]
        if cal_case not in trained:
            model = identify_tower(rec(cal_case), output="TTDspFA", decimate=1, turbine=tname)
            trained[cal_case] = (model, calibrate(surf, rec(cal_case), turbine=t, model=model,
                                                  noise=NOISE, seed=1))
        model, cal = trained[cal_case]
        ds = rec(case)
        dt = float(np.median(np.diff(ds["time"].values)))
        keep = ds["time"].values >= T_MIN
        y = add_sensor_noise(ds, ["TTDspFA"], seed=0, noise=NOISE)[:, 0]
        ys = {"tower": y, "unrelated": np.roll(y, int(round(SHIFT_S / dt))),
              "withheld": np.full_like(y, np.nan)}
        Ut, Ft = channel_si(ds, "RtVAvgxh"), channel_si(ds, "RtAeroFxh")
        for v in VARIANTS:
            U, F = fused_run(model, t, surf, cal, ds, ys[v])
            w = wind_metrics(U[keep], Ut[keep], dt)
            bands = band_error_rms(U[keep], Ut[keep], dt)
            th = thrust_metrics(F[keep], Ft[keep])["thrust_mean_abs_error_percent"]
            print(f"| {case} ({cal_case}) | {v} | {w['wind_rmse_mps']:.3f} | "
                  f"{w['wind_lag_s']:+.3f} | {w['coherence_mid']:.3f} | "
                  + " / ".join(f"{bands[k]:.3f}" for k in bands if k != "total")
                  + f" | {th:.2f} |", flush=True)


if __name__ == "__main__":
    main()
