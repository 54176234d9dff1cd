"""``towerwind evaluate``: metrics, figures, summary.json and report.html of a record."""

from __future__ import annotations

from pathlib import Path

import typer

from towerwind.exceptions import InputDataError

#: a wind field may miss the rotor disc by this fraction of R (grid rounding)
_COVER_RTOL = 0.01
#: relative hub-height difference between field and turbine that is refused
_HUB_RTOL = 0.02


def check_estimate_turbine(ds, turbine, record) -> None:
    """Refuse ``turbine`` when it is not the turbine the estimates were made for.

    The estimate file's ``attrs["turbine"]`` (name) and, when present,
    ``attrs["turbine_fingerprint"]`` (JSON) are compared physically as for tower
    models (:func:`towerwind.turbine.identity.same_turbine`: radius, hub height, rated
    power and speed within 2 %, blade count).
    """
    from towerwind.turbine.identity import candidate_fingerprints, same_turbine

    name = ds.attrs.get("turbine")
    fp = ds.attrs.get("turbine_fingerprint")
    if not name and fp is None:
        return
    same, reason = same_turbine(name, turbine, fingerprint_a=fp)
    if same:
        return
    if reason:
        why = f": {reason}"
    elif fp is None and not candidate_fingerprints(name):
        why = (f"; {record} names its turbine only, and {name!r} is neither a built-in "
               "turbine nor a description file, so the two cannot be compared "
               "physically: pass the --turbine given to `towerwind estimate`, or omit "
               "--turbine and give --rotor-radius, --hub-height and --n-blades")
    else:
        why = ""
    raise InputDataError(f"{record} holds estimates for turbine {str(name)!r}, not "
                         f"{turbine.name!r} (--turbine){why}")


def check_field_covers_rotor(wind_field, field, rotor_radius, hub_height, *,
                             check_hub: bool = True) -> None:
    """Refuse a wind field whose grid does not cover the rotor disc (or another hub).

    The maps and the rotor-plane mean use the grid points inside the rotor circle
    (radius R about y = 0, z = hub height): a grid smaller than the disc would
    silently average a part of it only. With ``check_hub`` a field generated for
    another hub height (its ``hub_height`` attribute, 2 %) is refused too.
    """
    if rotor_radius is None or hub_height is None:
        return
    R, zh = float(rotor_radius), float(hub_height)
    y = wind_field["y"].values
    z = wind_field["z"].values
    ylo, yhi, zlo, zhi = float(y.min()), float(y.max()), float(z.min()), float(z.max())
    short = {"left (y)": ylo - (-R), "right (y)": R - yhi,
             "bottom (z)": zlo - (zh - R), "top (z)": (zh + R) - zhi}
    bad = {k: v for k, v in short.items() if v > _COVER_RTOL * R}
    if bad:
        by = ", ".join(f"{v:.3g} m at the {k}" for k, v in bad.items())
        raise InputDataError(
            f"wind field {field} (y {ylo:.4g}..{yhi:.4g} m, z {zlo:.4g}..{zhi:.4g} m) does "
            f"not cover the rotor disc (R = {R:.4g} m at hub height {zh:.4g} m: y "
            f"{-R:.4g}..{R:.4g} m, z {zh - R:.4g}..{zh + R:.4g} m); short by {by}. Is it "
            "the field of this turbine's simulation?")
    fh = wind_field.attrs.get("hub_height")
    try:
        fh = float(fh)
    except (TypeError, ValueError):
        return
    if check_hub and fh == fh and abs(fh - zh) > _HUB_RTOL * max(fh, zh):
        raise InputDataError(
            f"wind field {field} was generated for hub height {fh:.4g} m, but the "
            f"turbine's hub is at {zh:.4g} m: is it the field of this turbine's "
            "simulation? (an explicit --hub-height is not checked)")


def register(app: typer.Typer) -> None:
    @app.command("evaluate")
    def evaluate(
        record: Path = typer.Argument(..., help="Record with *_est variables (.nc, .outb, ...)"),
        out: Path = typer.Option(..., "--out", help="Output directory"),
        field: Path = typer.Option(None, "--field",
                                   help="Wind field (.npz, .nc, .bts) for the maps"),
        rotor_radius: float = typer.Option(None, "--rotor-radius", help="Rotor radius R (m)"),
        hub_height: float = typer.Option(None, "--hub-height", help="Hub height (m)"),
        turbine: str = typer.Option(None, "--turbine",
                                    help="Turbine (built-in name, .yaml, .fst) for R, hub "
                                         "height and blade count"),
        t_min: float = typer.Option(60.0, "--t-min", help="Ignore samples before this time (s)"),
        rotor_speed_rpm: float = typer.Option(None, "--rotor-speed-rpm",
                                              help="Rotor speed for 1P/3P (rpm); default: "
                                                   "mean RotSpeed"),
        tower_fa_hz: float = typer.Option(None, "--tower-fa-hz",
                                          help="1st tower fore-aft frequency to mark (Hz)"),
        blade_hz: float = typer.Option(None, "--blade-hz",
                                       help="Blade frequency to mark (Hz)"),
        n_blades: int = typer.Option(None, "--n-blades", help="Number of blades (default 3)"),
    ) -> None:
        """Compare every *_est variable with its truth; write PNGs, summary.json, report.html."""
        from towerwind.cli._common import prepare_output
        from towerwind.evaluate import as_wind_field, evaluate_record, read_estimates
        from towerwind.evaluate.evaluation import estimate_file_rotor

        prepare_output(out, directory=True)  # fail before reading and scoring the record
        ds = read_estimates(record)
        explicit_hub = hub_height is not None
        if turbine is not None:
            from towerwind.turbine import load_turbine

            t = load_turbine(turbine)
            check_estimate_turbine(ds, t, record)
            rotor = t.rotor
            rotor_radius = rotor.tip_radius if rotor_radius is None else rotor_radius
            hub_height = rotor.hub_height if hub_height is None else hub_height
            n_blades = rotor.n_blades if n_blades is None else n_blades
        wind_field = None
        if field is not None:
            wind_field = as_wind_field(field)
            # without --turbine: the rotor the estimate file gives (attrs, fingerprint),
            # as evaluate_record takes it
            geo = estimate_file_rotor(ds)
            check_field_covers_rotor(
                wind_field, field,
                rotor_radius if rotor_radius is not None else geo["rotor_radius"],
                hub_height if hub_height is not None else geo["hub_height"],
                check_hub=not explicit_hub)
        summary = evaluate_record(
            ds, out, field=wind_field, rotor_radius=rotor_radius, hub_height=hub_height,
            t_min=t_min, rotor_speed_rpm=rotor_speed_rpm, n_blades=n_blades,
            tower_fa_hz=tower_fa_hz, blade_hz=blade_hz,
            report_title=f"towerwind evaluation of {record.name}",
        )
        for key, entry in summary["estimates"].items():
            shown = {k: v for k, v in entry.items()
                     if k not in ("name", "truth", "kind", "baseline", "n_samples")}
            text = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                             for k, v in shown.items())
            label = key if entry["baseline"] else f"{key} vs {entry['truth']}"
            typer.echo(f"{label}: {text}")
        typer.echo(f"wrote {out / 'summary.json'}, {out / 'report.html'} and "
                   f"{len(summary['figures'])} figures")
