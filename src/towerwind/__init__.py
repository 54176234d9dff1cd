"""towerwind: a wind turbine as its own anemometer.

Estimate the rotor-effective wind speed from tower fore-aft motion: BEM
aerodynamics, subspace identification of the tower, Kalman filter + RLS thrust
estimation and inverse aerodynamics, with the tools to build, tune and judge them.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("towerwind")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = ["__version__"]

#: the chain's subpackages, importable as attributes (``towerwind.aero.rotor_loads``)
_SUBPACKAGES = ("aero", "campaign", "cli", "demo", "estimate", "evaluate", "io", "pipeline",
                "sim", "sysid", "turbine", "wind")


def __getattr__(name: str):
    if name in _SUBPACKAGES:
        import importlib

        return importlib.import_module(f"towerwind.{name}")
    raise AttributeError(f"module 'towerwind' has no attribute {name!r}")
