"""JSON conversion shared by model files, command output and reports."""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["finite_float", "to_jsonable"]


def finite_float(x: Any) -> float | None:
    """``x`` as a float, or None when it is not a finite number (text such as "default",
    None, NaN, inf)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def to_jsonable(obj: Any) -> Any:
    """Nested data as JSON-ready Python objects.

    numpy arrays and scalars become lists and Python numbers, NaN/inf become None (JSON
    has no NaN), paths become strings and dates ISO strings.
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, _dt.datetime | _dt.date):
        return obj.isoformat()
    return obj
