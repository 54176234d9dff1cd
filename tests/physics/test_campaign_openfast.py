"""A campaign over OpenFAST records (``openfast_files`` + ``identification_file``): the
cases score the records' own wind, the configured window is the scored one, and the
estimators' warnings about a case reach status.json. Reference: OpenFAST's RtVAvgxh."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from towerwind.campaign import load_campaign, run_campaign
from towerwind.campaign.report import campaign_report

pytestmark = [pytest.mark.openfast, pytest.mark.slow]


def _cfg(openfast_dir, **extra):
    rec = lambda c: str(openfast_dir / c / f"{c}.outb")  # noqa: E731
    return load_campaign({"turbine": "nrel-5mw", "methods": ["fused"],
                          "identification_file": rec("NREL5MW_U14_TIB_s1401"),
                          "openfast_files": [rec("NREL5MW_U14_PRBS_s1403"),
                                             rec("NREL5MW_U14_TIB_s1402")], **extra})


def test_an_openfast_campaign_scores_the_records_and_reports_their_warnings(openfast_dir,
                                                                            tmp_path):
    with pytest.warns(UserWarning, match="blade pitch has .* rms above 1 Hz"):
        res = run_campaign(_cfg(openfast_dir), tmp_path / "all", workers=0, progress=False)
    assert res.complete and res.done == 2
    t = pd.read_parquet(tmp_path / "all" / "results.parquet")
    fused = t[t["method"] == "fused"].set_index("openfast_file")
    hub = t[t["method"] == "hub"].set_index("openfast_file")
    # the CLI matrix's figures for these pairs: 0.460 (s1403) and 0.360 m/s (s1402)
    assert (fused["wind_rmse_mps"] < 0.5).all()
    assert (fused["wind_rmse_mps"] < 0.5 * hub["wind_rmse_mps"]).all()
    assert (fused["duration_s"] > 599.0).all()  # no duration: the record after 60 s
    status = json.loads((tmp_path / "all" / "status.json").read_text())
    pitch = [w for w in status["warnings"] if "blade pitch" in w["message"]]
    assert len(pitch) == 1 and pitch[0]["cases"] == ["NREL5MW_U14_PRBS_s1403"]
    # the report plots each record at its own mean wind (there is no nominal wind speed)
    report = campaign_report(tmp_path / "all")
    assert (report.parent / "wind_rmse_mps.png").is_file()
    summary = json.loads((report.parent / "summary.json").read_text())
    assert summary["status"]["complete"]


def test_the_configured_duration_is_the_scored_window(openfast_dir, tmp_path):
    full = run_campaign(_cfg(openfast_dir), tmp_path / "f", workers=0, progress=False)
    short = run_campaign(_cfg(openfast_dir, duration=120.0), tmp_path / "s", workers=0,
                         progress=False)
    a, b = full.table, short.table
    assert (b["duration_s"] == 120.0).all()
    ka = a.set_index(["openfast_file", "method"])["wind_rmse_mps"]
    kb = b.set_index(["openfast_file", "method"])["wind_rmse_mps"]
    assert not (ka - kb).abs().lt(1e-9).all()  # another window, other scores
