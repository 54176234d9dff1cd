"""Speed of towerwind.sim against OpenFAST v5 (CPU times of the shared reference runs).

Target (issue #3): WindPACT 1.5 MW, 1000 s at dt = 0.01 s with every DOF on, in <= 30 s on
one core (>= 33 x real time). Prints simulated seconds per CPU second and the ratio to
OpenFAST's figure in ``../shared/data/openfast/README.md`` (section 3: 4.45 for the WindPACT
runs at DT = 0.005 s, 4.97 for the NREL 5MW at 0.01 s). Times are CPU seconds of this
process (``time.process_time``): on the shared 2-core machine the wall time also counts
the other engineers' jobs.

Usage::

    .venv/bin/python benchmarks/sim.py [--duration 1000]
"""

from __future__ import annotations

import argparse
import time

from towerwind.sim import simulate
from towerwind.turbine import load_turbine
from towerwind.wind import generate_field

OPENFAST_SIM_PER_CPU = {"windpact-1.5mw": 148.5, "nrel-5mw": 132.9}  # CPU s for 660 s


def _field(turbine, u, duration):
    width = 10.0 * round(0.125 * turbine.rotor.diameter + 0.5)
    return generate_field(mean_wind_speed=u, hub_height=turbine.rotor.hub_height,
                          grid_width=width, duration=duration + width / u + 5.0, dt=0.05,
                          ny=15, turbulence_intensity=0.16, shear_exponent=0.2, seed=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1000.0)
    args = ap.parse_args()
    T = args.duration
    for name, u in (("windpact-1.5mw", 18.0), ("nrel-5mw", 14.0)):
        t = load_turbine(name)
        c0 = time.process_time()
        w0 = time.perf_counter()
        simulate(t, u, duration=1.0)  # compile (or load the numba cache) outside the timing
        print(f"{name}: first call (numba compile or cache load) "
              f"{time.perf_counter() - w0:.1f} s wall, {time.process_time() - c0:.1f} s CPU")
        c0 = time.process_time()
        field = _field(t, u, T)
        c_field = time.process_time() - c0
        c0 = time.process_time()
        w0 = time.perf_counter()
        ds = simulate(t, field, duration=T)
        cpu = time.process_time() - c0
        wall = time.perf_counter() - w0
        k_cpu = ds.attrs["kernel_cpu_s"]
        of_ratio = 660.0 / OPENFAST_SIM_PER_CPU[name]
        print(f"{name}: {T:g} s simulated, all DOFs ({ds.attrs['dof_names']})")
        print(f"  wind field generation       {c_field:7.1f} s CPU (not counted below)")
        print(f"  simulate() total            {cpu:7.1f} s CPU, {wall:7.1f} s wall")
        print(f"  of which time-step kernel   {k_cpu:7.1f} s CPU "
              f"({1e6 * k_cpu / (T / 0.01):.0f} us per 0.01-s step)")
        print(f"  speed                       {T / cpu:7.1f} x real time per CPU "
              f"(target >= 33 for the WindPACT)")
        print(f"  OpenFAST v5 (README)        {of_ratio:7.2f} x real time per CPU "
              f"-> towerwind.sim is {T / cpu / of_ratio:.1f} x faster")
        short = 100.0
        base = simulate(t, field, duration=short).attrs["kernel_cpu_s"]
        st = simulate(t, field, duration=short, aero_coupling="stages").attrs["kernel_cpu_s"]
        na = simulate(t, field, duration=short, aerodynamics=False).attrs["kernel_cpu_s"]
        print(f"  kernel per {short:g} s: {base:.2f} s CPU; BEM at every RK4 stage {st:.2f} s "
              f"({st / base:.1f} x); structure + controller only {na:.2f} s "
              f"({100 * na / base:.0f} %)")


if __name__ == "__main__":
    main()
