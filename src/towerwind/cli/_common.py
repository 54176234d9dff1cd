"""Shared helpers of the CLI commands."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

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


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (and NaN) into JSON-friendly Python objects."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj: Any) -> str:
    return json.dumps(to_jsonable(obj), indent=2)
