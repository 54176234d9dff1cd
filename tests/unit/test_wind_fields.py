"""generate_field: representation, reproducibility, the Cholesky shortcut, bad input."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from towerwind.exceptions import ConfigurationError
from towerwind.wind import fields, generate_field, grid_coordinates, kaimal_spectrum

BASE = dict(mean_wind_speed=12.0, hub_height=90.0, grid_width=120.0, ny=6, duration=200.0,
            dt=0.25, turbulence_intensity=0.15)


def test_representation():
    ds = generate_field(**BASE, nz=5, grid_height=100.0, seed=11, shear_exponent=0.14)
    assert ds.u.dims == ("time", "y", "z") and ds.u.shape == (800, 6, 5)
    for c in "uvw":
        assert ds[c].dtype == np.float32 and ds[c].attrs["units"] == "m/s"
    np.testing.assert_allclose(ds.y.values, np.linspace(-60.0, 60.0, 6))
    np.testing.assert_allclose(ds.z.values, np.linspace(40.0, 140.0, 5))
    np.testing.assert_allclose(ds.time.values, 0.25 * np.arange(800))
    a = ds.attrs
    assert a["hub_height"] == 90.0 and a["mean_wind_speed"] == 12.0
    assert a["turbulence_intensity"] == pytest.approx(0.15)
    assert a["seed"] == 11 and a["shear_exponent"] == 0.14 and a["periodic"] == 0
    # InflowWind: a non-periodic grid starts half a grid width upstream.
    assert a["time_offset_s"] == pytest.approx(-60.0 / 12.0)
    assert ds.time.attrs["units"] == "s" and ds.y.attrs["units"] == "m"
    periodic = generate_field(**BASE, seed=11, periodic=True)
    assert periodic.attrs["time_offset_s"] == 0.0 and periodic.attrs["periodic"] == 1


def test_turbulence_class_sets_ntm_sigma():
    kw = {k: v for k, v in BASE.items() if k != "turbulence_intensity"}
    ds = generate_field(**kw, turbulence_class="A", seed=1)
    assert ds.attrs["sigma_u"] == pytest.approx(0.16 * (0.75 * 12.0 + 5.6))
    assert ds.attrs["turbulence_class"] == "A"


def test_reproducible_by_seed_and_independent_of_chunking():
    a = generate_field(**BASE, seed=5)
    b = generate_field(**BASE, seed=5, frequency_chunk=7)
    c = generate_field(**BASE, seed=6)
    for comp in "uvw":
        np.testing.assert_allclose(a[comp].values, b[comp].values, atol=1e-5)
        assert not np.allclose(a[comp].values, c[comp].values)


def test_unseeded_call_records_its_seed():
    a = generate_field(**BASE)
    b = generate_field(**BASE, seed=a.attrs["seed"])
    np.testing.assert_array_equal(a.u.values, b.u.values)


def test_identity_shortcut_changes_the_field_less_than_its_tolerance():
    # Where the shortcut applies every off-diagonal coherence is < tolerance, so the exact
    # Cholesky factor differs from I by O(tolerance) per entry and each Fourier coefficient by at
    # most ~(n - 1) tolerance of its amplitude; by Parseval the same bounds the rms difference.
    tol = 1e-4
    fast = generate_field(**BASE, seed=3, coherence_tolerance=tol, factorization="cholesky")
    full = generate_field(**BASE, seed=3, coherence_tolerance=1e-300, factorization="cholesky")
    nf = 800 // 2 + 1
    assert fast.attrs["n_cholesky"] < nf // 2 and full.attrs["n_cholesky"] == nf
    n = 36
    diff = (fast.u - full.u).values
    assert diff.std() < (n - 1) * tol * fast.attrs["sigma_u"]


@pytest.mark.parametrize(("ny", "nz", "dy", "dz", "decay"),
                         [(6, 6, 24.0, 24.0, 0.05), (5, 3, 10.0, 30.0, 0.05),
                          (2, 2, 20.0, 20.0, 0.01), (16, 16, 9.67, 9.67, 0.02)])
def test_embedding_factor_reproduces_the_coherence_matrix_exactly(ny, nz, dy, dz, decay):
    # The linear map xi -> Z (torus phasors to grid coefficients) must satisfy
    # G G^H = exp(-a R) whenever the embedding eigenvalues are non-negative.
    y = dy * np.arange(ny)
    z = 50.0 + dz * np.arange(nz)
    torus = fields._torus_distances(ny, nz, dy, dz)
    lam = fields._embedding_eigenvalues(np.array([decay]), torus)
    if lam.min() < -1e-10 * lam.max():
        pytest.fail("case chosen with a non-negative embedding")  # guard on the case list
    eye = np.eye(torus.size).reshape(torus.size, *torus.shape)
    sqrt_lam = np.broadcast_to(np.sqrt(np.clip(lam, 0.0, None)), eye.shape)
    g = fields._embedding_apply(sqrt_lam, eye, ny, nz).T  # (n, M^2)
    coh = np.exp(-decay * fields._distance_matrix(y, z))
    np.testing.assert_allclose(g @ g.conj().T, coh, atol=1e-12)


def test_low_frequencies_fall_back_to_cholesky():
    ds = generate_field(**BASE, seed=1)
    nf = 800 // 2 + 1
    a = ds.attrs
    assert a["n_cholesky"] > 0 and a["n_embedding"] > a["n_cholesky"]
    chol = generate_field(**BASE, seed=1, factorization="cholesky")
    assert chol.attrs["n_embedding"] == 0
    # Same set of coherent frequencies either way; the rest use the identity.
    assert a["n_cholesky"] + a["n_embedding"] == chol.attrs["n_cholesky"] < nf


def test_mean_profile_is_power_law():
    # The FFT fluctuation has no zero-frequency term, so over the whole (periodic) record the
    # time mean at every point is exactly the shear profile.
    ds = generate_field(**BASE, seed=8, shear_exponent=0.2)
    expected = 12.0 * (ds.z.values / 90.0) ** 0.2
    np.testing.assert_allclose(ds.u.mean("time").values, np.broadcast_to(expected, (6, 6)),
                               atol=2e-4)
    np.testing.assert_allclose(ds.v.mean("time").values, 0.0, atol=2e-4)


def test_uncorrelated_v_has_exactly_the_discretised_kaimal_variance():
    # v and w: unit phasors without coherence, so each point's variance is the sum over the
    # resolved frequencies of S(f_k) df (Nyquist term dropped).
    ds = generate_field(**BASE, seed=2)
    nt, dt = ds.sizes["time"], 0.25
    f = np.arange(1, nt // 2) / (nt * dt)
    df = 1.0 / (nt * dt)
    for comp, k in (("v", 1), ("w", 2)):
        sigma = ds.attrs[f"sigma_{comp}"]
        length = ds.attrs["length_scale_u"] * (2.7, 0.66)[k - 1] / 8.1
        expected = np.sum(kaimal_spectrum(f, sigma, length, 12.0)) * df
        np.testing.assert_allclose(ds[comp].var("time").values, expected, rtol=2e-5)


def test_grid_coordinates_below_ground():
    with pytest.raises(ConfigurationError, match="below ground"):
        grid_coordinates(50.0, 100.0, 120.0, 5, 5)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"turbulence_intensity": -0.1}, "turbulence_intensity"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.1}, "dt"),
        ({"duration": 0.5}, "time steps"),
        ({"duration": -5.0}, "duration"),
        ({"mean_wind_speed": 0.0}, "mean_wind_speed"),
        ({"grid_width": -1.0}, "grid_width"),
        ({"ny": 1}, "ny"),
        ({"ny": 4.5}, "ny"),
        ({"model": "von_karman"}, "model"),
        ({"factorization": "eigen"}, "factorization"),
        ({"seed": -3}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"grid_height": 200.0}, "below ground"),
        ({"coherence_tolerance": 0.0}, "coherence_tolerance"),
        ({"dtype": np.int32}, "dtype"),
        ({"shear_exponent": np.inf}, "shear_exponent"),
    ],
)
def test_bad_input(change, match):
    kw = {**BASE, **change}
    with pytest.raises(ConfigurationError, match=match):
        generate_field(**kw)


def test_unknown_keyword_is_type_error():
    with pytest.raises(TypeError):
        generate_field(**BASE, turbulence_model="IECKAI")


def test_mann_without_hipersim_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "hipersim", None)
    with pytest.raises(ConfigurationError, match="hipersim"):
        generate_field(**BASE, model="mann", seed=1)


def test_mann_field_via_hipersim():
    kw = dict(mean_wind_speed=10.0, hub_height=90.0, grid_width=64.0, ny=5, duration=409.6,
              dt=0.2, turbulence_intensity=0.12, shear_exponent=0.0)
    stds = []
    for seed in range(4):
        ds = generate_field(**kw, seed=seed, model="mann")
        assert ds.u.shape == (2048, 5, 5) and ds.attrs["model"] == "mann"
        stds.append([float(ds[c].std("time").mean()) for c in "uvw"])
    su, sv, sw = np.mean(stds, axis=0)
    # IEC Mann (Gamma 3.9) is anisotropic like the Kaimal set: sigma_u > sigma_v > sigma_w.
    assert su > sv > sw
    # hipersim scales the spectrum to the target; 4 short boxes leave ~10 % sampling error.
    assert su / 10.0 == pytest.approx(0.12, rel=0.25)
    assert float(ds.u.mean()) == pytest.approx(10.0, abs=0.5)
