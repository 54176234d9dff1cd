"""Estimation: rotor thrust from tower motion (thesis KF + RLS, augmented KF), the
inverse aerodynamics thrust -> rotor-effective wind, rotor-based and fused estimators.

>>> from towerwind.estimate import ThrustEstimator, TableInverse  # doctest: +SKIP
"""

from __future__ import annotations

from towerwind.estimate.correction import DynamicCorrection
from towerwind.estimate.inverse_aero import (
    AeroSurface,
    ExactInverse,
    InverseAero,
    NeuralInverse,
    TableInverse,
    calibrate_scales,
    calibrate_thrust_scale,
    load_inverse,
)
from towerwind.estimate.thrust import DEFAULTS, Estimate, ThrustEstimator, UnobservableMeanWarning
from towerwind.estimate.tower import MEASUREMENT_CHANNELS, TowerModel, default_measurement_noise

__all__ = [
    "DEFAULTS",
    "DynamicCorrection",
    "MEASUREMENT_CHANNELS",
    "AeroSurface",
    "Estimate",
    "ExactInverse",
    "InverseAero",
    "NeuralInverse",
    "TableInverse",
    "ThrustEstimator",
    "TowerModel",
    "UnobservableMeanWarning",
    "calibrate_scales",
    "calibrate_thrust_scale",
    "default_measurement_noise",
    "load_inverse",
]
