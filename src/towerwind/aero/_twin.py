"""Plain NumPy/SciPy twin of the BEM element solve, for tests and benchmarks.

Written independently of :mod:`towerwind.aero._kernels`: Ning's residual in its
textbook form (divisions by F, ``a`` and ``a'`` explicit), polars through
``np.interp`` in degrees, Buhl's quadratic solved with ``np.roots`` and the root
found by ``scipy.optimize.brentq``. It covers the regular regime only
(``vx > 0``, ``vt > 0``, F > 0 i.e. no element exactly at hub or tip) and is
slow (Python per element); it is not part of the public API.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

__all__ = ["element_solution_twin", "rotor_loads_twin"]

_EPS = 1e-6


def _coefficients(packed, row: int, alpha: float) -> tuple[float, float]:
    n = int(packed.n_alpha[row])
    a_deg = np.degrees(packed.alpha_tab[row, :n])
    x = np.degrees(np.arctan2(np.sin(alpha), np.cos(alpha)))
    return (float(np.interp(x, a_deg, packed.cl_tab[row, :n])),
            float(np.interp(x, a_deg, packed.cd_tab[row, :n])))


def _state(packed, i: int, phi: float, vx: float, vt: float, pitch: float) -> dict:
    r = packed.r[i]
    B = packed.n_blades
    theta = packed.twist[i] + pitch
    cl, cd = _coefficients(packed, int(packed.airfoil_id[i]), phi - theta)
    s, c = np.sin(phi), np.cos(phi)
    flags = packed.flags
    cn = cl * c + (cd * s if flags[3] else 0.0)
    ct = cl * s - (cd * c if flags[4] else 0.0)
    F = 1.0
    if flags[0]:
        F *= 2 / np.pi * np.arccos(np.exp(-B / 2 * (packed.tip_radius - r) / (r * abs(s))))
    if flags[1]:
        den = r if flags[5] else packed.hub_radius
        F *= 2 / np.pi * np.arccos(np.exp(-B / 2 * (r - packed.hub_radius) / (den * abs(s))))
    sigma = B * packed.chord[i] / (2 * np.pi * r)
    k = sigma * cn / (4 * F * s * s)
    kp = sigma * ct / (4 * F * s * c) if flags[2] else 0.0
    lam = vt / (vx * packed.cos_cone[i])
    if phi > 0:
        if k <= 2 / 3:
            a = k / (1 + k)
        else:
            coef = [4 * F * k - 50 / 9 + 4 * F, -8 * F * k - 4 * F + 40 / 9, 4 * F * k - 8 / 9]
            roots = np.roots(coef)
            roots = roots[np.isreal(roots)].real
            a = float(roots[(roots >= 0.4 - 1e-9) & (roots < 1.0)][0])
        res = s / (1 - a) - c / lam * (1 - kp)
    else:
        a = k / (k - 1)
        res = s * (1 - k) - c / lam * (1 - kp)
    ap = kp / (1 - kp)
    return {"res": res, "a": a, "ap": ap, "cl": cl, "cd": cd, "alpha": phi - theta}


def element_solution_twin(packed, vx: float, vt: float, pitch: float, i: int):
    """Twin of :func:`towerwind.aero._kernels.element_loads` for ``vx, vt > 0``.

    Returns (fn, ft, a, ap, phi, alpha, converged) with the kernel's units.
    """
    if not (vx > 0 and vt > 0):
        raise ValueError("the twin covers vx > 0 and vt > 0 only")

    def f(p):
        return _state(packed, i, p, vx, vt, pitch)["res"]

    for lo, hi in ((_EPS, np.pi / 2), (-np.pi / 4, -_EPS), (np.pi / 2, np.pi - _EPS)):
        if f(lo) * f(hi) <= 0:
            phi = brentq(f, lo, hi, xtol=1e-13, rtol=4 * np.finfo(float).eps, maxiter=200)
            break
    else:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    st = _state(packed, i, phi, vx, vt, pitch)
    vxn = vx * packed.cos_cone[i]
    w2 = (vxn * (1 - st["a"])) ** 2 + (vt * (1 + st["ap"])) ** 2
    q = 0.5 * packed.rho * w2 * packed.chord[i]
    s, c = np.sin(phi), np.cos(phi)
    fn = q * (st["cl"] * c + st["cd"] * s) * packed.cos_cone[i]
    ft = q * (st["cl"] * s - st["cd"] * c)
    alpha = float(np.arctan2(np.sin(st["alpha"]), np.cos(st["alpha"])))
    return fn, ft, st["a"], st["ap"], phi, alpha, True


def rotor_loads_twin(packed, axial_wind_speed: float, rotor_speed: float, pitch: float):
    """Thrust (N), torque (N m) and all-converged flag, summed as the kernel does."""
    thrust = torque = 0.0
    ok = True
    for i in range(packed.r.size):
        fn, ft, *_, conv = element_solution_twin(packed, axial_wind_speed,
                                                 rotor_speed * packed.r[i], pitch, i)
        thrust += fn * packed.dr[i]
        torque += ft * packed.r[i] * packed.dr[i]
        ok = ok and conv
    return packed.n_blades * thrust, packed.n_blades * torque, ok
