"""Turbine descriptions and loaders.

>>> from towerwind.turbine import load_turbine
>>> t = load_turbine("windpact-1.5mw")
>>> t.rotor.tip_radius
35.0
"""

from __future__ import annotations

from pathlib import Path

from towerwind.exceptions import TurbineError
from towerwind.turbine.files import (
    BUILTIN_TURBINES,
    builtin_turbine_path,
    read_polar_csv,
    read_turbine_yaml,
    turbine_from_dict,
    write_turbine_yaml,
)
from towerwind.turbine.model import (
    Airfoil,
    BladeStructure,
    Controller,
    Drivetrain,
    Nacelle,
    Rotor,
    Tower,
    Turbine,
)
from towerwind.turbine.openfast import read_openfast_deck, read_pitch_ipt

__all__ = [
    "BUILTIN_TURBINES",
    "Airfoil",
    "BladeStructure",
    "Controller",
    "Drivetrain",
    "Nacelle",
    "Rotor",
    "Tower",
    "Turbine",
    "builtin_turbine_path",
    "list_builtin_turbines",
    "load_turbine",
    "read_openfast_deck",
    "read_pitch_ipt",
    "read_polar_csv",
    "read_turbine_yaml",
    "turbine_from_dict",
    "write_turbine_yaml",
]


def list_builtin_turbines() -> list[str]:
    """Names of the built-in turbines."""
    return sorted(BUILTIN_TURBINES)


def load_turbine(name_or_path: str | Path | Turbine, **kwargs) -> Turbine:
    """Load a turbine from a built-in name, a YAML description or an OpenFAST deck.

    Parameters
    ----------
    name_or_path : str or path or Turbine
        ``"windpact-1.5mw"``, ``"nrel-5mw"``, a ``.yaml``/``.yml`` file, or an
        OpenFAST ``.fst`` file (ElastoDyn + AeroDyn15 + ServoDyn are read with
        openfast-io). A :class:`Turbine` is returned unchanged.
    **kwargs
        Passed to :func:`read_openfast_deck` (``name=``, ``controller=``).

    Raises
    ------
    TurbineError
        Unknown name, missing file, unsupported format or invalid content.
    """
    if isinstance(name_or_path, Turbine):
        return name_or_path
    s = str(name_or_path)
    if s.lower() in BUILTIN_TURBINES:
        if kwargs:
            raise TypeError(f"unrecognized keyword(s) for a built-in turbine: {sorted(kwargs)}")
        return read_turbine_yaml(builtin_turbine_path(s))
    p = Path(s)
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        if kwargs:
            raise TypeError(f"unrecognized keyword(s) for a YAML turbine: {sorted(kwargs)}")
        return read_turbine_yaml(p)
    if suffix == ".fst":
        return read_openfast_deck(p, **kwargs)
    if not p.exists():
        raise TurbineError(
            f"{s!r} is neither a built-in turbine ({', '.join(sorted(BUILTIN_TURBINES))}) "
            "nor an existing file"
        )
    raise TurbineError(f"{p}: unsupported turbine file type {suffix!r} (use .yaml or .fst)")
