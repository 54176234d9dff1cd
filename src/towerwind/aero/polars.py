"""Effective airfoil polars: what AeroDyn's unsteady airfoil model gives in steady flow.

AeroDyn's Beddoes–Leishman unsteady-aerodynamics models (``UA_Mod`` 2 and 3, with
``FLookup = True``) rebuild the normal and chord force from the separation point f of a
Kirchhoff flat plate, ``C_n = C_n,alpha (alpha - alpha_0) ((1 + sqrt f) / 2)^2``
(Damiani & Hayman 2017, eq. 1.32), with f looked up from the static table and the
airfoil file's own constants ``alpha0`` and ``C_nalpha``. In steady flow the model
settles to the static polar only where the lookup is in range. Where the static
``C_n`` lies beyond the line ``C_n,alpha (alpha - alpha_0)``, or has the other sign
(between the table's zero-lift angle and ``alpha0``), f is clipped to 1 and the
model gives the attached line instead. Several public decks carry such polars; the
OpenFAST r-test records the symptom as UA "directly influencing the mean lift"
(OpenFAST/r-test issue 20).

What it does to the loads (docs/aero.md, measured on the shared OpenFAST records):
- The WindPACT s826 tip airfoil has a negative-lift branch steeper than ``C_nalpha``
  between -8 and -12 deg. A steady BEM with the static table then under-predicts
  AeroDyn at high pitch, where the outer blade works there: 13 % in thrust and 25 % in
  torque at 25 m/s (pitch 28 deg). With this polar it is within 2 % / 4 %.
- The NREL 5 MW's airfoils: the steady gap to OpenFAST falls from +7 to +11 % to
  +4 to +5 %.

Angles are in degrees at the interface and radians inside.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from towerwind.turbine.model import UA_CONSTANT_KEYS

__all__ = ["UA_CONSTANT_KEYS", "ua_steady_coefficients", "ua_steady_polar"]

#: AeroDyn blends UA into the static polar over this many degrees below UACutout.
UA_CUTOUT_BLEND_DEG = 5.0

#: AeroDyn's offset in the chord-force separation lookup (Gonzalez; UnsteadyAero.f90).
_CHORD_OFFSET = 0.2

#: Resolution (deg) at which the effective polar is tabulated inside +-UACutout: the
#: transformation is nonlinear, so it is applied on a fine grid rather than on the
#: table's own nodes (0.02 deg gives the same rotor loads to 1e-5; 0.25 deg is off by
#: up to 1.3 % on the 5MW).
POLAR_RESOLUTION_DEG = 0.1


def ua_steady_coefficients(alpha_deg: Any, cl: Any, cd: Any, *, alpha0_deg: float,
                           c_nalpha: float, cd0: float, eta_e: float = 1.0,
                           cutout_deg: float = 45.0) -> tuple[np.ndarray, np.ndarray]:
    """Lift and drag that AeroDyn's B–L UA (UA_Mod 2/3, FLookup) settles to in steady flow.

    Parameters
    ----------
    alpha_deg : array_like (deg)
        Angles of attack in (-180, 180].
    cl, cd : array_like (-)
        Static coefficients at ``alpha_deg``.
    alpha0_deg : float (deg)
        The UA constant ``alpha0`` (not necessarily the table's zero-lift angle).
    c_nalpha : float (1/rad)
        The UA constant ``C_nalpha``. The compressibility factor 1/sqrt(1 - M^2) is left
        out: at the Mach numbers of these rotors (tip M ~ 0.2-0.25) it moves the loads
        by less than 0.1 %.
    cd0 : float (-)
        The UA constant ``Cd0``.
    eta_e : float (-)
        Chord-force recovery factor (AeroDyn uses 1 with FLookup).
    cutout_deg : float (deg)
        ``UACutout``: the static polar above it, a cosine blend over the 5 deg below it.

    Returns
    -------
    cl, cd : ndarray (-)

    Notes
    -----
    In steady flow the effective angle equals the geometric one and the lagged
    separation point equals its lookup f, so the model's output reduces to

    - ``r = C_n,st / (C_n,alpha (alpha - alpha_0))``, set to 0 when negative;
      ``f = min((2 sqrt r - 1)^2, 1)``;
    - ``C_n = C_n,alpha (alpha - alpha_0) ((1 + sqrt f) / 2)^2``;
    - ``C_c = eta_e C_n,alpha (alpha - alpha_0) tan(alpha) (sqrt f_c - 0.2)``, with
      ``f_c = min((C_c,st / (eta_e C_n,alpha (alpha - alpha_0) tan alpha) + 0.2)^2, 1.44)``;
    - ``C_n,st = c_l cos(alpha) + (c_d - C_d0) sin(alpha)`` and
      ``C_c,st = c_l sin(alpha) - (c_d - C_d0) cos(alpha)``;
    - back to ``c_l = C_n cos(alpha) + C_c sin(alpha)`` and
      ``c_d = C_n sin(alpha) - C_c cos(alpha) + C_d0``.

    Where ``0.25 <= r <= 1`` and the chord lookup is in range, the static polar comes
    back unchanged.
    """
    a_deg = np.asarray(alpha_deg, dtype=float)
    cl = np.asarray(cl, dtype=float)
    cd = np.asarray(cd, dtype=float)
    a = np.radians(a_deg)
    da = a - np.radians(alpha0_deg)
    # the angle difference on the circle, as AeroDyn's AddOrSub2Pi does
    da = (da + np.pi) % (2.0 * np.pi) - np.pi
    sa, ca = np.sin(a), np.cos(a)
    cn_st = cl * ca + (cd - cd0) * sa
    cc_st = cl * sa - (cd - cd0) * ca
    lin = c_nalpha * da
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(np.abs(lin) > 1e-12, cn_st / lin, 0.0)
    r = np.where(np.isfinite(r) & (r > 0.0), r, 0.0)
    f = np.minimum((2.0 * np.sqrt(r) - 1.0) ** 2, 1.0)
    cn = lin * (0.25 * (1.0 + np.sqrt(f)) ** 2)
    den = eta_e * lin * np.tan(a)
    fc_max = (1.0 + _CHORD_OFFSET) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        fc = np.where(np.abs(den) > 1e-12,
                      np.minimum((cc_st / den + _CHORD_OFFSET) ** 2, fc_max), fc_max)
    fc = np.where(np.isfinite(fc), fc, fc_max)
    cc = den * (np.sqrt(fc) - _CHORD_OFFSET)
    cc = np.where(np.isfinite(cc), cc, cc_st)
    cl_u = cn * ca + cc * sa
    cd_u = cn * sa - cc * ca + cd0
    x = np.clip((np.abs(a_deg) - (cutout_deg - UA_CUTOUT_BLEND_DEG)) / UA_CUTOUT_BLEND_DEG,
                0.0, 1.0)
    w = 0.5 * (1.0 + np.cos(np.pi * x))  # 1: UA, 0: static
    return w * cl_u + (1.0 - w) * cl, np.maximum(w * cd_u + (1.0 - w) * cd, 0.0)


def ua_steady_polar(airfoil: Any) -> Any:
    """The airfoil with the polar of :func:`ua_steady_coefficients` (``airfoil`` if no UA).

    Parameters
    ----------
    airfoil : Airfoil
        With ``airfoil.unsteady`` holding the UA constants (:data:`UA_CONSTANT_KEYS`);
        an airfoil without them is returned as it is.

    Returns
    -------
    Airfoil
        Tabulated every :data:`POLAR_RESOLUTION_DEG` within +-UACutout (plus the table's
        own angles), the static table linearly interpolated first (AeroDyn's default
        ``InterpOrd = 1``), ``cm`` dropped and ``unsteady`` cleared (a static polar).
    """
    if airfoil.unsteady is None:
        return airfoil
    # Built once per (immutable) Airfoil object: pack_rotor calls this for every
    # rotor_loads / coefficient_surface call, and the build costs ~0.2 ms per airfoil.
    cached = airfoil.__dict__.get("_ua_steady_polar")
    if cached is not None:
        return cached
    c = airfoil.unsteady
    cut = min(c["cutout_deg"], 180.0)
    a = np.union1d(airfoil.alpha_deg, np.arange(-cut, cut + 1e-9, POLAR_RESOLUTION_DEG))
    cl = np.interp(a, airfoil.alpha_deg, airfoil.cl)
    cd = np.interp(a, airfoil.alpha_deg, airfoil.cd)
    cl_u, cd_u = ua_steady_coefficients(a, cl, cd, alpha0_deg=c["alpha0_deg"],
                                        c_nalpha=c["c_nalpha"], cd0=c["cd0"],
                                        eta_e=c["eta_e"], cutout_deg=c["cutout_deg"])
    out = airfoil.replace(alpha_deg=a, cl=cl_u, cd=cd_u, cm=None, unsteady=None,
                          name=f"{airfoil.name} (UA steady state)")
    object.__setattr__(airfoil, "_ua_steady_polar", out)
    return out
