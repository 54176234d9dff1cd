"""Stage cache of the demo: one directory per (stage, content hash of its inputs).

Layout under ``DIR/.cache``::

    <stage>-<key>/            files the stage wrote (model JSON, NetCDF, PNGs...)
    <stage>-<key>/result.json the stage's JSON result, written last (atomically)

A stage counts as finished only when ``result.json`` exists, so an interrupted
stage (its directory without ``result.json``) is wiped and recomputed. The key is
``content_hash`` of the stage name, its settings, the keys of the stages it
depends on and the towerwind version, so a change anywhere upstream recomputes
everything downstream.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from towerwind._cache import atomic_write_text, content_hash

__all__ = ["StageCache"]

_RESULT = "result.json"


class StageCache:
    """Finished demo stages under ``root`` (normally ``DIR/.cache``).

    Parameters
    ----------
    root : str or pathlib.Path
        Cache directory (created on first use).
    version : str, optional
        Software version mixed into every key (default ``towerwind.__version__``).
    """

    def __init__(self, root: str | Path, *, version: str | None = None) -> None:
        if version is None:
            from towerwind import __version__ as version
        self.root = Path(root)
        self.version = str(version)

    def key(self, name: str, inputs: Any) -> str:
        """Content hash of a stage's inputs (settings + upstream keys + version)."""
        return content_hash({"stage": name, "inputs": inputs, "version": self.version})

    def directory(self, name: str, key: str) -> Path:
        """Where the stage's files live."""
        return self.root / f"{name}-{key}"

    def load(self, name: str, key: str) -> dict[str, Any] | None:
        """The stored result of a finished stage, or None."""
        p = self.directory(name, key) / _RESULT
        if not p.is_file():
            return None
        try:
            return json.loads(p.read_text())
        except (OSError, ValueError):
            return None

    def prepare(self, name: str, key: str) -> Path:
        """An empty directory for a stage about to run (leftovers of an interrupted run go)."""
        d = self.directory(name, key)
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
        return d

    def store(self, name: str, key: str, result: dict[str, Any]) -> None:
        """Mark the stage finished with its JSON result (atomic)."""
        from towerwind.evaluate.report import to_jsonable

        atomic_write_text(self.directory(name, key) / _RESULT,
                          json.dumps(to_jsonable(result), indent=1, allow_nan=False))
