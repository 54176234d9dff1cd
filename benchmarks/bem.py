"""Speed of the steady BEM (towerwind.aero) against its peers, measured in the same run.

Run:  .venv/bin/python benchmarks/bem.py [--repeat 7]

Prints timings (min and median of repeats, after warm-up) for
* the 40 x 40 (lambda, beta) C_T/C_P surface on the 15-element WindPACT blade:
  numba kernel threaded/serial, the xarray API, the NumPy/SciPy twin (estimated
  from a subset) and CCBlade (wisdem) if importable;
* one operating point: kernel, xarray API, CCBlade;
* the simulator-style per-element call: 3 blades x 15 elements from a user
  @njit loop;
and, when CCBlade is present, the agreement with CCBlade fed the same linear
polars (a correctness check of the solver, not a timing).
Targets (docs/aero.md): surface <= 0.05 s, single point <= 0.1 ms.
"""

from __future__ import annotations

import argparse
import math
import os
import time
import warnings

import numpy as np
from numba import njit

from towerwind.aero import _kernels as K
from towerwind.aero import (
    coefficient_surface,
    effective_airfoils,
    pack_rotor,
    rotor_loads,
    solve_bem,
)
from towerwind.aero._twin import rotor_loads_twin
from towerwind.turbine import load_turbine


def timeit(fn, repeat: int, number: int = 1) -> tuple[float, float]:
    """(min, median) seconds per call over ``repeat`` rounds of ``number`` calls."""
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return min(out), float(np.median(out))


@njit(cache=True)
def _rotor_step(packed, vx, omega, azimuths, pitch):
    thrust = 0.0
    torque = 0.0
    for b in range(azimuths.size):
        for i in range(packed.r.size):
            vt = omega * packed.r[i] + 0.5 * math.cos(azimuths[b])
            fn, ft, a, ap, phi, alpha, conv = K.element_loads_packed(packed, vx, vt, pitch, i)
            thrust += fn * packed.dr[i]
            torque += ft * packed.r[i] * packed.dr[i]
    return thrust, torque


@njit(cache=True)
def _many_steps(packed, n, vx, omega, azimuths, pitch):
    s = 0.0
    for k in range(n):
        t, q = _rotor_step(packed, vx + 1e-3 * (k % 7), omega, azimuths, pitch)
        s += t
    return s


def _ccblade(turbine, linear_polars: bool):
    from scipy.interpolate import RectBivariateSpline
    from wisdem.ccblade.ccblade import CCAirfoil, CCBlade

    r = turbine.rotor
    afs = []
    # the polars towerwind's kernel holds (with UA constants: their steady state)
    for af in effective_airfoils(turbine):
        c = CCAirfoil(af.alpha_deg, [1e6], af.cl, af.cd, np.zeros_like(af.cl))
        if linear_polars:
            a = np.radians(af.alpha_deg)
            re = [1e1, 1e15]
            c.cl_spline = RectBivariateSpline(a, re, np.c_[af.cl, af.cl], kx=1, ky=1, s=0)
            c.cd_spline = RectBivariateSpline(a, re, np.c_[af.cd, af.cd], kx=1, ky=1, s=0)
        afs.append(c)
    return CCBlade(r.radius, r.chord, r.twist_deg, [afs[i] for i in r.airfoil_id],
                   r.hub_radius, r.tip_radius, r.n_blades, turbine.air_density, 1.81e-5,
                   0.0, 0.0, 0.0, 0, derivatives=False, tiploss=True, hubloss=True,
                   wakerotation=True, usecd=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    rep = args.repeat
    warnings.simplefilter("ignore")

    t = load_turbine("windpact-1.5mw")
    p = pack_rotor(t)
    lam = np.linspace(2, 14, 40)
    beta = np.linspace(-2, 30, 40)
    L, B = np.meshgrid(lam, beta, indexing="ij")
    u = 10.0
    om = L * u / t.rotor.tip_radius
    Br = np.radians(B)
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
          "(timings are noisy when others run)")
    print(f"\n40 x 40 surface, {p.r.size} elements ({L.size * p.r.size} element solves)")
    res = {}
    res["kernel threaded"] = timeit(lambda: solve_bem(p, u, om, Br, parallel=True), rep)
    res["kernel serial"] = timeit(lambda: solve_bem(p, u, om, Br, parallel=False), rep)
    res["coefficient_surface (xarray)"] = timeit(lambda: coefficient_surface(t, lam, beta), rep)
    sub = [(i, j) for i in range(0, 40, 8) for j in range(0, 40, 8)]
    t0 = time.perf_counter()
    for i, j in sub:
        rotor_loads_twin(p, u, om[i, j], Br[i, j])
    twin = (time.perf_counter() - t0) / len(sub) * L.size
    res["NumPy/SciPy twin (from 25 pts)"] = (twin, twin)
    have_cc = True
    try:
        cc = _ccblade(t, linear_polars=False)
        rpm = (om * 30 / math.pi).ravel()
        res["CCBlade (wisdem)"] = timeit(
            lambda: cc.evaluate(np.full(L.size, u), rpm, B.ravel(), coefficients=True),
            max(2, rep // 3))
    except ImportError:
        have_cc = False
    base = res["kernel threaded"][0]
    for k, (mn, md) in res.items():
        print(f"  {k:32s} min {mn * 1e3:9.2f} ms  median {md * 1e3:9.2f} ms  "
              f"x{mn / base:8.1f} of threaded kernel")
    print(f"  target <= 50 ms: {'met' if base <= 0.05 else 'NOT met'} "
          f"(threaded kernel {base * 1e3:.1f} ms)")

    print("\nsingle operating point (18 m/s, 20.46 rpm, 10 deg)")
    one = {}
    one["solve_bem (packed)"] = timeit(
        lambda: solve_bem(p, 18.0, 20.46 * math.pi / 30, math.radians(10.0)), rep, 200)
    one["rotor_loads (Turbine object)"] = timeit(lambda: rotor_loads(t, 18.0, 20.46, 10.0),
                                                 rep, 20)
    one["rotor_loads (name: + YAML load)"] = timeit(
        lambda: rotor_loads("windpact-1.5mw", 18.0, 20.46, 10.0), max(2, rep // 2), 3)
    if have_cc:
        one["CCBlade evaluate"] = timeit(lambda: cc.evaluate([18.0], [20.46], [10.0]), rep, 20)
    b1 = one["solve_bem (packed)"][0]
    for k, (mn, md) in one.items():
        print(f"  {k:32s} min {mn * 1e6:9.1f} us  median {md * 1e6:9.1f} us  x{mn / b1:8.1f}")
    print(f"  target <= 0.1 ms: {'met' if b1 <= 1e-4 else 'NOT met'} (solve_bem {b1 * 1e6:.0f} us)")

    print("\nsimulator-style call: 3 blades x 15 elements inside a user @njit loop")
    az = np.array([0.0, 2.0943951, 4.1887902])
    n = 2000
    mn, md = timeit(lambda: _many_steps(p, n, 12.0, 2.0, az, 0.05), rep)
    per_step = mn / n
    print(f"  per rotor step (45 element solves)  min {per_step * 1e6:8.1f} us  "
          f"median {md / n * 1e6:8.1f} us  -> {per_step / 45 * 1e6:.2f} us per element")
    print(f"  a 660-s simulation at dt = 0.01 s: {per_step * 66000:.2f} s of aero")

    if have_cc:
        print("\ncorrectness: CCBlade with the same linear polars (kx=1, s=0), 40 x 40 surface")
        ccl = _ccblade(t, linear_polars=True)
        o = ccl.evaluate(np.full(L.size, u), (om * 30 / math.pi).ravel(), B.ravel(),
                         coefficients=True)[0]
        ds = rotor_loads(t, u, om * 30 / math.pi, B, quadrature="trapezoid")
        dct = np.abs(ds.CT.values - o["CT"].reshape(L.shape)).max()
        dcp = np.abs(ds.CP.values - o["CP"].reshape(L.shape)).max()
        print(f"  max |dCT| {dct:.2e}   max |dCP| {dcp:.2e}   (1600 points, all elements)")


if __name__ == "__main__":
    main()
