"""Time-domain simulator: reduced-order structure, BEM aerodynamics, baseline control.

Tower fore-aft (2 modes) and side-side (1) bending, rotor and generator azimuth with a
torsionally flexible shaft, first flap mode per blade; blade-element aerodynamics of the
rotating, moving blades in a full wind field; the turbine's variable-speed torque law and
gain-scheduled pitch controller. See docs/sim.md.

>>> from towerwind.sim import simulate
>>> ds = simulate("windpact-1.5mw", 14.0, duration=2.0, blade_flap=False)
>>> round(float(ds.GenPwr.mean()))  # kW, regulated at rated power above rated wind
1500
>>> ds.RtAeroFxh.attrs["units"], ds.TTDspFA.attrs["units"]
('N', 'm')
"""

from towerwind.sim.controller import ControllerSettings, controller_settings, torque_law
from towerwind.sim.excitation import PitchPerturbation, random_binary_signal
from towerwind.sim.sensors import DEFAULT_SENSOR_NOISE, SensorConfig, apply_sensors
from towerwind.sim.simulator import (
    OperatingPoint,
    SimulationOptions,
    simulate,
    stability_limit,
    steady_wind_field,
    trim,
)
from towerwind.sim.structure import (
    StructuralModel,
    beam_modes,
    build_structure,
    modal_analysis,
    tower_mode_shapes,
)

__all__ = [
    "DEFAULT_SENSOR_NOISE",
    "ControllerSettings",
    "OperatingPoint",
    "PitchPerturbation",
    "SensorConfig",
    "SimulationOptions",
    "StructuralModel",
    "apply_sensors",
    "beam_modes",
    "build_structure",
    "controller_settings",
    "modal_analysis",
    "random_binary_signal",
    "simulate",
    "stability_limit",
    "steady_wind_field",
    "torque_law",
    "tower_mode_shapes",
    "trim",
]
