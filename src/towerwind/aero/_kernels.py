"""Numba kernels of the steady blade-element momentum (BEM) solve.

Everything here is SI and radians, works on float64/int64 arrays, does no
validation and allocates nothing in the per-element path. The public, validated
API is :mod:`towerwind.aero.bem`; the plain NumPy/SciPy twin the tests compare
against is :mod:`towerwind.aero._twin`.

Method (Ning 2014, "A simple solution method for the blade element momentum
equations with guaranteed convergence", Wind Energy 17:1327-1345)
-------------------------------------------------------------------------------
Each element is one 1-D root find in the inflow angle phi. With
``k = sigma' c_n / (4 F sin^2 phi)`` and ``k' = sigma' c_t / (4 F sin phi cos phi)``
(thesis eqs 2.36-2.38 rearranged) the axial induction is ``a = k/(1+k)`` in the
momentum region (k <= 2/3, i.e. a <= 0.4, local C_T <= 0.96 F), Buhl's
high-induction curve (thesis eq 2.30/2.47, continuous in value and slope at
a = 0.4 for every F) above it, and ``a = k/(k-1)`` in the propeller-brake region
(phi < 0); ``a' = k'/(1-k')`` (eq 2.37). The residual of the kinematic relation
``tan phi = V_x (1-a) / (V_y (1+a'))`` (eq 2.24) is evaluated as

    R(phi) = V_y F sin(phi)/(1-a) - V_x cos(phi) F (1-k')

i.e. Ning's residual multiplied by ``F V_y``. The products ``F k`` and ``F k'`` are
formed directly, so the residual is finite for F -> 0 (tip and hub nodes),
V_x -> 0 and V_y -> 0 (parked), and has Ning's roots for F > 0.
Brackets are searched outwards from the induction-free angle
phi_g = atan2(|V_x|, |V_y|): (eps, phi_g] for windmill loads, then [phi_g, pi/2]
(both in Ning's momentum/empirical region (eps, pi/2]), then (eps, phi_g] for
propeller-like loads, and only if none has a sign change a scan of Ning's other
regions [-pi/4, -eps) (propeller brake) and (pi/2, pi - eps) for the sign change
nearest to phi_g. In normal operation this finds Ning's root; in reversed-flow
and parked states it avoids spurious roots next to phi = 0. Root: Brent's method
(inverse quadratic interpolation, secant, bisection safeguard) to PHI_TOL with
at most MAX_ITER iterations; no sign change anywhere -> converged = False.

Negative V_x or V_y are handled by solving the mirrored problem with |V_x|, |V_y|
(x -> -x mirrors the airfoil's camber, so c_n and c_t change sign with the
mirrored axis): the returned phi, alpha and loads are in the physical frame.
Exactly zero V_x and V_y returns zero loads.

Velocity and force conventions (element / blade frame)
-------------------------------------------------------
``vx`` (m/s)
    Inflow velocity normal to the rotor plane relative to the moving element,
    positive downwind (wind minus the element's downwind velocity). The
    induction reduces it: ``W_x = vx cos(precone) (1 - a)``.
``vt`` (m/s)
    In-plane velocity relative to the element, perpendicular to the blade axis,
    positive opposite to the blade motion (``Omega r`` for a rotating blade in
    still air, plus the in-plane wind component along that direction).
    ``W_t = vt (1 + a')``.
``pitch`` (rad)
    Blade pitch, positive towards feather; ``alpha = phi - (twist + pitch)``
    (thesis eq 2.14).
``fn`` (N/m)
    Aerodynamic force per unit blade length on ONE blade along the rotor axis
    (downwind positive): ``0.5 rho W^2 c (cl cos phi + cd sin phi) cos(precone)``
    (eq 2.18). Rotor thrust = sum over blades and elements of ``fn * dr``.
``ft`` (N/m)
    Force per unit blade length in the direction of blade motion (drives the
    rotor): ``0.5 rho W^2 c (cl sin phi - cd cos phi)`` (eq 2.19). Rotor torque =
    sum of ``ft * r * dr`` with ``r`` the distance from the shaft (field ``r``).
``a, ap`` (-)
    Axial and tangential induction factors of the converged solution.
``phi, alpha`` (rad)
    Inflow angle (from the rotor plane towards downwind) and angle of attack.
``converged`` (bool)
    True when the bracketed root find met the tolerance ``PHI_TOL``.

Exact signature of the per-element entry point
----------------------------------------------
The leading arguments are the fields of :class:`towerwind.aero.PackedRotor` in
order, so ``element_loads(*packed, vx, vt, pitch, i)`` works from Python (inside
``@njit`` code numba cannot star-unpack a NamedTuple: pass the fields, or use
``element_loads_packed``)::

    element_loads(r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab,
                  n_alpha, n_blades, hub_radius, tip_radius, cos_cone, rho,
                  flags, vx, vt, pitch, i)
        -> (fn, ft, a, ap, phi, alpha, converged)

    r          float64[n]   element distance from the shaft axis, r_blade cos(precone) (m)
    dr         float64[n]   element length along the blade (m) (unused here)
    chord      float64[n]   (m)
    twist      float64[n]   (rad, positive towards feather)
    airfoil_id int64[n]     row of the polar tables
    alpha_tab  float64[n_af, n_max]  angle of attack (rad), increasing, covering [-pi, pi]
    cl_tab, cd_tab float64[n_af, n_max]  lift, drag coefficients (-)
    n_alpha    int64[n_af]  number of valid columns per row
    n_blades   int64
    hub_radius, tip_radius float64  projected on the rotor plane (m)
    cos_cone   float64[n]   cos of each element's cone: precone plus the local slope of
                            the blade's precurve (1 for a straight, unconed blade)
    rho        float64      air density (kg/m^3)
    flags      int64[6]     1/0: tip loss, hub loss, tangential induction,
                            drag in axial induction, drag in tangential induction,
                            hub-loss exponent over the local radius r (thesis eq 2.27)
                            instead of over R_hub (AeroDyn/CCBlade, default 0)
    vx, vt     float64      (m/s), see above
    pitch      float64      (rad)
    i          int64        element index

``element_loads_packed(packed, vx, vt, pitch, i)`` is the same with the
:class:`~towerwind.aero.PackedRotor` itself as first argument (a NamedTuple is
a valid numba argument). Cost: about 1-2 microseconds per call (see
``benchmarks/bem.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = [
    "FLAG_DRAG_AXIAL",
    "FLAG_DRAG_TANGENTIAL",
    "FLAG_HUB_LOSS",
    "FLAG_HUB_LOSS_LOCAL_RADIUS",
    "FLAG_TANGENTIAL_INDUCTION",
    "FLAG_TIP_LOSS",
    "LOSS_CONST_ZERO",
    "MAX_ITER",
    "PHI_EPS",
    "PHI_TOL",
    "element_loads",
    "element_loads_many",
    "element_loads_packed",
    "loss_factor",
    "polar_coefficients",
    "rotor_loads_kernel",
    "rotor_loads_kernel_parallel",
]

FLAG_TIP_LOSS = 0
FLAG_HUB_LOSS = 1
FLAG_TANGENTIAL_INDUCTION = 2
FLAG_DRAG_AXIAL = 3
FLAG_DRAG_TANGENTIAL = 4
FLAG_HUB_LOSS_LOCAL_RADIUS = 5

#: Distance (rad) of the bracket ends from phi = 0 and phi = pi (Ning 2014).
PHI_EPS = 1e-6
#: Absolute tolerance on phi (rad) of the Brent iteration.
PHI_TOL = 1e-10
#: Iteration cap of the Brent iteration (it needs ~8-15 in practice).
MAX_ITER = 100
#: Residual evaluations of the fallback scan over (-pi/4, pi) (rare states only),
#: of which N_SCAN_BRAKE + 1 in the propeller-brake part (-pi/4, -eps].
N_SCAN = 96
N_SCAN_BRAKE = 12
#: A tip/hub-loss constant ``B (R - r) / (2 r)`` at or below this is zero: the node sits
#: on the tip or hub and gets AeroDyn's fixed inductions (a = 1, a' = 0). AeroDyn's test
#: is ``EqualRealNos(const, 0)``, i.e. 100 eps / 2 in double precision.
LOSS_CONST_ZERO = 50.0 * 2.220446049250313e-16

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_TWO_BY_PI = 2.0 / math.pi
_DBL_EPS = 2.220446049250313e-16

_JIT = {"cache": True, "error_model": "numpy", "nogil": True}
# Small helpers are inlined at numba-IR level so the residual keeps no dead work.
_JIT_INLINE = {**_JIT, "inline": "always"}


@njit(**_JIT_INLINE)
def polar_coefficients(alpha, row, alpha_tab, cl_tab, cd_tab, n_alpha):
    """Lift and drag coefficients at ``alpha`` (rad), linear in alpha.

    ``alpha`` is wrapped to [-pi, pi); the formula is np.interp's
    (slope times offset plus left value), clamped at the table ends.
    """
    x = alpha
    if x < -_PI or x >= _PI:
        x = (x + _PI) % _TWO_PI - _PI
    n = n_alpha[row]
    if x <= alpha_tab[row, 0]:
        return cl_tab[row, 0], cd_tab[row, 0]
    if x >= alpha_tab[row, n - 1]:
        return cl_tab[row, n - 1], cd_tab[row, n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if alpha_tab[row, mid] <= x:
            lo = mid
        else:
            hi = mid
    x0 = alpha_tab[row, lo]
    if x == x0:
        return cl_tab[row, lo], cd_tab[row, lo]
    dx = alpha_tab[row, hi] - x0
    cl = (cl_tab[row, hi] - cl_tab[row, lo]) / dx * (x - x0) + cl_tab[row, lo]
    cd = (cd_tab[row, hi] - cd_tab[row, lo]) / dx * (x - x0) + cd_tab[row, lo]
    return cl, cd


@njit(**_JIT_INLINE)
def loss_factor(const, abs_sin_phi):
    """Prandtl factor ``2/pi acos(exp(-const/|sin phi|))`` (thesis eqs 2.26-2.27).

    ``const`` is ``B (R - r) / (2 r)`` (tip) or ``B (r - R_hub) / (2 R_hub)`` (hub;
    ``2 r`` in the thesis's eq 2.27, see FLAG_HUB_LOSS_LOCAL_RADIUS);
    it is 0 at the tip/hub itself (F = 0) and |sin phi| -> 0 gives F -> 1.
    """
    if abs_sin_phi <= 0.0:
        return 1.0
    x = const / abs_sin_phi
    if x > 40.0:
        # exp(-40) = 4e-18: F rounds to 1, skip exp/acos (most hub-loss calls)
        return 1.0
    e = math.exp(-x)
    if e >= 1.0:
        return 0.0
    return _TWO_BY_PI * math.acos(e)


@njit(**_JIT_INLINE)
def _buhl_induction(F, Fk):
    """Axial induction on Buhl's curve for ``F k > 2F/3`` (a in [0.4, 1)).

    Root of 4 F k (1-a)^2 = 8/9 + (4F - 40/9) a + (50/9 - 4F) a^2, in the form
    that stays finite where the quadratic's leading coefficient vanishes.
    """
    g1 = 2.0 * Fk - (10.0 / 9.0 - F)
    g2 = 2.0 * Fk - F * (4.0 / 3.0 - F)
    g3 = 2.0 * Fk - (25.0 / 9.0 - 2.0 * F)
    sq = math.sqrt(g2) if g2 > 0.0 else 0.0
    if g1 >= 0.0:
        return (2.0 * Fk - 4.0 / 9.0) / (g1 + sq)
    return (g1 - sq) / g3


@njit(**_JIT_INLINE)
def _element_state(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                   alpha_tab, cl_tab, cd_tab, n_alpha, flags):
    """Residual and state at the mirrored-frame inflow angle ``phi_m``.

    Returns (residual, region, F, Fk, A, T, a_buhl, q_t, cn, ct, phi, alpha)
    with region 0 = momentum, 1 = Buhl, 2 = propeller brake.
    """
    s = math.sin(phi_m)
    c = math.cos(phi_m)
    sp = sx * s
    cp = sy * c
    # physical angle atan2(sx s, sy c) without atan2
    if sx > 0.0:
        phi = phi_m if sy > 0.0 else _PI - phi_m
    else:
        phi = -phi_m if sy > 0.0 else phi_m - _PI
    alpha = phi - theta
    cl, cd = polar_coefficients(alpha, row, alpha_tab, cl_tab, cd_tab, n_alpha)
    cn = cl * cp + cd * sp
    ct = cl * sp - cd * cp
    cn_i = cl * cp + (cd * sp if flags[FLAG_DRAG_AXIAL] != 0 else 0.0)
    ct_i = cl * sp - (cd * cp if flags[FLAG_DRAG_TANGENTIAL] != 0 else 0.0)
    abs_s = abs(s)
    F = 1.0
    if flags[FLAG_TIP_LOSS] != 0:
        F *= loss_factor(tip_c, abs_s)
    if flags[FLAG_HUB_LOSS] != 0:
        F *= loss_factor(hub_c, abs_s)
    Fk = sigma_p * sx * cn_i / (4.0 * s * s)
    a_buhl = 0.0
    if phi_m > 0.0:
        if Fk <= 2.0 * F / 3.0:
            region = 0
            A = s * (F + Fk)
        else:
            region = 1
            a_buhl = _buhl_induction(F, Fk)
            A = F * s / (1.0 - a_buhl)
    else:
        region = 2
        A = s * (F - Fk)
    if flags[FLAG_TANGENTIAL_INDUCTION] != 0:
        q_t = sigma_p * sy * ct_i / (4.0 * s)
    else:
        q_t = 0.0
    T = F * c - q_t
    res = vym * A - vxm * T
    return res, region, F, Fk, A, T, a_buhl, q_t, cn, ct, phi, alpha


@njit(**_JIT_INLINE)
def _residual(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
              alpha_tab, cl_tab, cd_tab, n_alpha, flags):
    return _element_state(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                          alpha_tab, cl_tab, cd_tab, n_alpha, flags)[0]


@njit(**_JIT)
def _residual_call(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                   alpha_tab, cl_tab, cd_tab, n_alpha, flags):
    """Out-of-line :func:`_residual` for the rarer bracket tests.

    Inlining every call site of the residual (about 10) doubles the compile time
    for ~10 % of run time; the hot ones (Brent, the first bracket) stay inlined.
    """
    return _residual(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                     alpha_tab, cl_tab, cd_tab, n_alpha, flags)


@njit(**_JIT)
def _state_call(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                alpha_tab, cl_tab, cd_tab, n_alpha, flags):
    """Out-of-line :func:`_element_state` (final state at the root)."""
    return _element_state(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                          alpha_tab, cl_tab, cd_tab, n_alpha, flags)


@njit(**_JIT)
def _brent(lo, hi, flo, fhi, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
           alpha_tab, cl_tab, cd_tab, n_alpha, flags):
    """Brent's zero finder on [lo, hi] with f(lo) f(hi) <= 0: (phi, converged)."""
    a = lo
    b = hi
    fa = flo
    fb = fhi
    if fa == 0.0:
        return a, True
    if fb == 0.0:
        return b, True
    c = a
    fc = fa
    d = b - a
    e = d
    for _ in range(MAX_ITER):
        if fb * fc > 0.0:
            c = a
            fc = fa
            d = b - a
            e = d
        if abs(fc) < abs(fb):
            a = b
            b = c
            c = a
            fa = fb
            fb = fc
            fc = fa
        tol = 2.0 * _DBL_EPS * abs(b) + 0.5 * PHI_TOL
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            return b, True
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:
                p = 2.0 * m * s
                q = 1.0 - s
            else:
                q = fa / fc
                r = fb / fc
                p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * m * q - abs(tol * q), abs(e * q)):
                e = d
                d = p / q
            else:
                d = m
                e = m
        else:
            d = m
            e = m
        a = b
        fa = fb
        if abs(d) > tol:
            b += d
        else:
            b += tol if m > 0.0 else -tol
        fb = _residual(b, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                       alpha_tab, cl_tab, cd_tab, n_alpha, flags)
    return b, False


@njit(**_JIT_INLINE)
def _in_plane_loads(theta, sy, vym, chord, rho, cos_cone, row, alpha_tab, cl_tab, cd_tab,
                    n_alpha):
    """Loads of a section that sees the in-plane flow only (V_x (1 - a) = 0).

    phi = 0 (pi when the section moves backwards), W = |v_t|. Returns
    (fn, ft, phi, alpha wrapped to [-pi, pi), cl).
    """
    phi = 0.0 if sy > 0.0 else _PI
    alpha = phi - theta
    cl, cd = polar_coefficients(alpha, row, alpha_tab, cl_tab, cd_tab, n_alpha)
    q = 0.5 * rho * vym * vym * chord
    ct = cl * math.sin(phi) - cd * math.cos(phi)
    alpha = (alpha + _PI) % _TWO_PI - _PI
    return q * cl * math.cos(phi) * cos_cone, q * ct, phi, alpha, cl


@njit(**_JIT)
def _solve_element(r, chord, twist, row, alpha_tab, cl_tab, cd_tab, n_alpha, n_blades,
                   hub_radius, tip_radius, cos_cone, rho, flags, vx, vt, pitch):
    """One element: (fn, ft, a, ap, phi, alpha, converged)."""
    theta = twist + pitch
    vxn = vx * cos_cone
    vxm = abs(vxn)
    vym = abs(vt)
    if vxm == 0.0 and vym == 0.0:
        alpha = (-theta + _PI) % _TWO_PI - _PI
        return 0.0, 0.0, 0.0, 0.0, 0.0, alpha, True
    sx = 1.0 if vxn >= 0.0 else -1.0
    sy = 1.0 if vt >= 0.0 else -1.0
    sigma_p = n_blades * chord / (_TWO_PI * r)
    tip_c = n_blades * (tip_radius - r) / (2.0 * r)
    # Hub-loss exponent over R_hub (Ning 2014, AeroDyn, CCBlade) or over r
    # (thesis eq 2.27, flag FLAG_HUB_LOSS_LOCAL_RADIUS).
    hub_den = r if flags[FLAG_HUB_LOSS_LOCAL_RADIUS] != 0 else hub_radius
    hub_c = n_blades * (r - hub_radius) / (2.0 * hub_den) if hub_den > 0.0 else 0.0
    if ((flags[FLAG_TIP_LOSS] != 0 and abs(tip_c) <= LOSS_CONST_ZERO)
            or (flags[FLAG_HUB_LOSS] != 0 and abs(hub_c) <= LOSS_CONST_ZERO)):
        # A node on the tip (or hub) itself, as OpenFAST blade files have: F = 0 for
        # every phi, the momentum balance is degenerate and any "root" is spurious
        # (it gave |ft| up to 4e7 N/m at the WindPACT tip). AeroDyn fixes the
        # inductions there, a = 1 and a' = 0 (BEMT "FixedInductions"): the section
        # sees the in-plane flow only, phi = 0, W = |vt|.
        fn, ft, phi, alpha, _ = _in_plane_loads(theta, sy, vym, chord, rho, cos_cone,
                                                row, alpha_tab, cl_tab, cd_tab, n_alpha)
        return fn, ft, 1.0, 0.0, phi, alpha, True

    # Bracket search from the induction-free angle phi_g outwards, so that with
    # several roots the one connected to the unloaded state is taken (Ning's
    # fixed order can land on a spurious root next to phi = 0 in reversed-flow
    # and parked states). Normal operation: root in (eps, phi_g), 2 evaluations.
    phi_g = min(max(math.atan2(vxm, vym), PHI_EPS), 0.5 * _PI)
    st_g = _element_state(phi_g, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                          alpha_tab, cl_tab, cd_tab, n_alpha, flags)
    f_g = st_g[0]
    windmill_load = st_g[3] >= 0.0
    f_eps = _residual(PHI_EPS, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                      alpha_tab, cl_tab, cd_tab, n_alpha, flags)
    lo = PHI_EPS
    hi = phi_g
    flo = f_eps
    fhi = f_g
    low_ok = f_eps * f_g <= 0.0
    bracketed = low_ok and windmill_load
    if not bracketed and phi_g < 0.5 * _PI:
        f_half = _residual_call(0.5 * _PI, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                           alpha_tab, cl_tab, cd_tab, n_alpha, flags)
        if f_g * f_half <= 0.0:
            lo, hi, flo, fhi = phi_g, 0.5 * _PI, f_g, f_half
            bracketed = True
    if not bracketed and low_ok:
        lo, hi, flo, fhi = PHI_EPS, phi_g, f_eps, f_g
        bracketed = True
    if not bracketed:
        # Rare states (reversed flow, parked, F ~ 0): scan (-pi/4, pi) for the
        # sign change nearest to phi_g. The residual is continuous on each side
        # of phi = 0 (its poles are at 0 and pi only), so a scan finds root pairs
        # that the end-point tests above miss.
        best = 1e300
        f_prev = 0.0
        x_prev = 0.0
        for k in range(N_SCAN + 1):
            if k <= N_SCAN_BRAKE:
                x = -0.25 * _PI + (0.25 * _PI - PHI_EPS) * k / N_SCAN_BRAKE
            else:
                x = PHI_EPS + (_PI - 2.0 * PHI_EPS) * (k - N_SCAN_BRAKE) / (N_SCAN - N_SCAN_BRAKE)
            f = _residual_call(x, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                          alpha_tab, cl_tab, cd_tab, n_alpha, flags)
            # Intervals across phi = 0 join two different residuals: skip them.
            if k > 0 and k != N_SCAN_BRAKE + 1 and f_prev * f <= 0.0:
                d = abs(0.5 * (x_prev + x) - phi_g)
                if d < best:
                    best = d
                    lo, hi, flo, fhi = x_prev, x, f_prev, f
                    bracketed = True
            f_prev = f
            x_prev = x
    if bracketed:
        phi_m, converged = _brent(lo, hi, flo, fhi, vxm, vym, sx, sy, sigma_p, tip_c,
                                  hub_c, theta, row, alpha_tab, cl_tab, cd_tab, n_alpha,
                                  flags)
    elif vxm == 0.0:
        # No axial flow and no root: the induction-free in-plane state is the
        # solution when the section then carries no axial force (c_l = 0, e.g.
        # a cylinder); otherwise it is flagged.
        fn, ft, phi, alpha, cl = _in_plane_loads(theta, sy, vym, chord, rho, cos_cone,
                                                 row, alpha_tab, cl_tab, cd_tab, n_alpha)
        return fn, ft, 0.0, 0.0, phi, alpha, abs(cl) <= 1e-12
    else:
        # No sign change in any bracket: report the geometric (induction-free)
        # angle, flagged; callers must not use it silently.
        phi_m = phi_g
        converged = False

    (res, region, F, Fk, A, T, a_buhl, q_t, cn, ct, phi,
     alpha) = _state_call(phi_m, vxm, vym, sx, sy, sigma_p, tip_c, hub_c, theta, row,
                             alpha_tab, cl_tab, cd_tab, n_alpha, flags)
    s = math.sin(phi_m)
    c = math.cos(phi_m)
    if not converged:
        a = 0.0
        ap = 0.0
        w = math.sqrt(vxm * vxm + vym * vym)
    else:
        # 1 - a and 1 + a' as ratios of finite products (no F division).
        if region == 0:
            den = F + Fk
            a = Fk / den if den != 0.0 else 0.0
            one_minus_a = F / den if den != 0.0 else 0.0
        elif region == 1:
            a = a_buhl
            one_minus_a = 1.0 - a_buhl
        else:
            den = F - Fk
            a = -Fk / den if den != 0.0 else 0.0
            one_minus_a = F / den if den != 0.0 else 0.0
        if T != 0.0:
            ap = q_t / T
            one_plus_ap = F * c / T
        else:
            ap = 0.0
            one_plus_ap = 1.0
        w_from_x = abs(vxm * one_minus_a / s) if s != 0.0 else -1.0
        w_from_t = abs(vym * one_plus_ap / c) if c != 0.0 else -1.0
        # The axial form is well conditioned on the Buhl branch (1 - a in
        # (0, 0.6]) and when phi is steep; the tangential one when phi is flat.
        if w_from_x >= 0.0 and (region == 1 or abs(s) >= abs(c) or w_from_t < 0.0):
            w = w_from_x
        else:
            w = w_from_t
        if not (w >= 0.0 and w < 1e300):
            w = math.sqrt(vxm * vxm + vym * vym)
            converged = False
    q = 0.5 * rho * w * w * chord
    fn = q * cn * cos_cone
    ft = q * ct
    alpha = (alpha + _PI) % _TWO_PI - _PI
    if phi > _PI:
        phi -= _TWO_PI
    return fn, ft, a, ap, phi, alpha, converged


@njit(**_JIT)
def element_loads(r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab, n_alpha,
                  n_blades, hub_radius, tip_radius, cos_cone, rho, flags, vx, vt, pitch,
                  i):
    """Loads of element ``i`` of one blade: (fn, ft, a, ap, phi, alpha, converged).

    See the module docstring for units and sign conventions.
    """
    return _solve_element(r[i], chord[i], twist[i], airfoil_id[i], alpha_tab, cl_tab,
                          cd_tab, n_alpha, n_blades, hub_radius, tip_radius, cos_cone[i],
                          rho, flags, vx, vt, pitch)


@njit(**_JIT)
def element_loads_packed(packed, vx, vt, pitch, i):
    """:func:`element_loads` with a :class:`~towerwind.aero.PackedRotor` argument."""
    return _solve_element(packed.r[i], packed.chord[i], packed.twist[i],
                          packed.airfoil_id[i], packed.alpha_tab, packed.cl_tab,
                          packed.cd_tab, packed.n_alpha, packed.n_blades,
                          packed.hub_radius, packed.tip_radius, packed.cos_cone[i],
                          packed.rho, packed.flags, vx, vt, pitch)


def _rotor_body(k, r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab, n_alpha,
                n_blades, hub_radius, tip_radius, cos_cone, rho, flags, vx, omega,
                pitch, thrust, torque, all_converged, el_fn, el_ft, el_a, el_ap, el_phi,
                el_alpha, el_conv, store):
    thr = 0.0
    trq = 0.0
    ok = True
    for j in range(r.size):
        fn, ft, a, ap, phi, alpha, conv = _solve_element(
            r[j], chord[j], twist[j], airfoil_id[j], alpha_tab, cl_tab, cd_tab, n_alpha,
            n_blades, hub_radius, tip_radius, cos_cone[j], rho[k], flags, vx[k],
            omega[k] * r[j], pitch[k])
        thr += fn * dr[j]
        trq += ft * r[j] * dr[j]
        ok = ok and conv
        if store:
            el_fn[k, j] = fn
            el_ft[k, j] = ft
            el_a[k, j] = a
            el_ap[k, j] = ap
            el_phi[k, j] = phi
            el_alpha[k, j] = alpha
            el_conv[k, j] = conv
    thrust[k] = n_blades * thr
    torque[k] = n_blades * trq
    all_converged[k] = ok


_rotor_body_jit = njit(**_JIT)(_rotor_body)


@njit(**_JIT)
def rotor_loads_kernel(r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab, n_alpha,
                       n_blades, hub_radius, tip_radius, cos_cone, flags, vx, omega,
                       pitch, rho, thrust, torque, all_converged, el_fn, el_ft, el_a, el_ap,
                       el_phi, el_alpha, el_conv, store):
    """Rotor thrust (N) and torque (N m) for points ``k``, serial loop.

    ``vx`` (m/s, along the shaft), ``omega`` (rad/s), ``pitch`` (rad) and ``rho``
    (kg/m^3) are 1-D of equal length; the outputs are written in place. The
    per-element arrays (shape (n_points, n_elements)) are written only when
    ``store`` is True (pass shape (1, 1) dummies otherwise).
    """
    for k in range(vx.size):
        _rotor_body_jit(k, r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab,
                        n_alpha, n_blades, hub_radius, tip_radius, cos_cone, rho, flags,
                        vx, omega, pitch, thrust, torque, all_converged, el_fn, el_ft, el_a,
                        el_ap, el_phi, el_alpha, el_conv, store)


@njit(parallel=True, **_JIT)
def rotor_loads_kernel_parallel(r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab,
                                n_alpha, n_blades, hub_radius, tip_radius, cos_cone,
                                flags, vx, omega, pitch, rho, thrust, torque, all_converged,
                                el_fn, el_ft, el_a, el_ap, el_phi, el_alpha, el_conv, store):
    """:func:`rotor_loads_kernel` with the points split over threads (prange)."""
    for k in prange(vx.size):
        _rotor_body_jit(k, r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab,
                        n_alpha, n_blades, hub_radius, tip_radius, cos_cone, rho, flags,
                        vx, omega, pitch, thrust, torque, all_converged, el_fn, el_ft, el_a,
                        el_ap, el_phi, el_alpha, el_conv, store)


def empty_element_outputs(n_points: int, n_elements: int, store: bool):
    """Output arrays for the rotor kernels (dummies of shape (1, 1) if not stored)."""
    shape = (n_points, n_elements) if store else (1, 1)
    f = [np.zeros(shape) for _ in range(6)]
    return (*f, np.zeros(shape, dtype=np.bool_))


@njit(**_JIT)
def element_loads_many(r, dr, chord, twist, airfoil_id, alpha_tab, cl_tab, cd_tab, n_alpha,
                       n_blades, hub_radius, tip_radius, cos_cone, rho, flags, vx, vt,
                       pitch, index, fn, ft, a, ap, phi, alpha, converged):
    """:func:`element_loads` over 1-D arrays ``vx, vt, pitch, index``, in place."""
    for k in range(vx.size):
        i = index[k]
        (fn[k], ft[k], a[k], ap[k], phi[k], alpha[k],
         converged[k]) = _solve_element(r[i], chord[i], twist[i], airfoil_id[i], alpha_tab,
                                        cl_tab, cd_tab, n_alpha, n_blades, hub_radius,
                                        tip_radius, cos_cone[i], rho, flags, vx[k], vt[k],
                                        pitch[k])
