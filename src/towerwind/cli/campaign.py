"""``towerwind campaign``: run and report many-case campaigns on Dask."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    sub = typer.Typer(help="Many turbulent cases × estimator methods, on Dask.",
                      no_args_is_help=True)

    @sub.command("run")
    def run(
        campaign: Path = typer.Argument(..., help="campaign YAML file"),
        out: Path = typer.Option(..., "--out", help="output directory (reused on re-run)"),
        scheduler: str = typer.Option(None, "--scheduler",
                                      help="existing dask scheduler, e.g. tcp://host:8786"),
        workers: int = typer.Option(None, "--workers",
                                    help="local worker processes (default 2; 0 = serial)"),
        quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    ) -> None:
        """Run every case (simulate → estimate → evaluate) and write results.parquet."""
        from towerwind.campaign import load_campaign, run_campaign
        from towerwind.cli._common import prepare_output

        cfg = load_campaign(campaign)  # validated before anything is scheduled
        prepare_output(out, directory=True, option="--out")
        res = run_campaign(cfg, out, scheduler=scheduler, workers=workers, progress=not quiet)
        state = "complete" if res.complete else "INCOMPLETE"
        typer.echo(f"{state}: {res.done} done, {res.skipped} reused, {res.failed} failed of "
                   f"{res.total} cases in {res.seconds:.1f} s -> {out / 'results.parquet'}")
        for label, err in res.errors.items():
            typer.echo(f"  failed {label}: {err}", err=True)
        if not res.complete:
            raise typer.Exit(1)

    @sub.command("report")
    def report(
        directory: Path = typer.Argument(..., help="campaign output directory"),
        out: Path = typer.Option(None, "--out", help="report directory (default DIR/report)"),
    ) -> None:
        """Aggregate a campaign: error vs wind speed and TI per method, thesis comparison."""
        import json

        from towerwind.campaign.report import campaign_report
        from towerwind.cli._common import prepare_output

        if out is not None:
            prepare_output(out, directory=True, option="--out")
        path = campaign_report(directory, out)
        status = json.loads((path.parent / "summary.json").read_text()).get("status", {})
        if not status.get("complete"):
            # the report is still written (partial results), but say so where it is run
            typer.echo(f"INCOMPLETE: {status.get('done')} of {status.get('total')} cases done",
                       err=True)
            for problem in status.get("problems", []):
                typer.echo(f"  {problem}", err=True)
        typer.echo(f"wrote {path}")

    app.add_typer(sub, name="campaign")
