"""Numba kernels of towerwind.sysid against plain NumPy twins."""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.sysid import _core
from towerwind.sysid._kernels import hankel_gram, predict_one_step, simulate_state_space


def _hankel(z: np.ndarray, n_blocks: int) -> np.ndarray:
    """Explicit block-Hankel matrix: block row s holds z[s:s+j].T."""
    j = z.shape[0] - n_blocks + 1
    return np.vstack([z[s:s + j].T for s in range(n_blocks)])


def _simulate_twin(a, b, c, d, u, x0):
    x = x0.copy()
    ys, xs = [], [x.copy()]
    for uk in u:
        ys.append(c @ x + d @ uk)
        x = a @ x + b @ uk
        xs.append(x.copy())
    return np.array(ys), np.array(xs)


def _predict_twin(a, b, c, d, k, u, y, x0):
    x = x0.copy()
    out = []
    for uk, yk in zip(u, y, strict=True):
        yh = c @ x + d @ uk
        out.append(yh)
        x = a @ x + b @ uk + k @ (yk - yh)
    return np.array(out)


@pytest.mark.parametrize(("q", "n_blocks"), [(1, 1), (2, 5), (3, 7)])
def test_hankel_gram_matches_explicit(q, n_blocks):
    z = np.random.default_rng(q).standard_normal((57, q))
    h = _hankel(z, n_blocks)
    g = hankel_gram(z, n_blocks, h.shape[1])
    np.testing.assert_allclose(g, h @ h.T, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("factorization", ["gram", "qr"])
def test_data_factor_is_square_root_of_scaled_gram(factorization):
    z = np.random.default_rng(3).standard_normal((400, 2))
    h = _hankel(z, 6)
    f = _core.data_factor(z, 6, factorization=factorization, chunk_rows=50)
    np.testing.assert_allclose(f @ f.T, h @ h.T / h.shape[1], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("factorization", ["gram", "qr"])
def test_data_factor_noise_floor_is_the_expected_gram_of_added_white_noise(factorization):
    # E[(H + N)(H + N)^T] / j = H H^T / j + diag(sigma^2) for white N of rms sigma per
    # signal: the floor is that expectation, relative to each signal's mean square
    rng = np.random.default_rng(4)
    z = rng.standard_normal((3000, 2)) * [2.0, 0.01]
    h = _hankel(z, 5)
    f = _core.data_factor(z, 5, factorization=factorization, chunk_rows=400,
                          noise_floor=0.1)
    lift = np.tile(0.1 ** 2 * np.mean(z ** 2, axis=0), 5)
    np.testing.assert_allclose(f @ f.T, h @ h.T / h.shape[1] + np.diag(lift), rtol=1e-10,
                               atol=1e-14)
    # and a drawn noise of that rms gives the same Gram matrix up to sampling error
    noisy = z + rng.standard_normal(z.shape) * 0.1 * np.sqrt(np.mean(z ** 2, axis=0))
    hn = _hankel(noisy, 5)
    d = np.diag(hn @ hn.T / hn.shape[1]) - np.diag(f @ f.T)
    assert np.all(np.abs(d) < 0.05 * np.diag(f @ f.T))


def test_data_factor_singular_data_uses_eigen_root():
    # a constant column makes the Gram matrix singular: Cholesky fails, eigh must take over
    z = np.column_stack([np.ones(100), np.random.default_rng(0).standard_normal(100)])
    h = _hankel(z, 4)
    f = _core.data_factor(z, 4)
    np.testing.assert_allclose(f @ f.T, h @ h.T / h.shape[1], atol=1e-10)


def test_simulate_and_predict_match_twins():
    rng = np.random.default_rng(5)
    n, m, l_out, nt = 3, 2, 2, 40
    a = 0.5 * rng.standard_normal((n, n))
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((l_out, n))
    d = rng.standard_normal((l_out, m))
    k = 0.1 * rng.standard_normal((n, l_out))
    u = rng.standard_normal((nt, m))
    y = rng.standard_normal((nt, l_out))
    x0 = rng.standard_normal(n)
    ys, xs = simulate_state_space(a, b, c, d, u, x0)
    ys2, xs2 = _simulate_twin(a, b, c, d, u, x0)
    np.testing.assert_allclose(ys, ys2, rtol=1e-12)
    np.testing.assert_allclose(xs, xs2, rtol=1e-12)
    yh, _ = predict_one_step(a, b, c, d, k, u, y, x0)
    np.testing.assert_allclose(yh, _predict_twin(a, b, c, d, k, u, y, x0), rtol=1e-12)


def test_regress_least_squares_on_rows():
    rng = np.random.default_rng(2)
    f = rng.standard_normal((5, 5))
    theta, res = _core.regress(f[3:], f[:3], 1e-12)
    # the residual is orthogonal to the regressors
    np.testing.assert_allclose(res @ f[:3].T, 0.0, atol=1e-12)
    np.testing.assert_allclose(theta @ f[:3] + res, f[3:], atol=1e-12)
