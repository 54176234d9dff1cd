"""``towerwind demo``: the whole chain in one command, with a self-contained report."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo(
        out: Path = typer.Option(Path("towerwind-demo"), "--out",
                                 help="Report directory (finished stages in OUT/.cache are "
                                 "reused)"),
        quick: bool = typer.Option(False, "--quick",
                                   help="Short records (200-s tests, 300-s identification) and a "
                                   "smaller network (~1 min)"),
        openfast: Path = typer.Option(None, "--openfast",
                                      help="Folder of OpenFAST records (.outb + .bts or "
                                      "_wind_u.npz) instead of the built-in simulator"),
        turbine: str = typer.Option(None, "--turbine",
                                    help="Built-in name, .yaml or .fst (default windpact-1.5mw; "
                                    "inferred from the records with --openfast)"),
        progress: bool = typer.Option(True, "--progress/--no-progress",
                                      help="Show one line per stage with elapsed times"),
    ) -> None:
        """Run aero -> identify -> estimate -> evaluate and write OUT/report.html + summary.json."""
        from towerwind.cli._common import prepare_output
        from towerwind.demo import run_demo

        prepare_output(out, directory=True)  # before the stages, not after them
        res = run_demo(out, quick=quick, openfast=openfast, turbine=turbine, progress=progress)
        typer.echo(f"wrote {res.report_path} and {out / 'summary.json'} "
                   f"in {res.seconds:.1f} s")
