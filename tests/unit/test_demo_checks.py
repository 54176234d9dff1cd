"""Demo guards: no unstable tower model is kept; OpenFAST records used and skipped."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from towerwind.demo import stages as st
from towerwind.demo.report import _settings_used
from towerwind.demo.runner import DemoSettings, OpenFastCase, _record_use
from towerwind.exceptions import ModelError


def _model(order: int, rho: float, heldout=None) -> SimpleNamespace:
    return SimpleNamespace(A=np.diag([rho, 0.5]), order=order,
                           meta={"order_selection": {"heldout_vaf_percent": heldout or {}}})


def _fake_identify(monkeypatch, results: dict) -> list:
    calls: list = []

    def fake(ds, *, decimate, order, **kw):
        calls.append((decimate, order))
        return results[(decimate, order)]

    monkeypatch.setattr(st.pl, "identify_tower_model", fake)
    return calls


def _identify(**kw):
    return st._identify_stable(None, [], record="id.nc", turbine=None, t_min=30.0,
                               method="n4sid", **kw)


def test_a_stable_model_is_returned_as_is(monkeypatch):
    calls = _fake_identify(monkeypatch, {(2, "auto"): _model(6, 0.99)})
    model, note = _identify(decimate=2, order="auto")
    assert model.order == 6 and note is None and calls == [(2, "auto")]


def test_an_unstable_auto_order_falls_back_to_the_best_stable_candidate(monkeypatch):
    heldout = {"10": -1.0, "8": 80.0, "6": 85.0}  # -1: unstable on the held-out check
    calls = _fake_identify(monkeypatch, {(2, "auto"): _model(10, 1.009, heldout),
                                         (2, 6): _model(6, 1.002), (2, 8): _model(8, 0.998)})
    with pytest.warns(UserWarning, match="unstable"):
        model, note = _identify(decimate=2, order="auto")
    assert model.order == 8 and calls == [(2, "auto"), (2, 6), (2, 8)]
    assert "used decimate 2, order 8" in note


def test_every_model_unstable_is_an_error_at_the_identify_stage(monkeypatch):
    _fake_identify(monkeypatch, {(2, "auto"): _model(10, 1.009), (4, "auto"): _model(12, 1.02)})
    with pytest.raises(ModelError, match=r"identify: every tower model identified on id.nc "
                                         r"is unstable.*1\.009.*longer identification record"):
        _identify(decimate=2, order="auto")


def test_quick_identification_record_is_long_enough():
    # 200 s gave an unstable NREL 5 MW model (see DemoSettings.quick_settings)
    assert DemoSettings.quick_settings("nrel-5mw").id_duration >= 300.0


def test_openfast_settings_do_not_list_the_simulated_tests():
    s = DemoSettings.quick_settings().to_dict()
    used = _settings_used(s, "openfast")
    assert "tests" not in used and "id_seed" not in used and "openfast_t_max" in used
    sim = _settings_used(s, "simulated")
    assert "tests" in sim and "openfast_t_min" not in sim


def _case(name: str, prbs: bool = False) -> OpenFastCase:
    return OpenFastCase(name, Path(f"of/{name}/{name}.outb"), None, None, prbs)


def test_skipped_records_are_listed_with_the_reason():
    idc, est, other = (_case("WP1.5MW_U18_PRBS_s2803", True), _case("WP1.5MW_U14_TIB_s2401"),
                       _case("NREL5MW_U14_TIB_s1401"))
    rec = _record_use([idc, est, other], [idc, est], idc, [est], "windpact-1.5mw", None)
    assert [r["use"] for r in rec["used"]] == ["identification", "estimation"]
    assert [Path(r["record"]).name for r in rec["skipped"]] == ["NREL5MW_U14_TIB_s1401.outb"]
    assert "nrel-5mw" in rec["skipped"][0]["reason"]
    assert "windpact-1.5mw" in rec["skipped"][0]["reason"]


def test_a_failed_rerun_leaves_no_summary_of_the_earlier_run(tmp_path):
    # the earlier run's summary.json said "complete": true next to the failed run's status
    import json

    from typer.testing import CliRunner

    from towerwind.cli import app

    out = tmp_path / "demo"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"complete": True}))
    (out / "report.html").write_text("<html></html>")
    empty = tmp_path / "no_records"
    empty.mkdir()
    r = CliRunner().invoke(app, ["demo", "--openfast", str(empty), "--out", str(out)])
    assert r.exit_code != 0
    assert not (out / "summary.json").exists() and not (out / "report.html").exists()
