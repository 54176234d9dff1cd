"""``towerwind demo --quick``: the whole chain on the built-in WindPACT 1.5 MW, once per module.

Checks the report directory the command writes: summary.json holds every key with
finite, physically sane numbers; report.html opens offline in headless Chromium with
all figures decoded; a re-run reuses the stage cache and reproduces the numbers.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import time

import pytest
from typer.testing import CliRunner

from towerwind.cli import app

MODAL_KEYS = ("frequency_hz", "damping_ratio")
THRUST_KEYS = ("thrust_mean_abs_error_percent",)
WIND_KEYS = ("wind_rmse_mps", "wind_bias_mps", "wind_correlation", "wind_lag_s")


@pytest.fixture(scope="module")
def quick_demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "report"
    t0 = time.perf_counter()
    res = CliRunner().invoke(app, ["demo", "--quick", "--out", str(out), "--no-progress"])
    seconds = time.perf_counter() - t0
    assert res.exit_code == 0, f"demo failed:\n{res.output}\n{res.exception!r}"
    return out, seconds


def _chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("the report check needs the chromium binary, not found on PATH; install it "
                "with: apt-get install -y chromium")


def _open_in_chromium(html_path, tmp_path) -> tuple[str, list[str]]:
    """Load a page headless (as tests/unit/test_report_browser.py): DOM after load, console."""
    env = dict(os.environ, HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path / "config"),
               XDG_CACHE_HOME=str(tmp_path / "cache"))
    cmd = [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}",
           "--enable-logging=stderr", "--v=0", "--dump-dom", html_path.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0, f"chromium failed ({proc.returncode}):\n{proc.stderr[-2000:]}"
    return proc.stdout, [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]


def _html_attr(dom: str, name: str) -> str | None:
    m = re.search(r"<html\b[^>]*\s" + re.escape(name) + r'="([^"]*)"', dom)
    return m.group(1) if m else None


def _summary(out):
    return json.loads((out / "summary.json").read_text())


def _finite(x) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


def test_quick_demo_writes_a_complete_report(quick_demo):
    out, seconds = quick_demo
    assert json.loads((out / "status.json").read_text())["complete"] is True
    assert (out / "report.html").is_file()
    s = _summary(out)
    for key in ("aero", "identification", "modal", "inverse", "tests", "thesis_comparison",
                "settings", "versions"):
        assert key in s, f"summary.json lacks {key!r}"
    ident = s["identification"]
    for key in MODAL_KEYS:
        assert _finite(ident["tower_fa"][key]), ident["tower_fa"]
    assert _finite(ident["vaf_percent"]) and ident["vaf_percent"] > 0
    assert _finite(ident["vaf_validation_percent"]) and ident["vaf_validation_percent"] > 0
    assert set(s["tests"]) == {"test1", "test2"}
    # the aero surface is published as NetCDF next to its figures
    assert (out / "aero" / "cp_ct_cq.nc").is_file()
    assert (out / "aero" / "Cp_Ct_Cq.txt").is_file()
    assert seconds < 240, f"quick demo took {seconds:.0f} s"


def test_identified_tower_frequency_matches_the_simulator(quick_demo):
    s = _summary(quick_demo[0])
    f_id = s["identification"]["tower_fa"]["frequency_hz"]
    f_sim = s["modal"]["tower_fa"]["frequency_hz"]
    # aerodynamic stiffness/damping shift the operating mode by ~1 % (OpenFAST: 0.4007 Hz
    # parked, 0.3945-0.3968 Hz operating); a different mode would be off by far more
    assert abs(f_id / f_sim - 1) < 0.04, (f_id, f_sim)
    zeta = s["identification"]["tower_fa"]["damping_ratio"]
    assert 0.003 < zeta < 0.2, zeta


def test_every_method_has_finite_metrics(quick_demo):
    s = _summary(quick_demo[0])
    for name, test in s["tests"].items():
        est = test["estimates"]
        for key in ("RtAeroFxh_rls_est", "RtAeroFxh_augmented_est", "RtAeroFxh_fused-ekf_est",
                    "RtAeroFxh_fused-dyn_est"):
            e = est[key]["thrust_mean_abs_error_percent"]
            # a thrust estimate that tracks the truth at all is within tens of percent
            assert _finite(e) and 0 < e < 50, (name, key, e)
        for key in ("RtVAvgxh_rls_est", "RtVAvgxh_rls-nn_est", "RtVAvgxh_augmented_est",
                    "RtVAvgxh_rotor-ekf_est", "RtVAvgxh_fused-ekf_est", "RtVAvgxh_fused-dyn_est",
                    "Wind1VelX_vs_RtVAvgxh"):
            for m in ("wind_rmse_mps", "wind_bias_mps", "wind_correlation"):
                assert _finite(est[key][m]), (name, key, m, est[key])
            assert est[key]["wind_rmse_mps"] < 5.0
            assert 0.3 < est[key]["wind_correlation"] <= 1.0, (name, key)
        # the error-by-band table covers every wind estimate, drawn or not (quick run)
        bands = test["wind_error_by_band"]
        for key in ("RtVAvgxh_rls-nn_est", "RtVAvgxh_rotor-ekf_est", "RtVAvgxh_fused-dyn_est",
                    "Wind1VelX_vs_RtVAvgxh"):
            b = bands[key]
            assert sum(v * v for k, v in b.items() if k != "total") == pytest.approx(
                b["total"] ** 2, rel=1e-6), (name, key, b)
        mc = test["mean_comparison"]["RtVAvgxh_rls-nn_est"]
        # Table 5.3: effective, rotor-plane and hub means all near the case's mean wind
        u = test["case"]["wind_speed"]
        for k in ("effective_mean_mps", "rotor_plane_mean_mps", "hub_height_mean_mps"):
            assert abs(mc[k] / u - 1) < 0.15, (name, k, mc[k], u)


def test_thesis_comparison_uses_this_runs_numbers(quick_demo):
    s = _summary(quick_demo[0])
    rows = {r["quantity"]: r for r in s["thesis_comparison"]}
    assert rows["1st FA frequency, identified (Hz)"]["thesis"] == 0.3804
    assert rows["1st FA frequency, identified (Hz)"]["towerwind"] == \
        s["identification"]["tower_fa"]["frequency_hz"]
    for r in s["thesis_comparison"]:
        if r["summary_key"] is None:  # a test the run has no record for
            continue
        path = r["summary_key"].split(".")
        node = s
        for p in path:
            node = node.get(p) if isinstance(node, dict) else None
        assert node == r["towerwind"], (r["quantity"], r["summary_key"])
    t1 = [r for r in s["thesis_comparison"] if r["quantity"].startswith("test 1")]
    assert t1 and all(_finite(r["towerwind"]) for r in t1)


def test_report_opens_offline_in_chromium(quick_demo, tmp_path):
    dom, console = _open_in_chromium(quick_demo[0] / "report.html", tmp_path)
    n = int(_html_attr(dom, "data-image-count") or 0)
    assert n >= 15, dom[:400]
    assert _html_attr(dom, "data-images-decoded") == "all"
    assert console == [], "console messages:\n" + "\n".join(console)
    assert "Thesis comparison" in dom and "0.3804" in dom
    assert "Wind error RMS (m/s) by frequency band" in dom


def test_rerun_reuses_the_cache(quick_demo):
    out, first = quick_demo
    before = _summary(out)
    t0 = time.perf_counter()
    res = CliRunner().invoke(app, ["demo", "--quick", "--out", str(out), "--no-progress"])
    second = time.perf_counter() - t0
    assert res.exit_code == 0, res.output
    after = _summary(out)
    assert all(v["cached"] for v in after["stages"].values()), after["stages"]
    assert second < 0.5 * first, (first, second)
    assert after["thesis_comparison"] == before["thesis_comparison"]
    assert after["identification"] == before["identification"]
    assert after["tests"] == before["tests"]
