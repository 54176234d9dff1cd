"""Statistics of generated Kaimal fields against the analytic IEC model.

Tolerances come from the method's sampling distribution, not from our outputs: with independent
uniform phases per frequency, the periodogram of point i at f_k is
``S(f_k) |sum_j B_ij exp(i theta_j)|^2`` (``B B^H`` = coherence matrix, ``sum_j |B_ij|^2 = 1``;
``B`` the Cholesky factor or the circulant-embedding factor), whose ratio to ``S(f_k)`` has mean 1
and variance ``1 - sum_j |B_ij|^4 <= 1``, independently across frequencies. An average over
``m`` bins therefore has a standard deviation ``<= 1/sqrt(m)``; for cross-spectra the
complex-Gaussian value ``sqrt((1 + Coh^2) / (2 m))`` bounds it. Tolerances are 4 of those
standard deviations.
"""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.wind import generate_field, iec_coherence, kaimal_spectrum

V_HUB = 14.0


@pytest.fixture(scope="module", params=["auto", "cholesky"])
def rotor_field(request):
    # One hour, 8 x 8 points over a 145 m grid: a coherent factor (Cholesky at the lowest
    # frequencies, else the circulant embedding, or Cholesky throughout) up to ~0.45 Hz and the
    # identity above, so every path is inside the tested 0.01-1 Hz range.
    return generate_field(mean_wind_speed=V_HUB, hub_height=90.0, grid_width=145.0, ny=8,
                          duration=3600.0, dt=0.25, turbulence_intensity=0.16, seed=101,
                          factorization=request.param)


@pytest.fixture(scope="module", params=["auto", "cholesky"])
def long_pair_field(request):
    # Ten hours on a 2 x 2 grid (20 m spacing) for tight coherence estimates.
    return generate_field(mean_wind_speed=10.0, hub_height=90.0, grid_width=20.0, ny=2,
                          duration=36000.0, dt=0.5, turbulence_intensity=0.12, seed=7,
                          factorization=request.param)


def _frequencies(ds):
    nt = ds.sizes["time"]
    dt = float(ds.time[1] - ds.time[0])
    df = 1.0 / (nt * dt)
    return np.arange(nt // 2 + 1) * df, df, nt


def _u_spectrum(ds):
    f, _, _ = _frequencies(ds)
    a = ds.attrs
    return kaimal_spectrum(f, a["sigma_u"], a["length_scale_u"], a["mean_wind_speed"])


def test_realized_turbulence_intensity(rotor_field):
    ds = rotor_field
    f, df, _ = _frequencies(ds)
    s = _u_spectrum(ds)[1:-1]  # resolved: no mean, no Nyquist term
    expected = np.sum(s) * df
    bound = np.sqrt(np.sum((s * df) ** 2))  # std of a point's sample variance (see module doc)
    var = ds.u.var("time").values
    assert abs(var.mean() - expected) < 4.0 * bound
    assert np.all(np.abs(var - expected) < 4.0 * bound)
    # Against the requested TI: the record cannot hold the variance below 1/T (the discretised
    # spectrum holds `expected`), plus sampling error.
    sigma2 = ds.attrs["sigma_u"] ** 2
    ti = np.sqrt(var.mean()) / V_HUB
    assert abs(var.mean() - sigma2) < (sigma2 - expected) + 4.0 * bound
    assert ti == pytest.approx(0.16, rel=0.12)


@pytest.mark.parametrize(("f_lo", "f_hi"), [(0.01, 0.12), (0.12, 0.3), (0.3, 0.6), (0.6, 1.0)])
def test_u_spectrum_matches_kaimal(rotor_field, f_lo, f_hi):
    ds = rotor_field
    f, df, nt = _frequencies(ds)
    u = ds.u.values.reshape(nt, -1).astype(float)
    x = np.fft.rfft(u - u.mean(axis=0), axis=0)
    psd = 2.0 * np.abs(x) ** 2 / (nt**2 * df)  # one-sided periodogram (m^2/s^2/Hz)
    band = (f >= f_lo) & (f < f_hi)
    m = int(band.sum())
    ratio = (psd[band] / _u_spectrum(ds)[band, None]).mean()
    tol = 4.0 / np.sqrt(m)
    assert tol <= 0.21  # bands were chosen with >= ~400 bins
    assert abs(ratio - 1.0) < tol, (ratio, tol)


def test_v_w_variance_ratios(rotor_field):
    ds = rotor_field
    sv = ds.v.std("time").values.mean()
    sw = ds.w.std("time").values.mean()
    su = ds.u.std("time").values.mean()
    # IEC: sigma_2/sigma_1 = 0.8, sigma_3/sigma_1 = 0.5; the record resolves a different fraction
    # of each spectrum (shorter scales lose less below 1/T), hence the discretised expectations.
    f, df, _ = _frequencies(ds)
    a = ds.attrs
    lam = a["length_scale_u"] / 8.1
    ev = np.sqrt(np.sum(kaimal_spectrum(f[1:-1], a["sigma_v"], 2.7 * lam, V_HUB)) * df)
    ew = np.sqrt(np.sum(kaimal_spectrum(f[1:-1], a["sigma_w"], 0.66 * lam, V_HUB)) * df)
    assert sv == pytest.approx(ev, rel=1e-3) and sw == pytest.approx(ew, rel=1e-3)
    assert sv / su == pytest.approx(0.8, rel=0.15)
    assert sw / su == pytest.approx(0.5, rel=0.15)


@pytest.mark.parametrize(("f_lo", "f_hi"),
                         [(0.005, 0.02), (0.02, 0.04), (0.04, 0.07), (0.07, 0.12), (0.12, 0.2)])
def test_u_coherence_matches_iec(long_pair_field, f_lo, f_hi):
    ds = long_pair_field
    f, df, nt = _frequencies(ds)
    x = np.fft.rfft(ds.u.values.reshape(nt, 4).astype(float), axis=0)
    s = _u_spectrum(ds)
    band = (f >= f_lo) & (f < f_hi)
    m = int(band.sum())
    # Points (iy, iz) flattened as iy * 2 + iz: horizontal, vertical and diagonal pairs.
    for i, j, d in ((0, 2, 20.0), (1, 3, 20.0), (0, 1, 20.0), (2, 3, 20.0),
                    (0, 3, 20.0 * np.sqrt(2)), (1, 2, 20.0 * np.sqrt(2))):
        cross = 2.0 * np.real(x[band, i] * np.conj(x[band, j])) / (nt**2 * df)
        est = np.mean(cross / s[band])
        coh = iec_coherence(f[band], d, 10.0, ds.attrs["coherence_scale"])
        tol = 4.0 * np.sqrt((1.0 + np.mean(coh) ** 2) / (2.0 * m))
        assert abs(est - np.mean(coh)) < tol, (i, j, est, np.mean(coh), tol)


@pytest.mark.parametrize("comp", ["v", "w"])
def test_v_w_are_uncorrelated_between_points(long_pair_field, comp):
    ds = long_pair_field
    f, df, nt = _frequencies(ds)
    x = np.fft.rfft(ds[comp].values.reshape(nt, 4).astype(float), axis=0)
    band = (f >= 0.005) & (f < 0.2)
    m = int(band.sum())
    norm = np.sqrt(np.abs(x[band, 0]) ** 2 * np.abs(x[band, 2]) ** 2)
    co = np.mean(np.real(x[band, 0] * np.conj(x[band, 2])) / norm)
    # Mean of cos(phase difference) of independent uniform phases: std 1/sqrt(2 m).
    assert abs(co) < 4.0 / np.sqrt(2.0 * m)
    # ... while u at the same pair is clearly coherent there.
    xu = np.fft.rfft(ds.u.values.reshape(nt, 4).astype(float), axis=0)
    cu = np.mean(np.real(xu[band, 0] * np.conj(xu[band, 2]))
                 / np.sqrt(np.abs(xu[band, 0]) ** 2 * np.abs(xu[band, 2]) ** 2))
    assert cu > 0.1


def test_shear_profile_of_a_long_record(rotor_field):
    # Power law of the mean, checked by a log-log fit of the grid-row means.
    ds = rotor_field
    z = ds.z.values
    mean = ds.u.mean(("time", "y")).values
    slope = np.polyfit(np.log(z / 90.0), np.log(mean / V_HUB), 1)[0]
    assert slope == pytest.approx(0.2, abs=1e-3)
