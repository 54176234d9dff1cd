"""Campaign report: aggregation over seeds and the written report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from towerwind.campaign.report import aggregate, campaign_report
from towerwind.exceptions import InputDataError


def _table() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for u in (14.0, 18.0, 25.0):
        for ti in (0.12, 0.16):
            for s in range(1, 4):
                for m in ("rls", "fused-dyn"):
                    rows.append({"wind_speed": u, "turbulence_intensity": ti, "seed": s,
                                 "method": m, "wind_rmse_mps": 0.1 * u * ti + rng.normal(0, .01),
                                 "thrust_mean_abs_error_percent": 10 * ti + s,
                                 "wind_correlation": 0.95, "wind_lag_s": 0.1})
    return pd.DataFrame(rows)


def test_aggregate_over_seeds():
    t = _table()
    agg = aggregate(t)
    assert len(agg) == 3 * 2 * 2
    row = agg[(agg.method == "rls") & (agg.wind_speed == 18.0) & (agg.turbulence_intensity == 0.16)]
    # thrust error 10*ti + seed over seeds 1..3: mean 3.6, min 2.6, max 4.6
    assert float(row["thrust_mean_abs_error_percent_mean"].iloc[0]) == pytest.approx(3.6)
    assert float(row["thrust_mean_abs_error_percent_min"].iloc[0]) == pytest.approx(2.6)
    assert int(row["thrust_mean_abs_error_percent_count"].iloc[0]) == 3


def test_report_written(tmp_path: Path):
    d = tmp_path / "camp"
    d.mkdir()
    _table().to_parquet(d / "results.parquet")
    (d / "status.json").write_text(json.dumps({"complete": False, "total": 37, "done": 36,
                                               "failed": 1, "errors": {"U9_s1": "boom"}}))
    html = campaign_report(d)
    text = html.read_text()
    assert "INCOMPLETE" in text and "boom" in text
    assert text.count("data:image/png;base64") >= 4
    summary = json.loads((d / "report" / "summary.json").read_text())
    test1 = [r for r in summary["thesis_comparison"] if r["test"] == "test 1"][0]
    assert test1["thesis_thrust_error_percent"] == 13.8
    assert test1["rls_thrust_error_percent"] == pytest.approx(10 * 0.16 + 2)


def test_not_a_campaign_dir(tmp_path: Path):
    with pytest.raises(InputDataError, match="not a campaign output directory"):
        campaign_report(tmp_path)
