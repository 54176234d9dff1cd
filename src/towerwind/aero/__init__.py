"""Steady blade-element momentum aerodynamics (thesis chapter 2).

Public API: :func:`rotor_loads`, :func:`coefficient_surface`,
:func:`thrust_coefficient`, :func:`power_coefficient`, :func:`torque_coefficient`,
:func:`element_loads`, :func:`operating_point_warnings`, the ROSCO writer/reader
and the plots; for hot paths
:func:`pack_rotor` + :func:`solve_bem`, and the numba per-element kernel
:func:`towerwind.aero._kernels.element_loads` for time-domain simulators.

>>> from towerwind.aero import rotor_loads
>>> ds = rotor_loads("windpact-1.5mw", 18.0, 20.46, 18.88)
>>> bool(ds.converged)
True
"""

from __future__ import annotations

from towerwind.aero._plausibility import operating_point_warnings
from towerwind.aero.bem import (
    AERO_OPTION_KEYS,
    POLAR_OPTION_KEYS,
    BemSolution,
    PackedRotor,
    aero_flags,
    effective_airfoils,
    element_loads,
    pack_rotor,
    power_coefficient,
    quadrature_weights,
    rotor_loads,
    solve_bem,
    thrust_coefficient,
    torque_coefficient,
)
from towerwind.aero.plots import plot_coefficient_contours, plot_tsr_slices
from towerwind.aero.polars import ua_steady_coefficients, ua_steady_polar
from towerwind.aero.surfaces import (
    coefficient_surface,
    read_rosco_cp_ct_cq,
    write_rosco_cp_ct_cq,
)

__all__ = [
    "AERO_OPTION_KEYS",
    "POLAR_OPTION_KEYS",
    "BemSolution",
    "PackedRotor",
    "aero_flags",
    "coefficient_surface",
    "effective_airfoils",
    "element_loads",
    "operating_point_warnings",
    "pack_rotor",
    "plot_coefficient_contours",
    "plot_tsr_slices",
    "power_coefficient",
    "quadrature_weights",
    "read_rosco_cp_ct_cq",
    "rotor_loads",
    "solve_bem",
    "thrust_coefficient",
    "torque_coefficient",
    "ua_steady_coefficients",
    "ua_steady_polar",
    "write_rosco_cp_ct_cq",
]
