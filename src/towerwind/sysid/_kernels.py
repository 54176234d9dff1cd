"""Numba kernels of the subspace identification (float64 arrays, no validation).

Each kernel has a plain NumPy twin in ``tests/unit/test_sysid_kernels.py``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def hankel_gram(z, n_blocks, n_cols):
    """Gram matrix ``H H^T`` of the block-Hankel matrix of ``z`` without forming ``H``.

    ``H`` has block rows ``s = 0..n_blocks-1``, each ``z[s:s+n_cols].T`` (q rows), so
    ``G[s*q + a, t*q + b] = sum_k z[k+s, a] z[k+t, b]`` for ``k < n_cols``. The first
    block row costs ``O(n_cols * n_blocks * q^2)``; the others follow from the sliding
    window recursion ``G[s+1, t+1] = G[s, t] + z[s+n] z[t+n]^T - z[s] z[t]^T``, so the
    cost is linear in the record length and the memory ``O((n_blocks q)^2)``.

    Parameters
    ----------
    z : ndarray of shape (N, q)
    n_blocks : int
    n_cols : int
        Number of Hankel columns, ``<= N - n_blocks + 1``.

    Returns
    -------
    ndarray of shape (n_blocks*q, n_blocks*q)
    """
    q = z.shape[1]
    r = n_blocks * q
    g = np.zeros((r, r))
    for d in range(n_blocks):
        for a in range(q):
            for b in range(q):
                acc = 0.0
                for k in range(n_cols):
                    acc += z[k, a] * z[k + d, b]
                g[a, d * q + b] = acc
    for s in range(1, n_blocks):
        for t in range(s, n_blocks):
            for a in range(q):
                for b in range(q):
                    g[s * q + a, t * q + b] = (
                        g[(s - 1) * q + a, (t - 1) * q + b]
                        + z[s - 1 + n_cols, a] * z[t - 1 + n_cols, b]
                        - z[s - 1, a] * z[t - 1, b]
                    )
    for i in range(r):
        for k in range(i + 1, r):
            g[k, i] = g[i, k]
    return g


@njit(cache=True)
def simulate_state_space(a, b, c, d, u, x0):
    """Simulate ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``.

    Parameters
    ----------
    a, b, c, d : ndarray
        Shapes (n, n), (n, m), (l, n), (l, m).
    u : ndarray of shape (N, m)
    x0 : ndarray of shape (n,)

    Returns
    -------
    y : ndarray of shape (N, l)
    x : ndarray of shape (N + 1, n)
        States, ``x[0] = x0``.
    """
    n = a.shape[0]
    nt = u.shape[0]
    m = u.shape[1]
    l_out = c.shape[0]
    y = np.zeros((nt, l_out))
    x = np.zeros((nt + 1, n))
    x[0] = x0
    for k in range(nt):
        for i in range(l_out):
            acc = 0.0
            for j in range(n):
                acc += c[i, j] * x[k, j]
            for j in range(m):
                acc += d[i, j] * u[k, j]
            y[k, i] = acc
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += a[i, j] * x[k, j]
            for j in range(m):
                acc += b[i, j] * u[k, j]
            x[k + 1, i] = acc
    return y, x


@njit(cache=True)
def predict_one_step(a, b, c, d, k_gain, u, y, x0):
    """One-step-ahead predictor of the innovation model (steady Kalman filter).

    ``yhat[k] = C xhat[k] + D u[k]``,
    ``xhat[k+1] = A xhat[k] + B u[k] + K (y[k] - yhat[k])``.

    Parameters
    ----------
    a, b, c, d, k_gain : ndarray
        Shapes (n, n), (n, m), (l, n), (l, m), (n, l).
    u : ndarray of shape (N, m)
    y : ndarray of shape (N, l)
    x0 : ndarray of shape (n,)

    Returns
    -------
    yhat : ndarray of shape (N, l)
    x : ndarray of shape (N + 1, n)
        Predicted states ``xhat[k | k-1]``.
    """
    n = a.shape[0]
    nt = u.shape[0]
    m = u.shape[1]
    l_out = c.shape[0]
    yhat = np.zeros((nt, l_out))
    x = np.zeros((nt + 1, n))
    e = np.zeros(l_out)
    x[0] = x0
    for k in range(nt):
        for i in range(l_out):
            acc = 0.0
            for j in range(n):
                acc += c[i, j] * x[k, j]
            for j in range(m):
                acc += d[i, j] * u[k, j]
            yhat[k, i] = acc
            e[i] = y[k, i] - acc
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += a[i, j] * x[k, j]
            for j in range(m):
                acc += b[i, j] * u[k, j]
            for j in range(l_out):
                acc += k_gain[i, j] * e[j]
            x[k + 1, i] = acc
    return yhat, x
