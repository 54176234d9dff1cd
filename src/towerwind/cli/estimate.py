"""``towerwind estimate``: thrust and rotor-effective wind from a record."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("estimate")
    def estimate(
        data: Path = typer.Argument(..., help="Record (.outb/.nc/.parquet/.csv)"),
        turbine: str = typer.Option(..., "--turbine", help="Built-in name, .yaml or .fst"),
        model: Path = typer.Option(None, "--model", help="Tower model JSON (towerwind identify)"),
        measurement: str = typer.Option(None, "--measurement",
                                        help="TTDspFA | YawBrTAxp | TwrBsMyt (must be the "
                                             "model's output; default: the model's)"),
        method: list[str] = typer.Option(None, "--method",
                                         help="rls | augmented | rotor-ekf | fused | "
                                              "fused-dyn | fused-ekf (repeatable; default: "
                                              "fused, the best: the rotor + tower EKF with "
                                              "the calibration's dynamic correction when "
                                              "there is one; fused-ekf without it)"),
        t_min: float = typer.Option(60.0, "--t-min", help="Start of the scored window (s)"),
        noise_deflection: float = typer.Option(0.001, "--noise-deflection",
                                               help="TTDspFA sensor noise added (m RMS)"),
        noise_accel: float = typer.Option(0.08, "--noise-accel",
                                          help="YawBrTAxp sensor noise added (m/s^2 RMS)"),
        noise_moment: float = typer.Option(1e5, "--noise-moment",
                                           help="TwrBsMyt sensor noise added (N m RMS)"),
        seed: int = typer.Option(0, "--seed", help="Seed of the sensor noise"),
        calibration_record: Path = typer.Option(
            None, "--calibration-record",
            help="Record with a known rotor-effective wind (RtVAvgxh, or a lidar: "
                 "--wind-reference) to calibrate the BEM thrust/torque scale and (with "
                 "--model) the dynamic correction of fused; with RtAeroFxh it also "
                 "tunes rls / augmented when asked for; default: the calibration stored "
                 "in the model file, else one made on the model's identification record "
                 "when it has the wind reference, else none"),
        no_calibration: bool = typer.Option(False, "--no-calibration",
                                            help="Run uncalibrated (steady BEM as is)"),
        wind_reference: str = typer.Option(
            None, "--wind-reference",
            help="Channel of the calibration record with the reference rotor-effective wind "
                 "(m/s), e.g. a lidar's; without RtAeroFxh/RtAeroMxh the thrust and torque "
                 "scales come from the tower model's static gain and the drivetrain balance "
                 "[default: RtVAvgxh]"),
        baseline: list[str] = typer.Option(
            None, "--baseline",
            help="Peer estimator run side by side (repeatable): rosco (ROSCO's compiled "
                 "EKF, WE_Mode 2; needs the rosco package) | welib (welib's tower-nacelle "
                 "Kalman filter with the accelerometer NcIMUTAxs, else YawBrTAxp, + "
                 "--noise-accel; needs welib and the record's OpenFAST deck: --turbine "
                 "X.fst, or an .fst next to "
                 "the record or in its input_deck/)"),
        deck: Path = typer.Option(
            None, "--deck",
            help="OpenFAST .fst of the record for --baseline welib (default: --turbine when "
                 "it is an .fst, else one next to the record or in its input_deck/)"),
        rosco_discon: Path = typer.Option(
            None, "--rosco-discon",
            help="ROSCO DISCON.IN of the turbine for --baseline rosco (default: the rosco "
                 "package's NREL-5MW one, for the NREL 5MW only: another turbine needs "
                 "its own)"),
        out: Path = typer.Option(..., "--out", help="Output .nc or .parquet"),
        json_: bool = typer.Option(False, "--json", help="Print metrics as JSON"),
    ) -> None:
        """Estimate thrust and rotor-effective wind; score against truth channels if present."""
        import warnings

        import numpy as np

        from towerwind.cli._common import dumps
        from towerwind.estimate.inverse_aero import AeroSurface
        from towerwind.estimate.peers import PEERS
        from towerwind.estimate.pipeline import (
            bridge_input_dropouts,
            calibrate,
            check_scoring_window,
            estimate_record,
            model_calibration,
            score,
        )
        from towerwind.estimate.tower import TowerModel
        from towerwind.exceptions import ConfigurationError
        from towerwind.io import read_record, write_record
        from towerwind.turbine import load_turbine

        if out.suffix.lower() not in (".nc", ".parquet"):
            raise ConfigurationError(f"--out {out}: write .nc or .parquet")  # before the work
        from towerwind.cli._common import prepare_output

        prepare_output(out)  # before the work, not after it
        bad = [b for b in (baseline or []) if b not in PEERS]
        if bad:
            raise ConfigurationError(f"--baseline {bad[0]!r}: choose from {', '.join(PEERS)}")
        _check_exclusive_options(no_calibration=no_calibration,
                                 calibration_record=calibration_record,
                                 wind_reference=wind_reference, baseline=baseline or [],
                                 deck=deck, rosco_discon=rosco_discon)
        wind_reference = wind_reference or "RtVAvgxh"
        ds = read_record(data, nan="keep")
        check_scoring_window(ds, t_min)  # before the work, not after it
        t = load_turbine(turbine)
        # a peer that cannot run is refused now, not after the estimate's work
        peer_setup = {b: _peer_setup(b, data, deck, turbine, t, rosco_discon)
                      for b in dict.fromkeys(baseline or [])}
        tm = TowerModel.load(model) if model is not None else None
        # dropouts: tower channels bridged by prediction, operating inputs held; flagged
        ds = bridge_input_dropouts(ds, keep=tuple(tm.output_names) if tm is not None else ())
        ds_full = ds
        if tm is not None:
            # a model identified on decimated data (identify's default) runs on the record
            # taken at the model's rate: every k-th sample, as a controller calling step()
            # every k-th cycle would
            from towerwind.pipeline import record_at_dt

            ds = record_at_dt(ds, tm.dt)
        if tm is None and measurement is not None:
            raise ConfigurationError(f"--measurement {measurement} needs --model: a tower model "
                                     f"identified for that channel (towerwind identify ... "
                                     f"--output {measurement})")
        if tm is not None:
            # before any calibration: another turbine's model must not get that far
            tm.check_compatible(turbine=t, source=f"--turbine {turbine}")
        if tm is not None and measurement is not None and measurement not in tm.output_names:
            raise ConfigurationError(f"--measurement {measurement} but the model {model} has "
                                     f"output(s) {list(tm.output_names)}")
        surf = AeroSurface.from_turbine(t)
        noise = {"TTDspFA": noise_deflection, "YawBrTAxp": noise_accel, "TwrBsMyt": noise_moment}
        if not method:
            method = ["fused" if tm is not None else "rotor-ekf"]
        cal = None
        cal_source = "none"
        if calibration_record is not None:
            # unused channels may have gaps; calibrate() refuses them in what it uses
            cal_ds = read_record(calibration_record, nan="keep")
            if tm is not None:
                cal_ds = record_at_dt(cal_ds, tm.dt)
            # the thesis KF + RLS and the augmented KF are tuned on the same record
            tune = tuple(m for m in method if m in ("rls", "augmented")) if tm is not None \
                else ()
            cal = calibrate(surf, cal_ds, turbine=t, model=tm, wind_channel=wind_reference,
                            noise=noise, seed=seed + 1, tune=tune)
            cal_source = f"calibration record {calibration_record}"
        elif tm is not None and not no_calibration:
            tune = tuple(m for m in method if m in ("rls", "augmented"))
            cal, cal_source = model_calibration(tm, t, wind_channel=wind_reference,
                                                noise=noise, seed=seed + 1, surface=surf,
                                                tune=tune)
            untuned = [m for m in tune if cal is not None and f"{m}_settings" not in cal
                       and bool(np.all(tm.mean_observable()))]
            if untuned:
                typer.secho(f"note: the model's calibration holds no tuned settings for "
                            f"{', '.join(untuned)} (a model file from before round 14, or "
                            "calibrated on a record without RtAeroFxh): they run with the "
                            "defaults; give --calibration-record with RtAeroFxh, or identify "
                            "again, to tune them", fg=typer.colors.YELLOW, err=True)
        if cal is not None:
            hint = (" (made anew on every run: `towerwind identify --turbine ...` stores it in "
                    "the model file)" if cal_source.startswith("made on") else "")
            typer.secho(f"calibration: {cal_source}{hint}", err=True)
        else:
            why = ("--no-calibration" if no_calibration else
                   "no --model" if tm is None else "the model file carries none")
            typer.secho(f"calibration: none ({why}; the steady BEM is used as it is)", err=True)
        if "fused-dyn" in method and (cal is None or tm is None):
            raise ConfigurationError("--method fused-dyn needs --model and a calibration with a "
                                     "dynamic correction (--calibration-record, or a model "
                                     "identified with --turbine on a record with the wind "
                                     "reference)")
        methods = tuple(method)
        run = tuple(dict.fromkeys(methods + ("rotor-ekf",)))
        est = estimate_record(ds, turbine=t, model=tm, methods=run, surface=surf,
                              calibration=cal if cal is not None else {}, noise=noise, seed=seed,
                              measurement=measurement)
        uncal = ()
        if cal is not None:
            # the same methods without the calibration, as the issue asks for both
            uncal = tuple(dict.fromkeys(_uncalibrated(m) for m in methods))
            with warnings.catch_warnings():
                # the record's checks were shown by the calibrated run; the tower-level one
                # would come again with other (uncalibrated) numbers
                warnings.simplefilter("ignore")
                base = estimate_record(ds, turbine=t, model=tm, methods=uncal, surface=surf,
                                       calibration={}, noise=noise, seed=seed,
                                       measurement=measurement)
            for m in uncal:
                for q in ("RtVAvgxh", "RtAeroFxh"):
                    if f"{q}_{m}_est" in base:
                        est[f"{q}_{m}-uncalibrated_est"] = base[f"{q}_{m}_est"]
        est.attrs["calibration_source"] = cal_source
        for b, setup in peer_setup.items():
            _run_peer(b, setup, est, ds_full, t, surf, noise_accel, seed)
        write_record(est, out)
        if json_:
            res = score(est, ds, t_min=t_min, window_checked=True)  # checked before the work
            without = ({m: res.get(_uncalibrated(m) + "-uncalibrated", {}) for m in methods}
                       if cal is not None else None)
            baselines = {"hub_anemometer": res.get("hub_anemometer", {}),
                         "rotor-ekf": res.get("rotor-ekf", {})}
            baselines.update({b: res.get(b) or ({"unavailable": est.attrs[f"unavailable_{b}"]}
                                                if f"unavailable_{b}" in est.attrs else {})
                              for b in dict.fromkeys(baseline or [])})
            report = {"methods": {m: res.get(m, {}) for m in methods},
                      "without_calibration": without,
                      "calibration_source": cal_source,
                      "baselines": baselines,
                      "calibration": dict(cal) if cal else None, "out": str(out)}
            typer.echo(dumps(report))
        else:
            res = score(est, ds, t_min=t_min, window_checked=True)  # checked before the work
            _print_table(res, methods, cal_source, t_min, tuple(baseline or ()))
            typer.echo(f"wrote {out}")


def _check_exclusive_options(*, no_calibration, calibration_record, wind_reference,
                             baseline, deck, rosco_discon) -> None:
    """Refuse options that the others make meaningless: silently ignoring one would let
    the user believe it was applied."""
    from towerwind.exceptions import ConfigurationError

    if no_calibration and calibration_record is not None:
        raise ConfigurationError(f"--no-calibration and --calibration-record "
                                 f"{calibration_record} exclude each other: give one of them")
    if no_calibration and wind_reference is not None:
        raise ConfigurationError(f"--wind-reference {wind_reference} names the calibration's "
                                 "reference wind, but --no-calibration runs without one: "
                                 "give one of them")
    if deck is not None and "welib" not in baseline:
        raise ConfigurationError(f"--deck {deck} is only used by --baseline welib, which is "
                                 "not asked for")
    if rosco_discon is not None and "rosco" not in baseline:
        raise ConfigurationError(f"--rosco-discon {rosco_discon} is only used by --baseline "
                                 "rosco, which is not asked for")


def _welib_deck(data, deck, turbine_arg):
    """The record's OpenFAST .fst for welib: --deck, else --turbine X.fst, else one next
    to the record or in its input_deck/ (ConfigurationError saying so when none)."""
    from towerwind.estimate import peers
    from towerwind.exceptions import ConfigurationError

    if deck is not None:
        if not deck.is_file():
            raise ConfigurationError(f"--deck {deck}: no such file")
        if deck.suffix.lower() != ".fst":
            raise ConfigurationError(f"--deck {deck}: give the OpenFAST main input file (.fst)")
        return deck
    fst = peers.find_openfast_deck(data, turbine_arg)
    if fst is None:
        raise ConfigurationError(
            f"--baseline welib needs the OpenFAST deck (.fst) of {data}: give it with --deck "
            f"PATH.fst, or --turbine PATH.fst, or put one .fst next to the record or in "
            f"{Path(data).resolve().parent / 'input_deck'}/ (none found there)")
    return fst


def _peer_setup(name, data, deck, turbine_arg, turbine, rosco_discon):
    """What a peer needs, checked before the work: rosco's DISCON.IN, welib's deck."""
    from towerwind.estimate import peers
    from towerwind.exceptions import ConfigurationError

    try:
        if name == "rosco":
            return peers.rosco_files(rosco_discon, turbine)[1]
        return _welib_deck(data, deck, turbine_arg)
    except peers.PeerUnavailable as e:
        raise ConfigurationError(f"--baseline {name}: {e}") from e


def _run_peer(name, setup, est, ds_full, turbine, surf, noise_accel, seed) -> None:
    """Run a peer on the full-rate record; its estimates go into ``est`` at est's times.

    ``setup`` is what :func:`_peer_setup` found: rosco's DISCON.IN or welib's deck."""
    import time

    import numpy as np
    import typer

    from towerwind.estimate import peers

    typer.secho(f"baseline {name}: running ...", err=True)
    t0 = time.perf_counter()
    try:
        if name == "rosco":
            U = peers.rosco_wind_estimate(ds_full, discon=setup, turbine=turbine)
            F = None
        else:
            U, F, _ = peers.welib_wind_estimate(
                ds_full, setup, surf, turbine, accel_noise=noise_accel, seed=seed,
                performance_file=peers.rosco_performance_file(turbine))
    except peers.PeerUnavailable as e:
        # found usable before the run (_peer_setup), failed on this record: the other
        # estimates are kept, the baseline is reported as unavailable with the reason
        typer.secho(f"warning: --baseline {name}: {e}", fg=typer.colors.YELLOW, err=True)
        est.attrs[f"unavailable_{name}"] = str(e)
        return
    el = time.perf_counter() - t0
    tf = ds_full["time"].values
    te = est["time"].values
    est[f"RtVAvgxh_{name}_est"] = ("time", np.interp(te, tf, U),
                                   {"units": "m/s", "long_name": f"{name} wind estimate"})
    if F is not None:
        est[f"RtAeroFxh_{name}_est"] = ("time", np.interp(te, tf, F),
                                        {"units": "N", "long_name": f"{name} thrust estimate"})
    est.attrs[f"samples_per_second_{name}"] = tf.size / el


def _uncalibrated(method: str) -> str:
    """The method run for the without-calibration figures (the fused family: the plain filter)."""
    from towerwind.estimate.pipeline import FUSED_METHODS

    return "fused-ekf" if method in FUSED_METHODS else method


def _print_table(res: dict, methods: tuple[str, ...], cal_source: str, t_min: float,
                 peers: tuple[str, ...] = ()) -> None:
    """The metrics as a table, when the record has truth channels (else nothing)."""
    from rich.console import Console
    from rich.table import Table

    rows = [(m, res.get(m, {})) for m in methods]
    rows += [(f"{m} (uncalibrated)", res[k]) for m in methods
             if (k := _uncalibrated(m) + "-uncalibrated") in res]
    rows += [(f"baseline: {b}", res[b]) for b in ("rotor-ekf", "hub_anemometer",
                                                  *dict.fromkeys(peers))
             if b in res and b not in methods]
    rows = [(name, r) for name, r in rows if "wind_rmse_mps" in r
            or "thrust_mean_abs_error_percent" in r]
    if not rows:
        return
    cols = (("wind_rmse_mps", "RMSE m/s", "{:.3f}"), ("wind_bias_mps", "bias m/s", "{:+.3f}"),
            ("wind_correlation", "corr", "{:.3f}"), ("wind_lag_s", "lag s", "{:+.3f}"),
            ("coherence_mid", "coh 0.1-0.5 Hz", "{:.3f}"),
            ("thrust_mean_abs_error_percent", "thrust err %", "{:.1f}"))
    table = Table(title=f"against RtVAvgxh / RtAeroFxh, t >= {t_min:g} s; calibration: "
                        f"{cal_source}", title_justify="left")
    table.add_column("estimate")
    for _, head, _ in cols:
        table.add_column(head, justify="right")
    for name, r in rows:
        table.add_row(name, *(fmt.format(r[k]) if isinstance(r.get(k), float | int)
                              and r[k] == r[k] else "" for k, _, fmt in cols))
    Console(width=120).print(table)
