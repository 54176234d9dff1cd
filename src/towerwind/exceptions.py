"""Exception hierarchy of towerwind.

Every error subclasses a built-in so callers can catch ``ValueError`` etc.
Messages name the offending file, field, channel or parameter and the value.
"""

from __future__ import annotations


class TowerwindError(Exception):
    """Base class of every towerwind error."""


class TurbineError(TowerwindError, ValueError):
    """A turbine description is invalid (bad file, field or value)."""


class InputDataError(TowerwindError, ValueError):
    """Input data is unusable: missing channel, NaNs, non-uniform time, wrong units..."""


class ConvergenceError(TowerwindError, RuntimeError):
    """A numerical solver did not converge."""


class ModelError(TowerwindError, ValueError):
    """A model (identified, trained or configured) is invalid or unsuitable."""


class ConfigurationError(TowerwindError, ValueError):
    """A simulation/estimation configuration is absurd or unstable."""


class NotOperatingError(TowerwindError, ValueError):
    """The turbine is parked or idling (rotor speed <= 0) where operation is required."""


class PlausibilityWarning(UserWarning):
    """A record or calibration looks wrong (units, sensor, turbine) but may still be right."""


__all__ = [
    "ConfigurationError",
    "PlausibilityWarning",
    "ConvergenceError",
    "InputDataError",
    "ModelError",
    "NotOperatingError",
    "TowerwindError",
    "TurbineError",
]
