"""What would it take to reach the 0.1-0.5 Hz coherence target? An inflow sensor.

``benchmarks/estimate_ceiling.py`` shows that the signals the estimators use (tower
deflection, rotor speed, pitch, generator torque) carry about 0.47-0.52 of RtVAvgxh's
power in 0.1-0.5 Hz, and that no structural sensor closes the gap to the issue's 0.55.
This script measures the other side: how much a point measurement of the inflow at
hub height would add, and how much of that survives the delay and noise a real sensor
has.

Protocol (that of ``estimate_openfast.py`` for the 5 MW records): tower model
identified and ``fused`` calibrated on the calibration record, ``fused`` run on the
test record with 1 mm deflection noise. Then a second, mean-preserving causal stage
(:class:`towerwind.estimate.correction.DynamicCorrection`, the increments of the
inflow signal at lags 0.01-6.4 s) is fitted on the calibration record's ``fused``
output and applied to the test record's. Only increments enter, so a sensor's mean
error (a nacelle anemometer's wake deficit) does not matter; its delay and noise do.

The inflow signal is OpenFAST's ``Wind1VelX``: the undisturbed wind at the hub point,
no induction, no nacelle. That is an idealisation of every real sensor:

* ``ideal``: Wind1VelX as it is (a spinner anemometer or a short-range hub lidar comes
  closest);
* ``late 0.5 s`` / ``late 1.0 s``: delayed, as a nacelle anemometer behind the rotor sees
  the wind about 0.5-1 s after the rotor does (5-10 m at 10-14 m/s in the near wake);
* ``noisy``: ideal plus 0.3 m/s RMS of noise below 1 Hz (white noise through a
  first-order 1 Hz low-pass, scaled), a rough stand-in for the wake turbulence a
  nacelle anemometer sees on top of the inflow;
* ``preview 1.0 s``: advanced by 1 s, an idealised hub lidar (frozen turbulence, no
  line-of-sight averaging) focused about 14 m upstream.

    .venv/bin/python benchmarks/estimate_inflow_sensor.py

About 10 s on 2 cores. Not used by any estimator of the package: it answers a
planning question (docs/estimate.md, "Findings").
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.signal

from towerwind.estimate import AeroSurface
from towerwind.estimate.correction import THRUST_CORRECTION_LAGS_S, DynamicCorrection
from towerwind.estimate.pipeline import calibrate, estimate_record
from towerwind.evaluate.metrics import wind_metrics
from towerwind.io import channel_si, read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

sys.path.insert(0, str(Path(__file__).resolve().parent))
from estimate_openfast import CASES, DATA, NOISE  # test record -> calibration record

T_MIN = 60.0
SENSORS = ("ideal", "late 0.5 s", "late 1.0 s", "noisy", "preview 1.0 s")
NOISE_RMS = 0.3  # m/s, the "noisy" sensor's noise below 1 Hz


def inflow_signal(ds, sensor: str, dt: float, seed: int) -> np.ndarray:
    """The hub-point wind (m/s) as the named sensor would report it."""
    u = channel_si(ds, "Wind1VelX").astype(float)
    if sensor == "ideal":
        return u
    if sensor.startswith("late"):
        n = int(round(float(sensor.split()[1]) / dt))
        return np.concatenate([np.full(n, u[0]), u[:-n]])
    if sensor.startswith("preview"):
        n = int(round(float(sensor.split()[1]) / dt))
        return np.concatenate([u[n:], np.full(n, u[-1])])
    if sensor == "noisy":
        rng = np.random.default_rng(seed)
        b, a = scipy.signal.butter(1, 1.0, fs=1.0 / dt)
        e = scipy.signal.lfilter(b, a, rng.standard_normal(u.size))
        return u + NOISE_RMS * e / np.std(e)
    raise ValueError(sensor)


def main() -> None:
    warnings.simplefilter("ignore")
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t)
    cases = {c: cal for c, cal in CASES.items() if c.startswith("NREL5MW")}
    records = {c: read_record(DATA / c / f"{c}.outb")
               for c in dict.fromkeys(list(cases) + list(cases.values()))}
    trained, fused = {}, {}

    def fused_wind(case: str, cal_case: str) -> np.ndarray:
        if (case, cal_case) not in fused:
            if cal_case not in trained:
                t0 = time.perf_counter()
                model = identify_tower(records[cal_case], output="TTDspFA", decimate=1,
                                       turbine="nrel-5mw")
                cal = calibrate(surf, records[cal_case], turbine=t, model=model, noise=NOISE,
                                seed=1)
                trained[cal_case] = (model, cal)
                print(f"trained on {cal_case} ({time.perf_counter() - t0:.0f} s)", flush=True)
            model, cal = trained[cal_case]
            # seed 1 on a calibration record, 0 on a test record (the protocol's)
            seed = 1 if case == cal_case else 0
            est = estimate_record(records[case], turbine=t, model=model, methods=("fused",),
                                  surface=surf, calibration=cal, noise=NOISE, seed=seed)
            fused[case, cal_case] = est["RtVAvgxh_fused_est"].values
        return fused[case, cal_case]

    keys = ("wind_rmse_mps", "wind_lag_s", "coherence_low", "coherence_mid")
    print("\nfused, then a causal stage on the increments of a hub-point inflow signal "
          f"(fitted on the calibration record), t >= {T_MIN:g} s")
    print("RMSE m/s / lag s / coherence 0.02-0.1 Hz / coherence 0.1-0.5 Hz")
    print("| record (calibrated on) | fused | " + " | ".join(f"+ {s}" for s in SENSORS) + " |")
    print("|---|---|" + "---|" * len(SENSORS))
    for case, cal_case in cases.items():
        ds, dc = records[case], records[cal_case]
        dt = float(np.median(np.diff(ds["time"].values)))
        keep = ds["time"].values >= T_MIN
        keep_c = dc["time"].values >= T_MIN
        truth = channel_si(ds, "RtVAvgxh")
        base = fused_wind(case, cal_case)
        base_c = fused_wind(cal_case, cal_case)
        cells = [wind_metrics(base[keep], truth[keep], dt)]
        for s in SENSORS:
            corr = DynamicCorrection(lags_s=THRUST_CORRECTION_LAGS_S, inputs=("inflow",))
            corr.fit(base_c, inflow_signal(dc, s, dt, seed=1)[:, None],
                     channel_si(dc, "RtVAvgxh"), dt, mask=keep_c)
            u = corr.predict(base, inflow_signal(ds, s, dt, seed=0)[:, None])
            cells.append(wind_metrics(u[keep], truth[keep], dt))
        print(f"| {case} ({cal_case}) | " + " | ".join(
            " / ".join(f"{m[k]:.3f}" for k in keys) for m in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
