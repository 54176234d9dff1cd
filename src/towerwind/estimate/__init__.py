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
from towerwind.estimate.tower import (
    MEASUREMENT_CHANNELS,
    TowerModel,
    default_measurement_noise,
    identify_modal_tower,
)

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
    "estimate_record",
    "identify_modal_tower",
    "load_inverse",
    "model_calibration",
    "tune_thrust_estimator",
]


def __getattr__(name: str):
    # the record-level pipeline imports the I/O and evaluation layers: loaded on first use
    if name in ("estimate_record", "model_calibration", "calibrate"):
        from towerwind.estimate import pipeline

        return getattr(pipeline, name)
    if name == "tune_thrust_estimator":  # imports the evaluation layer (matplotlib)
        from towerwind.estimate.tuning import tune_thrust_estimator

        return tune_thrust_estimator
    raise AttributeError(f"module 'towerwind.estimate' has no attribute {name!r}")
