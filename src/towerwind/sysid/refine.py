"""Refinement of a subspace model on the simulation error (B, D linear; or all, modal form).

Subspace estimates of ``B, D`` come from a finite-horizon regression; the simulated
(free-run) output, which is what the Kalman filter and the VAF rely on, is improved by
fitting them to the simulation error with ``A, C`` kept (linear least squares, the
modes do not change), or by an output-error fit of all parameters in real modal form.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.optimize import least_squares

from towerwind.sysid._kernels import predict_one_step, simulate_state_space

__all__ = ["modal_form", "refine_bd", "refine_output_error"]


def _responses(a, c, us, n_outputs, feedthrough=True):
    """Output responses to each B entry and each initial state (columns of the LS)."""
    n = a.shape[0]
    nt, m = us.shape
    cols = []
    zero_d = np.zeros((n_outputs, m))
    for j in range(m):
        for i in range(n):
            b = np.zeros((n, m))
            b[i, j] = 1.0
            cols.append(simulate_state_space(a, b, c, zero_d, us, np.zeros(n))[0])
    for j in range(m if feedthrough else 0):
        for k in range(n_outputs):
            col = np.zeros((nt, n_outputs))
            col[:, k] = us[:, j]
            cols.append(col)
    zb = np.zeros((n, 1))
    zu = np.zeros((nt, 1))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        cols.append(simulate_state_space(a, zb, c, np.zeros((n_outputs, 1)), zu, e)[0])
    return np.stack([x.ravel() for x in cols], axis=1)


def refine_bd(a: np.ndarray, c: np.ndarray, us: np.ndarray, ys: np.ndarray,
              feedthrough: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``B, D`` (and the initial state) minimising the simulation error, ``A, C`` fixed.

    The simulated output is linear in ``(B, D, x0)``, so this is one least-squares solve
    on ``n m + l m + n`` columns.

    Returns
    -------
    B : ndarray of shape (n, m)
    D : ndarray of shape (l, m)
    x0 : ndarray of shape (n,)
    """
    n = a.shape[0]
    m = us.shape[1]
    l_out = ys.shape[1]
    reg = _responses(a, c, us, l_out, feedthrough)
    theta = sla.lstsq(reg, ys.ravel(), cond=1e-12)[0]
    b = theta[:n * m].reshape(m, n).T
    nd = l_out * m if feedthrough else 0
    d = theta[n * m:n * m + nd].reshape(m, l_out).T if feedthrough else np.zeros((l_out, m))
    return b, d, theta[n * m + nd:]


def modal_form(a, b, c, k=None):
    """Real block-diagonal modal realisation with ``C`` normalised to [1, 0] per pair (SISO).

    Returns
    -------
    blocks : list of (kind, value) with kind "pair" (value = complex pole, Im > 0) or
        "real" (value = real pole)
    A, B, C, K : ndarray in the modal coordinates
    """
    lam, v = np.linalg.eig(a)
    cols, blocks = [], []
    for i, li in enumerate(lam):
        tol = 1e-10 * max(1.0, abs(li))
        if li.imag < -tol:
            continue
        if abs(li.imag) <= tol:
            cols.append(np.real(v[:, i])[:, None])
            blocks.append(("real", float(li.real)))
        else:
            cols.append(np.column_stack([v[:, i].real, v[:, i].imag]))
            blocks.append(("pair", complex(li)))
    t = np.hstack(cols)
    # scale each block so that its C entries become [1, 0] (pair) or 1 (real)
    pos = 0
    for kind, _ in blocks:
        if kind == "pair":
            c1, c2 = (c[0] @ t[:, pos:pos + 2])
            den = c1 * c1 + c2 * c2
            if den > 0:
                p = np.array([[c1, -c2], [c2, c1]]) / den
                t[:, pos:pos + 2] = t[:, pos:pos + 2] @ p
            pos += 2
        else:
            cv = float(c[0] @ t[:, pos])
            if cv != 0:
                t[:, pos] /= cv
            pos += 1
    am = np.linalg.solve(t, a @ t)
    bm = np.linalg.solve(t, b)
    cm = c @ t
    km = np.linalg.solve(t, k) if k is not None else None
    return blocks, am, bm, cm, km


def _assemble(params, blocks, n):
    a = np.zeros((n, n))
    c = np.zeros((1, n))
    pos, ip = 0, 0
    for kind, _ in blocks:
        if kind == "pair":
            r = np.exp(-np.exp(params[ip]))
            th = params[ip + 1]
            ar, ai = r * np.cos(th), r * np.sin(th)
            a[pos:pos + 2, pos:pos + 2] = [[ar, ai], [-ai, ar]]
            c[0, pos] = 1.0
            pos += 2
            ip += 2
        else:
            a[pos, pos] = np.tanh(params[ip])
            c[0, pos] = 1.0
            pos += 1
            ip += 1
    return a, c, ip


def refine_output_error(a, b, c, d, us, ys, *, feedthrough: bool = True,
                        max_nfev: int = 200):
    """Output-error fit of all parameters of a SISO model in real modal form.

    Poles are parametrised to stay stable (``|lambda| = exp(-exp(p))`` for pairs,
    ``tanh`` for real poles); ``B``, ``D`` and the initial state are free. Starts from
    the given model, minimises the simulation error with ``least_squares``.

    Returns
    -------
    A, B, C, D : ndarray
        Refined model (modal coordinates).
    T_info : dict
        ``blocks`` and solver status.
    """
    blocks, am, bm, cm, _ = modal_form(a, b, c)
    n = am.shape[0]
    p0 = []
    for kind, val in blocks:
        if kind == "pair":
            r = min(abs(val), 0.99995)
            p0 += [np.log(-np.log(r)), float(np.angle(val))]
        else:
            p0 += [float(np.arctanh(np.clip(val, -0.99995, 0.99995)))]
    npole = len(p0)
    x0 = refine_bd(am, cm, us, ys, feedthrough)[2]
    nd = 1 if feedthrough else 0
    theta0 = np.concatenate([p0, bm[:, 0], d[0][:nd], x0])

    def model(theta):
        a_, c_, _ = _assemble(theta, blocks, n)
        b_ = theta[npole:npole + n][:, None]
        d_ = theta[npole + n:npole + n + 1][None, :] if nd else np.zeros((1, 1))
        return a_, b_, c_, d_, theta[npole + n + nd:]

    def resid(theta):
        a_, b_, c_, d_, x_ = model(theta)
        return (simulate_state_space(a_, b_, c_, d_, us, x_)[0] - ys).ravel()

    sol = least_squares(resid, theta0, x_scale="jac", max_nfev=max_nfev)
    a_, b_, c_, d_, _ = model(sol.x)
    return a_, b_, c_, d_, {"status": int(sol.status), "nfev": int(sol.nfev),
                            "cost_start": float(0.5 * np.sum(resid(theta0) ** 2)),
                            "cost_end": float(sol.cost)}


def innovation_covariance(a, b, c, d, k, us, ys) -> np.ndarray:
    """Covariance of the one-step prediction errors of the innovation model on data."""
    n = a.shape[0]
    yhat, _ = predict_one_step(a, b, c, d, k, us, ys, np.zeros(n))
    e = (ys - yhat)[min(len(ys) // 10, 2000):]
    return (e.T @ e) / max(e.shape[0], 1)
