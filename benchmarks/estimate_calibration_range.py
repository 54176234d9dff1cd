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

    .venv/bin/python benchmarks/estimate_calibration_range.py

About 5 s.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from towerwind.estimate import AeroSurface
from towerwind.io import channel_si, read_record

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


def main() -> None:
    warnings.simplefilter("ignore")
    data = DATA
    surface = AeroSurface.from_turbine("nrel-5mw")
    print("| record | mean wind m/s | k_Q | k_T | 30-s windows: k_Q = a + b C_T (scatter) |")
    print("|---|---|---|---|---|")
    for path in (sorted(data.glob("NREL5MW_*/*.outb"))
                 + sorted((data / "modal").glob("NREL5MW_pluck_*/*.outb"))):
        u, kq, kt, win = scales(surface, read_record(path))
        fit = ""
        if "pluck" not in path.name and len(win) > 3:
            b, a = np.polyfit(win[:, 0], win[:, 1], 1)
            fit = f"{a:.3f} {b:+.3f} C_T ({np.std(win[:, 1] - (a + b * win[:, 0])):.3f})"
        print(f"| {path.stem} | {u:.1f} | {kq:.3f} | {kt:.3f} | {fit} |")


if __name__ == "__main__":
    main()
