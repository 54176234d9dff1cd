"""Estimation: rotor thrust from tower motion (thesis KF + RLS, augmented KF), the
inverse aerodynamics thrust -> rotor-effective wind, rotor-based and fused estimators.

>>> from towerwind.estimate import FusedEstimator  # doctest: +SKIP
>>> est = FusedEstimator.from_model("tower.json", "nrel-5mw")  # doctest: +SKIP
>>> wind = est.step(ttdspfa_m, rotor_speed_rpm, pitch_deg, gen_torque_nm)  # doctest: +SKIP
"""

from __future__ import annotations

from towerwind.estimate.correction import DynamicCorrection
from towerwind.estimate.fused import FUSED_DEFAULTS, FusedEstimator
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
from towerwind.estimate.rotor import RotorEKF
from towerwind.estimate.thrust import DEFAULTS, Estimate, ThrustEstimator, UnobservableMeanWarning
from towerwind.estimate.tower import MEASUREMENT_CHANNELS, TowerModel, default_measurement_noise

__all__ = [
    "DEFAULTS",
    "DynamicCorrection",
    "FUSED_DEFAULTS",
    "FusedEstimator",
    "MEASUREMENT_CHANNELS",
    "AeroSurface",
    "Estimate",
    "ExactInverse",
    "InverseAero",
    "NeuralInverse",
    "RotorEKF",
    "TableInverse",
    "ThrustEstimator",
    "TowerModel",
    "UnobservableMeanWarning",
    "calibrate_scales",
    "calibrate_thrust_scale",
    "default_measurement_noise",
    "load_inverse",
]
