"""The demo's stage cache: keys follow the inputs, unfinished stages are never reused."""

from __future__ import annotations

import json

import pytest

from towerwind.demo.cache import StageCache
from towerwind.demo.runner import _Progress, _Stages


def test_key_changes_with_inputs_and_version(tmp_path):
    a = StageCache(tmp_path, version="1.0")
    b = StageCache(tmp_path, version="1.1")
    k = a.key("identify", {"order": "auto", "decimate": 2})
    assert k == a.key("identify", {"decimate": 2, "order": "auto"})  # order of keys irrelevant
    assert k != a.key("identify", {"order": "auto", "decimate": 4})
    assert k != a.key("estimate", {"order": "auto", "decimate": 2})
    assert k != b.key("identify", {"order": "auto", "decimate": 2})


def test_result_visible_only_after_store(tmp_path):
    c = StageCache(tmp_path, version="x")
    key = c.key("s", {"a": 1})
    work = c.prepare("s", key)
    (work / "model.json").write_text("{}")
    assert c.load("s", key) is None  # files without result.json: interrupted stage
    c.store("s", key, {"value": 1.5, "nan": float("nan")})
    assert c.load("s", key) == {"value": 1.5, "nan": None}
    # strict JSON on disk
    json.loads((work / "result.json").read_text())


def test_prepare_wipes_an_interrupted_stage(tmp_path):
    c = StageCache(tmp_path, version="x")
    key = c.key("s", {})
    (c.prepare("s", key) / "half_written.nc").write_bytes(b"\0" * 10)
    assert list(c.prepare("s", key).iterdir()) == []


def _stages(tmp_path):
    return _Stages(tmp_path, _Progress(False, 3), lambda: None)


def test_runner_reuses_finished_stages_and_recomputes_changed(tmp_path):
    calls = []

    def stage(work, *, x):
        calls.append(x)
        (work / "out.txt").write_text(str(x))
        return {"x2": 2 * x}

    r = _stages(tmp_path)
    assert r.run("double", "double x", {"x": 3}, stage, x=3) == {"x2": 6}
    assert r.run("double", "double x", {"x": 3}, stage, x=3) == {"x2": 6}
    assert calls == [3]
    assert r.timings["double"]["cached"] is True
    assert r.run("double", "double x", {"x": 4}, stage, x=4) == {"x2": 8}
    assert calls == [3, 4]
    assert (r.dirs["double"] / "out.txt").read_text() == "4"


def test_failing_stage_is_not_cached(tmp_path):
    n = {"calls": 0}

    def stage(work):
        n["calls"] += 1
        (work / "partial.txt").write_text("half")
        raise RuntimeError("boom")

    r = _stages(tmp_path)
    for _ in range(2):
        with pytest.raises(RuntimeError, match="boom"):
            r.run("bad", "fails", {}, stage)
    assert n["calls"] == 2
    assert not (r.dirs["bad"] / "result.json").exists()
