"""Physical identity of a turbine: a small fingerprint to tell turbines apart.

A turbine's *name* says little: an OpenFAST deck is named after its file
(``NREL5MW_U14_TIB_s1401``), the same turbine is ``nrel-5mw`` as a built-in, and a
YAML copy can be called anything. Models identified on one turbine (tower models,
calibrations) therefore store a fingerprint with the name::

    {"n_blades": 3, "tip_radius": 63.0, "hub_height": 90.0,
     "rated_power": 5.0e6, "rated_rotor_speed_rpm": 12.1}

(m, W, rpm), and two turbines are the same when their fingerprints agree within
:data:`FINGERPRINT_RTOL` (2 %), whatever they are called.

>>> from towerwind.turbine import load_turbine
>>> from towerwind.turbine.identity import fingerprint_difference, turbine_fingerprint
>>> a = turbine_fingerprint(load_turbine("nrel-5mw"))
>>> b = turbine_fingerprint(load_turbine("windpact-1.5mw"))
>>> fingerprint_difference(a, a) is None
True
>>> fingerprint_difference(a, b)
'tip radius 63 m vs 35 m'
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path
from typing import Any

from towerwind.exceptions import TurbineError

__all__ = [
    "FINGERPRINT_KEYS",
    "FINGERPRINT_RTOL",
    "candidate_fingerprints",
    "fingerprint_difference",
    "parse_fingerprint",
    "same_turbine",
    "turbine_fingerprint",
    "turbine_identity",
    "turbine_name_key",
]

#: relative tolerance on the continuous fingerprint quantities
FINGERPRINT_RTOL = 0.02

#: fingerprint keys with their label and unit (n_blades must match exactly)
FINGERPRINT_KEYS: dict[str, tuple[str, str]] = {
    "n_blades": ("number of blades", ""),
    "tip_radius": ("tip radius", "m"),
    "hub_height": ("hub height", "m"),
    "rated_power": ("rated power", "W"),
    "rated_rotor_speed_rpm": ("rated rotor speed", "rpm"),
}

def turbine_fingerprint(turbine: Any) -> dict[str, float]:
    """Fingerprint of a :class:`~towerwind.turbine.Turbine` (see the module doc)."""
    r = turbine.rotor
    c = turbine.controller
    return {
        "n_blades": int(r.n_blades),
        "tip_radius": float(r.tip_radius),
        "hub_height": float(r.hub_height),
        "rated_power": float(c.rated_power),
        "rated_rotor_speed_rpm": float(c.rated_rotor_speed_rpm),
    }


def parse_fingerprint(value: Any) -> dict[str, float] | None:
    """A fingerprint from a dict or its JSON text (as stored in attrs); None if invalid."""
    if value is None:
        return None
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except ValueError:
            return None
    if not isinstance(value, dict):
        return None
    out: dict[str, float] = {}
    for k in FINGERPRINT_KEYS:
        if k in value and value[k] is not None:
            try:
                out[k] = float(value[k])
            except (TypeError, ValueError):
                return None
    return out or None


def _fmt(key: str, v: float) -> str:
    unit = FINGERPRINT_KEYS[key][1]
    if key == "rated_power":
        return f"{v / 1e6:.4g} MW"
    if key == "n_blades":
        return f"{int(v)}"
    return f"{v:.4g} {unit}".strip()


def fingerprint_difference(a: dict[str, float] | None, b: dict[str, float] | None,
                           rtol: float = FINGERPRINT_RTOL) -> str | None:
    """The first quantity in which two fingerprints differ, as text; None if they agree.

    Only keys present in both are compared; blade counts must be equal, the other
    quantities agree within ``rtol`` (relative to the larger value).
    """
    if not a or not b:
        return None
    for key, (label, _) in FINGERPRINT_KEYS.items():
        if key not in a or key not in b:
            continue
        x, y = float(a[key]), float(b[key])
        if key == "n_blades":
            bad = int(round(x)) != int(round(y))
        else:
            bad = abs(x - y) > rtol * max(abs(x), abs(y))
        if bad:
            return f"{label} {_fmt(key, x)} vs {_fmt(key, y)}"
    return None


def turbine_name_key(name: Any) -> str:
    """Turbine name key: case and punctuation ignored, a file path reduced to its stem."""
    s = str(name).strip()
    if Path(s).suffix.lower() in (".fst", ".yaml", ".yml"):
        s = Path(s).stem
    return "".join(ch for ch in s.lower() if ch.isalnum())


@lru_cache(maxsize=8)
def _builtin_fingerprint(name: str) -> tuple[tuple[str, float], ...]:
    from towerwind.turbine.files import builtin_turbine_path, read_turbine_yaml

    return tuple(turbine_fingerprint(read_turbine_yaml(builtin_turbine_path(name))).items())


def _file_fingerprint(path: Path) -> dict[str, float] | None:
    from towerwind.turbine import load_turbine

    try:
        return turbine_fingerprint(load_turbine(path))
    except (TurbineError, OSError, TypeError, ValueError):
        return None


def candidate_fingerprints(name_or_turbine: Any) -> list[dict[str, float]]:
    """Fingerprints a turbine given by object or by name can have (empty: unknown).

    A :class:`Turbine` gives its own, a built-in name the built-in's, a path to an
    existing ``.yaml``/``.fst`` the turbine of that file; any other name none (pass the
    :class:`Turbine` itself to compare the physics).
    """
    if name_or_turbine is None:
        return []
    if _is_turbine(name_or_turbine):
        return [turbine_fingerprint(name_or_turbine)]
    s = str(name_or_turbine).strip()
    if not s:
        return []
    from towerwind.turbine.files import BUILTIN_TURBINES

    if s.lower() in BUILTIN_TURBINES:
        try:
            return [dict(_builtin_fingerprint(s.lower()))]
        except TurbineError:  # pragma: no cover - packaged files
            return []
    p = Path(s)
    if p.suffix.lower() in (".fst", ".yaml", ".yml") and p.is_file():
        fp = _file_fingerprint(p)
        return [fp] if fp else []
    return []


def _is_turbine(x: Any) -> bool:
    return hasattr(x, "rotor") and hasattr(x, "controller") and hasattr(x, "name")


def same_turbine(a: Any, b: Any, *, fingerprint_a: Any = None,
                 fingerprint_b: Any = None) -> tuple[bool, str | None]:
    """Are ``a`` and ``b`` (Turbine objects or names) the same turbine?

    Returns ``(same, reason)``; ``reason`` names the differing quantity when the
    physics was compared and differs, else None.

    - Both sides with a known fingerprint (a :class:`Turbine`, or ``fingerprint_a``/
      ``fingerprint_b`` as stored with a model): the physics decides, names do not
      matter.
    - Otherwise equal names (case, punctuation and a ``.fst``/``.yaml`` suffix
      ignored) mean the same turbine; different names are still the same turbine
      when the fingerprints they resolve to (:func:`candidate_fingerprints`, e.g. a
      built-in name and a deck of that turbine) agree.
    """
    fa = parse_fingerprint(fingerprint_a)
    fb = parse_fingerprint(fingerprint_b)
    if fa is None and _is_turbine(a):
        fa = turbine_fingerprint(a)
    if fb is None and _is_turbine(b):
        fb = turbine_fingerprint(b)
    if fa is not None and fb is not None:
        d = fingerprint_difference(fa, fb)
        return d is None, d
    na = a.name if _is_turbine(a) else a
    nb = b.name if _is_turbine(b) else b
    ka = turbine_name_key(na) if na is not None else ""
    kb = turbine_name_key(nb) if nb is not None else ""
    if not ka or not kb or ka == kb:
        return True, None
    ca = [fa] if fa is not None else candidate_fingerprints(na)
    cb = [fb] if fb is not None else candidate_fingerprints(nb)
    if ca and cb:
        diffs = [fingerprint_difference(x, y) for x in ca for y in cb]
        if any(d is None for d in diffs):
            return True, None
        return False, diffs[0]
    return False, None


def turbine_identity(turbine: Any) -> tuple[str | None, dict[str, float] | None]:
    """Name and fingerprint of a turbine given by object, built-in name or file.

    A name or path that cannot be loaded gives its name (a file's stem) and no
    fingerprint.
    """
    if turbine is None:
        return None, None
    if _is_turbine(turbine):
        return str(turbine.name), turbine_fingerprint(turbine)
    from towerwind.turbine import load_turbine

    s = str(turbine)
    try:
        t = load_turbine(s)
    except (TurbineError, OSError, TypeError, ValueError):
        p = Path(s)
        name = p.stem if p.suffix.lower() in (".fst", ".yaml", ".yml") else s
        return name, None
    return str(t.name), turbine_fingerprint(t)
