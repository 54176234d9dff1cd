"""The ``towerwind`` command line (Typer). Commands are thin wrappers of the API."""

from __future__ import annotations

import importlib
import importlib.util

import typer

app = typer.Typer(
    name="towerwind",
    help="Rotor-effective wind speed from tower fore-aft motion: aero, sysid, estimation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# Each command module defines ``register(app)``; listed in the order of the chain.
_COMMAND_MODULES = (
    "aero",
    "simulate",
    "identify",
    "estimate",
    "evaluate",
    "demo",
    "campaign",
    "turbine",
)

for _name in _COMMAND_MODULES:
    _mod = f"towerwind.cli.{_name}"
    if importlib.util.find_spec(_mod) is not None:
        importlib.import_module(_mod).register(app)


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", help="Print the version and exit."),
) -> None:
    if version:
        from towerwind import __version__

        typer.echo(__version__)
        raise typer.Exit()


def main() -> None:
    """Entry point of the ``towerwind`` script; errors of towerwind print one clear line."""
    import warnings

    from towerwind.exceptions import TowerwindError

    def _show(message, category, filename, lineno, file=None, line=None):
        # one readable line per warning, not Python's "file:line: Category" form
        typer.secho(f"warning: {message}", fg=typer.colors.YELLOW, err=True)

    warnings.showwarning = _show
    for cat in (DeprecationWarning, PendingDeprecationWarning, FutureWarning):
        warnings.filterwarnings("ignore", category=cat)  # libraries' API notices, not the user's
    try:
        app()
    except TowerwindError as exc:
        typer.secho(f"error: {exc}", fg=typer.colors.RED, err=True)
        raise SystemExit(2) from None
