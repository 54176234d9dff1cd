"""Shared helpers of the CLI commands."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from towerwind._json import to_jsonable
from towerwind.exceptions import InputDataError


def parse_range(spec: str, name: str) -> np.ndarray:
    """Parse ``start:stop:count`` (inclusive, like numpy.linspace) or ``a,b,c`` or one value."""
    s = spec.strip()
    try:
        if ":" in s:
            parts = s.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            if n < 1:
                raise ValueError
            return np.linspace(a, b, n)
        return np.array([float(x) for x in s.split(",") if x.strip()])
    except ValueError:
        raise InputDataError(
            f"--{name} {spec!r}: expected START:STOP:COUNT (e.g. 2:14:40) or a comma list"
        ) from None


def dumps(obj: Any) -> str:
    return json.dumps(to_jsonable(obj), indent=2)


def prepare_output(path: Any, *, directory: bool = False, option: str = "--out") -> Path:
    """Check (and create the folders of) an output path before any work is done.

    A long run must not end in a traceback because its output cannot be written: a
    parent that is a file, a file where a folder is wanted, no permission. ``directory``
    says whether ``path`` itself is a folder (created) or a file (its parent created).

    Raises
    ------
    ConfigurationError
        Naming the option, the path and what is wrong with it.
    """
    import os

    from towerwind.exceptions import ConfigurationError

    p = Path(path)
    folder = p if directory else p.parent
    if directory and p.exists() and not p.is_dir():
        raise ConfigurationError(f"{option} {p}: is a file, a folder is needed")
    if not directory and p.is_dir():
        raise ConfigurationError(f"{option} {p}: is a folder, a file name is needed")
    for parent in [folder, *folder.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigurationError(f"{option} {p}: {parent} is a file, not a folder")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigurationError(f"{option} {p}: cannot create {folder}: "
                                 f"{exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise ConfigurationError(f"{option} {p}: {folder} is not writable")
    return p
