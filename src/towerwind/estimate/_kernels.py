"""numba kernels of the estimators (private).

Everything here works on float64 arrays in SI units and radians, with the tower
model in its *scaled* coordinates (see :class:`towerwind.estimate.tower.TowerModel`).
No validation, no objects: the public classes validate, pack and call these.

Each online estimator keeps its state in ONE flat work buffer and its constants
in ONE flat constant buffer, so a Python ``step`` is a single jitted call with
two array arguments (unboxing arrays dominates numba's call overhead). The
``*_run`` kernels loop over a whole record inside the jitted code.

NumPy twins of the recursions live in the unit tests.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------
# small dense helpers (n <= ~12): explicit loops beat LAPACK calls at this size
# ---------------------------------------------------------------------------


@njit(cache=True)
def _inv_ws(S, out, a, m):
    """Invert the leading m x m block of S into ``out`` using workspace ``a`` (no alloc)."""
    if m == 1:
        out[0, 0] = 1.0 / S[0, 0]
        return
    for i in range(m):
        for j in range(m):
            a[i, j] = S[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(m):
        piv = c
        big = abs(a[c, c])
        for r in range(c + 1, m):
            if abs(a[r, c]) > big:
                big = abs(a[r, c])
                piv = r
        if piv != c:
            for j in range(m):
                t = a[c, j]
                a[c, j] = a[piv, j]
                a[piv, j] = t
                t = out[c, j]
                out[c, j] = out[piv, j]
                out[piv, j] = t
        d = 1.0 / a[c, c]
        for j in range(m):
            a[c, j] *= d
            out[c, j] *= d
        for r in range(m):
            if r != c:
                f = a[r, c]
                if f != 0.0:
                    for j in range(m):
                        a[r, j] -= f * a[c, j]
                        out[r, j] -= f * out[c, j]


# ---------------------------------------------------------------------------
# Thesis KF + RLS input estimator (eqs 4.45-4.56)
# ---------------------------------------------------------------------------
#
# const layout (n states, p outputs), model in scaled coordinates:
#   [n, p, gamma, A(n*n), B(n), C(p*n), D(p), Q(n*n), R(p*p)]
# work layout:
#   [F, Prls, x(n), P(n*n), G(n), dropouts, S(p*p), K(n*p), frozen, scratch(2*n*n + 2*n*p)]
# G is M_k B (the thesis M_k of eq 4.53 applied to B): it carries the same
# information with O(n^2) instead of O(n^3) work, and lets a direct feedthrough
# D (acceleration, moment outputs) enter Lambda_k; with D = 0 it is exactly
# Lambda_k = H (A M_{k-1} + I) B of eq 4.52.
# "frozen": once the Riccati recursion (4.46)-(4.49) has converged (relative change
# of P below 1e-13), P, S and K are constant to machine precision and are no longer
# recomputed; a dropout unfreezes them.

_FREEZE_TOL = 1e-13


@njit(cache=True)
def _all_finite(y):
    """True when no measurement of the sample is missing (NaN = dropout)."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return False
    return True


@njit(cache=True)
def rls_sizes(n, p):
    nconst = 3 + n * n + n + p * n + p + n * n + p * p
    # [..., scratch T1, T2 (n*n each), PCt, xp (n*p each), AG (n), z, Lam (p),
    #  Si, Wa, M, Mi (p*p each)]
    nwork = (2 + n + n * n + n + 1 + p * p + n * p + 1 + 2 * n * n + 2 * n * p
             + n + 2 * p + 4 * p * p)
    return nconst, nwork


@njit(cache=True)
def _cov_predict(n, A, Q, Pin, T, Pout):
    """Pout = A Pin A^T + Q (T: n x n scratch; Pout may be Pin)."""
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * Pin[k, j]
            T[i, j] = acc
    for i in range(n):
        for j in range(n):
            acc = Q[i, j]
            for k in range(n):
                acc += T[i, k] * A[j, k]
            Pout[i, j] = acc


@njit(cache=True)
def _gain(n, p, C, R, Pp, PCt, S, Si, Wa, K, Pout):
    """Kalman gain K of the predicted covariance Pp, S = C Pp C^T + R and
    Pout = (I - K C) Pp (= Pp - K (Pp C^T)^T for the optimal gain); no allocation."""
    for i in range(n):
        for j in range(p):
            acc = 0.0
            for k in range(n):
                acc += Pp[i, k] * C[j, k]
            PCt[i, j] = acc
    for i in range(p):
        for j in range(p):
            acc = R[i, j]
            for k in range(n):
                acc += C[i, k] * PCt[k, j]
            S[i, j] = acc
    _inv_ws(S, Si, Wa, p)
    for i in range(n):
        for j in range(p):
            acc = 0.0
            for k in range(p):
                acc += PCt[i, k] * Si[k, j]
            K[i, j] = acc
    for i in range(n):
        for j in range(n):
            acc = Pp[i, j]
            for k in range(p):
                acc -= K[i, k] * PCt[j, k]
            Pout[i, j] = acc


@njit(cache=True)
def _symmetrise(n, Pn, P):
    """P = (Pn + Pn^T) / 2; returns the relative change of P (Frobenius), -1 if P = 0."""
    num = 0.0
    den = 0.0
    for i in range(n):
        for j in range(n):
            v = 0.5 * (Pn[i, j] + Pn[j, i])
            d = v - P[i, j]
            num += d * d
            den += v * v
            P[i, j] = v
    return math.sqrt(num / den) if den > 0 else -1.0


@njit(cache=True)
def _riccati(n, p, A, C, Q, R, P, S, K, T1, T2, PCt, Si, Wa):
    """One predict + update of the covariance; returns the relative change of P."""
    _cov_predict(n, A, Q, P, T1, T2)  # predicted covariance in T2
    _gain(n, p, C, R, T2, PCt, S, Si, Wa, K, T1)
    return _symmetrise(n, T1, P)


@njit(cache=True)
def rls_step(const, work, y):
    """One step of the thesis estimator; ``y`` (p,) scaled, NaN = dropout. Returns F_hat."""
    n = int(const[0])
    p = int(const[1])
    gam = const[2]
    o = 3
    A = const[o:o + n * n].reshape((n, n))
    o += n * n
    B = const[o:o + n]
    o += n
    C = const[o:o + p * n].reshape((p, n))
    o += p * n
    D = const[o:o + p]
    o += p
    Q = const[o:o + n * n].reshape((n, n))
    o += n * n
    R = const[o:o + p * p].reshape((p, p))

    w = 2
    x = work[w:w + n]
    w += n
    P = work[w:w + n * n].reshape((n, n))
    w += n * n
    G = work[w:w + n]
    w += n
    idrop = w
    w += 1
    S = work[w:w + p * p].reshape((p, p))
    w += p * p
    K = work[w:w + n * p].reshape((n, p))
    w += n * p
    ifro = w
    w += 1
    T1 = work[w:w + n * n].reshape((n, n))
    w += n * n
    T2 = work[w:w + n * n].reshape((n, n))
    w += n * n
    PCt = work[w:w + n * p].reshape((n, p))
    w += n * p
    xp = work[w:w + n]  # (n * p >= n)
    w += n * p
    AG = work[w:w + n]  # A G_{k-1} + B = (A M_{k-1} + I) B
    w += n
    z = work[w:w + p]
    w += p
    Lam = work[w:w + p]
    w += p
    Si = work[w:w + p * p].reshape((p, p))
    w += p * p
    Wa = work[w:w + p * p].reshape((p, p))
    w += p * p
    M = work[w:w + p * p].reshape((p, p))
    w += p * p
    Mi = work[w:w + p * p].reshape((p, p))
    valid = _all_finite(y)
    # (4.45) prediction without the input
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += A[i, k] * x[k]
        xp[i] = acc
    for i in range(n):
        acc = B[i]
        for k in range(n):
            acc += A[i, k] * G[k]
        AG[i] = acc
    if not valid:
        # dropout: predict only and hold the input estimate
        for i in range(n):
            x[i] = xp[i]
            G[i] = AG[i]
        _cov_predict(n, A, Q, P, T1, P)
        work[idrop] += 1.0
        work[ifro] = 0.0
        return work[0]
    if work[ifro] == 0.0:
        rel = _riccati(n, p, A, C, Q, R, P, S, K, T1, T2, PCt, Si, Wa)  # (4.46)-(4.49)
        if rel < _FREEZE_TOL:
            work[ifro] = 1.0
    # (4.50) innovation without the input; (4.51)
    for i in range(p):
        acc = y[i]
        for k in range(n):
            acc -= C[i, k] * xp[k]
        z[i] = acc
    for i in range(n):
        acc = xp[i]
        for j in range(p):
            acc += K[i, j] * z[j]
        x[i] = acc
    # (4.52) Lambda_k (+ D) and (4.53) applied to B: G_k = (I - K C) AG - K D
    for i in range(p):
        acc = D[i]
        for k in range(n):
            acc += C[i, k] * AG[k]
        Lam[i] = acc
    for i in range(n):
        acc = AG[i]
        for j in range(p):
            acc -= K[i, j] * (Lam[j])
        G[i] = acc
    # RLS with fading factor (4.54)-(4.56); s(k) = S_k
    F = work[0]
    Pr = work[1] / gam
    if p == 1:
        Kr = Pr * Lam[0] / (Lam[0] * Pr * Lam[0] + S[0, 0])
        F = F + Kr * (z[0] - Lam[0] * F)
        Pr = (1.0 - Kr * Lam[0]) * Pr
    else:
        for i in range(p):
            for j in range(p):
                M[i, j] = Lam[i] * Pr * Lam[j] + S[i, j]
        _inv_ws(M, Mi, Wa, p)
        KL = 0.0
        dF = 0.0
        for j in range(p):
            kr = 0.0
            for i in range(p):
                kr += Pr * Lam[i] * Mi[i, j]
            dF += kr * (z[j] - Lam[j] * F)
            KL += kr * Lam[j]
        F = F + dF
        Pr = (1.0 - KL) * Pr
    work[0] = F
    work[1] = Pr
    return F


@njit(cache=True)
def rls_run(const, work, Y, F_out, flag_out):
    """Whole record: Y (T, p) scaled; writes F_hat (T,) and flags (T,) (1 = dropout)."""
    for k in range(Y.shape[0]):
        F_out[k] = rls_step(const, work, Y[k])
        flag_out[k] = 0 if _all_finite(Y[k]) else 1


# ---------------------------------------------------------------------------
# Augmented (joint input-state) Kalman filter: thrust as a random walk or an
# integrated random walk (Lourens et al. 2012; Branlard et al. 2020)
# ---------------------------------------------------------------------------
#
# const layout (N = n + m augmented states, p outputs):
#   [N, p, iF, Aa(N*N), Ca(p*N), Qa(N*N), R(p*p)]    iF = index of F in the state
# work layout: [x(N), P(N*N), dropouts, S(p*p), K(N*p), frozen, scratch(2*N*N + 2*N*p)]
# x, P are the *predicted* x_{k|k-1}, P_{k|k-1}; K is the filter gain of the update.


@njit(cache=True)
def akf_sizes(N, p):
    return (3 + N * N + p * N + N * N + p * p,
            N + N * N + 1 + p * p + N * p + 1 + 2 * N * N + 2 * N * p + N + p + 2 * p * p)


@njit(cache=True)
def akf_step(const, work, y):
    N = int(const[0])
    p = int(const[1])
    iF = int(const[2])
    o = 3
    A = const[o:o + N * N].reshape((N, N))
    o += N * N
    C = const[o:o + p * N].reshape((p, N))
    o += p * N
    Q = const[o:o + N * N].reshape((N, N))
    o += N * N
    R = const[o:o + p * p].reshape((p, p))
    x = work[0:N]
    w = N
    P = work[w:w + N * N].reshape((N, N))
    w += N * N
    idrop = w
    w += 1
    S = work[w:w + p * p].reshape((p, p))
    w += p * p
    K = work[w:w + N * p].reshape((N, p))
    w += N * p
    ifro = w
    w += 1
    T1 = work[w:w + N * N].reshape((N, N))
    w += N * N
    T2 = work[w:w + N * N].reshape((N, N))
    w += N * N
    PCt = work[w:w + N * p].reshape((N, p))
    w += 2 * N * p
    xu = work[w:w + N]
    w += N
    z = work[w:w + p]
    w += p
    Si = work[w:w + p * p].reshape((p, p))
    w += p * p
    Wa = work[w:w + p * p].reshape((p, p))
    valid = _all_finite(y)
    if valid:
        if work[ifro] == 0.0:
            _gain(N, p, C, R, P, PCt, S, Si, Wa, K, T1)  # P_{k|k} into T1
        for i in range(p):
            acc = y[i]
            for k in range(N):
                acc -= C[i, k] * x[k]
            z[i] = acc
        for i in range(N):
            acc = x[i]
            for j in range(p):
                acc += K[i, j] * z[j]
            xu[i] = acc
    else:
        for i in range(N):
            xu[i] = x[i]
            for j in range(N):
                T1[i, j] = P[i, j]
        work[idrop] += 1.0
        work[ifro] = 0.0
    F = xu[iF]
    for i in range(N):
        acc = 0.0
        for k in range(N):
            acc += A[i, k] * xu[k]
        x[i] = acc
    if work[ifro] == 0.0:
        # P_{k+1|k} = A P_{k|k} A^T + Q, symmetrised; freeze once converged
        _cov_predict(N, A, Q, T1, T2, T1)
        rel = _symmetrise(N, T1, P)
        if valid and 0.0 <= rel < _FREEZE_TOL:
            work[ifro] = 1.0
    return F


@njit(cache=True)
def akf_run(const, work, Y, F_out, flag_out):
    for k in range(Y.shape[0]):
        F_out[k] = akf_step(const, work, Y[k])
        flag_out[k] = 0 if _all_finite(Y[k]) else 1


# ---------------------------------------------------------------------------
# Aerodynamic tables: regular grids, bilinear interpolation with derivatives
# ---------------------------------------------------------------------------
#
# A table is (x0, dx, nx, y0, dy, ny, values(nx*ny)) flattened into a const buffer
# at offset ``o``; helpers take the buffer and the offset.


@njit(cache=True)
def _cell(v, v0, dv, nv):
    f = (v - v0) / dv
    if f < 0.0:
        f = 0.0
    elif f > nv - 1.000001:
        f = nv - 1.000001
    i = int(f)
    return i, f - i


@njit(cache=True)
def table_eval(buf, o, xv, yv):
    """Bilinear value and partial derivatives (d/dx, d/dy) of the table at ``buf[o:]``."""
    x0 = buf[o]
    dx = buf[o + 1]
    nx = int(buf[o + 2])
    y0 = buf[o + 3]
    dy = buf[o + 4]
    ny = int(buf[o + 5])
    i, tx = _cell(xv, x0, dx, nx)
    j, ty = _cell(yv, y0, dy, ny)
    b = o + 6
    v00 = buf[b + i * ny + j]
    v01 = buf[b + i * ny + j + 1]
    v10 = buf[b + (i + 1) * ny + j]
    v11 = buf[b + (i + 1) * ny + j + 1]
    val = (v00 * (1 - tx) * (1 - ty) + v10 * tx * (1 - ty) + v01 * (1 - tx) * ty
           + v11 * tx * ty)
    ddx = ((v10 - v00) * (1 - ty) + (v11 - v01) * ty) / dx
    ddy = ((v01 - v00) * (1 - tx) + (v11 - v10) * tx) / dy
    return val, ddx, ddy


@njit(cache=True)
def table_size(nx, ny):
    return 6 + nx * ny


# ---------------------------------------------------------------------------
# Inverse aerodynamics: lambda from (c = C_T/lambda^2, pitch), thesis eq 4.57
# ---------------------------------------------------------------------------
#
# inv buffer: [kind, R, k_T, payload...]; k_T is the thrust calibration factor
# (C_T,cal = k_T C_T, so the model's c is 2F/(k_T rho pi R^4 Omega^2)).
# kind 0 (table): payload = table on (pitch rad, log c) of lambda (operating branch).
# kind 1 (mlp): payload = [n_layers, act, xm0, xm1, xs0, xs1, ym, ys,
#                          shapes(2*L), weights..., biases...] on inputs (log c, pitch rad).
# flags: 0 ok, 1 not operating (Omega <= 0), 2 outside the table (clipped),
#        3 missing input (NaN thrust or pitch)


@njit(cache=True)
def _mlp_one(inv, o, x0, x1):
    L = int(inv[o])
    act = int(inv[o + 1])
    h = np.empty(64)
    g = np.empty(64)
    # fastmath-free exact tanh keeps the NumPy twin bit-comparable
    h[0] = (x0 - inv[o + 2]) / inv[o + 4]
    h[1] = (x1 - inv[o + 3]) / inv[o + 5]
    ym = inv[o + 6]
    ys = inv[o + 7]
    sh = o + 8
    ow = sh + 2 * L
    nw = 0
    for li in range(L):
        nw += int(inv[sh + 2 * li]) * int(inv[sh + 2 * li + 1])
    ob = ow + nw
    for li in range(L):
        a = int(inv[sh + 2 * li])
        b = int(inv[sh + 2 * li + 1])
        for j in range(b):
            s = inv[ob + j]
            for i in range(a):
                s += h[i] * inv[ow + i * b + j]
            if li < L - 1:
                if act == 0:
                    s = math.tanh(s)
                elif s < 0.0:
                    s = 0.0
            g[j] = s
        for j in range(b):
            h[j] = g[j]
        ow += a * b
        ob += b
    return h[0] * ys + ym


@njit(cache=True)
def invert_one(inv, F, om, pit, rho):
    """Rotor-effective wind (m/s) and a flag from thrust F (N), Omega (rad/s), pitch (rad)."""
    if not (om > 1e-3):
        return np.nan, 1
    if not (math.isfinite(F) and math.isfinite(pit)):
        return np.nan, 3
    R = inv[1]
    kT = inv[2]
    c = 2.0 * F / (kT * rho * math.pi * R ** 4 * om * om)
    kind = int(inv[0])
    o = 3
    flag = 0
    if kind == 0:
        x0 = inv[o]
        dx = inv[o + 1]
        nx = int(inv[o + 2])
        y0 = inv[o + 3]
        dy = inv[o + 4]
        ny = int(inv[o + 5])
        if c <= 0.0:
            lc = y0
            flag = 2
        else:
            lc = math.log(c)
            if lc < y0 or lc > y0 + dy * (ny - 1):
                flag = 2
        if pit < x0 or pit > x0 + dx * (nx - 1):
            flag = 2
        lam, _, _ = table_eval(inv, o, pit, lc)
    else:
        if c <= 1e-12:
            c = 1e-12
            flag = 2
        lam = _mlp_one(inv, o, math.log(c), pit)
    if not (lam > 0.05):
        lam = 0.05
        flag = 2
    return R * om / lam, flag


@njit(cache=True)
def invert_run(inv, F, om, pit, rho, U_out, flag_out):
    for k in range(F.shape[0]):
        U, fl = invert_one(inv, F[k], om[k], pit[k], rho[k])
        U_out[k] = U
        flag_out[k] = fl


@njit(cache=True)
def rls_step_wind(const, work, y, inv, om, pit, rho, u_off, u_sc, out):
    """Thesis KF+RLS step followed by the inverse; out = [F (N), U (m/s), flag]."""
    F = u_off + u_sc * rls_step(const, work, y)
    U, fl = invert_one(inv, F, om, pit, rho)
    out[0] = F
    out[1] = U
    out[2] = fl


@njit(cache=True)
def akf_step_wind(const, work, y, inv, om, pit, rho, u_off, u_sc, out):
    F = u_off + u_sc * akf_step(const, work, y)
    U, fl = invert_one(inv, F, om, pit, rho)
    out[0] = F
    out[1] = U
    out[2] = fl


# ---------------------------------------------------------------------------
# Rotor-speed EKF (ROSCO WE_Mode 2 structure) and the fused rotor + tower EKF
# ---------------------------------------------------------------------------
#
# Aero const block: [R, rho, J, Ngear, eta, ct_scale, cq_scale, CT table, CQ table]
# Tables on (pitch rad, lambda).


@njit(cache=True)
def _aero(ab, U, om, pit):
    """Thrust (N), aero torque (N m) and their derivatives w.r.t. U and Omega."""
    R = ab[0]
    rho = ab[1]
    kt = ab[5]
    kq = ab[6]
    nx = int(ab[7 + 2])
    ny = int(ab[7 + 5])
    oq = 7 + 6 + nx * ny
    Uc = U if U > 0.5 else 0.5
    omc = om if om > 1e-3 else 1e-3
    lam = omc * R / Uc
    ct, _, dct = table_eval(ab, 7, pit, lam)
    cq, _, dcq = table_eval(ab, oq, pit, lam)
    ct *= kt
    dct *= kt
    cq *= kq
    dcq *= kq
    qa = 0.5 * rho * math.pi * R * R
    F = qa * ct * Uc * Uc
    Qa = qa * R * cq * Uc * Uc
    dlam_dU = -lam / Uc
    dlam_dom = R / Uc
    dF_dU = qa * (2.0 * ct * Uc + dct * dlam_dU * Uc * Uc)
    dF_dom = qa * dct * dlam_dom * Uc * Uc
    dQ_dU = qa * R * (2.0 * cq * Uc + dcq * dlam_dU * Uc * Uc)
    dQ_dom = qa * R * dcq * dlam_dom * Uc * Uc
    return F, Qa, dF_dU, dF_dom, dQ_dU, dQ_dom


@njit(cache=True)
def stall_tsr(ab, pit):
    """Tip-speed ratio of the torque maximum at pitch ``pit`` (rad), from the aero block."""
    nx = int(ab[7 + 2])
    ny = int(ab[7 + 5])
    o = 7 + 2 * (6 + nx * ny)
    nb = int(ab[o])
    f = (pit - ab[o + 1]) / ab[o + 2]
    if f <= 0.0:
        return ab[o + 3]
    if f >= nb - 1:
        return ab[o + 3 + nb - 1]
    i = int(f)
    t = f - i
    return (1.0 - t) * ab[o + 3 + i] + t * ab[o + 4 + i]


#: The fused wind is held on the operating branch: lambda >= STALL_MARGIN * stall_tsr
#: (a margin, so that strong gusts near the torque peak are not clipped).
STALL_MARGIN = 0.8


@njit(cache=True)
def aero_size(ntab_ct, ntab_cq):
    return 7 + ntab_ct + ntab_cq


@njit(cache=True)
def aero_loads_run(ab, U, om, pit, F_out, Q_out):
    for k in range(U.shape[0]):
        F, Qa, _, _, _, _ = _aero(ab, U[k], om[k], pit[k])
        F_out[k] = F
        Q_out[k] = Qa


# Rotor EKF const: [dt, L, TI, Rm, q11, q33, aero block...]
# work: [om, vt, vm, P(9), count]


@njit(cache=True)
def rotor_ekf_step(const, work, om_meas, pit, qgen):
    """ROSCO-style EKF on J dOmega/dt = Q_a(v_t + v_m) - N Q_g; returns v_t + v_m."""
    dt = const[0]
    L = const[1]
    TI = const[2]
    Rm = const[3]
    q11 = const[4]
    q33 = const[5]
    ab = const[6:]
    J = ab[2]
    Ng = ab[3]
    eta = ab[4]
    om = work[0]
    vt = work[1]
    vm = work[2]
    P = work[3:12].reshape((3, 3))
    v = vt + vm
    F, Qa, _, _, dQ_dU, dQ_dom = _aero(ab, v, om, pit)
    vmc = vm if vm > 0.5 else 0.5
    a22 = -math.pi * vmc / (2.0 * L)
    Fj = np.zeros((3, 3))
    Fj[0, 0] = dQ_dom / J
    Fj[0, 1] = dQ_dU / J
    Fj[0, 2] = dQ_dU / J
    Fj[1, 1] = a22
    A = np.eye(3) + dt * Fj
    Qc = np.zeros((3, 3))
    Qc[0, 0] = q11
    Qc[1, 1] = math.pi * vmc ** 3 * TI * TI / L
    Qc[2, 2] = q33
    # prediction (explicit Euler of the rotor equation, as ROSCO)
    om_p = om + dt * (Qa - Ng * qgen / eta) / J
    vt_p = vt + dt * a22 * vt
    vm_p = vm
    Pp = A @ P @ A.T + dt * Qc
    if math.isfinite(om_meas):
        S = Pp[0, 0] + Rm
        K0 = Pp[0, 0] / S
        K1 = Pp[1, 0] / S
        K2 = Pp[2, 0] / S
        e = om_meas - om_p
        om_p += K0 * e
        vt_p += K1 * e
        vm_p += K2 * e
        Kv = np.array([K0, K1, K2])
        for i in range(3):
            for j in range(3):
                P[i, j] = Pp[i, j] - Kv[i] * Pp[0, j]
    else:
        P[:, :] = Pp
        work[12] += 1.0
    if vm_p < 0.5:
        vm_p = 0.5
    work[0] = om_p
    work[1] = vt_p
    work[2] = vm_p
    return vt_p + vm_p


@njit(cache=True)
def rotor_ekf_run(const, work, om, pit, qgen, U_out, om_out):
    for k in range(om.shape[0]):
        U_out[k] = rotor_ekf_step(const, work, om[k], pit[k], qgen[k])
        om_out[k] = work[0]


# Fused EKF: states s = [Omega, x_tower (n), U, b] where U is the rotor-effective
# (relative) wind, a random walk, and b a slow thrust-model bias (random walk,
# in scaled thrust units). Measurements: rotor speed and the p tower outputs.
# const: [dt, n, p, qom, qU, qb, rom, u_off, u_scale, A(n*n), B(n), C(p*n), D(p),
#         Qx(n*n), Ry(p*p), lo(n), hi(n), aero block...]  (lo/hi: nonzero columns of A's rows;
#         Ry is diagonal: independent sensor noises, so the measurement rows are processed
#         one at a time)
# work: [s(N), P(N*N), count, F_last, scratch, y_in(p), x_corr(3)] with N = n + 3; the
# scratch holds every temporary of a step, so a step allocates nothing.


@njit(cache=True)
def _fused_scratch(n, p):
    N = n + 3
    nm = p + 1
    return nm * N + 3 * nm + 2 * N + N * N + n


@njit(cache=True)
def fused_sizes(n, p, naero):
    nconst = 9 + n * n + n + p * n + p + n * n + p * p + 2 * n + naero
    N = n + 3
    # [..., scratch, online input slot y (p), correction inputs (3)]
    return nconst, N + N * N + 2 + _fused_scratch(n, p) + p + 3


@njit(cache=True)
def _fused_views(const, work):
    """Typed views of the fused filter's constant and work buffers (made once per call)."""
    n = int(const[1])
    p = int(const[2])
    o = 9
    A = const[o:o + n * n].reshape((n, n))
    o += n * n
    B = const[o:o + n]
    o += n
    C = const[o:o + p * n].reshape((p, n))
    o += p * n
    D = const[o:o + p]
    o += p
    Qx = const[o:o + n * n].reshape((n, n))
    o += n * n
    Ry = const[o:o + p * p].reshape((p, p))
    o += p * p
    # nonzero column range [lo, hi) of each row of A: with a block-diagonal (modal) A
    # the covariance prediction is O(n^2) instead of O(n^3)
    lo = const[o:o + n]
    hi = const[o + n:o + 2 * n]
    o += 2 * n
    ab = const[o:]
    N = n + 3
    nm = p + 1
    s = work[0:N]
    P = work[N:N + N * N].reshape((N, N))
    aux = work[N + N * N:N + N * N + 2]  # [dropout count, last thrust]
    w = N + N * N + 2
    H = work[w:w + nm * N].reshape((nm, N))
    w += nm * N
    ym = work[w:w + 2 * nm]  # [noise row (0 rotor, 1 + i output i), kind of H row]
    w += 2 * nm
    e = work[w:w + nm]
    w += nm
    v = work[w:w + N]  # P h of the measurement row being processed
    w += N
    d = work[w:w + N]  # state change of the update so far
    w += N
    T1 = work[w:w + N * N].reshape((N, N))
    w += N * N
    xt = work[w:w + n]
    return (A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1, xt)


@njit(cache=True, error_model="numpy")
def _fused_core(const, A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1, xt,
                om_meas, y, pit, qgen):
    dt = const[0]
    n = A.shape[0]
    p = C.shape[0]
    qom = const[3]
    qU = const[4]
    qb = const[5]
    rom = const[6]
    u_off = const[7]
    u_sc = const[8]
    J = ab[2]
    Ng = ab[3]
    eta = ab[4]
    N = n + 3
    nm = p + 1
    iU = n + 1
    ib = n + 2
    om = s[0]
    U = s[iU]
    b = s[ib]
    F, Qa, dF_dU, dF_dom, dQ_dU, dQ_dom = _aero(ab, U, om, pit)
    Fs = (F - u_off) / u_sc + b  # scaled thrust input of the tower model
    # measurement update first (state is the prediction x_{k|k-1}); rows of missing
    # measurements are dropped (the kept rows are compacted to the top)
    for i in range(nm):
        for j in range(N):
            H[i, j] = 0.0
    r = 0
    if math.isfinite(om_meas):
        H[r, 0] = 1.0
        e[r] = om_meas - om
        ym[r] = 0.0  # the rotor-speed noise
        ym[nm + r] = 0.0  # H row r is nonzero in column 0 only
        r += 1
    for i in range(p):
        if not math.isfinite(y[i]):
            continue
        acc = D[i] * Fs
        for j in range(n):
            acc += C[i, j] * s[1 + j]
            H[r, 1 + j] = C[i, j]
        H[r, 0] = D[i] * dF_dom / u_sc
        H[r, iU] = D[i] * dF_dU / u_sc
        H[r, ib] = D[i]
        e[r] = y[i] - acc
        ym[r] = 1.0 + i  # output i's noise
        ym[nm + r] = 1.0 if D[i] == 0.0 else 2.0  # columns 1..n (a deflection) or all
        r += 1
    nk = r
    if nk < nm:
        aux[0] += 1.0
    # Independent measurement noises (Ry diagonal): the rows are processed one at a time,
    # the sequential form of the batch update (no matrix inverse; the rotor-speed row
    # touches one column only). With H held at the prediction, row j's innovation is
    # e_j - H_j (s - s_prior).
    for i in range(N):
        d[i] = 0.0
    for j in range(nk):
        kind = ym[nm + j]
        q0 = 0 if kind != 1.0 else 1
        q1 = 1 if kind == 0.0 else (n + 1 if kind == 1.0 else N)
        ri = int(ym[j])
        sj = rom if ri == 0 else Ry[ri - 1, ri - 1]
        for i in range(N):
            acc = 0.0
            for q in range(q0, q1):
                acc += P[i, q] * H[j, q]
            v[i] = acc
        ej = e[j]
        for q in range(q0, q1):
            sj += H[j, q] * v[q]
            ej -= H[j, q] * d[q]
        g = ej / sj
        inv = 1.0 / sj
        for i in range(N):
            s[i] += v[i] * g
            d[i] += v[i] * g
        # P = P - v v^T / s_j (symmetric: upper triangle, mirrored)
        for i in range(N):
            vi = v[i] * inv
            for jj in range(i, N):
                acc = P[i, jj] - vi * v[jj]
                P[i, jj] = acc
                P[jj, i] = acc
    om = s[0]
    U = s[iU]
    b = s[ib]
    if U < 0.5:
        U = 0.5
        s[iU] = U
    if om > 1e-3:
        # the same torque and thrust recur deep in stall at a much higher wind: a large
        # innovation must not carry the state onto that branch (it would stay there)
        Umax = om * ab[0] / (STALL_MARGIN * stall_tsr(ab, pit))
        if U > Umax:
            U = Umax
            s[iU] = U
    F, Qa, dF_dU, dF_dom, dQ_dU, dQ_dom = _aero(ab, U, om, pit)
    Fs = (F - u_off) / u_sc + b
    aux[1] = u_off + u_sc * Fs
    # prediction: P = Aj P Aj^T + Qf with the structured Jacobian
    #   Aj = [[a00, 0, a0U, 0], [bw, A, bU, B], [0, 0, 1, 0], [0, 0, 0, 1]]
    a00 = 1.0 + dt * dQ_dom / J
    a0U = dt * dQ_dU / J
    bU = dF_dU / u_sc
    for i in range(n):
        xt[i] = B[i] * dF_dom / u_sc  # bw
    for j in range(N):  # T1 = Aj P (row-wise; rows iU, ib of Aj are unit rows)
        T1[0, j] = a00 * P[0, j] + a0U * P[iU, j]
        T1[iU, j] = P[iU, j]
        T1[ib, j] = P[ib, j]
    for i in range(n):
        xi = xt[i]
        bi = B[i]
        l0 = int(lo[i])
        l1 = int(hi[i])
        if l1 - l0 == 2:  # a 2x2 modal block: unrolled (the common case)
            a0 = A[i, l0]
            a1 = A[i, l0 + 1]
            for j in range(N):
                T1[1 + i, j] = (xi * P[0, j] + bi * (bU * P[iU, j] + P[ib, j])
                                + a0 * P[1 + l0, j] + a1 * P[2 + l0, j])
        else:
            for j in range(N):
                acc = xi * P[0, j] + bi * (bU * P[iU, j] + P[ib, j])
                for q in range(l0, l1):
                    acc += A[i, q] * P[1 + q, j]
                T1[1 + i, j] = acc
    # P = T1 Aj^T + Qf: column j of Aj^T is row j of Aj; symmetric, upper triangle
    for i in range(N):
        P[i, 0] = a00 * T1[i, 0] + a0U * T1[i, iU]
        P[i, iU] = T1[i, iU]
        P[i, ib] = T1[i, ib]
    for r in range(n):
        xr = xt[r]
        br = B[r]
        l0 = int(lo[r])
        l1 = int(hi[r])
        if l1 - l0 == 2:
            a0 = A[r, l0]
            a1 = A[r, l0 + 1]
            for i in range(r + 2):  # rows 0 .. r+1 (upper triangle of column 1 + r)
                P[i, 1 + r] = (xr * T1[i, 0] + br * (bU * T1[i, iU] + T1[i, ib])
                               + a0 * T1[i, 1 + l0] + a1 * T1[i, 2 + l0])
        else:
            for i in range(r + 2):
                acc = xr * T1[i, 0] + br * (bU * T1[i, iU] + T1[i, ib])
                for q in range(l0, l1):
                    acc += A[r, q] * T1[i, 1 + q]
                P[i, 1 + r] = acc
    for i in range(N):  # mirror the upper triangle
        for j in range(i + 1, N):
            P[j, i] = P[i, j]
    P[0, 0] += qom
    P[iU, iU] += qU
    P[ib, ib] += qb
    for i in range(n):
        for j in range(n):
            P[1 + i, 1 + j] += Qx[i, j]
    # state prediction (after the covariance: xt is reused)
    for i in range(n):
        acc = B[i] * Fs
        for j in range(int(lo[i]), int(hi[i])):
            acc += A[i, j] * s[1 + j]
        xt[i] = acc
    s[0] = om + dt * (Qa - Ng * qgen / eta) / J
    for i in range(n):
        s[1 + i] = xt[i]
    return U


@njit(cache=True)
def fused_step(const, work, om_meas, y, pit, qgen):
    """One EKF step (update with the sample, then predict); returns the wind U (m/s)."""
    (A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1,
     xt) = _fused_views(const, work)
    return _fused_core(const, A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1,
                       xt, om_meas, y, pit, qgen)


@njit(cache=True)
def fused_online_step(oconst, work, om_meas, pit, qgen):
    """The online step, one dispatch with two arrays (unboxing arrays dominates the call).

    ``oconst`` = [fused const, correction const, n_work_fused, n_const_fused,
    n_const_correction]; ``work`` = [fused work, correction work]. The scaled
    measurement(s) are read from the input slot at the end of the fused work; with a
    correction (n_const_correction > 0) it follows in the same call.
    """
    mo = oconst.shape[0]
    nwf = int(oconst[mo - 3])
    ncf = int(oconst[mo - 2])
    ncc = int(oconst[mo - 1])
    const = oconst[:ncf]
    (A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1,
     xt) = _fused_views(const, work)
    p = C.shape[0]
    yin = work[nwf - p - 3:nwf - 3]
    U = _fused_core(const, A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1, xt,
                    om_meas, yin, pit, qgen)
    if ncc == 0:
        return U
    xc = work[nwf - 3:nwf]
    xc[0] = U
    xc[1] = om_meas
    xc[2] = pit
    return correction_step(oconst[ncf:ncf + ncc], work[nwf:], U, xc)


@njit(cache=True)
def fused_run(const, work, om, Y, pit, qgen, U_out, F_out, flag_out):
    (A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e, v, d, T1,
     xt) = _fused_views(const, work)
    for k in range(om.shape[0]):
        before = aux[0]
        U_out[k] = _fused_core(const, A, B, C, D, Qx, Ry, lo, hi, ab, s, P, aux, H, ym, e,
                               v, d, T1, xt, om[k], Y[k], pit[k], qgen[k])
        F_out[k] = aux[1]
        flag_out[k] = 1 if aux[0] > before else 0


# ---------------------------------------------------------------------------
# Calibrated dynamic correction (mean-preserving causal filter of increments)
# ---------------------------------------------------------------------------
#
# y_k = base_k + sum_i sum_j c[i, j] (x_i[k] - x_i[k - L_j])
# const: [m, nt, L (nt), c (m*nt)] and optionally the pitch-activity switch
#   [c_alt (m*nt), ip, K, b (K+1), a_1..a_K, alpha, on^2, off^2]: c_alt (the correction
#   fitted without the pitch terms) is used while the mean square of input ip, high-passed
#   (causal order-K filter b/a, K <= SWITCH_MAX_ORDER) and averaged exponentially
#   (alpha), is above on^2, until it falls below off^2 (hysteresis).
# work: [pos, count, ring (m * (Lmax + 1)), z (SWITCH_MAX_ORDER), ms, active]
# Before a signal has Lmax samples of history the missing past is the first sample, and the
# correction is faded in linearly over those Lmax + 1 samples (count = samples since the
# start): its increments against a stale first sample are not the ones it was fitted on,
# and right after a (re)start they carry the filter's own convergence, which its lead
# terms would amplify (up to 6 m/s in the first second on s1401).

SWITCH_MAX_ORDER = 4


@njit(cache=True)
def correction_sizes(m, lags_max):
    return 2 + m * (lags_max + 1) + SWITCH_MAX_ORDER + 2


@njit(cache=True)
def correction_step(const, work, base, x):
    m = int(const[0])
    nt = int(const[1])
    lmax = 0
    for j in range(nt):
        if const[2 + j] > lmax:
            lmax = int(const[2 + j])
    H = lmax + 1
    pos = int(work[0])
    oc = 2 + nt
    ot = oc + m * nt  # c_alt, then the switch settings (if any)
    sw = 2 + m * H  # switch state in work: z, ms, active
    switch = const.shape[0] > ot
    if switch:
        o = ot + m * nt
        ip = int(const[o])
        K = int(const[o + 1])
        ob = o + 2  # b_0 .. b_K
        oa = ob + K  # a_j at oa + j (j = 1..K)
        og = oa + K + 1  # alpha, on^2, off^2
        ims = sw + SWITCH_MAX_ORDER
    if work[1] == 0.0:  # first sample: fill the history with it
        for i in range(m):
            for q in range(H):
                work[2 + i * H + q] = x[i]
        if switch:
            work[ims] = -1.0  # the filter is started on the first finite sample
            work[ims + 1] = 0.0
    if switch:
        xp = x[ip]
        if math.isfinite(xp):
            if work[ims] < 0.0:
                # high-pass at rest for a constant input (zero output): z_i = sum_{j>i} b_j x
                for i in range(K):
                    acc = 0.0
                    for j in range(i + 1, K + 1):
                        acc += const[ob + j]
                    work[sw + i] = acc * xp
                work[ims] = 0.0
            # transposed direct form II
            yv = const[ob] * xp + work[sw]
            for i in range(K - 1):
                work[sw + i] = (const[ob + i + 1] * xp - const[oa + i + 1] * yv
                                + work[sw + i + 1])
            work[sw + K - 1] = const[ob + K] * xp - const[oa + K] * yv
            work[ims] += const[og] * (yv * yv - work[ims])
        if work[ims] > const[og + 1]:
            work[ims + 1] = 1.0
        elif work[ims] < const[og + 2]:
            work[ims + 1] = 0.0
        if work[ims + 1] != 0.0:
            oc = ot
    for i in range(m):
        work[2 + i * H + pos] = x[i]
    if work[1] < H:
        work[1] += 1.0
    ramp = work[1] / H
    out = 0.0
    for i in range(m):
        xi = x[i]
        if not math.isfinite(xi):
            continue
        for j in range(nt):
            q = pos - int(const[2 + j])
            if q < 0:
                q += H
            past = work[2 + i * H + q]
            if math.isfinite(past):
                out += const[oc + i * nt + j] * (xi - past)
    out = base + ramp * out
    pos += 1
    if pos >= H:
        pos = 0
    work[0] = pos
    return out


@njit(cache=True)
def correction_run(const, work, base, X, out):
    for k in range(base.shape[0]):
        out[k] = correction_step(const, work, base[k], X[k])
