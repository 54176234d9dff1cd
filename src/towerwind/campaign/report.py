"""``towerwind campaign report``: aggregate a campaign's table into figures and a report.

Per metric, the error against mean wind speed for each method and turbulence
intensity, with the spread over seeds (mean line, min–max band, individual seeds
as points); a summary table per method × wind speed × TI; and the comparison with
the thesis's two tests (18 m/s TI 16 %, 25 m/s TI 12 %) where the campaign has
matching cases.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from towerwind.exceptions import InputDataError

__all__ = ["aggregate", "campaign_report", "consistency_problems",
           "plot_metric_vs_wind_speed"]

METRICS = {
    "wind_rmse_mps": "wind RMSE (m/s)",
    "wind_correlation": "wind correlation (-)",
    "wind_lag_s": "wind lag (s)",
    "thrust_mean_abs_error_percent": "thrust mean abs. error (%)",
}
THESIS_TESTS = {"test 1": (18.0, 0.16, 13.8), "test 2": (25.0, 0.12, 7.3)}


def _load(directory: Path) -> tuple[pd.DataFrame, dict]:
    table = directory / "results.parquet"
    status = directory / "status.json"
    if not table.is_file() or not status.is_file():
        raise InputDataError(f"{directory}: not a campaign output directory (results.parquet "
                             "and status.json missing); run `towerwind campaign run` first")
    table, status = pd.read_parquet(table), json.loads(status.read_text())
    problems = consistency_problems(directory, table, status)
    if problems:
        # whatever status.json says: these results are not this campaign's, or not all
        status = {**status, "complete": False, "problems": problems}
    return table, status


def consistency_problems(directory: Path, table: pd.DataFrame, status: dict) -> list[str]:
    """Why the folder's status and table may not describe its ``campaign.json`` (or [])."""
    cfg_path = directory / "campaign.json"
    if not cfg_path.is_file():
        return ["campaign.json is missing: the results cannot be checked against a "
                "configuration"] if status.get("complete") else []
    cfg = json.loads(cfg_path.read_text())
    problems = []
    if "config_hash" in status:
        from towerwind.campaign.runner import config_hash

        if status["config_hash"] != config_hash(cfg):
            problems.append("status.json was written for another configuration than "
                            "campaign.json (a re-run with a changed configuration did not "
                            "finish); run `towerwind campaign run` again")
    return problems + _table_problems(table, cfg, status)


def _table_problems(table: pd.DataFrame, cfg: dict, status: dict) -> list[str]:
    """Rows of another configuration, or too few rows, for a complete campaign.

    Also catches folders written before status.json carried the configuration's hash.
    """
    if not status.get("complete"):
        return []
    if table.empty:
        return ["results.parquet is empty"]
    problems = []
    for col, want in (("measurement", cfg.get("measurement")),
                      ("duration_s", cfg.get("duration"))):
        if want is not None and col in table:
            other = sorted({v for v in table[col].dropna().unique() if v != want})
            if other:
                problems.append(f"results.parquet has {col} {other}, campaign.json "
                                f"{want!r}")
    n_cases = (len(cfg.get("openfast_files") or [])
               or len(cfg.get("wind_speeds", [])) * len(cfg.get("turbulence_intensities", []))
               * len(cfg.get("seeds", [])))
    case_cols = [c for c in ("wind_speed", "turbulence_intensity", "seed", "openfast_file")
                 if c in table]
    found = len(table[case_cols].drop_duplicates()) if case_cols else 0
    if n_cases and found != n_cases:
        problems.append(f"results.parquet has {found} cases, campaign.json {n_cases}")
    return problems


def aggregate(table: pd.DataFrame) -> pd.DataFrame:
    """Mean, std, min, max over seeds per method × wind speed × TI for each metric."""
    if table.empty:
        return table
    keys = [k for k in ("method", "wind_speed", "turbulence_intensity", "openfast_file")
            if k in table]
    cols = [m for m in METRICS if m in table]
    g = table.groupby(keys)[cols].agg(["mean", "std", "min", "max", "count"])
    g.columns = [f"{a}_{b}" for a, b in g.columns]
    return g.reset_index()


def plot_metric_vs_wind_speed(table: pd.DataFrame, metric: str):
    """Figure: ``metric`` vs mean wind speed, one line per method (and TI), seed spread."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.2))
    ax = fig.add_subplot(111)
    tis = sorted(table["turbulence_intensity"].dropna().unique()) if (
        "turbulence_intensity" in table) else [None]
    styles = ["-", "--", ":", "-."]
    for i, (method, dm) in enumerate(table.groupby("method")):
        color = f"C{i}"
        for j, ti in enumerate(tis):
            d = dm if ti is None else dm[dm["turbulence_intensity"] == ti]
            d = d.dropna(subset=[metric])
            if d.empty:
                continue
            s = d.groupby("wind_speed")[metric].agg(["mean", "min", "max"]).sort_index()
            label = method if ti is None else f"{method}, TI {100 * ti:g} %"
            ax.plot(s.index, s["mean"], styles[j % 4], color=color, marker="o", label=label)
            ax.fill_between(s.index, s["min"], s["max"], color=color, alpha=0.12)
            ax.plot(d["wind_speed"], d[metric], ".", color=color, alpha=0.5, ms=4)
    ax.set_xlabel("mean hub wind speed (m/s)")
    ax.set_ylabel(METRICS.get(metric, metric))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


def _thesis_rows(table: pd.DataFrame) -> list[dict]:
    rows = []
    if "wind_speed" not in table:
        return rows
    for name, (u, ti, thesis_err) in THESIS_TESTS.items():
        d = table[np.isclose(table["wind_speed"], u) & np.isclose(table["turbulence_intensity"],
                                                                  ti)]
        row = {"test": name, "wind_speed": u, "turbulence_intensity": ti,
               "thesis_thrust_error_percent": thesis_err}
        for method in ("rls", "fused", "fused-dyn", "fused-ekf", "augmented"):
            if "thrust_mean_abs_error_percent" not in d:  # e.g. wind-only rows
                row[f"{method}_thrust_error_percent"] = None
                continue
            dm = d[d["method"] == method]["thrust_mean_abs_error_percent"].dropna()
            row[f"{method}_thrust_error_percent"] = float(dm.mean()) if len(dm) else None
        row["cases"] = int(d["seed"].nunique()) if len(d) else 0
        rows.append(row)
    return rows


def campaign_report(directory: str | Path, out: str | Path | None = None) -> Path:
    """Write ``report.html``, ``summary.json`` and PNG figures for a campaign.

    Parameters
    ----------
    directory : path
        Output directory of :func:`towerwind.campaign.run_campaign`.
    out : path, optional
        Report directory (default ``directory/report``).

    Returns
    -------
    pathlib.Path
        The HTML report.
    """
    from towerwind.evaluate.plots import save_figure
    from towerwind.evaluate.report import Report

    directory = Path(directory)
    table, status = _load(directory)
    out = Path(out) if out is not None else directory / "report"
    out.mkdir(parents=True, exist_ok=True)
    agg = aggregate(table)
    thesis = _thesis_rows(table)
    summary = {"status": status, "aggregate": agg.to_dict(orient="records"),
               "thesis_comparison": thesis}
    rep = Report("towerwind campaign", summary=summary,
                 settings={"campaign": str(directory)})
    sec = rep.add_section("Status")
    state = "complete" if status.get("complete") else "INCOMPLETE (partial results)"
    sec.add_paragraph(f"{state}: {status.get('done')} of {status.get('total')} cases done, "
                      f"{status.get('failed')} failed.")
    for problem in status.get("problems", []):
        sec.add_paragraph(f"Not this campaign's complete results: {problem}.")
    if status.get("errors"):
        sec.add_table([{"case": k, "error": v} for k, v in status["errors"].items()],
                      caption="Failed cases")
    records = not table.empty and "wind_speed" not in table and "mean_wind_mps" in table
    if not table.empty and ("wind_speed" in table or records):
        # a campaign over OpenFAST records has no nominal wind speed: each record sits at
        # its own mean rotor-averaged wind
        plot_table = (table.assign(wind_speed=table["mean_wind_mps"].round(2)) if records
                      else table)
        sec = rep.add_section("Error vs mean wind speed")
        for metric in METRICS:
            if metric in table and table[metric].notna().any():
                fig = plot_metric_vs_wind_speed(plot_table, metric)
                if records:
                    fig.axes[0].set_xlabel("record's mean rotor-averaged wind RtVAvgxh (m/s)")
                save_figure(fig, out / f"{metric}.png")
                sec.add_figure(fig, caption=(
                    f"{METRICS[metric]}: one point per record" if records else
                    f"{METRICS[metric]}: mean over seeds (line), min-max (band), seeds (dots)"))
        if not records:
            rep.add_section("Thesis comparison").add_table(
                thesis, caption="Thesis Table 5.2 thrust error vs this campaign's matching "
                "cases")
    if not agg.empty:
        rep.add_section("Aggregated metrics").add_table(
            agg, caption="Per record" if records else "Over seeds", float_format="{:.3g}")
    if not table.empty:
        rep.add_section("All cases").add_table(table, float_format="{:.4g}")
    rep.write_json(out / "summary.json")
    return rep.write_html(out / "report.html")
