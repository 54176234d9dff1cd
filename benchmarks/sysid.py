"""Speed, memory and accuracy of towerwind.sysid against peers measured in the same run.

Synthetic truth: the issue-#4 two-mode tower (0.40 Hz / 2.70 Hz, zeta 0.03, 100 Hz, 1 %
output noise, broadband thrust + random binary perturbation) at 1e4, 1e5, 1e6 samples.
Peers (optional, if installed): SIPPY (``sippy-unipi``, N4SID with f = p = 20 and 50) and
``nfoursid`` (PO-MOESP; its memory grows as N^2, so it runs only where it fits).
``--openfast`` adds the OpenFAST references: N4SID vs PBSID vs one-mode OE, modal values
against the parked/operating truth and simulated VAF on other records, with the thrust
alone and with the rotor tilt moment (from ``RootMyc1..3`` and ``Azimuth``) as 2nd input.

Usage::

    python benchmarks/sysid.py [--sizes 1e4,1e5,1e6] [--peers] [--openfast] [--json out.json]

BLAS runs single-threaded for everybody (``OPENBLAS_NUM_THREADS=1`` unless set): the dense
problems are small and threads only thrash on the shared 2-core machine.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import time
import tracemalloc
import warnings
from functools import partial
from pathlib import Path

import numpy as np

from towerwind.sysid import (
    TILT_INPUT,
    fit_one_mode_oe,
    identify_n4sid,
    identify_pbsid,
    identify_tower,
    resample_to,
    tower_signals,
)
from towerwind.sysid.modal import modes_of
from towerwind.sysid.synthetic import two_mode_tower_data

TWO_INPUTS = ["RtAeroFxh", TILT_INPUT]
TRUE_F = (0.40, 2.70)
TRUE_Z = (0.03, 0.03)


def measured(fn):
    """(result, seconds, peak MiB of Python/NumPy allocations) of one call."""
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    sec = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return out, sec, peak


def errors(a, b, c, dt):
    md = [d for d in modes_of(a, b, c, dt) if d["damping_ratio"] < 0.5]
    md = sorted(md, key=lambda d: d["frequency_hz"])
    if len(md) < 2:
        return None
    e = []
    for d, f, z in zip(md[:2], TRUE_F, TRUE_Z, strict=True):
        e.append((100 * (d["frequency_hz"] / f - 1), 100 * (d["damping_ratio"] / z - 1)))
    return e


def fmt_err(e):
    if e is None:
        return "modes not found"
    return "  ".join(f"f {ef:+.3f}% zeta {ez:+.1f}%" for ef, ez in e)


def run_synthetic(sizes, peers):
    rows = []
    for n in sizes:
        u, y, truth = two_mode_tower_data(n, seed=2024)
        dt = truth["dt"]
        cases = [
            ("towerwind n4sid auto", partial(identify_n4sid, u, y, dt)),
            ("towerwind n4sid n=4", partial(identify_n4sid, u, y, dt, order=4)),
            ("towerwind pbsid auto", partial(identify_pbsid, u, y, dt)),
        ]
        if n <= 100_000:
            cases.append(("towerwind n4sid n=4 qr", partial(identify_n4sid, u, y, dt, order=4,
                                                            factorization="qr")))
        for name, fn in cases:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m, sec, peak = measured(fn)
            rows.append({"n": n, "method": name, "seconds": sec, "peak_mib": peak,
                         "order": m.order, "horizon": m.meta["settings"]["horizon"],
                         "errors": errors(m.A, m.B, m.C, m.dt)})
            print(f"N={n:>8} {name:<26} {sec:7.2f} s {peak:8.1f} MiB  order {m.order} "
                  f"h {m.meta['settings']['horizon']:>3}  {fmt_err(rows[-1]['errors'])}",
                  flush=True)
        if peers:
            rows += run_peers(u, y, dt, n)
    return rows


def run_peers(u, y, dt, n):
    rows = []
    try:
        from sippy_unipi import system_identification
    except ImportError:
        system_identification = None
    if system_identification is not None:
        for h in (20, 50):
            if n >= 1_000_000 and h == 50:
                continue  # 94 s / 5.9 GB measured before; skip by default
            def fn(h=h):
                return system_identification(y, u, "N4SID", SS_fixed_order=4, SS_f=h, SS_p=h,
                                             tsample=dt)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m, sec, peak = measured(fn)
            e = errors(np.asarray(m.A), np.asarray(m.B), np.asarray(m.C), dt)
            rows.append({"n": n, "method": f"SIPPY N4SID f=p={h}", "seconds": sec,
                         "peak_mib": peak, "order": 4, "horizon": h, "errors": e})
            print(f"N={n:>8} {'SIPPY N4SID f=p=' + str(h):<26} {sec:7.2f} s {peak:8.1f} MiB"
                  f"  order 4 h {h:>3}  {fmt_err(e)}", flush=True)
    try:
        import pandas as pd
        from nfoursid.nfoursid import NFourSID
    except ImportError:
        NFourSID = None
    if NFourSID is not None and n <= 10_000:
        def fn2():
            df = pd.DataFrame({"u": u, "y": y})
            sid = NFourSID(df, output_columns=["y"], input_columns=["u"], num_block_rows=50)
            sid.subspace_identification()
            return sid.system_identification(rank=4)[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ss, sec, peak = measured(fn2)
        e = errors(ss.a, ss.b, ss.c, dt)
        rows.append({"n": n, "method": "nfoursid h=50", "seconds": sec, "peak_mib": peak,
                     "order": 4, "horizon": 50, "errors": e})
        print(f"N={n:>8} {'nfoursid h=50':<26} {sec:7.2f} s {peak:8.1f} MiB  order 4 h  50  "
              f"{fmt_err(e)}", flush=True)
    return rows


def exponent(rows, method):
    pts = sorted((r["n"], r["seconds"]) for r in rows if r["method"] == method)
    if len(pts) < 2:
        return None
    n = np.log([p[0] for p in pts[-2:]])
    t = np.log([p[1] for p in pts[-2:]])
    return float((t[1] - t[0]) / (n[1] - n[0]))


OPENFAST = {
    "NREL 5MW land-based": ("NREL5MW_U14_PRBS_s1403",
                            ["NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402",
                             "NREL5MW_U11_TIB_s1101"], "U14"),
    "WindPACT 1.5MW": ("WP1.5MW_U18_PRBS_s2803",
                       ["WP1.5MW_U14_TIB_s2401", "WP1.5MW_U25_TI12_s2501"], "U18"),
}


def run_openfast(root: Path, decimate: int):
    from towerwind.io import read_record

    truth = json.loads((root / "modal" / "modal_summary.json").read_text())
    out = []
    for turbine, (train, vals, op) in OPENFAST.items():
        chans = ["RtAeroFxh", "TTDspFA", "RootMyc1", "RootMyc2", "RootMyc3", "Azimuth"]
        rec = read_record(root / train / f"{train}.outb", channels=chans)
        u, y, dt, _ = tower_signals(rec)
        sig, sig2 = {}, {}
        for v in vals:
            r = read_record(root / v / f"{v}.outb", channels=chans)
            uv, yv, dtv, _ = tower_signals(r)
            sig[v] = (resample_to(uv, dtv, dt * decimate), resample_to(yv, dtv, dt * decimate))
            uv2, _, _, _ = tower_signals(r, input=TWO_INPUTS)
            sig2[v] = (resample_to(uv2, dtv, dt * decimate), sig[v][1])
        parked = truth[turbine]["free_decay_parked_no_aero"]["FA1"]
        oper = truth[turbine]["operating_pluck_steady_wind_controller_on"][op]
        print(f"\n{turbine}: identified on {train}, truth parked {parked['matrix_pencil_fn_Hz']} "
              f"Hz / zeta {parked['matrix_pencil_zeta']}, operating {op} "
              f"{oper['matrix_pencil_fn_Hz']} Hz / zeta {oper['matrix_pencil_zeta']}")
        models = {}
        tw = partial(identify_tower, rec, decimate=decimate)
        for name, fn in [
            ("n4sid (open loop), D free", partial(tw, method="n4sid", feedthrough=True)),
            ("n4sid (open loop), D = 0", partial(tw, method="n4sid")),
            ("n4sid n=2", partial(tw, method="n4sid", order=2)),
            ("pbsid, D free", partial(tw, method="pbsid", feedthrough=True)),
            ("pbsid, D = 0 (default)", tw),
            ("pbsid n=2", partial(tw, order=2)),
            ("pbsid, thrust + tilt moment", partial(tw, input=TWO_INPUTS)),
            ("one-mode OE", partial(fit_one_mode_oe, u, y, dt, decimate=decimate)),
        ]:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m, sec, _ = measured(fn)
            models[name] = m
            fa = max(m.modes(), key=lambda d: d["participation"])
            v = {k: float(m.vaf(*s)) for k, s in (sig2 if m.n_inputs == 2 else sig).items()}
            out.append({"turbine": turbine, "method": name, "order": m.order,
                        "frequency_hz": fa["frequency_hz"], "damping_ratio": fa["damping_ratio"],
                        "vaf_validation_percent": v, "seconds": sec})
            print(f"  {name:<27} n={m.order:<2} FA1 {fa['frequency_hz']:.4f} Hz zeta "
                  f"{fa['damping_ratio']:.4f}  VAF " + "  ".join(
                      f"{k.split('_', 1)[1]} {x:5.1f}" for k, x in v.items())
                  + f"  ({sec:.1f} s)", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,1e5,1e6")
    ap.add_argument("--peers", action="store_true", help="also run SIPPY and nfoursid")
    ap.add_argument("--openfast", action="store_true")
    ap.add_argument("--openfast-dir", default=str(Path(__file__).resolve().parents[2]
                                                  / "shared" / "data" / "openfast"))
    ap.add_argument("--decimate", type=int, default=5)
    ap.add_argument("--json", default=None, help="write all figures to this JSON file")
    args = ap.parse_args()
    sizes = [int(float(s)) for s in args.sizes.split(",") if s]
    report: dict = {"blas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}
    identify_n4sid(*two_mode_tower_data(3000, seed=0)[:2], 0.01)  # numba compile (cached)
    rows = run_synthetic(sizes, args.peers)
    report["synthetic"] = rows
    print()
    for meth in ("towerwind n4sid auto", "towerwind n4sid n=4", "towerwind pbsid auto"):
        ex = exponent(rows, meth)
        if ex is not None:
            print(f"cost exponent (time ~ N^p) of {meth}: p = {ex:.2f} between the two largest N")
            report[f"exponent {meth}"] = ex
    for n in sizes:
        ours = [r for r in rows if r["n"] == n and r["method"] == "towerwind n4sid n=4"]
        peer = [r for r in rows if r["n"] == n and r["method"].startswith("SIPPY")]
        for p in peer:
            if ours:
                print(f"N={n}: SIPPY {p['method'][-6:]} / towerwind n4sid n=4 time ratio "
                      f"{p['seconds'] / ours[0]['seconds']:.1f}, memory ratio "
                      f"{p['peak_mib'] / max(ours[0]['peak_mib'], 1e-9):.1f}")
    if args.openfast:
        report["openfast"] = run_openfast(Path(args.openfast_dir), args.decimate)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2, default=float))


if __name__ == "__main__":
    main()
