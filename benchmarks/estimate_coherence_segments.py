"""How much the band coherence depends on the Welch segment length.

The issue's bar quotes coherences without their Welch settings. This prints the band
means (0.02-0.1 Hz / 0.1-0.5 Hz) of the magnitude-squared coherence with RtVAvgxh for
the hub anemometer (Wind1VelX: no estimator involved, so it pins down the metric),
ROSCO's compiled EKF (when the ``rosco`` package imports) and towerwind's best method
(``fused``: model and calibration from NREL5MW_U14_PRBS_s1403, 1 mm noise), t >= 60 s,
Hann window, 50 % overlap (:func:`towerwind.evaluate.metrics.band_coherence` with its
``nperseg``), with 20-, 50-, 81.92- and 100-s segments. Its default is 100 s for the low
band and 20 s for the mid band (two bins below the band's lower edge). Fewer, longer segments read
higher (the estimate's upward bias is about 1/number of segments).

    .venv/bin/python benchmarks/estimate_coherence_segments.py   # about 6 min with ROSCO
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from towerwind.estimate import AeroSurface
from towerwind.estimate.pipeline import calibrate, estimate_record
from towerwind.evaluate.metrics import band_coherence
from towerwind.io import channel_si, read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import DATA, NOISE, rosco_ekf

CASES = ("NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402", "NREL5MW_U11_TIB_s1101")
SEGMENTS_S = (20.0, 50.0, 81.92, 100.0)
BANDS = ((0.02, 0.1), (0.1, 0.5))


def band_means(est: np.ndarray, true: np.ndarray, dt: float, seg_s: float) -> list[float]:
    n = int(round(seg_s / dt))
    return [band_coherence(est, true, dt, lo, hi, nperseg=n) for lo, hi in BANDS]


def main() -> None:
    warnings.simplefilter("ignore")
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t)
    train = read_record(DATA / "NREL5MW_U14_PRBS_s1403" / "NREL5MW_U14_PRBS_s1403.outb")
    model = identify_tower(train, output="TTDspFA", decimate=1, turbine=t.name)
    cal = calibrate(surf, train, turbine=t, model=model, noise=NOISE, seed=1)
    print("coherence with RtVAvgxh, 0.02-0.1 / 0.1-0.5 Hz, per Welch segment length")
    print("| record | signal | " + " | ".join(f"{s:g} s" for s in SEGMENTS_S) + " |")
    print("|---|---|" + "---|" * len(SEGMENTS_S))
    for case in CASES:
        ds = read_record(DATA / case / f"{case}.outb")
        keep = ds["time"].values >= 60.0
        truth = channel_si(ds, "RtVAvgxh")[keep]
        est = estimate_record(ds, turbine=t, model=model, methods=("fused",), surface=surf,
                              calibration=cal, noise=NOISE, seed=0)
        signals = {"hub anemometer": channel_si(ds, "Wind1VelX")[keep],
                   "towerwind fused": est["RtVAvgxh_fused_est"].values[keep]}
        try:
            signals["ROSCO EKF (compiled)"] = rosco_ekf(ds)[keep]
        except ImportError as exc:
            print(f"ROSCO not run: {exc}")
        for name, sig in signals.items():
            cells = [" / ".join(f"{v:.3f}" for v in band_means(sig, truth, 0.01, s))
                     for s in SEGMENTS_S]
            print(f"| {case} | {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
