"""``towerwind identify``: subspace identification of the tower from a record."""

from __future__ import annotations

import time
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("identify")
    def identify(
        data: Path = typer.Argument(..., help="Record: .outb/.out/.nc/.parquet/.csv with "
                                    "OpenFAST channel names"),
        input: str = typer.Option("RtAeroFxh", "--input",
                                  help="Input(s), comma-separated: RtAeroFxh, bem, "
                                  "rotor_tilt (tilt moment from RootMyc1..3 and Azimuth) or "
                                  "channel names, e.g. RtAeroFxh,rotor_tilt"),
        output: str = typer.Option("TTDspFA", "--output",
                                   help="Tower channel: TTDspFA, YawBrTAxp, TwrBsMyt..."),
        order: str = typer.Option("auto", "--order", help="auto or an integer"),
        decimate: int = typer.Option(2, "--decimate", help="Anti-aliased decimation factor"),
        t_min: float = typer.Option(60.0, "--t-min", help="Discard t < T_MIN s (start-up)"),
        t_max: float = typer.Option(None, "--t-max", help="Discard t > T_MAX s"),
        horizon: int = typer.Option(None, "--horizon", help="Block rows (default: from data)"),
        validate: list[Path] = typer.Option(None, "--validate",
                                            help="Other record(s) for the validation VAF"),
        turbine: str = typer.Option(None, "--turbine",
                                    help="Turbine name/.yaml/.fst (for --input bem and the "
                                         "estimator calibration)"),
        wind_channel: str = typer.Option("RtVAvgxh", "--wind-channel",
                                         help="Rotor-averaged wind channel (m/s) for --input "
                                              "bem and the calibration (a lidar's in the "
                                              "field)"),
        calibrate_: bool = typer.Option(
            True, "--calibrate/--no-calibrate",
            help="With a turbine (--turbine, or named by the record) and the wind channel in "
                 "the record: also calibrate the fused estimator here (BEM thrust/torque "
                 "scales, dynamic correction; the rls and augmented settings) and store it in "
                 "the model file, which then holds the whole tuned estimator"),
        method: str = typer.Option("pbsid", "--method",
                                   help="pbsid (closed-loop consistent, default) or n4sid"),
        out: Path = typer.Option(..., "--out", help="Model JSON to write"),
        json_out: bool = typer.Option(False, "--json", help="Print a JSON summary"),
        plots: Path = typer.Option(None, "--plots", help="Folder for the figures"),
        operating_input: str = typer.Option(
            "Wind1VelX", "--operating-input",
            help="Undisturbed-wind channel for the operating (aero-damped) modes; "
            "'none' to skip"),
    ) -> None:
        """Identify the thrust-to-tower state-space model and write it as JSON."""
        import warnings

        import numpy as np

        from towerwind.cli._common import dumps
        from towerwind.exceptions import InputDataError
        from towerwind.io import read_record
        from towerwind.sysid import identify_tower, resample_to, tower_signals
        from towerwind.sysid.tower import operating_modes

        t_start = time.perf_counter()
        if "," in output:
            from towerwind.exceptions import ConfigurationError

            raise ConfigurationError(f"--output {output!r}: one tower channel per model "
                                     "(identify one model per sensor)")
        from towerwind.cli._common import prepare_output

        prepare_output(out)  # before the identification, not after it
        if plots is not None:
            prepare_output(plots, directory=True, option="--plots")
        inputs = [s.strip() for s in input.split(",") if s.strip()]
        input_arg: str | list[str] = inputs[0] if len(inputs) == 1 else inputs
        if order == "auto":
            order_arg: int | str = "auto"
        else:
            try:
                order_arg = int(order)
            except ValueError:
                raise InputDataError(f"--order {order!r}: expected 'auto' or an integer") from None
        ds = read_record(data, nan="keep")  # gaps in unused channels do not matter
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            model = identify_tower(ds, input=input_arg, output=output, method=method,
                                   order=order_arg, horizon=horizon, decimate=decimate,
                                   t_min=t_min, t_max=t_max, turbine=turbine,
                                   wind_channel=wind_channel)

            def scored(record, role="identification"):
                u, y, dt, info = tower_signals(record, input=input_arg, output=output,
                                               t_min=t_min, t_max=t_max, turbine=turbine,
                                               wind_channel=wind_channel, role=role)
                u = resample_to(u, dt, model.dt)
                y = resample_to(y, dt, model.dt)
                return u, y, info, float(np.mean(model.vaf(u, y)))

            u_tr, y_tr, info_tr, vaf_train = scored(ds)
            val = [(p, *scored(read_record(p, nan="keep"), "validation"))
                   for p in (validate or [])]
            operating = None
            if operating_input.lower() != "none" and operating_input in ds.data_vars:
                operating = operating_modes(ds, model, wind_channel=operating_input,
                                            output=output, decimate=decimate,
                                            t_min=t_min, t_max=t_max)
        _refuse_unusable(model, vaf_train, ds, t_min=t_min, t_max=t_max, decimate=decimate)
        calibration = None
        tname = turbine or _record_turbine(ds)
        if calibrate_ and tname and wind_channel in ds.data_vars:
            from towerwind.estimate.pipeline import store_calibration
            from towerwind.exceptions import ConfigurationError, ModelError
            from towerwind.pipeline import calibrate_aero
            from towerwind.turbine import load_turbine

            with warnings.catch_warnings():
                if turbine:  # identify_tower loaded it already and its warnings are shown
                    from towerwind.turbine.openfast import TurbineWarning

                    warnings.simplefilter("ignore", TurbineWarning)
                t_obj = load_turbine(tname)
            cal_ds = ds if t_max is None else ds.sel(time=slice(None, t_max))
            try:
                # the thesis KF + RLS and the augmented KF are tuned here too (about 1 s
                # each): the model file is then the whole tuned estimator
                calibration = calibrate_aero(cal_ds, t_obj, t_min=t_min,
                                             wind_channel=wind_channel, model=model,
                                             tune=("rls", "augmented"))
            except (InputDataError, ConfigurationError, ModelError) as exc:
                # the model is still good; only the estimator calibration is missing
                typer.secho(f"warning: no calibration stored: {exc}", fg=typer.colors.YELLOW,
                            err=True)
            else:
                store_calibration(model, calibration, record=_absolute(data), turbine=t_obj)
        elif calibrate_ and tname:
            typer.secho(f"note: no calibration stored: {data} has no wind reference channel "
                        f"{wind_channel!r} (pass --wind-channel, e.g. a lidar's rotor "
                        "average); `towerwind estimate` then runs uncalibrated unless given "
                        "--calibration-record", err=True)
        elif calibrate_ and not tname:
            named = ds.attrs.get("turbine")
            why = (f"the record names turbine {named!r}, which is neither a built-in turbine "
                   "nor a file here" if named else "the record names no turbine")
            typer.secho(f"note: no calibration stored: {why} (give --turbine NAME|PATH to "
                        "store the fused estimator's calibration in the model file)", err=True)
        shown: set[str] = set()
        for w in caught:
            text = str(w.message)
            # a deck read twice warns twice; a dependency's deprecation is not the user's
            if text in shown or issubclass(w.category, DeprecationWarning):
                continue
            shown.add(text)
            typer.secho(f"warning: {text}", fg=typer.colors.YELLOW, err=True)
        model.meta["vaf_percent"] = vaf_train
        if operating is not None:
            model.meta["operating_modes"] = operating
        if val:
            model.meta["validation"] = [{"source": str(p), "vaf_percent": v}
                                        for p, _, _, _, v in val]
            for p, _, _, _, v in val:
                if not v >= MIN_VALIDATION_VAF_PERCENT:
                    typer.secho(
                        f"warning: validation VAF {v:.1f} % on {p}: the model explains under "
                        f"{MIN_VALIDATION_VAF_PERCENT:g} % of the tower motion there (OpenFAST "
                        "validation records give 89-99 %); identify on a record nearer that "
                        "one's operating point, or on a longer one", fg=typer.colors.YELLOW,
                        err=True)
        model.to_json(out)
        if plots is not None:
            import matplotlib

            matplotlib.use("Agg")
            from towerwind.sysid.plots import plot_comparison, plot_singular_values

            plots.mkdir(parents=True, exist_ok=True)
            plot_singular_values(model, plots / "singular_values.png")
            plot_comparison(model, u_tr, y_tr, plots / "comparison_training.png",
                            title=f"{data.name} (training)", t0=info_tr["t_range"][0])
            for k, (p, u_v, y_v, info_v, _) in enumerate(val):
                plot_comparison(model, u_v, y_v, plots / f"comparison_validation_{k + 1}.png",
                                title=f"{p.name} (validation)", t0=info_v["t_range"][0])
        oscillating = [d for d in model.modes() if d["damping_ratio"] < 1.0]
        summary = {
            "order": model.order,
            # the structural modes: an N4SID model of order n also has poles that only fit
            # the noise (heavily damped, or at the Nyquist frequency); they stay listed,
            # flagged, in modes_structural
            "modes": [{"frequency_hz": d["frequency_hz"], "damping_ratio": d["damping_ratio"]}
                      for d in oscillating if d["structural"]],
            # thrust (and moment) inputs carry the aerodynamic damping force, so the modes
            # of this model are the structural ones (in operation); the operating,
            # aero-damped mode comes from a second identification with undisturbed wind
            "modes_structural": [{"frequency_hz": d["frequency_hz"],
                                  "damping_ratio": d["damping_ratio"],
                                  "participation": d["participation"],
                                  "structural": d["structural"]}
                                 for d in oscillating],
            "modes_operating": operating,
            "inputs": list(model.input_names),
            "vaf_percent": vaf_train,
            "vaf_validation_percent": (float(np.mean([v[-1] for v in val])) if val else None),
            "samples": model.meta["samples"],
            "calibration": ({"thrust_scale": calibration["thrust_scale"],
                             "torque_scale": calibration["torque_scale"],
                             "dynamic_correction_fit_rmse_mps":
                                 calibration.get("dynamic_correction", {}).get("fit_rmse"),
                             "thrust_correction_fit_rmse_N":
                                 calibration.get("thrust_correction", {}).get("fit_rmse")}
                            if calibration else None),
            "seconds": time.perf_counter() - t_start,
        }
        if json_out:
            typer.echo(dumps(summary))
        else:
            typer.echo(f"wrote {out}: order {model.order}, VAF {vaf_train:.1f} %"
                       + (f", validation {summary['vaf_validation_percent']:.1f} %" if val
                          else ""))
            for d in summary["modes"]:
                typer.echo(f"  mode {d['frequency_hz']:.4f} Hz, damping {d['damping_ratio']:.4f}")
            n_other = len(summary["modes_structural"]) - len(summary["modes"])
            if n_other:
                from towerwind.sysid.modal import STRUCTURAL_DAMPING_MAX

                typer.echo(f"  (+{n_other} noise pole(s): damping >= "
                           f"{STRUCTURAL_DAMPING_MAX:g} or at the Nyquist frequency; --json "
                           "lists them in modes_structural)")


#: Below this VAF (%) on a --validate record the model is warned about (the OpenFAST
#: validation records give 89-99 %, docs/sysid.md).
MIN_VALIDATION_VAF_PERCENT = 50.0

#: Below this VAF (%) on its own training record a model explains nothing of the tower.
MIN_USABLE_VAF_PERCENT = 10.0


def _refuse_unusable(model, vaf, ds, *, t_min, t_max, decimate) -> None:
    """An unstable model or one with (almost) no VAF is an error, not a written file."""
    import numpy as np

    from towerwind.exceptions import ModelError

    problems = []
    if not model.is_stable():
        p = np.abs(model.poles())
        problems.append(f"it is unstable (largest pole magnitude {p.max():.4f})")
    if not np.isfinite(vaf) or vaf < MIN_USABLE_VAF_PERCENT:
        problems.append(f"its VAF on the training record is {vaf:.1f} % "
                        f"(< {MIN_USABLE_VAF_PERCENT:g} %)")
    if not problems:
        return
    t = ds["time"].values
    t1 = t[-1] if t_max is None else min(t_max, t[-1])
    used = max(0.0, float(t1 - max(t_min, t[0])))
    nyq = 0.5 / (float(np.median(np.diff(t))) * decimate)
    # only the advice that applies: "use more record" on 600 s, or "lower --decimate" at
    # --decimate 1, sends the user the wrong way
    advice = []
    if used < 200.0:
        advice.append("identify on at least 200-300 s of operation (120 s is the minimum "
                      "accepted)")
    if nyq < 2.0:
        advice.append("keep the Nyquist frequency well above the tower's first mode (lower "
                      "--decimate)")
    elif nyq > 20.0:
        advice.append(f"try a lower sample rate (--decimate {2 * decimate} or more; this "
                      f"run used {decimate}): at {2 * nyq:.3g} Hz the fit spends its order "
                      "on the noise above the tower's modes")
    advice.append("check the input and output channels")
    raise ModelError(
        f"identified model is not usable: {' and '.join(problems)}. It used {used:.0f} s of "
        f"record (t >= {t_min:g} s) at a Nyquist frequency of {nyq:.3g} Hz: "
        + "; ".join(advice))


def _record_turbine(ds) -> str | None:
    """The turbine a record says it belongs to, if it can be loaded: its name when that is
    a built-in or an existing file, else the description file it was simulated from."""
    from pathlib import Path

    from towerwind.turbine import BUILTIN_TURBINES

    name = ds.attrs.get("turbine")
    if name and (str(name).lower() in BUILTIN_TURBINES or Path(str(name)).is_file()):
        return str(name)
    src = ds.attrs.get("turbine_source")
    if src and Path(str(src)).is_file():
        return str(src)
    return None


def _absolute(path: Path) -> str:
    """The record's path as stored in a model file: absolute, so it outlives the cwd."""
    try:
        return str(Path(path).absolute())
    except OSError:
        return str(path)
