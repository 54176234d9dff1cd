"""Small tower models shared by the estimator unit tests (not a test module)."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from towerwind.estimate import TowerModel


def one_mode_tower_model(dt: float = 0.01) -> TowerModel:
    """One fore-aft mode (0.34 Hz, 5 % damping), thrust -> TTDspFA, 5 MW scaling."""
    w, z = 2 * np.pi * 0.34, 0.05
    Ac = np.array([[0.0, 1.0], [-w * w, -2 * z * w]])
    Bc = np.array([[0.0], [w * w]])
    M = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((1, 3))]]) * dt)
    return TowerModel(A=M[:2, :2], B=M[:2, 2:], C=[[1.0, 0.0]], D=[[0.0]], dt=dt,
                      output_names=("TTDspFA",), input_scale=1e5, input_offset=4.5e5,
                      output_scale=[0.05], output_offset=[0.27],
                      process_cov=1e-5 * np.eye(2), turbine="nrel-5mw")
