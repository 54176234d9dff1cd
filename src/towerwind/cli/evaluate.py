"""``towerwind evaluate``: metrics, figures, summary.json and report.html of a record."""

from __future__ import annotations

from pathlib import Path

import typer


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
        from towerwind.evaluate import evaluate_record, read_estimates

        if turbine is not None:
            from towerwind.turbine import load_turbine

            rotor = load_turbine(turbine).rotor
            rotor_radius = rotor.tip_radius if rotor_radius is None else rotor_radius
            hub_height = rotor.hub_height if hub_height is None else hub_height
            n_blades = rotor.n_blades if n_blades is None else n_blades
        ds = read_estimates(record)
        summary = evaluate_record(
            ds, out, field=field, rotor_radius=rotor_radius, hub_height=hub_height,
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
