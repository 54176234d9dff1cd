"""``towerwind turbine``: list, show and export turbine descriptions."""

from __future__ import annotations

from pathlib import Path

import typer

_CONTROLLER_HELP = ("Take the controller from this turbine (built-in name or .yaml): for "
                    "decks whose controller is a DLL (e.g. the NREL 5MW DISCON)")


def _load(turbine: str, controller: str | None):
    from towerwind.turbine import load_turbine

    if controller is None:
        return load_turbine(turbine)
    ctrl = load_turbine(controller).controller
    if Path(turbine).suffix.lower() == ".fst":
        t = load_turbine(turbine, controller=ctrl)
    else:
        t = load_turbine(turbine).replace(controller=ctrl)
    _warn_if_misfit(t, controller)
    return t


def _warn_if_misfit(t, controller: str) -> None:
    """A borrowed controller is not checked against the rotor anywhere else: say when it
    cannot belong to it (a warning, as the user may know better, e.g. a scaled rotor)."""
    import warnings

    from towerwind.exceptions import PlausibilityWarning
    from towerwind.turbine.checks import controller_mismatch

    for msg in controller_mismatch(t):
        warnings.warn(f"controller from {controller} may not fit this rotor: {msg}",
                      PlausibilityWarning, stacklevel=2)


def _check_yaml_out(out: Path) -> Path:
    """Only .yaml/.yml: load_turbine picks the reader by suffix and reads no other."""
    from towerwind.cli._common import prepare_output
    from towerwind.exceptions import ConfigurationError

    if out.suffix.lower() not in (".yaml", ".yml"):
        raise ConfigurationError(f"--out {out}: the turbine is written as YAML; give a "
                                 f".yaml or .yml file name (got {out.suffix or 'no suffix'!r})")
    return prepare_output(out, option="--out")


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
    def show(
        turbine: str = typer.Argument(..., help="Built-in name, .yaml or .fst"),
        controller: str = typer.Option(None, "--controller", help=_CONTROLLER_HELP),
    ) -> None:
        """Print the main properties of a turbine."""
        t = _load(turbine, controller)
        r = t.rotor
        c = t.controller
        typer.echo(f"{t.name}: {t.description}")
        typer.echo(f"  rotor: {r.n_blades} blades, R={r.tip_radius:g} m, hub {r.hub_radius:g} m, "
                   f"{r.radius.size} stations, hub height {r.hub_height:.2f} m")
        typer.echo(f"  rated: {c.rated_power / 1e6:.3g} MW at {c.rated_rotor_speed_rpm:.4g} rpm")
        typer.echo(f"  tower: {t.tower.height:g} m, {t.tower.mass / 1e3:.1f} t; tower-top mass "
                   f"{t.tower_top_mass / 1e3:.1f} t")
        if controller is not None:
            typer.echo(f"  controller: from {controller}")

    @sub.command("export")
    def export(
        turbine: str = typer.Argument(..., help="Built-in name, .yaml or .fst"),
        out: Path = typer.Option(..., "--out", help="YAML file to write (.yaml or .yml)"),
        controller: str = typer.Option(None, "--controller", help=_CONTROLLER_HELP),
    ) -> None:
        """Write a turbine as an editable YAML description (e.g. convert an OpenFAST deck)."""
        from towerwind.turbine import write_turbine_yaml

        _check_yaml_out(out)
        import warnings

        from towerwind.turbine.checks import controller_mismatch
        from towerwind.turbine.openfast import TurbineWarning

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            t = _load(turbine, controller)
        for w in caught:  # shown as usual, and kept in the file for whoever loads it later
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        header = f"towerwind turbine description exported from {turbine}"
        header += "".join(f"\nNOTE (from reading the deck): {w.message}" for w in caught
                          if issubclass(w.category, TurbineWarning))
        if controller is not None:
            header += f"\ncontroller section taken from {controller}: check it against the deck"
            header += "".join(f"\nWARNING: {m}" for m in controller_mismatch(t))
        write_turbine_yaml(t, out, header=header)
        typer.echo(f"wrote {out}")

    app.add_typer(sub, name="turbine")
