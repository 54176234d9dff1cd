"""Open a report in headless Chromium: it loads offline, without console errors, images decoded.

The report's inline script sets ``<html data-images-decoded="all">`` after the load
event when every ``<img>`` has ``naturalWidth > 0`` (``"failed:N"`` otherwise); the
DOM dumped by Chromium after loading shows it. Needs Debian's chromium:
``apt-get install -y chromium``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import numpy as np
import pytest
from matplotlib.figure import Figure

from towerwind.evaluate import Report

INSTALL_HINT = "install it with: apt-get install -y chromium (Debian package 'chromium')"


def _chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail(f"headless-browser test needs the chromium binary, not found on PATH; "
                f"{INSTALL_HINT}")


def _open(html_path, tmp_path) -> tuple[str, list[str]]:
    """Load ``html_path`` headless; return the DOM after load and the console messages."""
    profile = tmp_path / "chromium-profile"
    env = dict(os.environ, HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path / "config"),
               XDG_CACHE_HOME=str(tmp_path / "cache"))
    cmd = [
        _chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--disable-extensions", f"--user-data-dir={profile}",
        "--enable-logging=stderr", "--v=0", "--dump-dom", html_path.resolve().as_uri(),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0, f"chromium failed ({proc.returncode}):\n{proc.stderr[-2000:]}"
    console = [line for line in proc.stderr.splitlines() if ":CONSOLE" in line]
    return proc.stdout, console


def _html_attr(dom: str, name: str) -> str | None:
    m = re.search(r"<html\b[^>]*\s" + re.escape(name) + r'="([^"]*)"', dom)
    return m.group(1) if m else None


def _small_report() -> Report:
    r = Report("Browser check")
    sec = r.add_section("Two figures and a table")
    for k in (1, 2):
        fig = Figure(figsize=(3.0, 2.0))
        fig.add_subplot().plot(np.arange(10), np.arange(10) ** k)
        sec.add_figure(fig, caption=f"figure {k}", dpi=60)
    sec.add_table([{"metric": "wind_rmse_mps", "value": 0.41},
                   {"metric": "coherence_low", "value": 0.93}], caption="metrics")
    return r


def test_report_loads_offline_with_images_decoded(tmp_path):
    path = _small_report().write_html(tmp_path / "report.html")
    dom, console = _open(path, tmp_path)
    assert _html_attr(dom, "data-image-count") == "2", dom[:500]
    assert _html_attr(dom, "data-images-decoded") == "all", dom[:500]
    assert "<td>wind_rmse_mps</td>" in dom
    assert console == [], "console messages:\n" + "\n".join(console)


def test_browser_check_detects_broken_and_external_images(tmp_path):
    # The same page with one image corrupted and one external image: the check must
    # report both, and the Content-Security-Policy must block the external load.
    text = _small_report().to_html()
    first = text.index("data:image/png;base64,") + len("data:image/png;base64,")
    text = text[:first] + "AAAA" + text[first + 4:]
    text = text.replace("</section>", '<img src="http://127.0.0.1:9/x.png" alt="ext"></section>',
                        1)
    path = tmp_path / "broken.html"
    path.write_text(text)
    dom, console = _open(path, tmp_path)
    assert _html_attr(dom, "data-image-count") == "3"
    assert _html_attr(dom, "data-images-decoded") == "failed:2"
    assert any("Content Security Policy" in line for line in console), console
