"""Wind fields: IEC turbulence generation, TurbSim/npz readers, rotor-effective wind speed.

A field is an :class:`xarray.Dataset` with dims (``time``, ``y``, ``z``), variables ``u``, ``v``,
``w`` (m/s), coordinates ``time`` (s), ``y`` (m, positive to the left looking downwind, 0 at the
hub), ``z`` (m above ground) and attrs ``hub_height``, ``mean_wind_speed``,
``turbulence_intensity``, ``seed``, ``shear_exponent``, ``time_offset_s``, ``periodic``,
``components``, ``source``. Slice ``k`` reaches the plane ``x`` (downwind positive, 0 = tower
axis) at simulation time ``k dt + time_offset_s + x / mean_wind_speed`` (InflowWind's
convention; ``time_offset_s = -(GridWidth/2)/U`` for non-periodic fields, 0 for periodic ones).

>>> from towerwind.wind import generate_field, rotor_effective_wind_speed
>>> ds = generate_field(mean_wind_speed=11.0, hub_height=90.0, grid_width=130.0, ny=6,
...                     duration=120.0, dt=0.25, turbulence_class="A", seed=7)
>>> rews = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5)
>>> rews.attrs["units"], rews.sizes["time"]
('m/s', 480)
"""

from towerwind.wind.fields import generate_field, grid_coordinates, rotor_grid_width
from towerwind.wind.readers import read_bts, read_wind_npz
from towerwind.wind.rotor_average import (
    blade_node_positions,
    check_field_covers_rotor,
    disk_average_weights,
    hub_height_wind,
    rotor_effective_wind_speed,
    sample_field,
)
from towerwind.wind.spectra import (
    IEC_TURBULENCE_CLASSES,
    TurbulenceParameters,
    coherence_decay_rate,
    iec_coherence,
    iec_turbulence_parameters,
    kaimal_band_variance,
    kaimal_spectrum,
    ntm_standard_deviation,
)

__all__ = [
    "IEC_TURBULENCE_CLASSES",
    "TurbulenceParameters",
    "blade_node_positions",
    "check_field_covers_rotor",
    "coherence_decay_rate",
    "disk_average_weights",
    "generate_field",
    "grid_coordinates",
    "rotor_grid_width",
    "hub_height_wind",
    "iec_coherence",
    "iec_turbulence_parameters",
    "kaimal_band_variance",
    "kaimal_spectrum",
    "ntm_standard_deviation",
    "read_bts",
    "read_wind_npz",
    "rotor_effective_wind_speed",
    "sample_field",
]
