"""Campaign folder state: a re-run with another configuration never leaves a stale
"complete"; the campaign's tower model file carries its calibration."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from towerwind.campaign import cases as campaign_cases
from towerwind.campaign import load_campaign, run_campaign
from towerwind.campaign.report import campaign_report
from towerwind.exceptions import ConfigurationError, ModelError

CAMPAIGN = {"turbine": "windpact-1.5mw", "duration": 20.0, "wind_speeds": [14.0, 18.0],
            "seeds": [1], "methods": ["fused"]}


def fake_case(spec, cfg, model, *, nc_dir=None, key=None):
    json.dumps(cfg)  # a custom runner gets the JSON config (the default one a Turbine)
    return [{**spec, "measurement": cfg["measurement"], "duration_s": cfg["duration"],
             "method": "fused", "wind_rmse_mps": 0.5}]


def _status(out: Path) -> dict:
    return json.loads((out / "status.json").read_text())


def _report_status(out: Path) -> dict:
    campaign_report(out)
    return json.loads((out / "report" / "summary.json").read_text())["status"]


def test_failed_rerun_with_other_config_is_not_reported_complete(tmp_path, monkeypatch):
    out = tmp_path / "camp"
    first = run_campaign(CAMPAIGN, out, workers=0, progress=False, case_runner=fake_case)
    assert first.complete and _status(out)["complete"]
    assert _report_status(out)["complete"]

    def broken(*args, **kwargs):
        raise ModelError("the tower model is unstable (spectral radius of A 1.000462 >= 1)")

    monkeypatch.setattr(campaign_cases, "prepare_model", broken)
    with pytest.raises(ModelError, match="unstable"):
        run_campaign({**CAMPAIGN, "measurement": "YawBrTAxp"}, out, workers=0, progress=False)
    status = _status(out)
    assert not status["complete"] and status["state"] == "failed"
    assert "unstable" in status["errors"]["tower model"]
    assert json.loads((out / "campaign.json").read_text())["measurement"] == "YawBrTAxp"
    assert pd.read_parquet(out / "results.parquet").empty  # no TTDspFA rows left behind
    assert not _report_status(out)["complete"]


def test_rerun_with_other_config_names_the_change(tmp_path):
    out = tmp_path / "camp"
    run_campaign(CAMPAIGN, out, workers=0, progress=False, case_runner=fake_case)
    res = run_campaign({**CAMPAIGN, "seeds": [1, 2]}, out, workers=0, progress=False,
                       case_runner=fake_case)
    assert res.changed == ["seeds"] and res.skipped == 2 and res.done == 2 and res.complete
    status = _status(out)
    assert status["complete"] and status["changed_since_previous"] == ["seeds"]
    assert _report_status(out)["complete"]


def test_report_checks_results_against_config(tmp_path):
    """A folder written before status.json carried the config hash (acceptance camp/out1)."""
    out = tmp_path / "camp"
    run_campaign(CAMPAIGN, out, workers=0, progress=False, case_runner=fake_case)
    status = _status(out)
    del status["config_hash"]
    (out / "status.json").write_text(json.dumps(status))
    cfg = json.loads((out / "campaign.json").read_text())
    (out / "campaign.json").write_text(json.dumps({**cfg, "measurement": "YawBrTAxp"}))
    report = _report_status(out)
    assert not report["complete"]
    assert "measurement ['TTDspFA'], campaign.json 'YawBrTAxp'" in report["problems"][0]
    assert "INCOMPLETE" in (out / "report" / "report.html").read_text()


def test_report_refuses_hash_mismatch(tmp_path):
    out = tmp_path / "camp"
    run_campaign(CAMPAIGN, out, workers=0, progress=False, case_runner=fake_case)
    cfg = json.loads((out / "campaign.json").read_text())
    (out / "campaign.json").write_text(json.dumps({**cfg, "spinup": 10.0}))
    report = _report_status(out)
    assert not report["complete"]
    assert any("another configuration" in p for p in report["problems"])


def test_old_folder_calibration_beside_the_model_still_read(tmp_path):
    model = tmp_path / "tower-abc.json"
    model.write_text(json.dumps({"meta": {}}))
    (tmp_path / "tower-abc.calibration.json").write_text(json.dumps({"thrust_scale": 1.1}))
    assert campaign_cases._is_prepared(model)
    assert campaign_cases.load_calibration(model, "windpact-1.5mw") == {"thrust_scale": 1.1}


def test_model_without_calibration_is_prepared_again(tmp_path):
    model = tmp_path / "tower-abc.json"
    model.write_text(json.dumps({"meta": {}}))
    assert not campaign_cases._is_prepared(model)


def test_out_that_is_a_file_is_refused(tmp_path):
    from typer.testing import CliRunner

    from towerwind.cli import app

    cfg = tmp_path / "c.yaml"
    cfg.write_text(json.dumps(CAMPAIGN))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    res = CliRunner().invoke(app, ["campaign", "run", str(cfg), "--out", str(blocker / "o")])
    assert res.exit_code != 0 and isinstance(res.exception, ConfigurationError)
    assert "--out" in str(res.exception) and "is a file" in str(res.exception)
    assert load_campaign(cfg).methods == ["fused"]


class _CaseWarning(UserWarning):
    pass


def warning_case(spec, cfg, model, *, nc_dir=None, key=None):
    import warnings

    warnings.warn("calibration record is far from this case", _CaseWarning, stacklevel=1)
    warnings.warn("calibration record is far from this case", _CaseWarning, stacklevel=1)
    if spec["wind_speed"] > 15:
        warnings.warn("only at 18 m/s", RuntimeWarning, stacklevel=1)
    warnings.warn("library internals", DeprecationWarning, stacklevel=1)
    return fake_case(spec, cfg, model)


def test_case_warnings_are_kept_and_reported_once(tmp_path):
    """A case's warnings are neither lost nor repeated: each distinct one is stored with its
    case, listed in status.json with the cases that raised it, and re-issued once."""
    out = tmp_path / "camp"
    with pytest.warns(Warning) as record:
        res = run_campaign(CAMPAIGN, out, workers=0, progress=False, case_runner=warning_case)
    assert res.complete
    mine = [w for w in record if issubclass(w.category, (_CaseWarning, RuntimeWarning))]
    assert len(mine) == 2  # two distinct warnings, each once for the whole campaign
    shared = next(w for w in mine if w.category is _CaseWarning)
    assert "2 cases" in str(shared.message)
    only18 = next(w for w in mine if w.category is RuntimeWarning)
    assert "case " in str(only18.message) and "18" in str(only18.message)
    assert not any(w.category is DeprecationWarning for w in record)
    status = _status(out)
    by_msg = {w["message"]: w for w in status["warnings"]}
    assert len(by_msg["calibration record is far from this case"]["cases"]) == 2
    assert len(by_msg["only at 18 m/s"]["cases"]) == 1
    for p in (out / "cases").glob("*.json"):
        warns = json.loads(p.read_text())["warnings"]
        first = next(w for w in warns if w["message"].startswith("calibration"))
        assert first["count"] == 2  # repeated inside the case: counted, stored once


def numbered_warning_case(spec, cfg, model, *, nc_dir=None, key=None):
    import warnings

    warnings.warn(f"scale {spec['wind_speed'] / 10:.2f} is far from 1", RuntimeWarning,
                  stacklevel=1)
    return fake_case(spec, cfg, model)


def test_case_warnings_differing_in_numbers_are_one_kind(tmp_path):
    with pytest.warns(RuntimeWarning) as record:
        run_campaign(CAMPAIGN, tmp_path / "c", workers=0, progress=False,
                     case_runner=numbered_warning_case)
    mine = [str(w.message) for w in record if w.category is RuntimeWarning]
    assert len(mine) == 1 and "2 cases" in mine[0]
    assert len(_status(tmp_path / "c")["warnings"]) == 2  # status.json keeps each message


def test_the_callers_error_filter_still_fails_a_case(tmp_path):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = run_campaign(CAMPAIGN, tmp_path / "e", workers=0, progress=False,
                           case_runner=numbered_warning_case)
    assert res.failed == 2 and not res.complete


def test_missing_files_and_duration_are_refused_at_load():
    with pytest.raises(ConfigurationError, match="missing required key 'duration'"):
        load_campaign({"turbine": "windpact-1.5mw", "wind_speeds": [14.0]})
    for key in ("identification_file", "model"):
        with pytest.raises(ConfigurationError, match=f"{key} 'nosuch' is not a file"):
            load_campaign({**CAMPAIGN, key: "nosuch"})


def test_an_unreachable_scheduler_marks_the_run_failed(tmp_path):
    out = tmp_path / "sched"
    with pytest.raises(ConfigurationError, match="cannot connect to the Dask scheduler"):
        run_campaign(CAMPAIGN, out, scheduler="tcp://127.0.0.1:9", progress=False,
                     case_runner=fake_case)
    status = _status(out)
    assert status["state"] == "failed" and "scheduler" in status["errors"]
