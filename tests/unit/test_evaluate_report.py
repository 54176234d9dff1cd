"""Report builder: self-contained HTML, embedded images, tables, JSON, atomic writes."""

from __future__ import annotations

import base64
import json
import re
import struct

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from towerwind.evaluate import Report, software_versions
from towerwind.evaluate._atomic import atomic_write
from towerwind.exceptions import InputDataError


def _figure(w=4.0, h=3.0):
    fig = Figure(figsize=(w, h))
    fig.add_subplot().plot([0, 1, 2], [1, 0, 1])
    return fig


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def _data_uris(text):
    return re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)


def test_html_embeds_figures_and_references_nothing_external(tmp_path):
    png = tmp_path / "given.png"
    _figure(2.0, 1.0).savefig(png, dpi=50)
    r = Report("Test report")
    r.add_section("Figures").add_figure(_figure(), caption="rendered", dpi=50)
    r.add_figure(png, caption="from file")
    text = r.write_html(tmp_path / "report.html").read_text()
    uris = _data_uris(text)
    assert len(uris) == 2
    assert _png_size(base64.b64decode(uris[0])) == (200, 150)
    assert base64.b64decode(uris[1]) == png.read_bytes()
    # Self-contained: no URL, no linked resource of any kind.
    no_data = re.sub(r'"data:[^"]*"', '""', text)
    assert not re.search(r"(?i)https?://|//[a-z]", no_data)
    assert "<link" not in no_data and "@import" not in no_data and "url(" not in no_data
    assert not re.search(r"<script[^>]*\ssrc=", text)
    assert "Content-Security-Policy" in text and "default-src 'none'" in text


def test_tables_from_dicts_and_dataframes():
    r = Report("t")
    sec = r.add_section("Tables")
    sec.add_table([{"metric": "wind_rmse_mps", "value": 0.123456},
                   {"metric": "wind_lag_s", "value": float("nan"), "extra": None}],
                  caption="rows")
    frame = pd.DataFrame({"value": [1.5, 2.5]}, index=pd.Index(["a", "b"], name="case"))
    sec.add_table(frame, caption="frame")
    text = r.to_html()
    assert "<th>metric</th><th>value</th><th>extra</th>" in text
    assert "<td>0.1235</td>" in text and "<td>n/a</td>" in text
    assert "<th>case</th><th>value</th>" in text and "<td>b</td><td>2.5</td>" in text
    with pytest.raises(InputDataError, match="list of dicts"):
        sec.add_table({"a": 1})
    with pytest.raises(InputDataError, match="list of dicts"):
        sec.add_table([1, 2])


def test_text_is_escaped():
    r = Report("<b>title</b>")
    r.add_section("a & b").add_paragraph("<script>alert(1)</script>")
    text = r.to_html()
    assert "<script>alert(1)</script>" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    assert "<h2>a &amp; b</h2>" in text and "<title>&lt;b&gt;title&lt;/b&gt;</title>" in text


def test_settings_and_versions_block():
    r = Report("t", settings={"t_min_s": 60.0})
    r.add_settings({"field": "wind.npz", "bands": [0.02, 0.1]})
    text = r.to_html()
    assert "Settings and versions" in text
    assert "<td>t_min_s</td><td>60.0</td>" in text and "[0.02, 0.1]" in text
    v = software_versions()
    for key in ("python", "numpy", "scipy", "numba", "xarray", "towerwind", "platform"):
        assert v[key] and f"<td>{key}</td>" in text


def test_json_summary_is_strict_json(tmp_path):
    r = Report("t", summary={"estimates": {"x_est": {"wind_lag_s": float("nan"),
                                                      "wind_rmse_mps": np.float32(0.5),
                                                      "n": np.int64(3)}}})
    path = r.write_json(tmp_path / "summary.json")
    d = json.loads(path.read_text())  # strict parse: NaN literals would still load, so:
    assert "NaN" not in path.read_text()
    assert d["estimates"]["x_est"] == {"wind_lag_s": None, "wind_rmse_mps": 0.5, "n": 3}
    assert d["title"] == "t" and "versions" in d and "generated_utc" in d
    r.summary["versions"] = 1
    with pytest.raises(InputDataError, match="reserved"):
        r.write_json(tmp_path / "again.json")


def test_bad_figures():
    r = Report("t")
    with pytest.raises(InputDataError, match="does not exist"):
        r.add_figure("/nonexistent/file.png")
    with pytest.raises(InputDataError, match="matplotlib Figure"):
        r.add_figure(42)


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "report.html"
    target.write_text("complete old report")

    def failing(fh):
        fh.write(b"half a rep")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(target, failing)
    assert target.read_text() == "complete old report"
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]
    Report("new").write_html(target)
    assert "<h1>new</h1>" in target.read_text()
