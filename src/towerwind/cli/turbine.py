"""``towerwind turbine``: list, show and export turbine descriptions."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    sub = typer.Typer(help="Turbine descriptions: list built-ins, show, export to YAML.",
                      no_args_is_help=True)

    @sub.command("list")
    def list_() -> None:
        """List the built-in turbines."""
        from towerwind.turbine import list_builtin_turbines

        for n in list_builtin_turbines():
            typer.echo(n)

    @sub.command("show")
    def show(turbine: str = typer.Argument(..., help="Built-in name, .yaml or .fst")) -> None:
        """Print the main properties of a turbine."""
        from towerwind.turbine import load_turbine

        t = load_turbine(turbine)
        r = t.rotor
        c = t.controller
        typer.echo(f"{t.name}: {t.description}")
        typer.echo(f"  rotor: {r.n_blades} blades, R={r.tip_radius:g} m, hub {r.hub_radius:g} m, "
                   f"{r.radius.size} stations, hub height {r.hub_height:.2f} m")
        typer.echo(f"  rated: {c.rated_power / 1e6:.3g} MW at {c.rated_rotor_speed_rpm:.4g} rpm")
        typer.echo(f"  tower: {t.tower.height:g} m, {t.tower.mass / 1e3:.1f} t; tower-top mass "
                   f"{t.tower_top_mass / 1e3:.1f} t")

    @sub.command("export")
    def export(
        turbine: str = typer.Argument(..., help="Built-in name, .yaml or .fst"),
        out: Path = typer.Option(..., "--out", help="YAML file to write"),
    ) -> None:
        """Write a turbine as an editable YAML description (e.g. convert an OpenFAST deck)."""
        from towerwind.turbine import load_turbine, write_turbine_yaml

        write_turbine_yaml(load_turbine(turbine), out,
                           header=f"towerwind turbine description exported from {turbine}")
        typer.echo(f"wrote {out}")

    app.add_typer(sub, name="turbine")
