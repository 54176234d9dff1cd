"""Self-contained HTML + JSON reports: sections of paragraphs, tables and figures.

:class:`Report` collects content and writes

* ``write_html(path)``: ONE HTML file with inline CSS, figures embedded as
  base64 ``data:`` URIs and no external reference of any kind. A
  Content-Security-Policy forbids the browser to load anything that is not
  inline, so the page renders identically offline. A small inline script marks
  ``<html data-images-decoded="all">`` once every image has decoded (``"failed:N"``
  otherwise), which headless-browser tests check.
* ``write_json(path)``: the machine-readable summary (``summary.json``).

Both writes are atomic (temporary file, then rename), so a half-written report
is never presented as complete.
"""

from __future__ import annotations

import base64
import datetime as _dt
import hashlib
import html
import io
import json
import math
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from towerwind._json import to_jsonable
from towerwind.evaluate._atomic import atomic_write
from towerwind.exceptions import InputDataError

__all__ = ["Report", "Section", "software_versions"]

_VERSIONED_PACKAGES = ("numpy", "scipy", "numba", "xarray", "pandas", "matplotlib", "towerwind")

_IMAGE_CHECK_JS = (
    "window.addEventListener('load',function(){"
    "var im=document.images,bad=0;"
    "for(var i=0;i<im.length;i++){if(!(im[i].complete&&im[i].naturalWidth>0)){bad++;}}"
    "var r=document.documentElement;"
    "r.setAttribute('data-image-count',String(im.length));"
    "r.setAttribute('data-images-decoded',bad?'failed:'+bad:'all');});"
)
# Allow exactly this script (by hash), inline styles and data: images; nothing else.
_SCRIPT_HASH = base64.b64encode(hashlib.sha256(_IMAGE_CHECK_JS.encode()).digest()).decode()
_CSP = (f"default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
        f"script-src 'sha256-{_SCRIPT_HASH}'; base-uri 'none'; form-action 'none'")

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;
margin:2em auto;max-width:70em;padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #446;padding-bottom:.2em}
h2{border-bottom:1px solid #99a;margin-top:1.8em}
.table-wrap{overflow-x:auto}
table{border-collapse:collapse;margin:.8em 0;font-size:.92em}
th,td{border:1px solid #bbc;padding:.25em .6em;text-align:right}
th{background:#eef}
td:first-child,th:first-child{text-align:left}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
figure{margin:1.2em 0}
figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:.9em;color:#444}
.settings td{text-align:left;font-family:ui-monospace,'DejaVu Sans Mono',monospace}
.meta{color:#666;font-size:.85em}
"""

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_JPEG_MAGIC = b"\xff\xd8\xff"


def software_versions() -> dict[str, str]:
    """Versions of Python, the numerical stack and towerwind, and the platform.

    Returns
    -------
    dict of str to str
        ``python``, ``numpy``, ``scipy``, ``numba``, ``xarray``, ``pandas``,
        ``matplotlib``, ``towerwind`` (``"not installed"`` when absent) and
        ``platform``.
    """
    out = {"python": platform.python_version()}
    for name in _VERSIONED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["platform"] = platform.platform()
    return out


def _format_cell(value, float_format: str) -> str:
    if value is None:
        return ""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return "n/a" if not math.isfinite(value) else float_format.format(value)
    return str(value)


def _table_rows(data) -> tuple[list[str], list[list[Any]]]:
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - pandas is a dependency
        pd = None
    if pd is not None and isinstance(data, pd.DataFrame):
        frame = data
        if not isinstance(frame.index, pd.RangeIndex):
            frame = frame.reset_index()
        return [str(c) for c in frame.columns], frame.to_numpy(dtype=object).tolist()
    if isinstance(data, Mapping):
        raise InputDataError("table: expected a list of dicts or a DataFrame, got one dict")
    if not isinstance(data, Sequence) or not all(isinstance(r, Mapping) for r in data):
        raise InputDataError(
            f"table: expected a list of dicts or a pandas DataFrame, got {type(data).__name__}"
        )
    columns: list[str] = []
    for row in data:
        for key in row:
            if str(key) not in columns:
                columns.append(str(key))
    rows = [[{str(k): v for k, v in r.items()}.get(c) for c in columns] for r in data]
    return columns, rows


def _image_bytes(figure, dpi: int, close: bool) -> tuple[bytes, str]:
    if isinstance(figure, str | Path):
        path = Path(figure)
        if not path.is_file():
            raise InputDataError(f"figure file {path} does not exist")
        data = path.read_bytes()
        if data.startswith(_PNG_MAGIC):
            return data, "image/png"
        if data.startswith(_JPEG_MAGIC):
            return data, "image/jpeg"
        raise InputDataError(f"figure file {path} is neither PNG nor JPEG")
    if hasattr(figure, "savefig"):
        buf = io.BytesIO()
        try:
            figure.savefig(buf, format="png", dpi=dpi)
        finally:
            if close:
                from towerwind.evaluate.plots import release_figure

                release_figure(figure)
        return buf.getvalue(), "image/png"
    raise InputDataError(
        f"figure: expected a matplotlib Figure or a PNG/JPEG path, got {type(figure).__name__}"
    )


class Section:
    """One headed part of a :class:`Report`; build it with the ``add_*`` methods.

    Parameters
    ----------
    heading : str or None
        Section heading (None for the untitled part before the first heading).
    """

    def __init__(self, heading: str | None):
        self.heading = heading
        self.blocks: list[tuple[str, dict[str, Any]]] = []

    def add_paragraph(self, text: str) -> Section:
        """Append a paragraph of plain text (HTML-escaped).

        Parameters
        ----------
        text : str
            The paragraph.

        Returns
        -------
        Section
            ``self``, for chaining.
        """
        self.blocks.append(("paragraph", {"text": str(text)}))
        return self

    def add_table(self, data, *, caption: str | None = None,
                  float_format: str = "{:.4g}") -> Section:
        """Append a table from a list of dicts (one per row) or a pandas DataFrame.

        Parameters
        ----------
        data : list of dict or pandas.DataFrame
            Rows; columns are the union of the dict keys in first-seen order (a
            non-default DataFrame index becomes the first column(s)).
        caption : str, optional
            Table caption.
        float_format : str, optional
            ``str.format`` pattern for floats (default ``"{:.4g}"``); NaN shows
            as ``n/a``, None as an empty cell.

        Returns
        -------
        Section
            ``self``, for chaining.

        Raises
        ------
        InputDataError
            ``data`` is neither a list of dicts nor a DataFrame.
        """
        columns, rows = _table_rows(data)
        self.blocks.append(("table", {"columns": columns, "rows": rows, "caption": caption,
                                      "float_format": float_format}))
        return self

    def add_figure(self, figure, *, caption: str | None = None, alt: str | None = None,
                   dpi: int = 110, close: bool = True) -> Section:
        """Append a figure, embedded as a base64 data URI.

        Parameters
        ----------
        figure : matplotlib.figure.Figure or str or pathlib.Path
            A figure (rendered to PNG now) or a PNG/JPEG file (read now).
        caption : str, optional
            Caption under the figure.
        alt : str, optional
            Alternative text (default: the caption).
        dpi : int, optional
            Resolution when rendering a Figure (default 110).
        close : bool, optional
            Release a Figure after rendering it (default True).

        Returns
        -------
        Section
            ``self``, for chaining.

        Raises
        ------
        InputDataError
            Missing file, not PNG/JPEG, or not a figure.
        """
        data, mime = _image_bytes(figure, dpi, close)
        self.blocks.append(("figure", {"data": data, "mime": mime, "caption": caption,
                                       "alt": alt if alt is not None else (caption or "figure")}))
        return self

    def _html(self) -> str:
        parts = []
        if self.heading is not None:
            parts.append(f"<section>\n<h2>{html.escape(self.heading)}</h2>")
        else:
            parts.append("<section>")
        for kind, b in self.blocks:
            if kind == "paragraph":
                parts.append(f"<p>{html.escape(b['text'])}</p>")
            elif kind == "table":
                parts.append(_table_html(b["columns"], b["rows"], b["caption"],
                                         b["float_format"]))
            else:
                uri = f"data:{b['mime']};base64," + base64.b64encode(b["data"]).decode("ascii")
                cap = (f"<figcaption>{html.escape(b['caption'])}</figcaption>"
                       if b["caption"] else "")
                parts.append(f'<figure><img src="{uri}" alt="{html.escape(b["alt"])}">'
                             f"{cap}</figure>")
        parts.append("</section>")
        return "\n".join(parts)


def _table_html(columns, rows, caption, float_format, css_class=None) -> str:
    cls = f' class="{css_class}"' if css_class else ""
    out = [f'<div class="table-wrap"><table{cls}>']
    if caption:
        out.append(f"<caption>{html.escape(caption)}</caption>")
    if columns:
        out.append("<thead><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
                   + "</tr></thead>")
    out.append("<tbody>")
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(_format_cell(v, float_format))}</td>"
                                    for v in r) + "</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


class Report:
    """A report of headed sections, written as one self-contained HTML file and a JSON summary.

    Parameters
    ----------
    title : str
        Report title.
    settings : mapping, optional
        Settings to record (options, input files, ...); more via :meth:`add_settings`.
    summary : mapping, optional
        Machine-readable results written by :meth:`write_json` (e.g. metrics);
        also available and mutable as the ``summary`` attribute.

    Examples
    --------
    >>> r = Report("demo")
    >>> _ = r.add_section("Metrics").add_table([{"metric": "wind_rmse_mps", "value": 0.41}])
    >>> "wind_rmse_mps" in r.to_html()
    True
    """

    _RESERVED = ("title", "generated_utc", "settings", "versions")

    def __init__(self, title: str, *, settings: Mapping | None = None,
                 summary: Mapping | None = None):
        self.title = str(title)
        self.settings: dict[str, Any] = dict(settings or {})
        self.summary: dict[str, Any] = dict(summary or {})
        self.sections: list[Section] = []
        self.created = _dt.datetime.now(_dt.UTC).replace(microsecond=0)

    def add_section(self, heading: str) -> Section:
        """Start a new section; later ``Report.add_*`` calls also go into it.

        Parameters
        ----------
        heading : str
            Section heading.

        Returns
        -------
        Section
            The new section.
        """
        sec = Section(str(heading))
        self.sections.append(sec)
        return sec

    def _current(self) -> Section:
        if not self.sections:
            self.sections.append(Section(None))
        return self.sections[-1]

    def add_paragraph(self, text: str) -> Report:
        """Append a paragraph to the current section (see :meth:`Section.add_paragraph`).

        Parameters
        ----------
        text : str
            The paragraph (plain text, HTML-escaped).

        Returns
        -------
        Report
            ``self``, for chaining.
        """
        self._current().add_paragraph(text)
        return self

    def add_table(self, data, *, caption: str | None = None,
                  float_format: str = "{:.4g}") -> Report:
        """Append a table to the current section (see :meth:`Section.add_table`).

        Parameters
        ----------
        data : list of dict or pandas.DataFrame
            Rows.
        caption : str, optional
            Table caption.
        float_format : str, optional
            ``str.format`` pattern for floats (default ``"{:.4g}"``).

        Returns
        -------
        Report
            ``self``, for chaining.
        """
        self._current().add_table(data, caption=caption, float_format=float_format)
        return self

    def add_figure(self, figure, *, caption: str | None = None, alt: str | None = None,
                   dpi: int = 110, close: bool = True) -> Report:
        """Append a figure to the current section (see :meth:`Section.add_figure`).

        Parameters
        ----------
        figure : matplotlib.figure.Figure or str or pathlib.Path
            A figure or a PNG/JPEG file.
        caption : str, optional
            Caption under the figure.
        alt : str, optional
            Alternative text (default: the caption).
        dpi : int, optional
            Resolution when rendering a Figure (default 110).
        close : bool, optional
            Release a Figure after rendering it (default True).

        Returns
        -------
        Report
            ``self``, for chaining.
        """
        self._current().add_figure(figure, caption=caption, alt=alt, dpi=dpi, close=close)
        return self

    def add_settings(self, settings: Mapping) -> Report:
        """Record settings (merged into the settings block of HTML and JSON).

        Parameters
        ----------
        settings : mapping
            Name -> value (JSON-serialisable after numpy conversion).

        Returns
        -------
        Report
            ``self``, for chaining.
        """
        self.settings.update(dict(settings))
        return self

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary: title, time, the ``summary`` entries, settings and versions.

        Returns
        -------
        dict
            JSON-ready (NaN as None, numpy converted).

        Raises
        ------
        InputDataError
            A ``summary`` key collides with ``title``, ``generated_utc``,
            ``settings`` or ``versions``.
        """
        clash = sorted(set(self.summary) & set(self._RESERVED))
        if clash:
            raise InputDataError(f"Report.summary: key(s) {clash} are reserved")
        out: dict[str, Any] = {"title": self.title, "generated_utc": self.created.isoformat()}
        out.update(self.summary)
        out["settings"] = self.settings
        out["versions"] = software_versions()
        return to_jsonable(out)

    def to_html(self) -> str:
        """The complete, self-contained HTML document.

        Returns
        -------
        str
        """
        settings_rows = [[k, v if isinstance(v, str) else json.dumps(to_jsonable(v))]
                         for k, v in self.settings.items()]
        version_rows = [[k, v] for k, v in software_versions().items()]
        body = [f"<h1>{html.escape(self.title)}</h1>",
                f'<p class="meta">generated {html.escape(self.created.isoformat())}</p>']
        body += [s._html() for s in self.sections]
        body.append("<section>\n<h2>Settings and versions</h2>")
        if settings_rows:
            body.append(_table_html(["setting", "value"], settings_rows, "Settings", "{}",
                                    css_class="settings"))
        body.append(_table_html(["software", "version"], version_rows, "Versions", "{}",
                                css_class="settings"))
        body.append("</section>")
        return (
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{html.escape(self.title)}</title>\n<style>{_CSS}</style>\n"
            f"<script>{_IMAGE_CHECK_JS}</script>\n</head>\n<body>\n"
            + "\n".join(body) + "\n</body>\n</html>\n"
        )

    def write_html(self, path) -> Path:
        """Write the report as one self-contained HTML file, atomically.

        Parameters
        ----------
        path : str or pathlib.Path
            Target file; its directory must exist.

        Returns
        -------
        pathlib.Path
        """
        text = self.to_html().encode("utf-8")
        return atomic_write(path, lambda fh: fh.write(text))

    def write_json(self, path) -> Path:
        """Write :meth:`to_dict` as JSON (strict: no NaN literals), atomically.

        Parameters
        ----------
        path : str or pathlib.Path
            Target file, e.g. ``summary.json``; its directory must exist.

        Returns
        -------
        pathlib.Path
        """
        text = (json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n").encode("utf-8")
        return atomic_write(path, lambda fh: fh.write(text))
