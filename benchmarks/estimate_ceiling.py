"""How much 0.1-0.5 Hz coherence with RtVAvgxh do the signals themselves carry?

The multiple coherence gamma^2_{u|x}(f) = S_ux S_xx^-1 S_xu / S_uu of the truth u =
RtVAvgxh with a set of signals x is the fraction of the truth's power at f that the
best linear (non-causal, perfectly calibrated) combination of those signals explains:
a ceiling for any estimator that is close to linear around the operating point.
It is computed per record (Welch, Hann, 20-s segments: 0.05 Hz resolution, about 59
half-overlapping segments after t >= 60 s) and averaged over 0.1-0.5 Hz. With p
signals and K segments the estimate is biased upward by roughly p/K (about 0.02 per
signal here), so the single-signal figures of the estimators (p = 1) are printed with
the same estimator for comparison.

Signal sets: the measured ones that the estimators use (TTDspFA with 1 mm noise,
RotSpeed, BldPitch1, GenTq), the same plus the accelerometer (YawBrTAxp with
0.08 m/s^2 noise), and the *true* aerodynamic thrust (and torque) with rotor speed and
pitch (what a perfect thrust estimate would give a linearised inverse).

    .venv/bin/python benchmarks/estimate_ceiling.py [--estimates DIR]

``--estimates DIR`` (NetCDF files written by ``towerwind estimate --out``, one per
record, named ``<case>.nc``) adds the estimators' own (p = 1) coherence.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.signal
import xarray as xr

from towerwind.estimate.tuning import add_sensor_noise
from towerwind.io import channel_si, read_record

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import DATA

CASES = ("NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402", "NREL5MW_U11_TIB_s1101",
         "NREL5MW_U14_PRBS_s1403")
NOISE = {"TTDspFA": 1e-3, "YawBrTAxp": 0.08}
SETS = {
    "measured: TTDspFA, RotSpeed, BldPitch1, GenTq": ("TTDspFA", "RotSpeed", "BldPitch1",
                                                      "GenTq"),
    "measured + YawBrTAxp": ("TTDspFA", "RotSpeed", "BldPitch1", "GenTq", "YawBrTAxp"),
    "true RtAeroFxh, RotSpeed, BldPitch1": ("RtAeroFxh", "RotSpeed", "BldPitch1"),
    "true RtAeroFxh, RtAeroMxh, RotSpeed, BldPitch1": ("RtAeroFxh", "RtAeroMxh", "RotSpeed",
                                                       "BldPitch1"),
    "hub anemometer Wind1VelX": ("Wind1VelX",),
}
T_MIN = 60.0
NPERSEG = 2000
BAND = (0.1, 0.5)


def multiple_coherence(u: np.ndarray, X: np.ndarray, dt: float) -> float:
    """Band mean of the multiple coherence of ``u`` with the columns of ``X``."""
    sig = [u - u.mean()] + [X[:, i] - X[:, i].mean() for i in range(X.shape[1])]
    p = len(sig)
    f = None
    S = {}
    for i in range(p):
        for j in range(i, p):
            f, S[i, j] = scipy.signal.csd(sig[i], sig[j], fs=1 / dt, nperseg=NPERSEG)
            S[j, i] = np.conj(S[i, j])
    band = np.nonzero((f >= BAND[0] - 1e-9) & (f <= BAND[1] + 1e-9))[0]
    g = []
    for k in band:
        M = np.array([[S[i, j][k] for j in range(p)] for i in range(p)])
        Sxu = M[1:, 0]
        g.append(float((np.conj(Sxu) @ np.linalg.solve(M[1:, 1:], Sxu)).real / M[0, 0].real))
    return float(np.mean(g))


def signals(ds: xr.Dataset, names: tuple[str, ...], seed: int) -> np.ndarray:
    """SI columns, sensor noise on the tower channels only (the protocol's)."""
    return add_sensor_noise(ds, list(names), seed=seed,
                            noise={ch: NOISE.get(ch, 0.0) for ch in names})


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--estimates", type=Path, default=None)
    args = ap.parse_args()
    rec = {c: read_record(DATA / c / f"{c}.outb") for c in CASES}
    print(f"multiple coherence with RtVAvgxh, {BAND[0]}-{BAND[1]} Hz, t >= {T_MIN:g} s, "
          f"{NPERSEG}-sample segments")
    print("| signals (p) | " + " | ".join(CASES) + " |")
    print("|---|" + "---|" * len(CASES))
    rows = dict(SETS)
    for label, names in rows.items():
        cells = []
        for c in CASES:
            ds = rec[c]
            k = ds["time"].values >= T_MIN
            dt = float(np.median(np.diff(ds["time"].values)))
            u = channel_si(ds, "RtVAvgxh")[k]
            cells.append(f"{multiple_coherence(u, signals(ds, names, seed=0)[k], dt):.3f}")
        print(f"| {label} ({len(names)}) | " + " | ".join(cells) + " |", flush=True)
    if args.estimates is None:
        return
    names = sorted({str(v) for c in CASES if (args.estimates / f"{c}.nc").exists()
                    for v in xr.open_dataset(args.estimates / f"{c}.nc").data_vars
                    if str(v).startswith("RtVAvgxh") and str(v).endswith("_est")})
    for name in names:
        cells = []
        for c in CASES:
            p = args.estimates / f"{c}.nc"
            ds = rec[c]
            k = ds["time"].values >= T_MIN
            dt = float(np.median(np.diff(ds["time"].values)))
            est = xr.open_dataset(p) if p.exists() else None
            if est is None or name not in est:
                cells.append("")
                continue
            u = channel_si(ds, "RtVAvgxh")[k]
            cells.append(f"{multiple_coherence(u, est[name].values[k, None], dt):.3f}")
        print(f"| estimate {name} (1) | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
