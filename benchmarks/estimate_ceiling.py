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

A second table gives the floor of the thrust error (mean |F_hat - F| / mean |F|) on
every shared turbulent record: the steady BEM at the TRUE rotor-averaged wind, with
the thrust scale of the identification record of docs/estimate.md and with the
record's own best scale; and the part of RtAeroFxh above 1 Hz (the error of the truth
itself low-passed at 1 Hz, zero phase), which an estimator tracking the thrust below
the 3P and blade frequencies leaves.

A third table asks how much of the rest the tower channels could still explain, and how
much of that needs the future: the in-sample least-squares fit of RtAeroFxh minus the
calibrated BEM thrust at the TRUE wind on a 3-s FIR of the noisy deflection (1 mm) alone
and with the noisy accelerometer (0.08 m/s^2), either causal (taps 0 ... 3 s in the past)
or centred (+-1.5 s: a smoother that waits 1.5 s). Fitted on the record itself, so an
upper bound for a linear online correction (causal) and for a fixed-lag smoother
(centred).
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
from estimate_openfast import CASES as CASES_OF_PROTOCOL  # record -> calibration record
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




def _protocol_records():
    """(case, BEM surface, calibration record's thrust scale, record) per protocol pair."""
    from towerwind.estimate import AeroSurface
    from towerwind.estimate.inverse_aero import calibrate_scales
    from towerwind.turbine import load_turbine

    surfaces = {}
    for case, cal in CASES_OF_PROTOCOL.items():
        name = "nrel-5mw" if case.startswith("NREL") else "windpact-1.5mw"
        if name not in surfaces:
            t = load_turbine(name)
            surfaces[name] = (t, AeroSurface.from_turbine(t))
        t, surf = surfaces[name]
        k_cal = calibrate_scales(surf, read_record(DATA / cal / f"{cal}.outb"),
                                 turbine=t)["thrust_scale"]
        yield case, surf, k_cal, read_record(DATA / case / f"{case}.outb")


def thrust_floor() -> None:
    from towerwind.evaluate.metrics import thrust_mean_abs_error_percent

    print("\nthrust error floor (%), t >= 60 s")
    print("| record | BEM at true wind, calibration record's k_T | same, record's own k_T "
          "| RtAeroFxh content above 1 Hz |")
    print("|---|---|---|---|")
    for case, surf, k_cal, ds in _protocol_records():
        keep = ds["time"].values >= T_MIN
        dt = float(np.median(np.diff(ds["time"].values)))
        F = channel_si(ds, "RtAeroFxh")[keep]
        Fb = surf.thrust(channel_si(ds, "RtVAvgxh")[keep], channel_si(ds, "RotSpeed")[keep],
                         np.degrees(channel_si(ds, "BldPitch1"))[keep])
        k_own = float(np.dot(Fb, F) / np.dot(Fb, Fb))
        b, a = scipy.signal.butter(2, 1.0, fs=1.0 / dt)
        low = scipy.signal.filtfilt(b, a, F)
        print(f"| {case} | {thrust_mean_abs_error_percent(k_cal * Fb, F):.1f} | "
              f"{thrust_mean_abs_error_percent(k_own * Fb, F):.1f} | "
              f"{thrust_mean_abs_error_percent(low, F):.1f} |", flush=True)


def _fir(x: np.ndarray, taps: int, lead: int = 0) -> np.ndarray:
    """Columns x[k + lead - i], i = 0 ... taps - 1 (edges held)."""
    xp = np.concatenate([np.full(taps, x[0]), x, np.full(lead, x[-1])])
    n = x.size
    return np.column_stack([xp[taps + lead - i: taps + lead - i + n] for i in range(taps)])


def thrust_tower_bound() -> None:
    from towerwind.evaluate.metrics import thrust_mean_abs_error_percent

    taps = 300
    print("\nthrust error (%) of k_T F_BEM(true wind) + a linear FIR of the tower channels, "
          "fitted in-sample, t >= 60 s")
    print("| record | no FIR | causal, TTDspFA | causal, TTDspFA + YawBrTAxp "
          "| centred +-1.5 s, TTDspFA | centred, TTDspFA + YawBrTAxp |")
    print("|---|---|---|---|---|---|")
    for case, surf, k_cal, ds in _protocol_records():
        keep = ds["time"].values >= T_MIN
        F = channel_si(ds, "RtAeroFxh")
        Fb = k_cal * surf.thrust(channel_si(ds, "RtVAvgxh"), channel_si(ds, "RotSpeed"),
                                 np.degrees(channel_si(ds, "BldPitch1")))
        Y = add_sensor_noise(ds, ["TTDspFA", "YawBrTAxp"], seed=0, noise=NOISE)
        r = (F - Fb)[keep]
        cells = [f"{thrust_mean_abs_error_percent(Fb[keep], F[keep]):.1f}"]
        for lead in (0, taps // 2):
            for cols in ((0,), (0, 1)):
                X = np.hstack([_fir(Y[:, c], taps, lead) for c in cols])[keep]
                X = np.column_stack([X, np.ones(X.shape[0])])
                c, *_ = np.linalg.lstsq(X, r, rcond=None)
                cells.append(f"{thrust_mean_abs_error_percent(Fb[keep] + X @ c, F[keep]):.1f}")
        print(f"| {case} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
    thrust_floor()
    thrust_tower_bound()
