"""IEC 61400-1 ed. 3 parameters, Kaimal spectra and coherence against the standard's formulas."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from towerwind.exceptions import ConfigurationError
from towerwind.wind import (
    iec_coherence,
    iec_turbulence_parameters,
    kaimal_band_variance,
    kaimal_spectrum,
    ntm_standard_deviation,
)


@pytest.mark.parametrize(("cls", "i_ref"), [("A", 0.16), ("B", 0.14), ("C", 0.12), ("b", 0.14)])
def test_ntm_classes_follow_iec_formula(cls, i_ref):
    v = 14.0
    p = iec_turbulence_parameters(v, 90.0, turbulence_class=cls)
    sigma1 = i_ref * (0.75 * v + 5.6)
    assert p.sigma == pytest.approx((sigma1, 0.8 * sigma1, 0.5 * sigma1))
    assert p.turbulence_intensity == pytest.approx(sigma1 / v)
    assert ntm_standard_deviation(v, i_ref) == pytest.approx(sigma1)


def test_readme_target_intensities():
    # shared/data/openfast/README.md table 3: class B targets 16.1 % at 14 m/s, 14.9 % at 18 m/s,
    # 17.6 % at 11 m/s.
    for v, ti in ((14.0, 0.161), (18.0, 0.149), (11.0, 0.176)):
        p = iec_turbulence_parameters(v, 90.0, turbulence_class="B")
        assert p.turbulence_intensity == pytest.approx(ti, abs=5e-4)


@pytest.mark.parametrize(("z_hub", "lam1"), [(90.0, 42.0), (60.0, 42.0), (40.0, 28.0)])
def test_length_scales(z_hub, lam1):
    p = iec_turbulence_parameters(10.0, z_hub, turbulence_intensity=0.1)
    assert p.length_scale == pytest.approx((8.1 * lam1, 2.7 * lam1, 0.66 * lam1))
    assert p.coherence_scale == pytest.approx(8.1 * lam1)
    assert p.sigma[0] == pytest.approx(1.0)


def test_kaimal_integrates_to_variance():
    sigma, length, v = 1.7, 340.2, 12.0
    total, _ = quad(lambda f: kaimal_spectrum(f, sigma, length, v), 0.0, np.inf, limit=200)
    assert total == pytest.approx(sigma**2, rel=1e-6)
    band, _ = quad(lambda f: kaimal_spectrum(f, sigma, length, v), 0.01, 0.3)
    assert kaimal_band_variance(0.01, 0.3, sigma, length, v) == pytest.approx(band, rel=1e-8)


def test_kaimal_high_frequency_slope_is_minus_five_thirds():
    f = np.array([10.0, 100.0])
    s = kaimal_spectrum(f, 1.0, 340.0, 10.0)
    assert np.log(s[1] / s[0]) / np.log(10.0) == pytest.approx(-5.0 / 3.0, abs=2e-3)


def test_coherence_formula_and_limits():
    v, lc = 11.0, 340.2
    f = np.array([0.0, 0.1, 1.0])
    r = 20.0
    expected = np.exp(-12.0 * np.sqrt((f * r / v) ** 2 + (0.12 * r / lc) ** 2))
    assert iec_coherence(f, r, v, lc) == pytest.approx(expected)
    assert iec_coherence(0.3, 0.0, v, lc) == pytest.approx(1.0)
    assert np.all(np.diff(iec_coherence(0.05, np.array([1.0, 5.0, 50.0]), v, lc)) < 0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"turbulence_intensity": -0.1},
        {"turbulence_intensity": 0.0},
        {"turbulence_intensity": 16.0},
        {"turbulence_class": "D"},
        {},
        {"turbulence_intensity": 0.1, "turbulence_class": "A"},
    ],
)
def test_bad_turbulence_specification(kwargs):
    with pytest.raises(ConfigurationError, match="turbulence"):
        iec_turbulence_parameters(10.0, 90.0, **kwargs)


@pytest.mark.parametrize(("v", "z", "name"), [(0.0, 90.0, "mean_wind_speed"),
                                              (10.0, -1.0, "hub_height"),
                                              (np.nan, 90.0, "mean_wind_speed")])
def test_bad_speed_or_height(v, z, name):
    with pytest.raises(ConfigurationError, match=name):
        iec_turbulence_parameters(v, z, turbulence_class="A")
