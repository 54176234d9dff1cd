"""Shared helpers of the CLI commands."""

from __future__ import annotations

import json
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
