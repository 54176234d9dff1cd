"""Estimators vs baselines on the shared OpenFAST records (the table of docs/estimate.md).

Protocol (issue #5): for every test record the tower model is identified
(``towerwind.sysid.identify_tower``, TTDspFA, decimate=1) on a DIFFERENT record of the
same turbine, and every setting is chosen on that identification/calibration record
only: the BEM thrust/torque scales and the dynamic correction
(``towerwind.estimate.pipeline.calibrate``), and the noise settings of the thesis
KF+RLS and of the augmented KF (``tune_thrust_estimator`` grid, minimum thrust error).
The thesis KF+RLS is run on the subspace model (``rls``) and on a 2-state modal model
fitted on the same record (``rls-modal``, ``identify_modal_tower``).
Sensor noise 1 mm RMS on TTDspFA (seed 0 on the test record, seed 1 on the
calibration record), t >= 60 s, truth RtVAvgxh (wind) and RtAeroFxh (thrust); metrics
from ``towerwind.evaluate.metrics``. Every method is run without (``/uncal``) and with
(``/cal``) the calibration; ``fused-dyn`` exists only calibrated. Baselines: the hub
anemometer (Wind1VelX), the inverse of the TRUE RtAeroFxh through the (un)calibrated
steady BEM surface, and the peers' filters when their packages import (see
``_peers``). A second table gives each wind estimate's error RMS per frequency band
(``towerwind.evaluate.band_error_rms``: where in the spectrum each method loses).

    .venv/bin/python benchmarks/estimate_openfast.py [--cases ...] [--out FILE.json]
        [--figures docs/figures] [--from-json FILE.json]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

from towerwind.estimate import AeroSurface, TableInverse
from towerwind.estimate.pipeline import calibrate, estimate_record, score
from towerwind.estimate.tower import identify_modal_tower
from towerwind.estimate.tuning import DEFAULT_GRIDS, tune_thrust_estimator
from towerwind.evaluate.metrics import band_error_rms, wind_metrics
from towerwind.io import channel_si, read_record
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "openfast"
# test record -> identification / calibration record
CASES = {
    "NREL5MW_U11_TIB_s1101": "NREL5MW_U14_PRBS_s1403",
    "NREL5MW_U14_TIB_s1401": "NREL5MW_U14_PRBS_s1403",
    "NREL5MW_U14_TIB_s1402": "NREL5MW_U14_PRBS_s1403",
    "NREL5MW_U14_PRBS_s1403": "NREL5MW_U14_TIB_s1402",
    "WP1.5MW_U14_TIB_s2401": "WP1.5MW_U18_PRBS_s2803",
    "WP1.5MW_U18_PRBS_s2803": "WP1.5MW_U14_TIB_s2401",
    "WP1.5MW_U25_TI12_s2501": "WP1.5MW_U18_PRBS_s2803",
}
TURBINE = {"NREL5MW": "nrel-5mw", "WP1.5MW": "windpact-1.5mw"}
NOISE = {"TTDspFA": 1e-3}
GRIDS = DEFAULT_GRIDS  # the tuning helper's grids (towerwind.estimate.tuning)
KEYS = ("wind_rmse_mps", "wind_bias_mps", "wind_correlation", "wind_lag_s", "coherence_low",
        "coherence_mid", "thrust_mean_abs_error_percent")
ORDER = ("fused-dyn/cal", "fused-ekf/cal", "fused-ekf/uncal", "rotor-ekf/cal", "rotor-ekf/uncal",
         "augmented/cal", "augmented/uncal", "rls/cal", "rls/uncal", "rls-modal/cal",
         "rls-modal/uncal", "hub_anemometer",
         "true_thrust/uncal", "true_thrust/cal", "welib-tnkf", "rosco-ekf")
#: rows of the error-by-band table (towerwind.evaluate.band_error_rms, default bands)
BAND_ORDER = ("fused-dyn/cal", "fused-ekf/cal", "rotor-ekf/cal", "augmented/cal", "rls/cal",
              "welib-tnkf", "rosco-ekf", "hub_anemometer", "true_thrust/cal")


def _bands(U, Ut, keep):
    """Wind error RMS per frequency band (m/s) of an estimate over the scored window."""
    return band_error_rms(np.asarray(U, float)[keep], np.asarray(Ut, float)[keep], 0.01)


def _peers(ds, keep, case, surf, turbine):
    """Peer filters run on the same record when their packages import ({} otherwise).

    ROSCO's compiled EKF (:func:`towerwind.estimate.peers.rosco_wind_estimate`; NREL 5MW
    only: the wheel ships no WindPACT DISCON.IN) and welib's TN-KF
    (:func:`towerwind.estimate.peers.welib_wind_estimate`, tower-top accelerometer with
    0.08 m/s^2 noise, seed 0; for the 5 MW with ROSCO's shipped Cp_Ct_Cq.NREL5MW.txt as
    its aerodynamic map, otherwise with towerwind's BEM surface).
    """
    from towerwind.estimate.peers import (
        PeerUnavailable,
        find_openfast_deck,
        rosco_performance_file,
        rosco_wind_estimate,
        welib_wind_estimate,
    )
    from towerwind.evaluate.metrics import thrust_metrics

    res = {}
    Ut = channel_si(ds, "RtVAvgxh")
    if case.startswith("NREL5MW"):
        try:
            U = rosco_wind_estimate(ds)
        except PeerUnavailable as e:
            print(f"rosco-ekf not run: {e}")
        else:
            res["rosco-ekf"] = wind_metrics(U[keep], Ut[keep], 0.01)
            res["rosco-ekf"]["error_by_band"] = _bands(U, Ut, keep)
    try:
        U, F, sps = welib_wind_estimate(ds, find_openfast_deck(DATA / case / f"{case}.outb"),
                                        surf, turbine,
                                        performance_file=rosco_performance_file(turbine))
    except PeerUnavailable as e:
        print(f"welib-tnkf not run: {e}")
    else:
        r = wind_metrics(U[keep], Ut[keep], 0.01)
        r.update(thrust_metrics(F[keep], channel_si(ds, "RtAeroFxh")[keep]))
        r["us_per_step"] = sps * 1e6
        r["error_by_band"] = _bands(U, Ut, keep)
        res["welib-tnkf"] = r
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(ROOT / "results" / "estimate_openfast.json"))
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--figures", default=None,
                    help="directory for the error-by-band figures (e.g. docs/figures)")
    ap.add_argument("--from-json", default=None,
                    help="print the tables (and figures) of a saved --out file; run nothing")
    args = ap.parse_args()
    if args.from_json:
        report(json.loads(Path(args.from_json).read_text()), args.figures)
        return
    warnings.simplefilter("ignore")
    records, trained, surfaces = {}, {}, {}

    def rec(c):
        if c not in records:
            records[c] = read_record(DATA / c / f"{c}.outb")
        return records[c]

    table = {}
    for case in args.cases:
        train = CASES[case]
        tname = TURBINE[case.split("_")[0]]
        t = load_turbine(tname)
        if tname not in surfaces:
            surfaces[tname] = AeroSurface.from_turbine(t)
        surf = surfaces[tname]
        if train not in trained:
            t0 = time.perf_counter()
            model = identify_tower(rec(train), output="TTDspFA", decimate=1, turbine=tname)
            cal = calibrate(surf, rec(train), turbine=t, model=model, noise=NOISE, seed=1)
            tuned = {m: tune_thrust_estimator(model, rec(train), method=m, grid=g, seed=1,
                                              measurement_noise=NOISE["TTDspFA"]).best
                     for m, g in GRIDS.items()}
            # thesis KF + RLS also on a 2-state modal model fitted on the same record
            modal = identify_modal_tower(rec(train), turbine=tname)
            tuned["rls-modal"] = tune_thrust_estimator(
                modal, rec(train), method="rls", seed=1, measurement_noise=NOISE["TTDspFA"],
                grid={"forgetting_factor": GRIDS["rls"]["forgetting_factor"]}).best
            trained[train] = (model, cal, tuned, modal)
            print(f"trained on {train}: n={model.A.shape[0]}, k_T={cal['thrust_scale']:.3f}, "
                  f"k_Q={cal['torque_scale']:.3f}, tuned {tuned} "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
        model, cal, tuned, modal = trained[train]
        ds = rec(case)
        res = {}
        keep = ds["time"].values >= 60
        Ut = channel_si(ds, "RtVAvgxh")
        for tag, c, meths in (("uncal", None, ("rls", "augmented", "rotor-ekf", "fused-ekf")),
                              ("cal", cal, ("rls", "augmented", "rotor-ekf", "fused-ekf",
                                            "fused-dyn"))):
            est = estimate_record(ds, turbine=t, model=model, methods=meths, surface=surf,
                                  calibration=c, noise=NOISE, seed=0,
                                  rls_kwargs=tuned["rls"], augmented_kwargs=tuned["augmented"])
            sc = score(est, ds, t_min=60.0)
            for m in meths:
                res[f"{m}/{tag}"] = sc[m]
                res[f"{m}/{tag}"]["error_by_band"] = _bands(est[f"RtVAvgxh_{m}_est"].values,
                                                            Ut, keep)
            res["hub_anemometer"] = sc["hub_anemometer"]
            res["hub_anemometer"]["error_by_band"] = _bands(channel_si(ds, "Wind1VelX"), Ut,
                                                            keep)
            est = estimate_record(ds, turbine=t, model=modal, methods=("rls",), surface=surf,
                                  calibration=c, noise=NOISE, seed=0,
                                  rls_kwargs=tuned["rls-modal"])
            res[f"rls-modal/{tag}"] = score(est, ds, t_min=60.0)["rls"]
        F = channel_si(ds, "RtAeroFxh")
        for tag, k in (("uncal", 1.0), ("cal", cal["thrust_scale"])):
            U, _ = TableInverse(surf, thrust_scale=k).wind_speed(F, ds)
            res[f"true_thrust/{tag}"] = wind_metrics(U[keep], Ut[keep], 0.01)
            res[f"true_thrust/{tag}"]["error_by_band"] = _bands(U, Ut, keep)
        res.update(_peers(ds, keep, case, surf, t))
        res["calibration"] = {"thrust_scale": cal["thrust_scale"],
                              "torque_scale": cal["torque_scale"],
                              "dynamic_correction_fit_rmse":
                                  cal["dynamic_correction"]["fit_rmse"]}
        res["tuned"] = tuned
        res["identified_on"] = train
        res["modal_model"] = {k: modal.meta[k] for k in ("frequency_hz", "damping_ratio",
                                                         "gain_m_per_N", "vaf_percent")}
        table[case] = res
        f = res["fused-dyn/cal"]
        print(f"{case}: fused-dyn RMSE {f['wind_rmse_mps']:.3f} corr {f['wind_correlation']:.3f} "
              f"lag {f['wind_lag_s']:+.2f} coh {f['coherence_low']:.2f}/"
              f"{f['coherence_mid']:.2f} thrust {f['thrust_mean_abs_error_percent']:.2f} %",
              flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(table, indent=1, default=float))
    print(f"wrote {out}")
    report(table, args.figures)


#: estimates drawn in the error-by-band figures (label: key in the table)
FIGURE_METHODS = {"fused": "fused-dyn/cal", "rotor-ekf (rotor side)": "rotor-ekf/cal",
                  "augmented (tower side)": "augmented/cal", "welib TN-KF": "welib-tnkf",
                  "ROSCO EKF": "rosco-ekf", "hub anemometer": "hub_anemometer"}


def report(table: dict, figures: str | None = None) -> None:
    """Print the two markdown tables; with ``figures`` also write one error-by-band bar
    chart per record there (``estimate_error_bands_<record>.png``)."""
    print("| record | method | " + " | ".join(KEYS) + " |")
    print("|" + "---|" * (len(KEYS) + 2))
    for case, res in table.items():
        for m in ORDER:
            r = res.get(m)
            if r is None:
                continue
            vals = [f"{r[k]:.3f}" if k in r and np.isfinite(r[k]) else "" for k in KEYS]
            print(f"| {case} | {m} | " + " | ".join(vals) + " |")
    # where in the spectrum each method loses (squares add up to the error variance)
    bands = None
    for case, res in table.items():
        for m in BAND_ORDER:
            r = res.get(m, {}).get("error_by_band")
            if r is None:
                continue
            if bands is None:
                bands = [k for k in r if k != "total"]
                print("\nwind error RMS (m/s) by band (Hz), mean removed")
                print("| record | method | " + " | ".join(bands) + " | std |")
                print("|" + "---|" * (len(bands) + 3))
            print(f"| {case} | {m} | " + " | ".join(f"{r[k]:.3f}" for k in bands)
                  + f" | {r['total']:.3f} |")
    if figures:
        from towerwind.evaluate import plot_band_errors, save_figure

        d = Path(figures)
        d.mkdir(parents=True, exist_ok=True)
        for case, res in table.items():
            errs = {label: res[k]["error_by_band"] for label, k in FIGURE_METHODS.items()
                    if "error_by_band" in res.get(k, {})}
            if errs:
                fig = plot_band_errors(errs, title=f"{case}: wind error by frequency band "
                                                   f"(identified on {res['identified_on']})")
                print(f"wrote {save_figure(fig, d / f'estimate_error_bands_{case}.png')}")


if __name__ == "__main__":
    main()
