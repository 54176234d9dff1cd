"""How far does one calibration carry? The BEM torque and thrust scales across operating points.

For every NREL 5MW record in the shared OpenFAST data (turbulent, and the steady-inflow
pluck runs of ``openfast/modal``) this prints the least-squares scales of OpenFAST's
aerodynamic loads against towerwind's steady BEM at the record's own rotor-averaged wind,
rotor speed and pitch (t >= 60 s):

    k_Q = sum(RtAeroMxh * Q_BEM) / sum(Q_BEM^2),   k_T likewise with RtAeroFxh.

A single calibration record gives one pair; if the pairs differ between operating points,
a calibration made at one wind speed is biased at another (docs/estimate.md,
"Calibration"). For the turbulent records it also fits k_Q over 30-s windows against the
windows' mean C_T, to show whether one record could calibrate the trend itself.

The last two columns repeat k_Q and k_T with the blades bent as OpenFAST bent them: the
BEM of every element sees its local cone (precone + the slope of ElastoDyn's first flap
mode, ``BldFl1Sh`` of the deck's blade file, scaled to the record's ``OoPDefl1`` low-passed
at 0.3 Hz) and its projected radius. The steady BEM of towerwind has rigid blades; this
asks how much of the trend the flexible blades explain (every 25th sample, t >= 60 s).

    .venv/bin/python benchmarks/estimate_calibration_range.py

About 20 s.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numba
import numpy as np
import scipy.signal

from towerwind.aero import _kernels as K
from towerwind.aero import pack_rotor
from towerwind.estimate import AeroSurface
from towerwind.io import channel_si, read_record
from towerwind.turbine import load_turbine

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "openfast"
T_MIN = 60.0
WINDOW_S = 30.0


def scales(surface, ds):
    """(mean wind, k_Q, k_T, per-window (mean C_T, k_Q) rows) of one record."""
    t = ds["time"].values
    keep = t >= T_MIN
    U = channel_si(ds, "RtVAvgxh")
    om = channel_si(ds, "RotSpeed")
    pitch = np.degrees(channel_si(ds, "BldPitch1"))
    Q, F = channel_si(ds, "RtAeroMxh"), channel_si(ds, "RtAeroFxh")
    Qb, Fb = surface.torque(U, om, pitch), surface.thrust(U, om, pitch)
    ct = surface.thrust_coefficient(om * surface.tip_radius / U, pitch)

    def ls(a, b, k):
        return float(a[k] @ b[k] / (b[k] @ b[k]))

    rows = []
    for t0 in np.arange(T_MIN, t[-1] - WINDOW_S, WINDOW_S):
        k = (t >= t0) & (t < t0 + WINDOW_S)
        rows.append((float(ct[k].mean()), ls(Q, Qb, k)))
    return float(U[keep].mean()), ls(Q, Qb, keep), ls(F, Fb, keep), np.array(rows)


def flap_mode_slope(deck_dir: Path) -> np.ndarray:
    """Coefficients c_2..c_6 of ElastoDyn's first flap mode phi(x) = sum c_k x^k."""
    text = next(deck_dir.glob("*Blade.dat")).read_text()
    return np.array([float(re.search(rf"^\s*(\S+)\s+BldFl1Sh\({k}\)", text, re.M).group(1))
                     for k in range(2, 7)])


@numba.njit(cache=False)
def _bent_rotor_loads(hub, tip_len, frac, slope_shape, oop, chord, twist, afid,
                      alpha_tab, cl_tab, cd_tab, n_alpha, nb, rho, flags, dr, precone,
                      vx, om, pitch):
    """Thrust, torque of the rotor whose blades are bent by ``oop`` (m at the tip)."""
    n = frac.size
    # projected radius: hub + integral of cos(local cone) along the blade
    m = 400
    r_el = np.empty(n)
    acc = hub * np.cos(precone)
    xs_prev = 0.0
    c_prev = np.cos(precone)
    j = 0
    for i in range(1, m + 1):
        x = i / m
        d = 0.0
        for k in range(slope_shape.size):
            d += slope_shape[k] * (k + 2) * x ** (k + 1)
        c = np.cos(precone + oop * d / tip_len)
        acc_new = acc + 0.5 * (c + c_prev) * (x - xs_prev) * tip_len
        while j < n and frac[j] <= x:
            w = (frac[j] - xs_prev) / (x - xs_prev)
            r_el[j] = acc + w * (acc_new - acc)
            j += 1
        acc, xs_prev, c_prev = acc_new, x, c
    while j < n:
        r_el[j] = acc
        j += 1
    tip_r = acc
    thr = 0.0
    trq = 0.0
    for j in range(n):
        d = 0.0
        for k in range(slope_shape.size):
            d += slope_shape[k] * (k + 2) * frac[j] ** (k + 1)
        cone = precone + oop * d / tip_len
        fn, ft, _, _, _, _, _ = K._solve_element(
            r_el[j], chord[j], twist[j], afid[j], alpha_tab, cl_tab, cd_tab, n_alpha, nb,
            hub * np.cos(precone), tip_r, np.cos(cone), rho, flags, vx,
            om * r_el[j], pitch)
        thr += fn * dr[j]
        trq += ft * r_el[j] * dr[j]
    return nb * thr, nb * trq


def bent_scales(turbine, ds, shape) -> tuple[float, float]:
    """k_Q, k_T against the BEM of the blades bent by the record's OoPDefl1."""
    rot = turbine.rotor
    p = pack_rotor(turbine)
    pc = np.radians(rot.precone_deg)
    L = rot.tip_radius - rot.hub_radius
    frac = (rot.radius - rot.hub_radius) / L
    t = ds["time"].values
    k = np.flatnonzero(t >= T_MIN)[::25]
    U = channel_si(ds, "RtVAvgxh")[k]
    om = channel_si(ds, "RotSpeed")[k]
    pitch = np.radians(ds["BldPitch1"].values[k])
    b, a = scipy.signal.butter(2, 0.3 * 2 * float(t[1] - t[0]))
    oop = scipy.signal.filtfilt(b, a, ds["OoPDefl1"].values)[k]
    Q = channel_si(ds, "RtAeroMxh")[k]
    F = channel_si(ds, "RtAeroFxh")[k]
    Fb = np.empty(k.size)
    Qb = np.empty(k.size)
    for i in range(k.size):
        Fb[i], Qb[i] = _bent_rotor_loads(rot.hub_radius, L, frac, shape, oop[i], p.chord,
                                         p.twist, p.airfoil_id, p.alpha_tab, p.cl_tab,
                                         p.cd_tab, p.n_alpha, p.n_blades, p.rho, p.flags,
                                         p.dr, pc, U[i], om[i], pitch[i])
    return float(Q @ Qb / (Qb @ Qb)), float(F @ Fb / (Fb @ Fb))


def main() -> None:
    warnings.simplefilter("ignore")
    data = DATA
    surface = AeroSurface.from_turbine("nrel-5mw")
    turbine = load_turbine("nrel-5mw")
    print("| record | mean wind m/s | mean OoPDefl1 m | k_Q | k_T | 30-s windows: k_Q = a + b C_T "
          "(scatter) | k_Q, bent blades | k_T, bent blades |")
    print("|---|---|---|---|---|---|---|---|")
    for path in (sorted(data.glob("NREL5MW_*/*.outb"))
                 + sorted((data / "modal").glob("NREL5MW_pluck_*/*.outb"))):
        ds = read_record(path)
        u, kq, kt, win = scales(surface, ds)
        fit = ""
        if "pluck" not in path.name and len(win) > 3:
            b, a = np.polyfit(win[:, 0], win[:, 1], 1)
            fit = f"{a:.3f} {b:+.3f} C_T ({np.std(win[:, 1] - (a + b * win[:, 0])):.3f})"
        kq_b, kt_b = bent_scales(turbine, ds, flap_mode_slope(path.parent / "input_deck"))
        oop = float(ds["OoPDefl1"].values[ds["time"].values >= T_MIN].mean())
        print(f"| {path.stem} | {u:.1f} | {oop:.2f} | {kq:.3f} | {kt:.3f} | {fit} | {kq_b:.3f} | "
              f"{kt_b:.3f} |")


if __name__ == "__main__":
    main()
