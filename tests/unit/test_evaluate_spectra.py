"""Spectra and turbine frequencies of towerwind.evaluate against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.evaluate import power_spectral_density, signal_spectra, turbine_frequencies
from towerwind.exceptions import InputDataError


@pytest.mark.parametrize("f0", [0.2, 0.6, 1.2])
def test_a_sine_shows_its_peak_at_its_frequency(f0):
    dt = 0.01
    t = np.arange(60000) * dt
    rng = np.random.default_rng(1)
    p = power_spectral_density(np.sin(2 * np.pi * f0 * t) + 0.1 * rng.standard_normal(t.size), dt)
    assert float(p.frequency[int(np.argmax(p.values))]) == pytest.approx(f0, abs=0.01)


def test_psd_integrates_to_the_variance():
    dt = 0.05
    x = 2.0 + 1.7 * np.random.default_rng(2).standard_normal(40000)
    p = power_spectral_density(x, dt)
    df = float(p.frequency[1] - p.frequency[0])
    assert float(p.sum()) * df == pytest.approx(1.7**2, rel=0.03)
    assert df == pytest.approx(0.01)  # default 100-s segments


def test_psd_uses_the_longest_finite_stretch():
    dt = 0.05
    t = np.arange(20000) * dt
    x = np.sin(2 * np.pi * 0.5 * t)
    x[:5000] = np.nan
    p = power_spectral_density(x, dt)
    assert float(p.frequency[int(np.argmax(p.values))]) == pytest.approx(0.5, abs=0.01)


def test_signal_spectra_share_one_grid_and_reject_bad_input():
    dt = 0.05
    rng = np.random.default_rng(3)
    ds = signal_spectra({"a": rng.standard_normal(8000), "b": rng.standard_normal(8000)}, dt)
    assert set(ds.data_vars) == {"a", "b"} and ds["a"].dims == ("frequency",)
    with pytest.raises(InputDataError, match="no signal"):
        signal_spectra({}, dt)
    with pytest.raises(InputDataError, match="nperseg"):
        power_spectral_density(np.zeros(100), dt, nperseg=4)


def test_turbine_frequencies():
    f = turbine_frequencies(12.1, tower_fa_hz=0.342, blade_hz=0.7)
    assert f["1P"] == pytest.approx(12.1 / 60)
    assert f["3P"] == pytest.approx(3 * 12.1 / 60)
    assert f["tower FA"] == 0.342 and f["blade"] == 0.7
    assert turbine_frequencies(20.0, n_blades=2)["2P"] == pytest.approx(40.0 / 60)
    assert turbine_frequencies() == {}
    with pytest.raises(InputDataError, match="rotor_speed_rpm"):
        turbine_frequencies(-1.0)
    with pytest.raises(InputDataError, match="n_blades"):
        turbine_frequencies(10.0, n_blades=2.5)
