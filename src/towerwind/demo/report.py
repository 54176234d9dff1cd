"""Assemble the demo's ``summary.json`` and self-contained ``report.html``.

Every towerwind number in the report comes from the stage results of this run;
the only literal numbers are the thesis's and OpenFAST's reference values
(:data:`towerwind.pipeline.THESIS_REFERENCE`, :data:`~towerwind.pipeline.OPENFAST_REFERENCE_MODES`).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path
from typing import Any

from towerwind import pipeline as pl

__all__ = ["build_report", "thesis_comparison"]

_METHOD_LABELS = {
    "RtAeroFxh_rls_est": "KF + RLS (thesis)",
    "RtAeroFxh_augmented_est": "augmented KF",
    "RtAeroFxh_fused-ekf_est": "fused rotor + tower EKF",
    "RtVAvgxh_rls_est": "KF + RLS, exact inverse",
    "RtVAvgxh_rls-nn_est": "KF + RLS, neural inverse (thesis)",
    "RtVAvgxh_augmented_est": "augmented KF, exact inverse",
    "RtVAvgxh_rotor-ekf_est": "rotor EKF (ROSCO-style baseline)",
    "RtVAvgxh_fused-ekf_est": "fused rotor + tower EKF",
    "RtAeroFxh_fused-dyn_est": "fused EKF + dynamic correction",
    "RtVAvgxh_fused-dyn_est": "fused EKF + dynamic correction",
}
_THESIS_WIND = "RtVAvgxh_rls-nn_est"
_THESIS_THRUST = "RtAeroFxh_rls_est"
_BIG_FILE = 5 * 2**20


def _get(d: Any, *path: str) -> Any:
    for p in path:
        if not isinstance(d, dict) or p not in d:
            return None
        d = d[p]
    return d


def _link_or_copy(src: Path, dst: Path) -> None:
    if src.stat().st_size > _BIG_FILE:
        try:
            os.link(src, dst)
            return
        except OSError:
            pass
    shutil.copy2(src, dst)


def _publish(runner, out: Path) -> dict[str, str]:
    """Each stage's files (not result.json) to ``out/<stage>/``; big files are hard-linked."""
    folders = {}
    for name, d in runner.dirs.items():
        if not d.is_dir():
            continue
        target = out / name
        if target.exists():
            shutil.rmtree(target)
        target.mkdir(parents=True)
        for f in d.iterdir():
            if f.is_file() and f.name != "result.json":
                _link_or_copy(f, target / f.name)
        folders[name] = name
    return folders


def _thesis_test_for(results: dict[str, Any], which: str) -> tuple[str | None, dict | None]:
    """The run's record that plays the thesis's test (same name, or nearest mean wind)."""
    tests = results.get("tests", {})
    if which in tests:
        return which, tests[which]
    want = pl.THESIS_REFERENCE["tests"][which]["wind_speed"]
    best = None
    for name, t in tests.items():
        u = _get(t, "case", "wind_speed")
        if u is None:
            continue
        if abs(u - want) <= 2.0 and (best is None or abs(u - want) < best[0]):
            best = (abs(u - want), name)
    return (best[1], tests[best[1]]) if best else (None, None)


def thesis_comparison(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Rows ``quantity``, ``thesis``, ``towerwind``, ``towerwind_source``, ``summary_key``.

    Parameters
    ----------
    results : dict
        The stage results of one demo run (see :func:`towerwind.demo.run_demo`).

    Returns
    -------
    list of dict
    """
    ref = pl.THESIS_REFERENCE
    ident = results.get("identify", {})
    modal = results.get("modal", {})
    m1, m2 = ref["tower_modes"]
    sim_src = "simulator modal analysis" if results.get("mode") == "simulated" else \
        "towerwind simulator modal analysis of this turbine"
    rows = [
        {"quantity": "1st FA frequency, identified (Hz)",
         "thesis": m1["identified_frequency_hz"],
         "towerwind": _get(ident, "tower_fa", "frequency_hz"),
         "towerwind_source": "identified model",
         "summary_key": "identification.tower_fa.frequency_hz"},
        {"quantity": "1st FA damping ratio, identified (-)",
         "thesis": m1["identified_damping_ratio"],
         "towerwind": _get(ident, "tower_fa", "damping_ratio"),
         "towerwind_source": "identified model",
         "summary_key": "identification.tower_fa.damping_ratio"},
        {"quantity": "1st FA frequency, structural model (Hz)", "thesis": m1["fast_frequency_hz"],
         "towerwind": _get(modal, "tower_fa", "frequency_hz"), "towerwind_source": sim_src,
         "summary_key": "modal.tower_fa.frequency_hz"},
        {"quantity": "1st FA damping ratio, structural model (-)",
         "thesis": m1["fast_damping_ratio"], "towerwind": _get(modal, "tower_fa", "damping_ratio"),
         "towerwind_source": sim_src, "summary_key": "modal.tower_fa.damping_ratio"},
        {"quantity": "2nd FA frequency, identified (Hz)", "thesis": m2["identified_frequency_hz"],
         "towerwind": _get(ident, "tower_fa2", "frequency_hz"),
         "towerwind_source": "identified model (nearest mode)",
         "summary_key": "identification.tower_fa2.frequency_hz"},
        {"quantity": "2nd FA frequency, structural model (Hz)", "thesis": m2["fast_frequency_hz"],
         "towerwind": _get(modal, "tower_fa2", "frequency_hz"), "towerwind_source": sim_src,
         "summary_key": "modal.tower_fa2.frequency_hz"},
        {"quantity": "VAF, recorded thrust input, independent records (%)",
         "thesis": ref["vaf_percent"], "towerwind": ident.get("vaf_validation_percent"),
         "towerwind_source": "identified model on the test records",
         "summary_key": "identification.vaf_validation_percent"},
        {"quantity": "VAF on the identification record (%)", "thesis": None,
         "towerwind": ident.get("vaf_percent"), "towerwind_source": "identified model",
         "summary_key": "identification.vaf_percent"},
    ]
    for which, label in (("test1", "test 1 (18 m/s, TI 16 %)"),
                         ("test2", "test 2 (25 m/s, TI 12 %)")):
        tref = ref["tests"][which]
        name, test = _thesis_test_for(results, which)
        src = f"record {name}" if name else "no record of this kind in this run"
        est = _get(test, "evaluation", "estimates") or {}
        mc = _get(test, "evaluation", "mean_comparison") or {}
        wind_key = _THESIS_WIND if _THESIS_WIND in mc else next(iter(mc), None)
        if name is None:
            # nothing to compare: one row says so, not four rows of "None" keys
            rows.append({"quantity": f"{label}: thrust error and mean winds",
                         "thesis": tref["thrust_mean_abs_error_percent"], "towerwind": None,
                         "towerwind_source": "no record of this kind in this run",
                         "summary_key": None})
            continue
        wsrc = f", {wind_key}" if wind_key else ""
        rows += [
            {"quantity": f"{label}: thrust error, mean |F̂-F|/mean |F| (%)",
             "thesis": tref["thrust_mean_abs_error_percent"],
             "towerwind": _get(est, _THESIS_THRUST, "thrust_mean_abs_error_percent"),
             "towerwind_source": f"{src}, KF + RLS",
             "summary_key": f"tests.{name}.estimates.{_THESIS_THRUST}."
                            "thrust_mean_abs_error_percent"},
            {"quantity": f"{label}: mean effective wind (m/s)",
             "thesis": tref["effective_mean_mps"],
             "towerwind": _get(mc, wind_key or "", "effective_mean_mps"),
             "towerwind_source": f"{src}{wsrc}",
             "summary_key": f"tests.{name}.mean_comparison.{wind_key}.effective_mean_mps"},
            {"quantity": f"{label}: mean wind over the rotor plane (m/s)",
             "thesis": tref["rotor_plane_mean_mps"],
             "towerwind": _get(mc, wind_key or "", "rotor_plane_mean_mps"),
             "towerwind_source": f"{src}, wind field",
             "summary_key": f"tests.{name}.mean_comparison.{wind_key}.rotor_plane_mean_mps"},
            {"quantity": f"{label}: mean hub-height wind (m/s)",
             "thesis": tref["hub_height_mean_mps"],
             "towerwind": _get(mc, wind_key or "", "hub_height_mean_mps"),
             "towerwind_source": f"{src}, Wind1VelX",
             "summary_key": f"tests.{name}.mean_comparison.{wind_key}.hub_height_mean_mps"},
        ]
    return rows


def _modal_rows(results: dict[str, Any]) -> list[dict[str, Any]]:
    ident = results.get("identify", {})
    modal = results.get("modal", {})
    rows = []
    for mode, key in (("1st FA", "tower_fa"), ("2nd FA", "tower_fa2")):
        rows.append({"mode": mode, "source": "towerwind identified model",
                     "frequency_hz": _get(ident, key, "frequency_hz"),
                     "damping_ratio": _get(ident, key, "damping_ratio")})
        rows.append({"mode": mode, "source": "towerwind simulator modal analysis (structure)",
                     "frequency_hz": _get(modal, key, "frequency_hz"),
                     "damping_ratio": _get(modal, key, "damping_ratio")})
        for r in modal.get("openfast_reference", []):
            if r["mode"] == mode:
                rows.append({"mode": mode, "source": r["method"],
                             "frequency_hz": r["frequency_hz"],
                             "damping_ratio": r["damping_ratio"]})
        t = pl.THESIS_REFERENCE["tower_modes"][0 if mode == "1st FA" else 1]
        rows.append({"mode": mode, "source": "thesis Table 3.1, FAST",
                     "frequency_hz": t["fast_frequency_hz"],
                     "damping_ratio": t["fast_damping_ratio"]})
        rows.append({"mode": mode, "source": "thesis Table 3.1, identified",
                     "frequency_hz": t["identified_frequency_hz"],
                     "damping_ratio": t["identified_damping_ratio"]})
    return rows


def _metric_rows(entries: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    skip = {"name", "truth", "kind", "baseline"}
    rows = []
    for k, v in (entries or {}).items():
        if v.get("kind") != kind:
            continue
        label = "hub anemometer (baseline)" if v.get("baseline") else _METHOD_LABELS.get(k, k)
        rows.append({"estimate": k, "method": label, "truth": v.get("truth"),
                     **{mk: mv for mk, mv in v.items() if mk not in skip}})
    return rows


#: settings that only drive the simulated records / only the OpenFAST records
_SIMULATION_SETTINGS = ("duration", "id_duration", "spinup", "dt", "id_wind_speed",
                        "id_turbulence_intensity", "id_seed", "prbs_amplitude_deg",
                        "prbs_clock_s", "tests", "grid_width", "grid_points", "field_dt",
                        "shear_exponent")
_OPENFAST_SETTINGS = ("openfast_t_min", "openfast_t_max")


def _settings_used(settings: dict[str, Any], mode: str | None) -> dict[str, Any]:
    """The settings this run used: the simulated test definitions mean nothing for
    OpenFAST records (and the OpenFAST window nothing for simulated ones)."""
    unused = _SIMULATION_SETTINGS if mode == "openfast" else _OPENFAST_SETTINGS
    return {k: v for k, v in settings.items() if k not in unused}


def build_report(out: Path, results: dict[str, Any], settings, runner, *, started: float
                 ) -> dict[str, Any]:
    """Write ``summary.json`` and then ``report.html`` (atomically) into ``out``.

    Parameters
    ----------
    out : pathlib.Path
        Report directory.
    results : dict
        Stage results.
    settings : DemoSettings
    runner : towerwind.demo.runner._Stages
        For the stage directories and timings.
    started : float
        ``time.perf_counter()`` at the start of the run.

    Returns
    -------
    dict
        The summary as written to ``summary.json``.
    """
    from towerwind.evaluate import Report

    folders = _publish(runner, out)
    mode = results.get("mode")
    tinfo = results.get("turbine", {})
    title = (f"towerwind demo: {tinfo.get('name')} "
             + ("(reduced-order simulator)" if mode == "simulated"
                else f"(OpenFAST records in {results.get('openfast_dir')})"))
    rep = Report(title)
    used_settings = _settings_used(settings.to_dict(), mode)
    rep.add_settings({"mode": mode, "turbine": tinfo, **used_settings})

    # ---- overview
    sec = rep.add_section("Overview")
    sec.add_paragraph(
        "The chain of Saberi Nasrabad (2016): BEM aerodynamics, subspace identification of the "
        "tower from closed-loop data with a ±0.5° random binary pitch perturbation (§3.5.2), "
        "Kalman filter + RLS thrust estimation from the tower-top fore-aft deflection (TTDspFA), "
        "inverse aerodynamics to the rotor-effective wind, and the turbulent tests of chapter 5, "
        "with the alternatives and baselines towerwind offers. Every towerwind number below was "
        "computed in this run; the literal numbers are the thesis's and OpenFAST's references.")
    if mode == "openfast":
        sec.add_paragraph(
            f"Records: OpenFAST outputs in {results.get('openfast_dir')}; identification on "
            f"{_get(results, 'records', 'identification', 'record')}, estimation on "
            f"{', '.join(results.get('tests', {}))}. Truth: RtAeroFxh (aerodynamic thrust) and "
            "RtVAvgxh (AeroDyn's rotor-averaged relative inflow).")
        for rec in _get(results, "openfast_records", "skipped") or []:
            sec.add_paragraph(f"Skipped record {rec['record']}: {rec['reason']}.")
    else:
        sec.add_paragraph(
            "Records: towerwind's reduced-order closed-loop simulator (tower FA/SS modes, "
            "blade flap, flexible drivetrain, BEM aerodynamics, the turbine's built-in pitch "
            "controller) in IEC Kaimal turbulence from towerwind.wind. Truth: RtAeroFxh and "
            "RtVAvgxh of the simulator.")
    timing = [{"stage": k, "what": v["label"], "seconds": v["seconds"], "cached": v["cached"]}
              for k, v in runner.timings.items()]
    sec.add_table(timing, caption="Stages (cached = reused from an earlier run)",
                  float_format="{:.1f}")

    # ---- thesis comparison
    comp = thesis_comparison(results)
    sec = rep.add_section("Thesis comparison")
    sec.add_paragraph(
        "Side by side: the thesis's numbers (Table 3.1, the VAF of §3.6, Tables 5.2 and 5.3) and "
        "towerwind's on the same kind of test. The thesis's structural references are FAST v7 "
        "values of its own WindPACT model; towerwind's are its simulator's modal analysis "
        "(OpenFAST v5 references in the identification section).")
    sec.add_table(comp, caption="Thesis against towerwind")

    # ---- aerodynamics
    aero = results.get("aero", {})
    sec = rep.add_section("Aerodynamics (thesis chapter 2)")
    sec.add_paragraph(
        f"Steady BEM surface on {aero.get('n_tsr')} tip-speed ratios x {aero.get('n_pitch')} "
        f"pitch angles ({aero.get('n_not_converged')} points not converged); max C_P "
        f"{aero.get('max_cp', float('nan')):.4f} at TSR "
        f"{aero.get('tsr_at_max_cp', float('nan')):.3g}"
        f", pitch {aero.get('pitch_at_max_cp_deg', float('nan')):.3g}°. Files: "
        f"aero/cp_ct_cq.nc (NetCDF), aero/Cp_Ct_Cq.txt (ROSCO format).")
    for key, cap in (("contours", "C_P and C_T over tip-speed ratio and pitch"),
                     ("slices", "C_P and C_T against tip-speed ratio at fixed pitch")):
        f = _get(aero, "figures", key)
        if f:
            sec.add_figure(runner.dirs["aero"] / f, caption=cap)
    bem = results.get("bem", {})
    rows = [{"wind input": k, **{mk: mv for mk, mv in v.items() if mk != "wind_channel"}}
            for k, v in bem.items() if isinstance(v, dict) and "thrust_mean_abs_error_percent" in v]
    src = "OpenFAST (AeroDyn)" if mode == "openfast" else "the simulator"
    sec.add_paragraph(f"BEM thrust from the record's wind, rotor speed and pitch against the "
                      f"aerodynamic thrust RtAeroFxh of {src} on the identification record "
                      "(thesis Figs 2.7, 3.6d).")
    if rows:
        sec.add_table(rows, caption="Steady BEM thrust against RtAeroFxh")
    f = _get(bem, "figures", "bem_thrust")
    if f:
        sec.add_figure(runner.dirs["bem"] / f, caption=f"BEM against {src}")

    # ---- identification
    ident = results.get("identify", {})
    sec = rep.add_section("Tower identification (thesis §3.4-3.6)")
    idrec = results.get("records", {}).get("identification", {})
    case = idrec.get("case") or {}
    if case:
        sec.add_paragraph(
            f"Identification record: {case.get('wind_speed')} m/s, TI "
            f"{100 * case.get('turbulence_intensity', float('nan')):.0f} %, "
            f"{case.get('duration_s')} s after {case.get('spinup_s')} s spin-up, closed loop "
            f"with a ±{case.get('prbs_amplitude_deg')}° random binary pitch perturbation "
            f"(clock {settings.prbs_clock_s} s).")
    else:
        sec.add_paragraph(f"Identification record: {idrec.get('record')}.")
    sec.add_paragraph(
        f"N4SID from RtAeroFxh (N) to TTDspFA (m), decimated by {settings.decimate} "
        f"(dt {ident.get('dt_s')} s), order {ident.get('order')} (automatic from the "
        f"singular values); VAF {ident.get('vaf_percent', float('nan')):.2f} % on the "
        f"identification record, {ident.get('vaf_validation_percent') or float('nan'):.2f} % "
        "on the independent records (recorded thrust as input); with the BEM thrust as input "
        f"(aero error included, thesis Fig 3.7): "
        f"{ident.get('vaf_validation_bem_input_percent') or float('nan'):.2f} %. Calibration of "
        f"the BEM surface on the identification record: thrust x"
        f"{_get(ident, 'calibration', 'thrust_scale') or float('nan'):.4f}, torque x"
        f"{_get(ident, 'calibration', 'torque_scale') or float('nan'):.4f}.")
    if ident.get("identification_fallback"):
        sec.add_paragraph(f"Note: {ident['identification_fallback']}.")
    if ident.get("calibration_note"):
        sec.add_paragraph(f"Note: {ident['calibration_note']}")
    sec.add_table(_modal_rows(results), caption="Tower modes: identified, simulator, OpenFAST, "
                  "thesis", float_format="{:.4g}")
    sec.add_table(ident.get("modes", []), caption="All underdamped modes of the identified model")
    if ident.get("validation"):
        sec.add_table(ident["validation"], caption="VAF per validation record (%)")
    for key, cap in (("singular_values", "Singular values and the chosen order (thesis Fig 3.4)"),
                     ("comparison_training", "Identification record: measured and simulated "
                      "TTDspFA, time and frequency"),
                     ("comparison_validation", "Independent record, recorded thrust as input "
                      "(thesis Fig 3.7)"),
                     ("comparison_validation_bem", "Independent record, BEM thrust as input")):
        f = _get(ident, "figures", key)
        if f:
            sec.add_figure(runner.dirs["identify"] / f, caption=cap)

    # ---- inverse aerodynamics
    inv = results.get("inverse", {})
    sec = rep.add_section("Inverse aerodynamics (thesis §4.2)")
    sec.add_paragraph(
        f"Neural network {tuple(inv.get('hidden_layer_sizes', []))} (tanh) from "
        "[log(2F/(ρπR⁴Ω²)), β] to the tip-speed ratio, trained on the operating branch of the "
        f"BEM C_T/λ² surface ({inv.get('n_samples')} samples, {inv.get('max_iter')} epochs, "
        f"{inv.get('train_seconds', float('nan')):.1f} s). Validation: held-out samples and "
        f"{inv.get('n_check')} random operating points against the exact (table) inverse.")
    sec.add_table([{k: inv.get(k) for k in ("validation_rmse_tsr", "validation_rmse_wind_rel",
                                            "wind_rmse_mps", "wind_max_abs_error_mps")}],
                  caption="Inverse-aerodynamics validation error")

    # ---- tests
    for name, test in results.get("tests", {}).items():
        ev = test.get("evaluation", {})
        d = runner.dirs.get(f"evaluate_{name}")
        sec = rep.add_section(f"Estimation: {test.get('label', name)}")
        case = test.get("case", {})
        sec.add_paragraph(
            "Methods: KF + RLS of the thesis (exact and neural inverse), the augmented KF, the "
            "fused rotor + tower EKF (also with its dynamic correction fitted on the "
            "identification record), the ROSCO-style rotor EKF and the hub anemometer "
            f"(Wind1VelX). Case: {', '.join(f'{k} {v}' for k, v in case.items() if k != 'stats')}."
            f" Estimation throughput (samples/s): "
            f"{_get(test, 'estimate', 'samples_per_second')}.")
        sec.add_table(_metric_rows(ev.get("estimates"), "thrust"),
                      caption="Thrust estimates against RtAeroFxh (thesis Table 5.2)")
        sec.add_table(_metric_rows(ev.get("estimates"), "wind"),
                      caption="Wind estimates and baselines")
        bands = ev.get("wind_error_by_band") or {}
        if bands:
            sec.add_table([{"estimate": k, **v} for k, v in bands.items()],
                          caption="Wind error RMS (m/s) by frequency band (Hz), mean removed; "
                                  "'total' is the error standard deviation")
        mc = ev.get("mean_comparison") or {}
        if mc:
            sec.add_table([{"estimate": k, **v} for k, v in mc.items()],
                          caption="Mean wind speeds (thesis Table 5.3)")
        cm = ev.get("correlation_maps") or {}
        if cm:
            sec.add_table([{"signal": k, **v} for k, v in cm.items()],
                          caption="Correlation with the wind field (thesis eq 5.1, Figs 5.3, 5.6)")
        for key, f in (ev.get("figures") or {}).items():
            if d is not None and (d / f).is_file():
                sec.add_figure(d / f, caption=key.replace("_", " "))
        for note in ev.get("notes") or []:
            sec.add_paragraph(f"Note: {note}")

    # ---- summary.json
    summary = {
        "complete": True,
        "mode": mode,
        "turbine": tinfo,
        "aero": {**{k: v for k, v in aero.items() if k != "figures"},
                 "bem_vs_record_thrust": {k: v for k, v in bem.items() if isinstance(v, dict)
                                          and k != "figures"}},
        "identification": {k: v for k, v in ident.items() if k != "figures"},
        **({"openfast_records": results["openfast_records"]}
           if "openfast_records" in results else {}),
        "modal": results.get("modal", {}),
        "inverse": inv,
        "tests": {name: {"label": t.get("label"), "case": t.get("case"),
                         **{k: v for k, v in (t.get("evaluation") or {}).items()},
                         "estimation": {k: v for k, v in (t.get("estimate") or {}).items()}}
                  for name, t in results.get("tests", {}).items()},
        "thesis_comparison": comp,
        "stages": {k: {kk: vv for kk, vv in v.items()} for k, v in runner.timings.items()},
        "folders": folders,
        "seconds": time.perf_counter() - started,
    }
    rep.summary.update(summary)
    rep.write_json(out / "summary.json")
    rep.write_html(out / "report.html")
    return rep.to_dict()
