"""Tuning helper: pick the fading factor / noise levels on a training record.

Grid search minimising the thrust error (``thrust_mean_abs_error_percent`` against
``RtAeroFxh``) on a record with known thrust, with realistic sensor noise added
(seeded). Use a record *different* from the one you evaluate on.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from towerwind.estimate.thrust import ThrustEstimator
from towerwind.estimate.tower import TowerModel, default_measurement_noise
from towerwind.evaluate.metrics import thrust_mean_abs_error_percent
from towerwind.exceptions import ConfigurationError

__all__ = ["DEFAULT_GRIDS", "TuningResult", "add_sensor_noise", "tune_thrust_estimator"]

#: Default search grids. The tower models identified on the OpenFAST records want a
#: process-noise scale well below 1 (5 MW s1403: rls 1e-4, augmented 1e-3), so the grids
#: span 1 ... 1e-4.
DEFAULT_GRIDS: dict[str, dict[str, list]] = {
    "rls": {"forgetting_factor": [0.95, 0.99, 0.995, 0.999],
            "process_noise_scale": [1.0, 1e-2, 1e-4]},
    "augmented": {"thrust_noise": [3e4, 1e5, 3e5, 1e6],
                  "process_noise_scale": [1.0, 1e-1, 1e-2, 1e-3]},
}


@dataclass(frozen=True)
class TuningResult:
    """Outcome of :func:`tune_thrust_estimator`.

    Attributes
    ----------
    best : dict
        Estimator keyword arguments of the lowest error.
    best_error_percent : float (%)
    table : list of dict
        Every grid point with its ``thrust_mean_abs_error_percent``.
    """

    best: dict
    best_error_percent: float
    table: list


def add_sensor_noise(ds: xr.Dataset, channels: list[str], *, seed: int = 0,
                     noise: dict[str, float] | None = None) -> np.ndarray:
    """Measurements (T, p) in SI with white Gaussian sensor noise (seeded).

    Parameters
    ----------
    ds : xarray.Dataset
    channels : list of str
    seed : int
        Seed of ``numpy.random.default_rng``.
    noise : dict, optional
        Standard deviation per channel (SI); default
        :func:`~towerwind.estimate.tower.default_measurement_noise`.
    """
    from towerwind.io import channel_si

    rng = np.random.default_rng(seed)
    cols = []
    for ch in channels:
        s = noise[ch] if noise and ch in noise else default_measurement_noise(ch)
        if not (np.isfinite(s) and s >= 0):
            raise ConfigurationError(f"sensor noise of {ch!r} must be a standard deviation "
                                     f">= 0 (SI), got {s!r}")
        v = channel_si(ds, ch)
        cols.append(v + rng.normal(0.0, s, v.size))
    return np.column_stack(cols)


def tune_thrust_estimator(model: Any, ds: xr.Dataset, *, method: str = "rls",
                          grid: dict[str, list] | None = None, seed: int = 0,
                          t_min: float = 60.0, measurement_noise: Any = None,
                          **fixed: Any) -> TuningResult:
    """Grid search of the estimator settings on a training record with known thrust.

    Parameters
    ----------
    model : TowerModel, StateSpaceModel or path
    ds : xarray.Dataset
        Training record with the model's outputs and ``RtAeroFxh``.
    method : {"rls", "augmented"}
    grid : dict of list, optional
        Keyword -> candidate values (default :data:`DEFAULT_GRIDS`: gamma and Q scale
        for ``rls``, thrust random-walk intensity and Q scale for ``augmented``).
    seed : int
        Seed of the added sensor noise.
    t_min : float (s)
        Samples before it are ignored in the error.
    measurement_noise : float or sequence (SI), optional
        Sensor noise added and assumed (default per channel).
    **fixed
        Further constructor arguments held fixed.

    Returns
    -------
    TuningResult
    """
    from towerwind.io import channel_si

    if method not in DEFAULT_GRIDS:
        raise ConfigurationError(f"method must be 'rls' or 'augmented', got {method!r}")
    m = TowerModel.load(model)
    g = grid or DEFAULT_GRIDS[method]
    noise = None
    if measurement_noise is not None:
        sig = np.atleast_1d(measurement_noise)
        noise = {ch: float(sig[min(i, sig.size - 1)]) for i, ch in enumerate(m.output_names)}
    Y = add_sensor_noise(ds, list(m.output_names), seed=seed, noise=noise)
    F = channel_si(ds, "RtAeroFxh")
    keep = ds["time"].values >= t_min
    table = []
    best, best_err = None, np.inf
    keys = list(g)
    for values in itertools.product(*(g[k] for k in keys)):
        kw = dict(zip(keys, values, strict=True))
        est = ThrustEstimator(m, method=method, measurement_noise=measurement_noise,
                              **fixed, **kw).fit()
        Fh = est.run(ds, measurements=Y)["RtAeroFxh_est"].values
        err = thrust_mean_abs_error_percent(Fh[keep], F[keep])
        table.append({**kw, "thrust_mean_abs_error_percent": err})
        if err < best_err:
            best, best_err = kw, err
    return TuningResult(best=best, best_error_percent=float(best_err), table=table)
