"""Benchmark of towerwind.wind.generate_field against peer turbulence generators.

Case (issue #3): 16 x 16 grid over 145 m around a 90 m hub, 1000 s, (u, v, w) at 20 Hz (and
10 Hz), 14 m/s, TI 16 %, IEC Kaimal + IEC coherence. Every generator runs in its own
subprocess so the peak resident memory (ru_maxrss, includes the interpreter and imports) is its
own. Peers run when installed: hipersim's Mann box (``pip install hipersim``) and, with
``--pyconturb``, PyConTurb (``pip install pyconturb``, IEC Kaimal/coherence, ``nf_chunk=200``;
stopped after ``--timeout`` s). towerwind runs with both factorisations. TurbSim is not run here;
its CPU time for the (smaller, 15 x 15, 671 s) reference fields is quoted from
``shared/data/openfast/README.md``.

After the timings the script checks the 20 Hz field statistically (TI, band PSD vs Kaimal,
neighbour coherence vs IEC) and, when the shared data is present, compares the same estimators
on TurbSim's field of NREL5MW_U14_TIB_s1401.

Usage::

    python benchmarks/wind.py              # ours + hipersim peers (when installed) + statistics
    python benchmarks/wind.py --pyconturb  # also PyConTurb (slow)
    python benchmarks/wind.py --no-peers
    python benchmarks/wind.py --quick    # 20 Hz only, ours only, no statistics
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

CASE = dict(mean_wind_speed=14.0, hub_height=90.0, grid_width=145.0, ny=16, duration=1000.0,
            turbulence_intensity=0.16)
ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("TOWERWIND_SHARED_DATA", ROOT.parent / "shared" / "data"))


def _run_ours(fs: float, model: str = "kaimal", factorization: str = "auto") -> dict:
    from towerwind.wind import generate_field

    t = time.perf_counter()
    ds = generate_field(**CASE, dt=1.0 / fs, seed=1, model=model, factorization=factorization)
    out = {"seconds": time.perf_counter() - t, "shape": list(ds.u.shape)}
    if model == "kaimal":
        out["n_cholesky"] = ds.attrs["n_cholesky"]
        out["n_frequencies"] = ds.sizes["time"] // 2 + 1
    return out


def _run_pyconturb(fs: float) -> dict:
    from pyconturb import gen_spat_grid, gen_turb

    y = np.linspace(-72.5, 72.5, 16)
    z = 90.0 + y
    spat_df = gen_spat_grid(y, z)
    sigma = CASE["turbulence_intensity"] * CASE["mean_wind_speed"]

    def sig_func(spat_df, **kwargs):
        k = spat_df.loc[["k"]].values.astype(int).squeeze()
        return sigma * (1.0 * (k == 0) + 0.8 * (k == 1) + 0.5 * (k == 2))

    t = time.perf_counter()
    df = gen_turb(spat_df, T=CASE["duration"], nt=int(CASE["duration"] * fs), u_ref=14.0,
                  z_ref=90.0, sig_func=sig_func, seed=1, nf_chunk=200)
    return {"seconds": time.perf_counter() - t, "shape": list(df.shape)}


def _run_hipersim(fs: float) -> dict:
    from hipersim import MannTurbulenceField

    nt = int(CASE["duration"] * fs)
    t = time.perf_counter()
    box = MannTurbulenceField.generate(alphaepsilon=1.0, L=33.6, Gamma=3.9, Nxyz=(nt, 16, 16),
                                       dxyz=(14.0 / fs, 145.0 / 15, 145.0 / 15), seed=1)
    box.scale_TI(TI=0.16, U=14.0)
    return {"seconds": time.perf_counter() - t, "shape": list(np.shape(box.uvw))}


RUNNERS = {
    "towerwind kaimal": lambda fs: _run_ours(fs),
    "towerwind kaimal (cholesky)": lambda fs: _run_ours(fs, factorization="cholesky"),
    "towerwind mann (hipersim)": lambda fs: _run_ours(fs, "mann"),
    "pyconturb nf_chunk=200": _run_pyconturb,
    "hipersim mann": _run_hipersim,
}
NEEDS = {"towerwind mann (hipersim)": "hipersim", "pyconturb nf_chunk=200": "pyconturb",
         "hipersim mann": "hipersim"}


def _cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _child(name: str, fs: float) -> None:
    # Imports first, so the CPU time below is the generation's (its threads included).
    for mod in ("towerwind.wind", "hipersim", "pyconturb"):
        if importlib.util.find_spec(mod.split(".")[0]) is not None:
            __import__(mod)
    cpu0 = _cpu_seconds()
    out = RUNNERS[name](fs)
    out["cpu_seconds"] = _cpu_seconds() - cpu0
    out["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps(out))


def _measure(name: str, fs: float, timeout: float) -> dict | None:
    mod = NEEDS.get(name)
    if mod and importlib.util.find_spec(mod) is None:
        return None
    try:
        proc = subprocess.run([sys.executable, __file__, "--child", name, "--fs", str(fs)],
                              capture_output=True, text=True, check=False, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"seconds": float("inf"), "maxrss_mb": float("nan"), "timeout": timeout}
    if proc.returncode != 0:
        print(f"  {name}: failed: {proc.stderr.strip().splitlines()[-1:]}")
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _band_stats(u: np.ndarray, dt: float, sigma: float, length: float, v: float, lc: float,
                spacing: float) -> dict:
    from towerwind.wind import iec_coherence, kaimal_spectrum

    nt = u.shape[0]
    x = np.fft.rfft(u - u.mean(axis=0), axis=0)
    f = np.fft.rfftfreq(nt, dt)
    df = f[1]
    s = kaimal_spectrum(f, sigma, length, v)
    psd = 2.0 * np.abs(x) ** 2 / (nt**2 * df)
    out = {}
    for lo, hi in ((0.01, 0.1), (0.1, 0.3), (0.3, 1.0)):
        b = (f >= lo) & (f < hi)
        ratio = float((psd[b] / s[b, None, None]).mean())
        xi, xj = x[b, :-1, :], x[b, 1:, :]
        coh = np.real(xi * np.conj(xj)).sum(0) / np.sqrt(
            (np.abs(xi) ** 2).sum(0) * (np.abs(xj) ** 2).sum(0))
        # The band estimate sums cross-spectra, i.e. weights each bin by its PSD: so does the
        # reference.
        iec = float(np.sum(s[b] * iec_coherence(f[b], spacing, v, lc)) / np.sum(s[b]))
        out[f"{lo}-{hi} Hz"] = (ratio, float(coh.mean()), iec)
    return out


def _statistics() -> None:
    from towerwind.wind import generate_field, read_bts

    print("\nStatistics of the 20 Hz towerwind field (seed 1):")
    ds = generate_field(**CASE, dt=0.05, seed=1)
    a = ds.attrs
    nt = ds.sizes["time"]
    f = np.fft.rfftfreq(nt, 0.05)
    from towerwind.wind import kaimal_spectrum

    expected = np.sum(kaimal_spectrum(f[1:-1], a["sigma_u"], a["length_scale_u"], 14.0)) * f[1]
    var = ds.u.var("time").values
    print(f"  requested TI {a['turbulence_intensity']:.4f}; realised grid-mean TI "
          f"{np.sqrt(var.mean()) / 14.0:.4f}; expected from the resolved spectrum "
          f"{np.sqrt(expected) / 14.0:.4f} (the record cannot hold variance below 1/T)")
    print(f"  sigma_v/sigma_u {ds.v.std('time').mean() / ds.u.std('time').mean():.3f} (IEC 0.8), "
          f"sigma_w/sigma_u {ds.w.std('time').mean() / ds.u.std('time').mean():.3f} (IEC 0.5)")
    spacing = float(ds.y[1] - ds.y[0])
    ours = _band_stats(ds.u.values.astype(float), 0.05, a["sigma_u"], a["length_scale_u"], 14.0,
                       a["coherence_scale"], spacing)
    print(f"  band: PSD/Kaimal, neighbour co-coherence (dy = {spacing:.2f} m) vs IEC "
          "(PSD-weighted band mean)")
    for band, (r, c, iec) in ours.items():
        print(f"    {band:>12}: PSD ratio {r:.3f}; coherence {c:.3f} vs IEC {iec:.3f}")
    bts = SHARED / "openfast" / "NREL5MW_U14_TIB_s1401" / "NREL5MW_U14_TIB_s1401.bts"
    if bts.is_file():
        ts = read_bts(bts)
        sigma = 0.14 * (0.75 * 14.0 + 5.6)
        sp = float(ts.y[1] - ts.y[0])
        ref = _band_stats(ts.u.values.astype(float), 0.05, sigma, 340.2, 14.0, 340.2, sp)
        cpu0 = _cpu_seconds()
        mine = generate_field(mean_wind_speed=14.0, hub_height=90.0, grid_width=145.0, ny=15,
                              duration=672.0, dt=0.05, turbulence_class="B", seed=2)
        cpu_15 = _cpu_seconds() - cpu0
        ours15 = _band_stats(mine.u.values.astype(float), 0.05, sigma, 340.2, 14.0, 340.2, sp)
        print(f"  TurbSim's case (15 x 15, 672 s, 20 Hz, class B) with towerwind: "
              f"{mine.attrs['generation_s']:.2f} s wall, {cpu_15:.2f} s CPU; TurbSim 26.0-30.4 "
              "CPU s for its 14 m/s cases (README)")
        print(f"  same estimators, TurbSim NREL5MW_U14_TIB_s1401 vs towerwind (15 x 15, 672 s, "
              f"class B, dy = {sp:.2f} m):")
        for band in ref:
            (rt, ct, iec), (ro, co, _) = ref[band], ours15[band]
            print(f"    {band:>12}: PSD ratio TurbSim {rt:.3f} / ours {ro:.3f}; coherence "
                  f"TurbSim {ct:.3f} / ours {co:.3f} (IEC {iec:.3f})")
        for comp in "vw":
            print(f"    grid-mean std {comp}: TurbSim {float(ts[comp].std('time').mean()):.4f}, "
                  f"ours {float(mine[comp].std('time').mean()):.4f} m/s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--fs", type=float, default=20.0, help=argparse.SUPPRESS)
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--pyconturb", action="store_true",
                    help="also time PyConTurb (slow: > 600 s at 10 Hz on this loaded machine)")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per generator run")
    args = ap.parse_args()
    if args.child:
        _child(args.child, args.fs)
        return
    print(f"16 x 16 grid, {CASE['duration']:.0f} s, u v w, 14 m/s, TI 16 %; "
          f"{os.cpu_count()} CPUs (shared: timings are noisy)")
    names = ["towerwind kaimal"]
    if not (args.no_peers or args.quick):
        names += ["towerwind kaimal (cholesky)", "towerwind mann (hipersim)", "hipersim mann"]
        if args.pyconturb:
            names.append("pyconturb nf_chunk=200")
    for fs in (20.0,) if args.quick else (20.0, 10.0):
        results = {}
        for name in names:
            r = _measure(name, fs, args.timeout)
            if r is None:
                print(f"  {fs:4.0f} Hz {name:28s} not installed / failed")
                continue
            if "timeout" in r:
                print(f"  {fs:4.0f} Hz {name:28s} > {r['timeout']:.0f} s (stopped)", flush=True)
                continue
            results[name] = r
            extra = ""
            if "n_cholesky" in r:
                extra = f"  ({r['n_cholesky']} of {r['n_frequencies']} frequencies factorised)"
            print(f"  {fs:4.0f} Hz {name:28s} {r['seconds']:7.2f} s wall {r['cpu_seconds']:7.2f} s "
                  f"CPU  peak RSS {r['maxrss_mb']:6.0f} MB{extra}", flush=True)
        base = results.get("towerwind kaimal")
        if base:
            for name, r in results.items():
                if name != "towerwind kaimal":
                    ratio = r["seconds"] / base["seconds"]
                    cpu = r["cpu_seconds"] / base["cpu_seconds"]
                    print(f"       {name} / towerwind kaimal = {ratio:.2f}x wall, {cpu:.2f}x CPU")
    print("  TurbSim (not run; README): 13.2-30.4 CPU s for 15 x 15 x 13428 steps at 20 Hz")
    if not args.quick:
        _statistics()


if __name__ == "__main__":
    main()
