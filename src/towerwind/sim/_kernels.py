"""numba kernels of the time-domain simulator (SI, radians, float64; no validation).

The public driver is :func:`towerwind.sim.simulate`. Everything here works on the packed
NamedTuples built there:

* :class:`PackedStructure` — the linear structural model (mass, damping, stiffness of the
  tower modes, drivetrain and blade flap) plus the geometry the loads need;
* :class:`PackedWind` — a full field (``u, v, w`` of shape (nt, ny, nz)) and its grid, the
  frozen-turbulence convection speed and the optional tower potential-flow table;
* :class:`PackedController` — the discrete torque and pitch laws.

One time step (``run_chunk``) at ``t_n``: (1) the controller acts when its own clock is due,
(2) aerodynamics for the state at ``t_n`` (every blade element: the wind at its rotating
position, minus the structural velocity, into the quasi-steady BEM element solve of
:mod:`towerwind.aero._kernels`), (3) outputs at ``t_n``, (4) one classical RK4 step of the
structural state to ``t_{n+1}`` with the generalised aerodynamic forces linearly extrapolated
from ``t_{n-1}, t_n`` over the step (second-order accurate coupling, one BEM evaluation per
step instead of four) and generator torque and pitch demand held (zero-order hold, as a
sampled controller does). ``run_chunk_stages`` re-evaluates the loads at every RK4 stage
instead (four BEM evaluations per step), for checking the extrapolation.

NumPy twins: :func:`towerwind.sim.controller.torque_law` (torque law); the tests compare
``controller_step`` with re-implementations of DISCON / PitchCntrl_ACH and ``rotor_aero`` with
the steady BEM of :func:`towerwind.aero.solve_bem`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from towerwind.aero._kernels import element_loads
from towerwind.wind._kernels import sample_uvw

_JIT = {"cache": True, "error_model": "numpy", "nogil": True}
_TWO_PI = 2.0 * math.pi

# controller styles
STYLE_BASELINE = 0
STYLE_ACH = 1

# controller state slots
CS_T_LAST = 0      # time of the last controller action (s)
CS_OMEGA_F = 1     # filtered speed measurement (rad/s, HSS for baseline, LSS for ACH)
CS_INTEG = 2       # integrator (baseline: integral of the LSS speed error, rad; ACH: rad pitch)
CS_PD = 3          # derivative-filter state
CS_AWIND = 4       # ACH anti-windup excess (rad)
CS_CMD = 5         # pitch command of the controller (rad, without perturbation)
CS_TORQUE = 6      # generator torque (N m, HSS)
CS_ERR = 7         # previous speed error (rad/s), pure-derivative case
CS_SIZE = 8

# output columns of run_chunk
OUT_NAMES = (
    "Time", "Wind1VelX", "Wind1VelY", "Wind1VelZ", "BldPitch1", "BlPitchC1", "Azimuth",
    "RotSpeed", "GenSpeed", "TTDspFA", "TTDspSS", "YawBrTAxp", "YawBrTAyp", "TwrBsMyt",
    "TwrBsMxt", "RotThrust", "RotTorq", "OoPDefl1", "RtVAvgxh", "RtAeroFxh", "RtAeroMxh",
    "GenTq", "GenPwr", "PitchPerturbation", "YawBrTVxp", "NacWindVelX", "RtAeroMyh",
    "BEMNotConverged",
)
N_OUT = len(OUT_NAMES)


class PackedStructure(NamedTuple):
    """Structural model and geometry as arrays (see :mod:`towerwind.sim.structure`)."""

    M0: np.ndarray          # (n, n) mass matrix without the azimuth-dependent flap coupling
    C: np.ndarray           # (n, n)
    K: np.ndarray           # (n, n)
    Kcf: np.ndarray         # (n,) centrifugal stiffening per Omega^2 (flap)
    Qg: np.ndarray          # (n,) constant gravity generalised force
    fa_top: np.ndarray      # (n,)
    fa_slope: np.ndarray    # (n,)
    ss_top: np.ndarray      # (n,)
    ss_slope: np.ndarray    # (n,)
    flap_idx: np.ndarray    # (nb,) int64 or empty
    locked: np.ndarray      # (n,) int64, 1 = coordinate held (zero acceleration)
    rotor_idx: int
    gen_idx: int            # -1 when the drivetrain is rigid
    gear: float
    j_rotor: float
    j_gen_hss: float
    flap_phi: np.ndarray    # (ne,) flap shape at the aero stations
    flap_s0: float
    flap_s1: float
    flap_g_cyc: float       # coefficient of cos(psi_k) of the flap gravity force (N)
    flap_cf: float          # coefficient of Omega^2 of the coned-blade centrifugal flap force
    apex: np.ndarray        # (3,) apex relative to the tower top (m)
    xs: np.ndarray          # shaft axis (downwind)
    ys: np.ndarray
    zs: np.ndarray
    cos_pc: float
    sin_pc: float
    s_aero: np.ndarray      # (ne,) element distance from the apex along the blade (m)
    x_aero: np.ndarray      # (ne,) precurve: offset normal to the coned blade, downwind (m)
    tower_height: float
    tower_m0_fa: np.ndarray  # (n,) int mu phi dz of the fore-aft modes (0 elsewhere)
    tower_m1_fa: np.ndarray  # (n,) int mu z phi dz
    tower_m0_ss: np.ndarray  # (n,) side-side
    tower_m1_ss: np.ndarray
    top_m: float            # sums over the rigid top masses (kg, kg m, kg m^2)
    top_mx: float
    top_my: float
    top_mz: float
    top_mzz: float
    top_mxx: float
    rotor_mass: float
    gravity: float
    anemometer: np.ndarray  # (3,) nacelle anemometer position relative to the tower top


class PackedWind(NamedTuple):
    """A full field and its grid (see :mod:`towerwind.wind._kernels`)."""

    u: np.ndarray
    v: np.ndarray
    w: np.ndarray
    t0: float
    dt: float
    y0: float
    dy: float
    z0: float
    dz: float
    periodic: bool
    convection: float       # frozen-turbulence convection speed (m/s)
    hub_height: float
    tower_potential: int    # 1: AeroDyn baseline potential flow around the tower
    tower_z: np.ndarray     # heights of the tower radius table (m)
    tower_r: np.ndarray     # tower radius (m)


class PackedController(NamedTuple):
    """Discrete controller settings, SI (rad, rad/s, N m), see :mod:`towerwind.sim.controller`."""

    enabled: int
    style: int
    dt: float
    gear: float
    gen_eff: float
    # torque law (HSS rad/s, N m)
    w_cut_in: float
    w_rgn2: float
    w_trans: float
    w_sync: float
    w_rated_torque: float
    k_opt: float
    slope15: float
    slope25: float
    rated_power_mech: float
    rated_torque: float
    max_torque: float
    max_torque_rate: float
    constant_power: int
    rgn3_min_pitch: float
    torque_every_step: int
    # pitch law (LSS rad/s error -> rad)
    w_ref_lss: float
    kp: float
    ki: float
    kd: float
    tau_d: float
    pd_decay: float        # discrete decay factor of the derivative filter per controller step
    aw_gain: float         # ACH anti-windup gain (1/s)
    gs_pitch: np.ndarray   # (m,) rad
    gs_factor: np.ndarray  # (m,)
    gs_factor_ki: np.ndarray  # (m,) integral gain's own factor (ROSCO: KI scheduled apart)
    rosco_integral: int       # 1: integrate KI(beta) e (ROSCO), 0: KI(beta) times int e (DISCON)
    min_pitch: float
    max_pitch: float
    max_rate: float
    tau_act: float
    filter_w: float        # speed-filter corner (rad/s); 0 disables
    fixed_pitch: float     # used when the controller is disabled
    fixed_torque: float


# --------------------------------------------------------------------------- helpers
@njit(**_JIT)
def _dot(a, b):
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit(**_JIT)
def _chol_solve(A, b, x):
    """Solve A x = b for a small symmetric positive definite A (overwritten)."""
    n = b.size
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]


@njit(**_JIT)
def _tower_radius(pw, z):
    # np.interp holds the end values outside the table
    return np.interp(z, pw.tower_z, pw.tower_r)


@njit(**_JIT)
def wind_at(pw, t, x, y, z):
    """Undisturbed (u, v, w) at (x, y, z) (m) and simulation time t (s), frozen turbulence."""
    u, v, w, _ = sample_uvw(pw.u, pw.v, pw.w, pw.t0, pw.dt, pw.y0, pw.dy, pw.z0, pw.dz,
                            pw.periodic, t - x / pw.convection, y, z)
    return u, v, w


# --------------------------------------------------------------------------- aerodynamics
@njit(**_JIT)
def rotor_aero(t, q, qd, pitch, ps, pw, pr, Qa, res):
    """Blade-element loads of the whole rotor for one structural state.

    Writes the generalised aerodynamic forces into ``Qa`` (n,) and into ``res`` (12,):
    thrust along the shaft (N), torque (N m), force on the tower top (Fx, Fy, Fz, N) and
    moment about it (Mx, My, Mz, N m), the node average of the relative inflow along the
    shaft (m/s), the number of unconverged element solves, the aerodynamic tilt moment
    about the hub (N m, +y) and the blade-1 flap force (N).
    """
    n = q.size
    for i in range(n):
        Qa[i] = 0.0
    xt = _dot(ps.fa_top, q)
    yt = _dot(ps.ss_top, q)
    vxt = _dot(ps.fa_top, qd)
    vyt = _dot(ps.ss_top, qd)
    wy = _dot(ps.fa_slope, qd)      # tower-top rotation rate about +y (tilting downwind)
    wx = -_dot(ps.ss_slope, qd)     # about +x (side-side slope towards +y is a -x rotation)
    psi = q[ps.rotor_idx]
    omega = qd[ps.rotor_idx]
    nb = pr.n_blades
    ne = pr.r.size
    nflap = ps.flap_idx.size
    ax, ay, az = ps.apex[0], ps.apex[1], ps.apex[2]
    xs0, xs1, xs2 = ps.xs[0], ps.xs[1], ps.xs[2]
    ys0, ys1, ys2 = ps.ys[0], ps.ys[1], ps.ys[2]
    zs0, zs1, zs2 = ps.zs[0], ps.zs[1], ps.zs[2]
    cpc = ps.cos_pc
    spc = ps.sin_pc
    H = ps.tower_height
    fx = fy = fz = mx = my = mz = 0.0
    thrust = 0.0
    torque = 0.0
    vsum = 0.0
    bad = 0.0
    tilt_moment = 0.0
    flap1 = 0.0
    for k in range(nb):
        psik = psi + _TWO_PI * k / nb
        c = math.cos(psik)
        s = math.sin(psik)
        er0 = c * zs0 - s * ys0
        er1 = c * zs1 - s * ys1
        er2 = c * zs2 - s * ys2
        em0 = -s * zs0 - c * ys0          # direction of blade motion
        em1 = -s * zs1 - c * ys1
        em2 = -s * zs2 - c * ys2
        eb0 = cpc * er0 + spc * xs0
        eb1 = cpc * er1 + spc * xs1
        eb2 = cpc * er2 + spc * xs2
        n0 = cpc * xs0 - spc * er0
        n1 = cpc * xs1 - spc * er1
        n2 = cpc * xs2 - spc * er2
        bk = 0.0
        bdk = 0.0
        if nflap > 0:
            bk = q[ps.flap_idx[k]]
            bdk = qd[ps.flap_idx[k]]
        qb = 0.0
        for j in range(ne):
            sj = ps.s_aero[j]
            xj = ps.x_aero[j]
            dr = pr.dr[j]
            phij = ps.flap_phi[j] if nflap > 0 else 0.0
            rx = ax + sj * eb0 + xj * n0
            ry = ay + sj * eb1 + xj * n1
            rz = az + sj * eb2 + xj * n2
            # structural velocity: tower-top translation and rotation, flap (spin is in vt)
            vsx = vxt + wy * rz + bdk * phij * n0
            vsy = vyt - wx * rz + bdk * phij * n1
            vsz = wx * ry - wy * rx + bdk * phij * n2
            px = xt + rx + bk * phij * n0
            py = yt + ry
            pz = H + rz
            u, v, w = wind_at(pw, t, px, py, pz)
            if pw.tower_potential != 0 and pz < H:
                # potential flow around the (deflected) tower: AeroDyn TwrPotent = 1
                rt = _tower_radius(pw, pz)
                dxt = px - xt * (pz / H) ** 2
                dyt = py - yt * (pz / H) ** 2
                d2 = dxt * dxt + dyt * dyt
                if d2 > rt * rt:
                    f = rt * rt / (d2 * d2)
                    du = -u * f * (dxt * dxt - dyt * dyt)
                    dv = -u * f * 2.0 * dxt * dyt
                    u += du
                    v += dv
            vrx = u - vsx
            vry = v - vsy
            vrz = w - vsz
            vn = vrx * n0 + vry * n1 + vrz * n2
            # pr.r[j]: the element's distance from the shaft, precurve included
            vt = omega * pr.r[j] - (vrx * em0 + vry * em1 + vrz * em2)
            fn, ft, _a, _ap, _phi, _alpha, conv = element_loads(
                pr.r, pr.dr, pr.chord, pr.twist, pr.airfoil_id, pr.alpha_tab, pr.cl_tab,
                pr.cd_tab, pr.n_alpha, pr.n_blades, pr.hub_radius, pr.tip_radius,
                pr.cos_cone, pr.rho, pr.flags, vn / cpc, vt, pitch, j)
            if not conv:
                bad += 1.0
            fnn = fn / cpc
            Fx = (fnn * n0 + ft * em0) * dr
            Fy = (fnn * n1 + ft * em1) * dr
            Fz = (fnn * n2 + ft * em2) * dr
            fx += Fx
            fy += Fy
            fz += Fz
            mx += ry * Fz - rz * Fy
            my += rz * Fx - rx * Fz
            mz += rx * Fy - ry * Fx
            thrust += fn * dr
            torque += ft * pr.r[j] * dr
            # tilt moment about the apex along +y (the hub's aerodynamic pitching moment)
            tilt_moment += (sj * eb2 + xj * n2) * Fx - (sj * eb0 + xj * n0) * Fz
            qb += fnn * phij * dr
            vsum += vrx * xs0 + vry * xs1 + vrz * xs2
        if nflap > 0:
            Qa[ps.flap_idx[k]] = qb
        if k == 0:
            flap1 = qb
    for i in range(n):
        Qa[i] += ps.fa_top[i] * fx + ps.fa_slope[i] * my + ps.ss_top[i] * fy - ps.ss_slope[i] * mx
    Qa[ps.rotor_idx] += torque
    res[0] = thrust
    res[1] = torque
    res[2] = fx
    res[3] = fy
    res[4] = fz
    res[5] = mx
    res[6] = my
    res[7] = mz
    res[8] = vsum / (nb * ne)
    res[9] = bad
    res[10] = tilt_moment
    res[11] = flap1


# --------------------------------------------------------------------------- dynamics
@njit(**_JIT)
def deriv(x, Qa, torque_gen, demand, ps, pc, dx, Mw, rhs, acc):
    """Time derivative of the state ``x = [q, qd, pitch]`` for given loads (in place).

    ``Qa``: generalised aerodynamic forces; ``torque_gen``: generator torque (N m, HSS);
    ``demand``: pitch demand (rad) of the actuator. ``Mw``, ``rhs``, ``acc`` are work arrays
    of shape (n, n), (n,), (n,); ``acc`` returns the accelerations.
    """
    n = rhs.size
    psi = x[ps.rotor_idx]
    omega = x[n + ps.rotor_idx]
    nflap = ps.flap_idx.size
    for i in range(n):
        s = Qa[i] + ps.Qg[i] - ps.Kcf[i] * omega * omega * x[i]
        for j in range(n):
            s -= ps.C[i, j] * x[n + j] + ps.K[i, j] * x[j]
            Mw[i, j] = ps.M0[i, j]
        rhs[i] = s
    gen = ps.gen_idx if ps.gen_idx >= 0 else ps.rotor_idx
    rhs[gen] -= ps.gear * torque_gen
    if nflap > 0:
        tilt_rate = 0.0
        for i in range(n):
            tilt_rate += ps.fa_slope[i] * x[n + i]
        cyc = 0.0
        for k in range(nflap):
            psik = psi + _TWO_PI * k / nflap
            c = math.cos(psik)
            s = math.sin(psik)
            ik = ps.flap_idx[k]
            cyc += x[ik] * c
            # blade flap coupled with the tilt of the rotating rotor (cos psi_k): inertia,
            # Coriolis of the tilt rate, gravity on the coned blade, centrifugal cone force
            rhs[ik] += (2.0 * omega * ps.flap_s1 * s * tilt_rate + ps.flap_g_cyc * c
                        + ps.flap_cf * omega * omega)
            for i in range(n):
                cpl = ps.flap_s1 * ps.fa_slope[i] * c
                Mw[ik, i] += cpl
                Mw[i, ik] += cpl
        for i in range(n):
            rhs[i] -= omega * omega * ps.flap_s1 * ps.fa_slope[i] * cyc
    for i in range(n):
        if ps.locked[i] != 0:
            for j in range(n):
                Mw[i, j] = 0.0
                Mw[j, i] = 0.0
            Mw[i, i] = 1.0
            rhs[i] = 0.0
    _chol_solve(Mw, rhs, acc)
    for i in range(n):
        dx[i] = x[n + i]
        dx[n + i] = acc[i]
    if pc.tau_act > 0.0:
        rate = (demand - x[2 * n]) / pc.tau_act
        if rate > pc.max_rate:
            rate = pc.max_rate
        elif rate < -pc.max_rate:
            rate = -pc.max_rate
        dx[2 * n] = rate
    else:
        dx[2 * n] = 0.0


@njit(**_JIT)
def rk4_step(x, dt, Qa0, dQa, torque_gen, demand, ps, pc, k1, k2, k3, k4, xt, Qs, Mw, rhs, acc):
    """Classical RK4 from t to t+dt; generalised aero forces Qa0 + (tau) dQa at stage time tau."""
    m = x.size
    n = Qa0.size
    deriv(x, Qa0, torque_gen, demand, ps, pc, k1, Mw, rhs, acc)
    for i in range(m):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    for i in range(n):
        Qs[i] = Qa0[i] + 0.5 * dt * dQa[i]
    deriv(xt, Qs, torque_gen, demand, ps, pc, k2, Mw, rhs, acc)
    for i in range(m):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    deriv(xt, Qs, torque_gen, demand, ps, pc, k3, Mw, rhs, acc)
    for i in range(m):
        xt[i] = x[i] + dt * k3[i]
    for i in range(n):
        Qs[i] = Qa0[i] + dt * dQa[i]
    deriv(xt, Qs, torque_gen, demand, ps, pc, k4, Mw, rhs, acc)
    for i in range(m):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(**_JIT)
def _stage_aero(t, xs, ps, pw, pr, Qs, res, q, qd):
    n = q.size
    for i in range(n):
        q[i] = xs[i]
        qd[i] = xs[n + i]
    rotor_aero(t, q, qd, xs[2 * n], ps, pw, pr, Qs, res)


@njit(**_JIT)
def rk4_step_aero(x, t, dt, Qa0, torque_gen, demand, ps, pw, pr, pc, k1, k2, k3, k4, xt, Qs,
                  Mw, rhs, acc, res, q, qd):
    """Classical RK4 with the blade-element loads re-evaluated at every stage (4 BEM solves)."""
    m = x.size
    deriv(x, Qa0, torque_gen, demand, ps, pc, k1, Mw, rhs, acc)
    for i in range(m):
        xt[i] = x[i] + 0.5 * dt * k1[i]
    _stage_aero(t + 0.5 * dt, xt, ps, pw, pr, Qs, res, q, qd)
    deriv(xt, Qs, torque_gen, demand, ps, pc, k2, Mw, rhs, acc)
    for i in range(m):
        xt[i] = x[i] + 0.5 * dt * k2[i]
    _stage_aero(t + 0.5 * dt, xt, ps, pw, pr, Qs, res, q, qd)
    deriv(xt, Qs, torque_gen, demand, ps, pc, k3, Mw, rhs, acc)
    for i in range(m):
        xt[i] = x[i] + dt * k3[i]
    _stage_aero(t + dt, xt, ps, pw, pr, Qs, res, q, qd)
    deriv(xt, Qs, torque_gen, demand, ps, pc, k4, Mw, rhs, acc)
    for i in range(m):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


# --------------------------------------------------------------------------- controller
@njit(**_JIT)
def torque_law(pc, w_hss, pitch_cmd):
    """Generator torque (N m) of the variable-speed law at HSS speed ``w_hss`` (rad/s)."""
    region3 = w_hss >= pc.w_rated_torque
    if pc.style == STYLE_BASELINE and pitch_cmd >= pc.rgn3_min_pitch:
        region3 = True
    if region3:
        if pc.constant_power != 0:
            tq = pc.rated_power_mech / max(w_hss, 1e-6)
        else:
            tq = pc.rated_torque
    elif w_hss <= pc.w_cut_in:
        tq = 0.0
    elif w_hss < pc.w_rgn2:
        tq = pc.slope15 * (w_hss - pc.w_cut_in)
    elif w_hss < pc.w_trans:
        tq = pc.k_opt * w_hss * w_hss
    else:
        # slip line, capped at its rated-speed value (an infinitely steep line at zero slip)
        cap = pc.rated_power_mech / pc.w_rated_torque if pc.constant_power != 0 \
            else pc.rated_torque
        tq = min(pc.slope25 * (w_hss - pc.w_sync), cap)
    if tq > pc.max_torque:
        tq = pc.max_torque
    if tq < 0.0:
        tq = 0.0
    return tq


@njit(**_JIT)
def gain_schedule(pc, pitch):
    """Gain-schedule factor at ``pitch`` (rad), held constant outside the table."""
    return np.interp(pitch, pc.gs_pitch, pc.gs_factor)


@njit(**_JIT)
def gain_schedule_ki(pc, pitch):
    """The integral gain's gain-schedule factor at ``pitch`` (rad)."""
    return np.interp(pitch, pc.gs_pitch, pc.gs_factor_ki)


@njit(**_JIT)
def controller_step(pc, cs, t, w_gen_hss, w_rotor, pitch_meas):
    """One action of the discrete controller at time t: updates ``cs`` (see CS_* slots).

    ``w_gen_hss``: generator speed (rad/s), ``w_rotor``: rotor speed (rad/s),
    ``pitch_meas``: measured blade pitch (rad) as the controller sees it.
    """
    elapsed = t - cs[CS_T_LAST]
    cs[CS_T_LAST] = t
    # speed measurement and its first-order low-pass filter
    if pc.style == STYLE_BASELINE:
        meas = w_gen_hss
    else:
        meas = w_rotor
    if pc.filter_w > 0.0:
        alpha = math.exp(-elapsed * pc.filter_w)
        cs[CS_OMEGA_F] = (1.0 - alpha) * meas + alpha * cs[CS_OMEGA_F]
    else:
        cs[CS_OMEGA_F] = meas
    wf = cs[CS_OMEGA_F]
    w_lss = wf / pc.gear if pc.style == STYLE_BASELINE else wf
    # torque
    if pc.torque_every_step == 0:
        tq = torque_law(pc, w_lss * pc.gear, cs[CS_CMD])
        if pc.max_torque_rate > 0.0:
            dmax = pc.max_torque_rate * elapsed
            last = cs[CS_TORQUE]
            if tq > last + dmax:
                tq = last + dmax
            elif tq < last - dmax:
                tq = last - dmax
        cs[CS_TORQUE] = tq
    err = w_lss - pc.w_ref_lss
    if pc.style == STYLE_BASELINE:
        gk = gain_schedule(pc, cs[CS_CMD])
        if pc.rosco_integral:
            # ROSCO's PI: the integral state is the pitch share itself, I += KI(beta) e dt,
            # held within the pitch limits. The DISCON form below, KI(beta) times the
            # integrated error, makes beta = f(beta) K a fixed-point loop that alternates
            # every step wherever d ln f / d ln beta < -1 (ROSCO's KI schedules of BAR_10,
            # the 2.8-127 and the IEA-15 above 15-17 deg).
            gki = gain_schedule_ki(pc, cs[CS_CMD])
            cs[CS_INTEG] = min(max(cs[CS_INTEG] + gki * pc.ki * err * elapsed, pc.min_pitch),
                               pc.max_pitch)
            cmd = gk * pc.kp * err + cs[CS_INTEG]
        else:
            cs[CS_INTEG] += err * elapsed
            lo = pc.min_pitch / (gk * pc.ki) if pc.ki > 0.0 else 0.0
            hi = pc.max_pitch / (gk * pc.ki) if pc.ki > 0.0 else 0.0
            if pc.ki > 0.0:
                cs[CS_INTEG] = min(max(cs[CS_INTEG], lo), hi)
            cmd = gk * (pc.kp * err + pc.ki * cs[CS_INTEG])
        if pc.kd > 0.0:
            cmd += gk * _derivative(pc, cs, err, elapsed)
        cmd = min(max(cmd, pc.min_pitch), pc.max_pitch)
        step = pc.max_rate * elapsed
        cmd = pitch_meas + min(max(cmd - pitch_meas, -step), step)
        cmd = min(max(cmd, pc.min_pitch), pc.max_pitch)
    else:
        gs = gain_schedule(pc, pitch_meas)
        u1 = gs * err
        cs[CS_INTEG] += elapsed * (pc.ki * u1 - pc.aw_gain * gs * cs[CS_AWIND])
        pd = pc.kp * u1
        if pc.kd > 0.0:
            pd = _pd_filtered(pc, cs, u1, elapsed)
        phi = cs[CS_INTEG] + pd
        cmd = min(max(phi, pc.min_pitch), pc.max_pitch)
        cs[CS_AWIND] = phi - cmd
        # rate limit on the command itself: the measured pitch may carry a perturbation
        step = pc.max_rate * elapsed
        last = cs[CS_CMD]
        cmd = last + min(max(cmd - last, -step), step)
    cs[CS_CMD] = cmd


@njit(**_JIT)
def _pd_filtered(pc, cs, u, h):
    """Output of (kp + kd s)/(1 + tau s) for input u held over h (RK4-discretised state)."""
    if pc.tau_d > 0.0:
        b = (pc.kp - pc.kd / pc.tau_d) / pc.tau_d
        cs[CS_PD] = pc.pd_decay * cs[CS_PD] + (1.0 - pc.pd_decay) * pc.tau_d * b * u
        return pc.kd / pc.tau_d * u + cs[CS_PD]
    d = (u - cs[CS_ERR]) / h if h > 0.0 else 0.0
    cs[CS_ERR] = u
    return pc.kp * u + pc.kd * d


@njit(**_JIT)
def _derivative(pc, cs, err, h):
    """Filtered derivative kd s/(1 + tau s) of the speed error (baseline style)."""
    if pc.tau_d > 0.0:
        # state form: y = kd/tau (e - z), z' = (e - z)/tau
        cs[CS_PD] = pc.pd_decay * cs[CS_PD] + (1.0 - pc.pd_decay) * err
        return pc.kd / pc.tau_d * (err - cs[CS_PD])
    d = (err - cs[CS_ERR]) / h if h > 0.0 else 0.0
    cs[CS_ERR] = err
    return pc.kd * d


# --------------------------------------------------------------------------- main loop
@njit(**_JIT)
def _pre_step(step, x, cs, Qprev, t, dt, p_n, ps, pw, pr, pc, o, aero_on,
              ach_sees_perturbation, w):
    """Controller, loads and outputs at ``t`` (row ``o``); returns (torque, demand, n_bad).

    ``w`` holds the work arrays (Qa, dQa, res, Mw, rhs, acc, dxo, q, qd); ``Qa`` and
    ``dQa`` are left with the loads at ``t`` and their rate for the integration.
    """
    Qa, dQa, res, Mw, rhs, acc, dxo, q, qd = w
    n = Qprev.size
    ir = ps.rotor_idx
    ig = ps.gen_idx if ps.gen_idx >= 0 else ps.rotor_idx
    g = ps.gravity
    H = ps.tower_height
    n_bad = 0.0
    w_gen = x[n + ig] * pc.gear
    w_rot = x[n + ir]
    if pc.enabled != 0:
        if t >= cs[CS_T_LAST] + pc.dt - 1e-9:
            meas = x[2 * n] if ach_sees_perturbation else x[2 * n] - p_n
            controller_step(pc, cs, t, w_gen, w_rot, meas)
        if pc.torque_every_step != 0:
            cs[CS_TORQUE] = torque_law(pc, w_gen, cs[CS_CMD])
    else:
        cs[CS_CMD] = pc.fixed_pitch
        cs[CS_TORQUE] = pc.fixed_torque
    demand = cs[CS_CMD] + p_n
    if pc.tau_act <= 0.0:
        x[2 * n] = demand
    pitch = x[2 * n]
    torque_gen = cs[CS_TORQUE]
    for i in range(n):
        q[i] = x[i]
        qd[i] = x[n + i]
    if aero_on:
        rotor_aero(t, q, qd, pitch, ps, pw, pr, Qa, res)
        n_bad += res[9]
    else:
        for i in range(n):
            Qa[i] = 0.0
        for i in range(12):
            res[i] = 0.0
    if step == 0 and Qprev[0] != Qprev[0]:  # NaN marks "no previous step"
        for i in range(n):
            Qprev[i] = Qa[i]
    for i in range(n):
        dQa[i] = (Qa[i] - Qprev[i]) / dt
    # accelerations at t for the outputs
    deriv(x, Qa, torque_gen, demand, ps, pc, dxo, Mw, rhs, acc)
    # ---- outputs at t
    xtop = _dot(ps.fa_top, q)
    ytop = _dot(ps.ss_top, q)
    th = _dot(ps.fa_slope, q)
    ga = _dot(ps.ss_slope, q)
    axt = _dot(ps.fa_top, acc)
    ayt = _dot(ps.ss_top, acc)
    tha = _dot(ps.fa_slope, acc)
    gaa = _dot(ps.ss_slope, acc)
    fx, fy, fz = res[2], res[3], res[4]
    mxa, mya = res[5], res[6]
    # tower-base moments by summing the loads above the base (aero, top bodies, tower)
    m_fa = (mya + H * fx - xtop * fz
            - (H * ps.top_m + ps.top_mz) * axt - (H * ps.top_mz + ps.top_mzz) * tha
            - ps.top_mxx * tha + g * (ps.top_m * xtop + ps.top_mx + th * ps.top_mz)
            - _dot(ps.tower_m1_fa, acc) + g * _dot(ps.tower_m0_fa, q))
    m_ss = (mxa + ytop * fz - H * fy
            + (H * ps.top_m + ps.top_mz) * ayt + (H * ps.top_mz + ps.top_mzz) * gaa
            - g * (ps.top_m * ytop + ps.top_my + ga * ps.top_mz)
            + _dot(ps.tower_m1_ss, acc) - g * _dot(ps.tower_m0_ss, q))
    nflap = ps.flap_idx.size
    if nflap > 0:
        psi = q[ir]
        for k in range(nflap):
            ck = math.cos(psi + _TWO_PI * k / nflap)
            bdd = acc[ps.flap_idx[k]]
            m_fa -= bdd * (ps.flap_s0 * ps.cos_pc * ps.xs[0] * (H + ps.apex[2])
                           + ps.flap_s1 * ck)
    j_spin = ps.j_rotor * acc[ir] + ps.j_gen_hss * ps.gear * acc[ig]
    m_ss -= j_spin * ps.xs[0]
    shaft_acc = (axt + tha * ps.apex[2]) * ps.xs[0] + (-tha * ps.apex[0]) * ps.xs[2]
    rot_thrust = res[0] - ps.rotor_mass * (g * ps.xs[2] + shaft_acc)
    if nflap > 0:
        for k in range(nflap):
            rot_thrust -= ps.flap_s0 * ps.cos_pc * acc[ps.flap_idx[k]]
    uh, vh, wh = wind_at(pw, t, 0.0, 0.0, pw.hub_height)
    o[0] = t
    o[1] = uh
    o[2] = vh
    o[3] = wh
    o[4] = pitch
    o[5] = demand
    o[6] = q[ir] % _TWO_PI
    o[7] = qd[ir]
    o[8] = qd[ig] * pc.gear
    o[9] = xtop
    o[10] = ytop
    o[11] = axt
    o[12] = ayt
    o[13] = m_fa
    o[14] = m_ss
    o[15] = rot_thrust
    o16 = res[1] - ps.j_rotor * acc[ir]
    o[16] = o16
    o[17] = q[ps.flap_idx[0]] if nflap > 0 else 0.0
    o[18] = res[8]
    o[19] = res[0]
    o[20] = res[1]
    tq_out = torque_gen
    if ps.locked[ir] != 0 and qd[ir] != 0.0:
        # prescribed rotor speed: the generator holds it, absorbing the shaft torque
        tq_out = o16 / ps.gear
    o[21] = tq_out
    o[22] = tq_out * qd[ig] * pc.gear * pc.gen_eff
    o[23] = p_n
    o[24] = _dot(ps.fa_top, qd)
    ua, _va, _wa = wind_at(pw, t, xtop + ps.anemometer[0], ytop + ps.anemometer[1],
                           H + ps.anemometer[2])
    o[25] = ua
    o[26] = res[10]
    o[27] = res[9]
    return torque_gen, demand, n_bad


def _work(n):
    return (np.zeros(n), np.zeros(n), np.zeros(12), np.zeros((n, n)), np.zeros(n),
            np.zeros(n), np.zeros(2 * n + 1), np.zeros(n), np.zeros(n))


_work_jit = njit(**_JIT)(_work)


@njit(**_JIT)
def run_chunk(x, cs, Qprev, t_start, dt, n_steps, prbs, ps, pw, pr, pc, out, aero_on,
              ach_sees_perturbation):
    """Advance ``n_steps`` steps of ``dt`` from ``t_start``; outputs at each start time.

    ``x``: state [q, qd, pitch] (updated); ``cs``: controller state (updated); ``Qprev``:
    generalised aero forces of the previous step (updated; for the extrapolation);
    ``prbs``: pitch perturbation (rad) per step; ``out``: (n_steps, N_OUT).
    The loads are extrapolated over the RK4 stages. Returns the number of unconverged BEM
    element solves.
    """
    n = Qprev.size
    m = x.size
    w = _work_jit(n)
    Qa, dQa, _res, Mw, rhs, acc = w[0], w[1], w[2], w[3], w[4], w[5]
    k1, k2, k3, k4, xt = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    Qs = np.zeros(n)
    n_bad = 0.0
    for step in range(n_steps):
        t = t_start + step * dt
        torque_gen, demand, bad = _pre_step(step, x, cs, Qprev, t, dt, prbs[step], ps, pw, pr,
                                            pc, out[step], aero_on, ach_sees_perturbation, w)
        n_bad += bad
        rk4_step(x, dt, Qa, dQa, torque_gen, demand, ps, pc, k1, k2, k3, k4, xt, Qs, Mw, rhs,
                 acc)
        for i in range(n):
            Qprev[i] = Qa[i]
    return n_bad


@njit(**_JIT)
def run_chunk_stages(x, cs, Qprev, t_start, dt, n_steps, prbs, ps, pw, pr, pc, out,
                     ach_sees_perturbation):
    """:func:`run_chunk` with the blade-element loads re-evaluated at every RK4 stage."""
    n = Qprev.size
    m = x.size
    w = _work_jit(n)
    Qa, Mw, rhs, acc = w[0], w[3], w[4], w[5]
    k1, k2, k3, k4, xt = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    Qs = np.zeros(n)
    res2 = np.zeros(12)
    q2 = np.zeros(n)
    qd2 = np.zeros(n)
    n_bad = 0.0
    for step in range(n_steps):
        t = t_start + step * dt
        torque_gen, demand, bad = _pre_step(step, x, cs, Qprev, t, dt, prbs[step], ps, pw, pr,
                                            pc, out[step], True, ach_sees_perturbation, w)
        n_bad += bad
        rk4_step_aero(x, t, dt, Qa, torque_gen, demand, ps, pw, pr, pc, k1, k2, k3, k4, xt, Qs,
                      Mw, rhs, acc, res2, q2, qd2)
        for i in range(n):
            Qprev[i] = Qa[i]
    return n_bad


@njit(**_JIT)
def averaged_loads(q, pitch, omega, ps, pw, pr, n_azimuth, t, Qa_mean, res_mean):
    """Generalised aero forces and rotor loads averaged over rotor azimuth (steady state).

    The structure is at rest at ``q`` (rotor azimuth varied), rotor speed ``omega``.
    """
    n = q.size
    qq = q.copy()
    qd = np.zeros(n)
    qd[ps.rotor_idx] = omega
    Qa = np.zeros(n)
    res = np.zeros(12)
    for i in range(n):
        Qa_mean[i] = 0.0
    for i in range(12):
        res_mean[i] = 0.0
    nb = pr.n_blades
    for a in range(n_azimuth):
        qq[ps.rotor_idx] = _TWO_PI * a / (n_azimuth * nb)
        rotor_aero(t, qq, qd, pitch, ps, pw, pr, Qa, res)
        for i in range(n):
            Qa_mean[i] += Qa[i] / n_azimuth
        for i in range(12):
            res_mean[i] += res[i] / n_azimuth
