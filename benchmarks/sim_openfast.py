"""Compare towerwind.sim with the OpenFAST v5 reference runs; writes the docs/sim.md figures.

Runs the full 660-s turbulent cases NREL5MW_U14_TIB_s1401 and WP1.5MW_U14_TIB_s2401 on their
own TurbSim ``.bts`` field, the steady operating points of README section 2 and the parked
free decays, and writes

* ``docs/figures/sim_openfast_<turbine>.png`` (time series and spectra against OpenFAST),
* ``docs/figures/sim_openfast_stats.json`` (every number quoted in docs/sim.md).

Usage::

    .venv/bin/python benchmarks/sim_openfast.py [--duration 660] [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np
from scipy.signal import welch

from towerwind.io import read_record
from towerwind.sim import build_structure, modal_analysis, simulate, trim
from towerwind.sysid.modal import fit_free_decay
from towerwind.turbine import load_turbine
from towerwind.wind import read_bts

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "nrel-5mw": "NREL5MW_U14_TIB_s1401",
    "windpact-1.5mw": "WP1.5MW_U14_TIB_s2401",
}
STEADY = [  # README section 2: turbine, U, pitch deg, rpm, GenPwr kW, RtAeroFxh kN, TTDspFA m
    ("nrel-5mw", 11.0, 0.00, 11.828, 4250.0, 652.3, 0.3560),
    ("nrel-5mw", 14.0, 7.93, 12.100, 5000.0, 461.9, 0.2537),
    ("nrel-5mw", 18.0, 14.47, 12.100, 5000.0, 340.1, 0.1924),
    ("windpact-1.5mw", 14.0, 12.17, 20.463, 1500.0, 135.9, 0.1854),
    ("windpact-1.5mw", 18.0, 18.88, 20.463, 1500.0, 106.4, 0.1379),
]
FREE_DECAY = {"nrel-5mw": (0.3244, 0.00352, "NREL5MW_freedecay_parked"),
              "windpact-1.5mw": (0.4007, 0.01318, "WP1.5MW_freedecay_parked")}
CHANNELS = ["RtAeroFxh", "TTDspFA", "GenPwr", "RotSpeed", "BldPitch1", "TwrBsMyt", "YawBrTAxp",
            "OoPDefl1", "RtVAvgxh"]


PLUCKS = [  # README section 4: operating pluck, matrix pencil 3-30 s
    ("nrel-5mw", 11.0, 0.3409, 0.0597), ("nrel-5mw", 14.0, 0.3427, 0.0766),
    ("nrel-5mw", 18.0, 0.3408, 0.0838), ("windpact-1.5mw", 14.0, 0.3968, 0.0905),
    ("windpact-1.5mw", 18.0, 0.3945, 0.0842),
]


def _peak(f, p, lo, hi):
    m = (f >= lo) & (f <= hi)
    return float(f[m][np.argmax(p[m])])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=660.0)
    ap.add_argument("--data", type=Path, default=Path(os.environ.get(
        "TOWERWIND_SHARED_DATA", ROOT.parent / "shared" / "data")))
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    of = args.data / "openfast"
    args.out.mkdir(parents=True, exist_ok=True)
    stats: dict = {"steady": [], "free_decay": {}, "turbulent": {}, "modal": {}}

    for name, u, p, rpm, pw, thr, x in STEADY:
        ds = simulate(name, u, duration=60.0)
        s = ds.sel(time=slice(30, None))
        row = {"turbine": name, "U": u,
               "pitch_deg": [float(s.BldPitch1.mean()), p],
               "rpm": [float(s.RotSpeed.mean()), rpm],
               "GenPwr_kW": [float(s.GenPwr.mean()), pw],
               "RtAeroFxh_kN": [float(s.RtAeroFxh.mean()) / 1e3, thr],
               "TTDspFA_m": [float(s.TTDspFA.mean()), x]}
        op = trim(name, u)
        row["trim_pitch_deg"] = math.degrees(op.pitch)
        stats["steady"].append(row)
        print("steady", row)

    for name, (f_ref, z_ref, case) in FREE_DECAY.items():
        ref = read_record(of / "modal" / case / f"{case}.outb")
        x0 = float(ref.TTDspFA.values[0])
        ds = simulate(name, None, duration=60.0, parked=True, aerodynamics=False,
                      initial_conditions={"TTDspFA": x0})
        f, z = fit_free_decay(ds.time.values, ds.TTDspFA.values, f_ref)
        fr, zr = fit_free_decay(ref.time.values[:6001], ref.TTDspFA.values[:6001], f_ref)
        model = build_structure(load_turbine(name))
        modes = modal_analysis(model)
        stats["free_decay"][name] = {"sim": [f, z], "openfast_fit": [fr, zr],
                                     "openfast_readme": [f_ref, z_ref]}
        stats["modal"][name] = modes
        print("decay", name, stats["free_decay"][name])

    stats["pluck"] = []
    for name, u, f_ref, z_ref in PLUCKS:
        ds = simulate(name, u, duration=30.0, initial_conditions={"TTDspFA": 0.0})
        s = ds.sel(time=slice(3.0, 30.0))
        f, z = fit_free_decay(s.time.values, s.TTDspFA.values, f_ref)
        stats["pluck"].append({"turbine": name, "U": u, "sim": [f, z], "openfast": [f_ref, z_ref]})
        print("pluck", stats["pluck"][-1])

    for name, case in CASES.items():
        field = read_bts(of / case / f"{case}.bts")
        t0 = time.perf_counter()
        ds = simulate(name, field, duration=args.duration)
        wall = time.perf_counter() - t0
        ref = read_record(of / case / f"{case}.outb")
        a = ds.sel(time=slice(60.0, None))
        b = ref.sel(time=slice(60.0, float(a.time[-1]))).interp(time=a.time)
        st = {"wall_s": wall, "kernel_s": ds.attrs["kernel_wall_s"], "channels": {}}
        for k in CHANNELS:
            xs, xr = a[k].values, b[k].values
            st["channels"][k] = {"sim_mean": float(xs.mean()), "of_mean": float(xr.mean()),
                                 "sim_std": float(xs.std()), "of_std": float(xr.std()),
                                 "corr": float(np.corrcoef(xs, xr)[0, 1])}
        t = load_turbine(name)
        f1p = float(a.RotSpeed.mean()) / 60.0
        peaks = {}
        for k, (lo, hi) in {"TTDspFA": (0.25, 0.6), "RtAeroFxh": (2.5 * f1p, 3.5 * f1p),
                            "OoPDefl1": (0.5 * f1p, 1.5 * f1p)}.items():
            f, ps_ = welch(a[k].values - a[k].values.mean(), fs=100.0, nperseg=8192)
            _, pr_ = welch(b[k].values - b[k].values.mean(), fs=100.0, nperseg=8192)
            peaks[k] = [_peak(f, ps_, lo, hi), _peak(f, pr_, lo, hi)]
        st["peaks_hz"] = peaks
        stats["turbulent"][name] = st
        print(name, json.dumps(st, indent=1))

        fig, axes = plt.subplots(4, 2, figsize=(12, 11))
        for i, (k, scale, unit) in enumerate([("RtAeroFxh", 1e-3, "kN"), ("TTDspFA", 1, "m"),
                                              ("GenPwr", 1, "kW"), ("BldPitch1", 1, "deg")]):
            ax = axes[i, 0]
            ax.plot(b.time, b[k] * scale, lw=0.8, label="OpenFAST v5")
            ax.plot(a.time, a[k] * scale, lw=0.8, label="towerwind.sim", alpha=0.8)
            ax.set_xlim(300, 400)
            ax.set_ylabel(f"{k} ({unit})")
            ax = axes[i, 1]
            f, ps_ = welch(a[k].values, fs=100.0, nperseg=8192)
            _, pr_ = welch(b[k].values, fs=100.0, nperseg=8192)
            ax.loglog(f[1:], pr_[1:], lw=0.8, label="OpenFAST v5")
            ax.loglog(f[1:], ps_[1:], lw=0.8, label="towerwind.sim", alpha=0.8)
            ax.set_xlim(0.01, 10)
            for fx in (f1p, 3 * f1p):
                ax.axvline(fx, color="0.7", lw=0.5, ls="--")
        axes[0, 0].legend(loc="upper right")
        axes[-1, 0].set_xlabel("time (s)")
        axes[-1, 1].set_xlabel("frequency (Hz)")
        fig.suptitle(f"{t.name}: {case} (same TurbSim field), t >= 60 s; dashed: 1P, 3P")
        fig.tight_layout()
        fig.savefig(args.out / f"sim_openfast_{name}.png", dpi=110)
        plt.close(fig)

    (args.out / "sim_openfast_stats.json").write_text(json.dumps(stats, indent=1))
    print("wrote", args.out)


if __name__ == "__main__":
    main()
