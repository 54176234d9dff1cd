"""Campaign speed-up: a 24-case campaign on 2 local Dask workers vs serially.

Run from the project root::

    python benchmarks/campaign.py [--duration 600]

Prints both wall times and the ratio (target: >= 1.7x on this 2-core machine). The
tower model is identified once beforehand and shared by both runs, so the figure is
the case throughput alone. Warm the numba cache first (the script does one case).
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from towerwind.campaign import load_campaign, run_campaign
from towerwind.campaign.cases import prepare_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    cfg = load_campaign({
        "turbine": "windpact-1.5mw", "duration": args.duration, "spinup": 10.0,
        "wind_speeds": [14.0, 18.0], "turbulence_intensities": [0.12, 0.16],
        "seeds": [1, 2, 3, 4, 5, 6], "methods": ["rls", "fused"], "grid_points": 11,
        "identification": {"duration": 180.0},
    })
    root = Path(tempfile.mkdtemp(prefix="tw-campaign-bench-"))
    try:
        t0 = time.perf_counter()
        prepare_model(cfg, root / "model")
        print(f"identification (once): {time.perf_counter() - t0:.1f} s")
        warm = load_campaign({**cfg.model_dump(mode="json"), "wind_speeds": [14.0],
                              "turbulence_intensities": [0.12], "seeds": [99]})
        shutil.copytree(root / "model", root / "warm" / "model")
        run_campaign(warm, root / "warm", workers=0, progress=False)
        times = {}
        for name, workers in (("serial", 0), (f"{args.workers} workers", args.workers)):
            out = root / name.replace(" ", "_")
            shutil.copytree(root / "model", out / "model")
            t0 = time.perf_counter()
            res = run_campaign(cfg, out, workers=workers, progress=False)
            times[name] = time.perf_counter() - t0
            print(f"{name:>10}: {times[name]:7.1f} s for {res.total} cases "
                  f"({res.done} done, {res.failed} failed)")
        s, p = times["serial"], times[f"{args.workers} workers"]
        print(f"speed-up {s / p:.2f}x (target >= 1.7x); cpu count {os.cpu_count()}")
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
