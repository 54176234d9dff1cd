"""Is a converged BEM point a physical one? Warnings for states far outside the model.

The BEM root find converges for almost any input: 2000 rpm on a 35-m rotor gives a
"converged" C_T of about 1000. Convergence says the equations were solved, not that
they describe the rotor, so :func:`operating_point_warnings` flags three symptoms
(docs/aero.md, "Plausibility of operating points").
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

#: Tip-speed ratios above this multiple of the highest one of normal operation
#: (rated rotor speed at cut-in wind) are flagged: no controller drives a rotor there.
TSR_FACTOR = 2.0

#: Tip Mach number above which the (incompressible) airfoil tables no longer hold.
TIP_MACH_LIMIT = 0.5

#: Speed of sound (m/s) at sea level, 15 degC.
SPEED_OF_SOUND = 340.3

#: Momentum theory with Buhl's high-induction curve ends at C_T = 2 (a = 1).
CT_LIMIT = 2.0

#: Betz limit 16/27: no steady rotor in free flow extracts more.
CP_LIMIT = 16.0 / 27.0


def normal_tsr_limit(turbine: Any) -> float:
    """Highest tip-speed ratio of normal operation: rated rotor speed at cut-in wind."""
    c = turbine.controller
    omega = c.rated_rotor_speed_rpm * np.pi / 30.0
    return float(omega * turbine.rotor.tip_radius / c.cut_in_wind_speed)


def _worst(values: np.ndarray, bad: np.ndarray, fmt: str) -> str:
    """The largest flagged value as text; for many points also how many are flagged."""
    worst = format(float(np.max(values[bad])), fmt)
    if values.size == 1:
        return worst
    return f"up to {worst} ({int(np.count_nonzero(bad))} of {values.size} points)"


def operating_point_warnings(turbine: Any, loads: xr.Dataset) -> list[str]:
    """Reasons why converged points of :func:`~towerwind.aero.rotor_loads` are not physical.

    Parameters
    ----------
    turbine : Turbine or str
        The turbine ``loads`` were computed for.
    loads : xarray.Dataset
        From :func:`~towerwind.aero.rotor_loads` (``tsr``, ``CT``, ``rotor_speed``).

    Returns
    -------
    list of str
        Empty when every point is plausible; otherwise one message per symptom:
        tip-speed ratio above :data:`TSR_FACTOR` times :func:`normal_tsr_limit`,
        tip Mach number above :data:`TIP_MACH_LIMIT`, C_T above :data:`CT_LIMIT`.

    Examples
    --------
    >>> from towerwind.aero import operating_point_warnings, rotor_loads
    >>> operating_point_warnings("windpact-1.5mw", rotor_loads("windpact-1.5mw", 8.0, 20.46, 0.0))
    []
    """
    from towerwind.aero.bem import _turbine

    t = _turbine(turbine)
    tsr = np.atleast_1d(np.asarray(loads["tsr"].values, dtype=float))
    ct = np.atleast_1d(np.asarray(loads["CT"].values, dtype=float))
    rpm = np.atleast_1d(np.asarray(loads["rotor_speed"].values, dtype=float))
    out = []
    limit = TSR_FACTOR * normal_tsr_limit(t)
    if np.any(tsr > limit):
        out.append(f"tip-speed ratio {_worst(tsr, tsr > limit, '.4g')} is more than "
                   f"{TSR_FACTOR:g} x the highest of normal operation "
                   f"({normal_tsr_limit(t):.3g}: rated rotor speed at cut-in wind); the rotor "
                   "is driven far outside its design")
    mach = rpm * (np.pi / 30.0) * t.rotor.tip_radius / SPEED_OF_SOUND
    if np.any(mach > TIP_MACH_LIMIT):
        out.append(f"tip Mach number {_worst(mach, mach > TIP_MACH_LIMIT, '.3g')} is above "
                   f"{TIP_MACH_LIMIT:g}: the airfoil tables are incompressible-flow data")
    if np.any(ct > CT_LIMIT):
        out.append(f"C_T {_worst(ct, ct > CT_LIMIT, '.4g')} is above {CT_LIMIT:g}, beyond "
                   "momentum theory with Buhl's high-induction correction")
    return out


def surface_plausibility(surface: xr.Dataset) -> tuple[np.ndarray, list[str]]:
    """Which points of a C_P/C_T surface are physical, and why the others are not.

    A surface is non-dimensional, so only the non-dimensional symptoms apply: C_T above
    :data:`CT_LIMIT` (beyond momentum theory with Buhl's curve; the high-TSR, low-pitch
    corner of wide grids) and C_P above the Betz limit :data:`CP_LIMIT`. (Tip speed and
    Mach number depend on the evaluation wind speed, not on the coefficients.)

    Parameters
    ----------
    surface : xarray.Dataset
        From :func:`~towerwind.aero.coefficient_surface` (``CT``, ``CP`` on
        ``tsr`` x ``pitch``).

    Returns
    -------
    plausible : ndarray of bool, shape (n_tsr, n_pitch)
    messages : list of str
        One per symptom, naming how many points and where; empty when all are plausible.
    """
    ct = np.asarray(surface["CT"].values, dtype=float)
    cp = np.asarray(surface["CP"].values, dtype=float)
    lam = np.asarray(surface["tsr"].values, dtype=float)
    beta = np.asarray(surface["pitch"].values, dtype=float)
    L, B = np.meshgrid(lam, beta, indexing="ij")
    out = []
    checks = ((ct > CT_LIMIT, ct, "C_T", f"above {CT_LIMIT:g}, beyond momentum theory with "
               "Buhl's high-induction correction"),
              (cp > CP_LIMIT, cp, "C_P", f"above the Betz limit {CP_LIMIT:.3f}"))
    # a point without finite coefficients is not a physical one either
    bad_any = ~(np.isfinite(ct) & np.isfinite(cp))
    for bad, values, name, why in checks:
        if np.any(bad):
            bad_any |= bad
            out.append(f"{name} up to {float(np.nanmax(values[bad])):.4g} is {why} at "
                       f"{int(np.count_nonzero(bad))} of {values.size} points (TSR "
                       f"{L[bad].min():.3g} to {L[bad].max():.3g}, pitch {B[bad].min():.3g} "
                       f"to {B[bad].max():.3g} deg); those points are not physical")
    nonfinite = ~(np.isfinite(ct) & np.isfinite(cp))
    if np.any(nonfinite):
        out.append(f"{int(np.count_nonzero(nonfinite))} of {ct.size} points have no finite "
                   "C_T or C_P")
    return ~bad_any, out
