"""Linear-algebra core of the subspace methods, on a square root of the data Gram matrix.

Both methods work on ``F`` with ``F F^T = H H^T / j``, where ``H`` is the block-Hankel
matrix of ``z_k = [u_k; y_k]`` with ``p + f`` block rows and ``j`` columns. Since
``H = sqrt(j) F Q`` for some ``Q`` with orthonormal rows (the LQ factorisation of
thesis eqs 3.31 and 3.33 with ``L = sqrt(j) F``), every row-space projection of the data
(orthogonal, oblique, weighted) is computed on the rows of ``F`` (length ``r``) instead
of the rows of ``H`` (length ``j``), and least-squares regressions among rows of ``H``
are least-squares problems in ``F``. Nothing of size ``j`` is formed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from towerwind.sysid._kernels import hankel_gram

# Rank truncation of the least-squares solves, relative to the largest singular value.
# The Gram route squares the condition number, so singular values of H below
# ~sqrt(eps) * sigma_max are numerically zero there; the QR route keeps ~eps.
RCOND_GRAM = 1e-7
RCOND_QR = 1e-11


def hankel_columns(n_samples: int, n_blocks: int) -> int:
    return n_samples - n_blocks + 1


def data_factor(z: np.ndarray, n_blocks: int, *, factorization: str = "gram",
                chunk_rows: int | None = None, noise_floor: float = 0.0) -> np.ndarray:
    """Square root ``F`` (r x r) of ``H H^T / j`` for the block Hankel matrix of ``z``.

    ``factorization="gram"``: Gram matrix by the sliding lag-product kernel (cost linear
    in N, memory r^2) and its Cholesky factor (symmetric eigen-square-root for singular,
    noise-free data). ``"qr"``: the R factor of the QR of ``H^T`` accumulated chunk by chunk,
    ``R <- qr([R; H_chunk^T])`` (cost ``2 N r^2``, memory ``chunk * r``), then ``F = R^T``.

    ``noise_floor`` (-) > 0 factors ``H H^T / j + diag(noise_floor^2 ms)`` instead, with
    ``ms`` the mean square of each component of ``z`` (repeated per block row): what white
    noise of that relative rms on every signal would add to the Gram matrix in
    expectation, without drawing any.
    """
    n, q = z.shape
    j = hankel_columns(n, n_blocks)
    r = n_blocks * q
    lift = None
    if noise_floor > 0:
        lift = noise_floor ** 2 * np.tile(np.mean(np.asarray(z, float) ** 2, axis=0), n_blocks)
    if factorization == "gram":
        g = hankel_gram(np.ascontiguousarray(z, dtype=np.float64), n_blocks, j) / j
        if lift is not None:
            g[np.diag_indices_from(g)] += lift
        try:
            return np.linalg.cholesky(g)
        except np.linalg.LinAlgError:
            # singular (noise-free or not exciting) data: any square root will do
            lam, v = np.linalg.eigh(g)
            return v * np.sqrt(np.clip(lam, 0.0, None))
    if factorization == "qr":
        from numpy.lib.stride_tricks import sliding_window_view

        rows = chunk_rows or max(8 * r, 16384)
        windows = sliding_window_view(z, (n_blocks, q))[:, 0]  # (n - L + 1, L, q), a view
        rmat = np.zeros((0, r))
        for k0 in range(0, j, rows):
            block = windows[k0:min(k0 + rows, j)].reshape(-1, r)
            rmat = np.linalg.qr(np.vstack([rmat, block]), mode="r")
        if lift is not None:
            rmat = np.linalg.qr(np.vstack([rmat, np.diag(np.sqrt(j * lift))]), mode="r")
        return rmat.T / np.sqrt(j)
    raise ValueError(f"factorization must be 'gram' or 'qr', got {factorization!r}")


def regress(target: np.ndarray, regressor: np.ndarray, rcond: float) -> tuple[np.ndarray,
                                                                               np.ndarray]:
    """Least squares ``target ~ theta @ regressor`` on row representations.

    Returns ``theta`` and the residual representation ``target - theta @ regressor``.
    """
    if regressor.shape[0] == 0:
        return np.zeros((target.shape[0], 0)), target.copy()
    theta = sla.lstsq(regressor.T, target.T, cond=rcond, lapack_driver="gelsd")[0].T
    return theta, target - theta @ regressor


@dataclass
class Layout:
    """Row indices of the block-Hankel data (block s, component c -> row s*q + c)."""

    m: int
    l: int
    p: int
    f: int
    feedthrough: bool = True

    @property
    def q(self) -> int:
        return self.m + self.l

    def rows(self, blocks, which: str) -> np.ndarray:
        comps = {"u": range(self.m), "y": range(self.m, self.q), "z": range(self.q)}[which]
        return np.array([s * self.q + c for s in blocks for c in comps], dtype=np.int64)


@dataclass
class Projection:
    """Result of the projection step: what order selection and realisation need."""

    singular_values: np.ndarray
    left: np.ndarray            # left singular vectors of the weighted projection
    w1_inv: np.ndarray | None   # inverse of the left weighting (CVA), None = identity
    obliq: np.ndarray           # O_rep (f*l x r) or the predictor-based equivalent
    extra: dict


def _inv_sqrt_weight(cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(W, W^-1) with W = cov^{-1/2} via a Cholesky factor (triangular solves only)."""
    c = cov + np.eye(cov.shape[0]) * (1e-12 * np.trace(cov) / cov.shape[0])
    low = np.linalg.cholesky(c)
    w = sla.solve_triangular(low, np.eye(cov.shape[0]), lower=True)
    return w, low


def n4sid_projection(fmat: np.ndarray, lay: Layout, weighting: str, rcond: float) -> Projection:
    """Oblique projection ``O = Y_f /_{U_f} W_p`` (eq 3.37) and its weighted SVD (eq 3.38)."""
    p, f = lay.p, lay.f
    wp = lay.rows(range(p), "z")
    uf = lay.rows(range(p, p + f), "u")
    yf = lay.rows(range(p, p + f), "y")
    reg = np.concatenate([uf, wp])
    theta, _ = regress(fmat[yf], fmat[reg], rcond)
    theta_w = theta[:, uf.size:]
    obliq = theta_w @ fmat[wp]
    w1_inv = None
    if weighting == "n4sid":
        weighted = obliq
    else:
        _, obliq_perp = regress(obliq, fmat[uf], rcond)       # O Pi_{Uf-perp}
        weighted = obliq_perp
        if weighting == "cva":
            _, yf_perp = regress(fmat[yf], fmat[uf], rcond)   # Y_f Pi_{Uf-perp}
            w1, w1_inv = _inv_sqrt_weight(yf_perp @ yf_perp.T)
            weighted = w1 @ obliq_perp
        elif weighting != "moesp":
            raise ValueError(f"weighting must be 'n4sid', 'moesp' or 'cva', got {weighting!r}")
    u_svd, s, _ = np.linalg.svd(weighted, full_matrices=False)
    return Projection(s, u_svd, w1_inv, obliq, {"theta_w": theta_w})


def n4sid_realize(fmat: np.ndarray, lay: Layout, proj: Projection, n: int,
                  rcond: float) -> dict:
    """States from the observability matrix and A, B, C, D by least squares (eqs 3.53-3.57)."""
    p, f, l = lay.p, lay.f, lay.l
    gam = proj.left[:, :n] * np.sqrt(proj.singular_values[:n])
    if proj.w1_inv is not None:
        gam = proj.w1_inv @ gam
    x_i = sla.lstsq(gam, proj.obliq, cond=rcond)[0]                   # eq 3.55
    # shifted projection O_{i+1} = Y_f^- /_{U_f^-} W_p^+ (eq 3.51)
    wp1 = lay.rows(range(p + 1), "z")
    uf1 = lay.rows(range(p + 1, p + f), "u")
    yf1 = lay.rows(range(p + 1, p + f), "y")
    theta1, _ = regress(fmat[yf1], fmat[np.concatenate([uf1, wp1])], rcond)
    obliq1 = theta1[:, uf1.size:] @ fmat[wp1]
    x_i1 = sla.lstsq(gam[:-l], obliq1, cond=rcond)[0]                  # eq 3.56
    u_i = fmat[lay.rows([p], "u")]
    y_i = fmat[lay.rows([p], "y")]
    if lay.feedthrough:
        theta, resid = regress(np.vstack([x_i1, y_i]), np.vstack([x_i, u_i]), rcond)  # eq 3.57
    else:
        # D = 0: y_i regressed on x_i alone, so u_i's correlation with the current noise
        # (instantaneous feedback) cannot leak into C
        th_x, res_x = regress(x_i1, np.vstack([x_i, u_i]), rcond)
        th_y, res_y = regress(y_i, x_i, rcond)
        theta = np.vstack([th_x, np.hstack([th_y, np.zeros((lay.l, lay.m))])])
        resid = np.vstack([res_x, res_y])
    return _split_abcd(theta, resid, n, lay.m, gam)


def _split_abcd(theta, resid, n, m, gam) -> dict:
    cov = resid @ resid.T
    return {
        "A": theta[:n, :n], "B": theta[:n, n:n + m],
        "C": theta[n:, :n], "D": theta[n:, n:n + m],
        "Q": cov[:n, :n], "S": cov[:n, n:], "R": cov[n:, n:],
        "gamma": gam,
    }


def pbsid_projection(fmat: np.ndarray, lay: Layout, weighting: str,
                     rcond: float) -> Projection:
    """Predictor-based (PBSID-opt) estimate of ``Gamma_f K_p Z_p`` by row-wise regressions.

    For each future lag t, ``y_{k+t}`` is regressed on the past ``z_{k-p..k-1}``, the
    intermediate ``z_{k..k+t-1}`` and ``u_{k+t}``; the coefficients of the past are the
    block row ``C Abar^t K_p`` of the predictor (``Abar = A - K C``), which does not
    require future inputs to be uncorrelated with past noise, so feedback does not bias it.
    """
    p, f, q, m = lay.p, lay.f, lay.q, lay.m
    past = lay.rows(range(p), "z")
    # In the natural row order (block by block, inputs before outputs) the regressors of
    # y_{k+t} are exactly the rows before it, so one LQ factorisation F = L Q' gives all f
    # regressions: the coefficients on the leading s rows are L[i, :s] @ inv(L)[:s, :s].
    low = np.linalg.qr(fmat.T, mode="r").T
    d = np.abs(np.diag(low))
    tiny = rcond * d.max()
    low = low.copy()
    # rank-deficient (noise-free) data: lift vanishing pivots, i.e. minimum-norm-like
    # regression on the independent rows instead of dividing by ~0
    idx = np.flatnonzero(d < tiny)
    low[idx, idx] = tiny
    winv = sla.solve_triangular(low, np.eye(low.shape[0]), lower=True)
    rows = []
    resid = []
    for t in range(f):
        yrows = lay.rows([p + t], "y")
        s_t = (p + t) * q + (m if lay.feedthrough else 0)
        theta = low[yrows, :s_t] @ winv[:s_t, :s_t]
        rows.append(theta[:, :past.size])
        resid.append(fmat[yrows] - theta @ fmat[:s_t])
    mmat = np.vstack(rows)                   # Gamma_f K_p  (f*l x p*q)
    obliq = mmat @ fmat[past]
    w1_inv = None
    weighted = obliq
    if weighting == "cva":
        # left weight by the inverse square root of the future prediction-error
        # covariance, so the singular values read as signal-to-noise ratios
        ef = np.vstack(resid)
        w1, w1_inv = _inv_sqrt_weight(ef @ ef.T)
        weighted = w1 @ obliq
    u_svd, s, _ = np.linalg.svd(weighted, full_matrices=False)
    return Projection(s, u_svd, w1_inv, obliq, {"M": mmat})


def pbsid_realize(fmat: np.ndarray, lay: Layout, proj: Projection, n: int,
                  rcond: float) -> dict:
    """States ``X = Gamma^+ Gamma K_p Z_p`` at k and k+1, then C, D and A, B, K by LS."""
    p, m = lay.p, lay.m
    gam = proj.left[:, :n] * np.sqrt(proj.singular_values[:n])
    if proj.w1_inv is not None:
        gam = proj.w1_inv @ gam
    tmap = sla.lstsq(gam, proj.extra["M"], cond=rcond)[0]    # past data -> state
    x_k = tmap @ fmat[lay.rows(range(p), "z")]
    x_k1 = tmap @ fmat[lay.rows(range(1, p + 1), "z")]
    u_k = fmat[lay.rows([p], "u")]
    y_k = fmat[lay.rows([p], "y")]
    if lay.feedthrough:
        theta_cd, e_k = regress(y_k, np.vstack([x_k, u_k]), rcond)
    else:
        theta_cd, e_k = regress(y_k, x_k, rcond)
        theta_cd = np.hstack([theta_cd, np.zeros((lay.l, m))])
    theta_abk, w_res = regress(x_k1, np.vstack([x_k, u_k, e_k]), rcond)
    out = {
        "A": theta_abk[:, :n], "B": theta_abk[:, n:n + m], "K": theta_abk[:, n + m:],
        "C": theta_cd[:, :n], "D": theta_cd[:, n:n + m],
        "R": e_k @ e_k.T, "gamma": gam,
        "state_residual_cov": w_res @ w_res.T,
    }
    rho_w = x_k1 - out["A"] @ x_k - out["B"] @ u_k
    out["Q"] = rho_w @ rho_w.T
    out["S"] = rho_w @ e_k.T
    return out
