"""C_P of published OpenFAST decks against the Cp_Ct_Cq tables shipped with them.

The rosco wheel (dev dependency) ships the IEA-15-240-RWT, BAR_10 and NREL 2.8-127 decks
with their rotor-performance tables. For each, the steady BEM of the deck as read
(`load_turbine(deck.fst)`), and the same rotor with its precurve cleared, are compared with
the table on every ``--stride``-th tip-speed ratio and pitch, over the points where the
table's C_P exceeds 0.05. Prints the table quoted in docs/aero.md ("Precone and shaft tilt").

    python benchmarks/bem_published_decks.py [--stride 4]
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stride", type=int, default=4)
    args = ap.parse_args()

    import rosco

    from towerwind.aero.surfaces import coefficient_surface, read_rosco_cp_ct_cq
    from towerwind.turbine import load_turbine

    root = Path(rosco.__file__).resolve().parent.parent / "Examples" / "Test_Cases"
    decks = [
        ("NREL 2.8-127", root / "NREL_2p8_127" / "NREL-2p8-127.fst",
         root / "NREL_2p8_127" / "NREL-2p8-127_Cp_Ct_Cq.txt"),
        ("BAR_10", root / "BAR_10" / "BAR_10.fst", root / "BAR_10" / "Cp_Ct_Cq.BAR_10.txt"),
        ("IEA-15-240-RWT", root / "IEA-15-240-RWT" / "IEA-15-240-RWT-Monopile"
         / "IEA-15-240-RWT-Monopile.fst",
         root / "IEA-15-240-RWT" / "IEA-15-240-RWT" / "Cp_Ct_Cq.IEA15MW.txt"),
    ]
    print("| deck | RMS C_P without precurve | with | max C_P ours / table | s |")
    print("|---|---|---|---|---|")
    for name, fst, table in decks:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            turbine = load_turbine(fst)
        ref = read_rosco_cp_ct_cq(table)
        tsr = ref["tsr"].values[::args.stride]
        pitch = ref["pitch"].values[::args.stride]
        theirs = ref["CP"].sel(tsr=tsr, pitch=pitch).transpose("tsr", "pitch").values
        keep = theirs > 0.05
        rms = []
        for t in (turbine.replace(rotor=turbine.rotor.replace(precurve=None)), turbine):
            ours = coefficient_surface(t, tsr, pitch)["CP"].transpose("tsr", "pitch").values
            rms.append(float(np.sqrt(np.mean((ours - theirs)[keep] ** 2))))
        print(f"| {name} | {rms[0]:.4f} | {rms[1]:.4f} | {np.nanmax(ours):.4f} / "
              f"{np.nanmax(theirs):.4f} | {time.perf_counter() - t0:.1f} |")


if __name__ == "__main__":
    main()
