"""Does a controller fit the rotor it drives? Checks for borrowed controllers.

A deck whose controller is a DLL gets its controller from another turbine
(``towerwind turbine export DECK.fst --controller NAME``). Nothing ties that
controller to the rotor: the WindPACT 1.5 MW controller (20.46 rpm) on the 63-m
NREL 5 MW rotor spins the tip at 135 m/s. :func:`controller_mismatch` names such
misfits with two rules of thumb (docs/tutorial-openfast.md).
"""

from __future__ import annotations

import math
from typing import Any

#: Tip speed (m/s) at rated rotor speed above which a controller is flagged: utility
#: rotors run at 60-90 m/s (noise and erosion limits).
MAX_RATED_TIP_SPEED = 100.0

#: Rated power as a fraction of the Betz-limit power of the rotor at the controller's
#: rated wind speed, outside which the controller does not fit the rotor. Real turbines
#: sit near 0.7-0.8 (C_P about 0.45 at rated); above 1 is impossible.
RATED_POWER_FRACTION = (0.35, 1.0)

_BETZ = 16.0 / 27.0


def rated_tip_speed(turbine: Any) -> float:
    """Blade tip speed (m/s) at the controller's rated rotor speed."""
    return turbine.controller.rated_rotor_speed_rpm * math.pi / 30.0 * turbine.rotor.tip_radius


def rated_power_fraction(turbine: Any) -> float:
    """Rated power / Betz-limit power of the rotor at the controller's rated wind (-)."""
    c = turbine.controller
    betz = 0.5 * turbine.air_density * turbine.rotor.swept_area * c.rated_wind_speed ** 3 * _BETZ
    return float(c.rated_power / betz)


def controller_mismatch(turbine: Any) -> list[str]:
    """Reasons why ``turbine.controller`` does not fit ``turbine.rotor`` (empty: fits).

    Flags a rated tip speed above :data:`MAX_RATED_TIP_SPEED` and a rated power
    outside :data:`RATED_POWER_FRACTION` of what the rotor can extract at the
    controller's rated wind speed (Betz limit, air density of the turbine).

    Examples
    --------
    >>> from towerwind.turbine import load_turbine
    >>> controller_mismatch(load_turbine("nrel-5mw"))
    []
    >>> wp, big = load_turbine("windpact-1.5mw"), load_turbine("nrel-5mw")
    >>> len(controller_mismatch(big.replace(controller=wp.controller)))
    2
    """
    c = turbine.controller
    out = []
    v_tip = rated_tip_speed(turbine)
    if v_tip > MAX_RATED_TIP_SPEED:
        out.append(f"rated rotor speed {c.rated_rotor_speed_rpm:.4g} rpm on a "
                   f"{turbine.rotor.tip_radius:g}-m rotor gives a tip speed of {v_tip:.0f} m/s "
                   f"(> {MAX_RATED_TIP_SPEED:g} m/s; utility rotors run at 60-90 m/s)")
    frac = rated_power_fraction(turbine)
    lo, hi = RATED_POWER_FRACTION
    if not lo <= frac <= hi:
        betz = c.rated_power / frac
        what = "more than the Betz limit allows" if frac > hi else "far below what it delivers"
        out.append(f"rated power {c.rated_power / 1e6:.3g} MW is {frac:.0%} of the rotor's "
                   f"Betz-limit power at the rated wind {c.rated_wind_speed:g} m/s "
                   f"({betz / 1e6:.3g} MW): {what}")
    return out
