"""Sensor models: white noise and bias on the measured channels; the truth is always kept.

>>> cfg = SensorConfig(noise={"YawBrTAxp": 0.08}, seed=1)
>>> cfg.noise["YawBrTAxp"]
0.08
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from towerwind.exceptions import ConfigurationError

__all__ = ["DEFAULT_SENSOR_NOISE", "MEASURED_SUFFIX", "SensorConfig", "apply_sensors"]

MEASURED_SUFFIX = "_meas"
"""Suffix of the measured (noisy, biased) copy of a channel."""

DEFAULT_SENSOR_NOISE: dict[str, float] = {
    "TTDspFA": 0.002,      # m: strain-gauge / GNSS derived tower-top deflection
    "YawBrTAxp": 0.08,     # m/s^2: nacelle accelerometer (published choice)
    "TwrBsMyt": 50.0,      # kN-m: tower-base strain gauges
    "RotSpeed": 0.01,      # rpm
    "GenSpeed": 1.0,       # rpm
    "BldPitch1": 0.05,     # deg
    "GenTq": 0.02,         # kN-m
    "GenPwr": 5.0,         # kW
    "NacWindVelX": 0.3,    # m/s: nacelle anemometer
}
"""White-noise standard deviations of :meth:`SensorConfig.default`, in the channel units."""


@dataclass(frozen=True)
class SensorConfig:
    """Noise and bias of the sensors, per channel, in the channel's own units.

    Parameters
    ----------
    noise : mapping of str to float
        Channel name -> white-noise standard deviation (e.g. ``{"YawBrTAxp": 0.08}`` m/s^2).
    bias : mapping of str to float
        Channel name -> constant offset.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.

    Each named channel ``X`` of a simulation gets a measured copy ``X_meas`` = truth + bias +
    noise; the noise-free ``X`` is kept.
    """

    noise: Mapping[str, float] = field(default_factory=dict)
    bias: Mapping[str, float] = field(default_factory=dict)
    seed: int | None = None

    def __post_init__(self) -> None:
        for what, table in (("noise", self.noise), ("bias", self.bias)):
            for name, v in table.items():
                v = float(v)
                if not np.isfinite(v) or (what == "noise" and v < 0):
                    need = "finite and >= 0" if what == "noise" else "finite"
                    raise ConfigurationError(
                        f"sensor {what} of {name!r} must be {need}, got {v!r}")
        object.__setattr__(self, "noise", {k: float(v) for k, v in self.noise.items()})
        object.__setattr__(self, "bias", {k: float(v) for k, v in self.bias.items()})

    @classmethod
    def default(cls, seed: int | None = None) -> SensorConfig:
        """The noise levels of :data:`DEFAULT_SENSOR_NOISE`, no bias."""
        return cls(noise=dict(DEFAULT_SENSOR_NOISE), seed=seed)

    def channels(self) -> list[str]:
        """Channels with a measured copy."""
        return sorted(set(self.noise) | set(self.bias))


def apply_sensors(ds: xr.Dataset, config: SensorConfig) -> xr.Dataset:
    """Add ``<channel>_meas`` = truth + bias + white noise for each configured channel.

    Parameters
    ----------
    ds : xarray.Dataset
        A simulation record.
    config : SensorConfig

    Returns
    -------
    xarray.Dataset
        A copy with the measured channels added.

    Raises
    ------
    ConfigurationError
        A configured channel is not in the record.
    """
    missing = [c for c in config.channels() if c not in ds.data_vars]
    if missing:
        raise ConfigurationError(
            f"sensor config names channel(s) {missing} that the simulation does not output "
            f"(available: {sorted(ds.data_vars)})")
    rng = np.random.default_rng(config.seed)
    out = ds.copy()
    for name in config.channels():
        truth = ds[name].values
        sd = config.noise.get(name, 0.0)
        b = config.bias.get(name, 0.0)
        meas = truth + b + (rng.standard_normal(truth.shape) * sd if sd > 0 else 0.0)
        attrs = dict(ds[name].attrs)
        attrs.update({"sensor_noise_std": sd, "sensor_bias": b, "truth": name})
        out[name + MEASURED_SUFFIX] = (ds[name].dims, meas.astype(truth.dtype), attrs)
    return out
