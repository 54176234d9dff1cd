"""Metrics of towerwind.evaluate against analytic cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from towerwind.evaluate import (
    COHERENCE_BANDS_HZ,
    ERROR_BANDS_HZ,
    band_coherence,
    band_error_rms,
    bias,
    coherence_spectrum,
    correlation,
    lag_seconds,
    mean_comparison,
    rmse,
    thrust_mean_abs_error_percent,
    thrust_metrics,
    transfer_function_estimate,
    wind_metrics,
)
from towerwind.exceptions import InputDataError


def _lowpass_noise(n, dt, f_cut, rng):
    """Gaussian noise with a flat spectrum below f_cut (Hz) and none above (unit variance)."""
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[np.fft.rfftfreq(n, dt) > f_cut] = 0.0
    x = np.fft.irfft(spec, n)
    return x / x.std()


def _delayed(x, dt, delay_s):
    """x delayed by delay_s (any fraction of a sample), exactly, as a periodic signal."""
    n = x.size
    f = np.fft.rfftfreq(n, dt)
    return np.fft.irfft(np.fft.rfft(x) * np.exp(-2j * np.pi * f * delay_s), n)


# --- thrust error (thesis Table 5.2) ------------------------------------------------------


def test_thrust_error_of_a_scaled_estimate_is_the_scale_error():
    true = 4.0e5 + 1.0e5 * np.sin(np.linspace(0, 20, 1000))
    assert thrust_mean_abs_error_percent(1.138 * true, true) == pytest.approx(13.8)


def test_thrust_error_is_ratio_of_means_not_mean_of_ratios():
    true = np.array([100.0, 300.0])
    est = np.array([110.0, 290.0])
    # mean|e| = 10, mean|F| = 200 -> 5 %; the mean of ratios would be 6.67 %.
    assert thrust_mean_abs_error_percent(est, true) == pytest.approx(5.0)


def test_thrust_error_ignores_nan_pairs():
    true = np.array([100.0, np.nan, 100.0, 100.0])
    est = np.array([90.0, 100.0, 110.0, np.nan])
    assert thrust_mean_abs_error_percent(est, true) == pytest.approx(10.0)


def test_thrust_error_rejects_zero_truth_and_too_few_samples():
    with pytest.raises(InputDataError, match="zero"):
        thrust_mean_abs_error_percent([1.0, 2.0], [0.0, 0.0])
    with pytest.raises(InputDataError, match="valid"):
        thrust_mean_abs_error_percent([1.0, np.nan], [1.0, 1.0])


def test_thrust_metrics_keys_and_values():
    rng = np.random.default_rng(3)
    true = 4.7e5 + 1.0e5 * rng.standard_normal(5000)
    m = thrust_metrics(1.05 * true, true)
    assert set(m) == {"thrust_mean_abs_error_percent", "thrust_rmse_N", "thrust_bias_percent"}
    assert m["thrust_bias_percent"] == pytest.approx(5.0 * np.mean(true) / np.mean(np.abs(true)))
    assert m["thrust_rmse_N"] == pytest.approx(0.05 * np.sqrt(np.mean(true**2)))
    assert m["thrust_mean_abs_error_percent"] == pytest.approx(5.0)


# --- rmse, bias, correlation ----------------------------------------------------------------


def test_rmse_and_bias_of_a_constant_offset():
    true = np.linspace(5.0, 20.0, 101)
    assert rmse(true - 0.7, true) == pytest.approx(0.7)
    assert bias(true - 0.7, true) == pytest.approx(-0.7)


def test_rmse_of_a_sine_error_is_amplitude_over_root_two():
    t = np.arange(10000) * 0.01
    true = 12.0 + np.cos(0.3 * t)
    err = 0.5 * np.sin(2 * np.pi * 1.0 * t)  # exactly 100 periods
    assert rmse(true + err, true) == pytest.approx(0.5 / math.sqrt(2), rel=1e-9)
    assert bias(true + err, true) == pytest.approx(0.0, abs=1e-12)


def test_correlation_of_affine_maps_is_plus_minus_one():
    x = np.random.default_rng(0).standard_normal(500)
    assert correlation(3.0 * x + 7.0, x) == pytest.approx(1.0)
    assert correlation(-0.5 * x, x) == pytest.approx(-1.0)


def test_correlation_with_independent_noise_matches_theory():
    rng = np.random.default_rng(11)
    n, sigma = 200_000, 0.75
    s = rng.standard_normal(n)
    rho = correlation(s + sigma * rng.standard_normal(n), s)
    assert rho == pytest.approx(1.0 / math.sqrt(1.0 + sigma**2), abs=4.0 / math.sqrt(n))


def test_correlation_errors():
    with pytest.raises(InputDataError, match="constant"):
        correlation(np.ones(10), np.arange(10.0))
    with pytest.raises(InputDataError, match="samples"):
        correlation(np.arange(10.0), np.arange(9.0))
    with pytest.raises(InputDataError, match="1-D"):
        correlation(np.ones((3, 3)), np.ones((3, 3)))
    with pytest.raises(InputDataError, match="valid"):
        correlation([1.0, 2.0, np.nan], [1.0, 2.0, 3.0])


def test_unknown_keyword_raises_type_error():
    with pytest.raises(TypeError):
        rmse([1.0, 2.0], [1.0, 2.0], weights=[1, 1])
    with pytest.raises(TypeError):
        lag_seconds([1.0] * 20, [1.0] * 20, 0.1, max_lag=3)


# --- lag --------------------------------------------------------------------------------------


@pytest.mark.parametrize("delay_samples", [7, -12, 0])
def test_lag_of_an_integer_delay(delay_samples):
    dt = 0.05
    x = _lowpass_noise(8192, dt, 1.0, np.random.default_rng(5))
    est = np.roll(x, delay_samples)  # est[n] = x[n - d]: late by d samples when d > 0
    assert lag_seconds(est, x, dt) == pytest.approx(delay_samples * dt, abs=0.01 * dt)


def test_lag_of_a_fractional_delay_uses_subsample_refinement():
    dt = 0.1
    x = _lowpass_noise(16384, dt, 0.8, np.random.default_rng(6))
    delay = 0.537  # 5.37 samples
    lag = lag_seconds(_delayed(x, dt, delay), x, dt)
    assert lag == pytest.approx(delay, abs=0.1 * dt)
    assert abs(lag - round(delay / dt) * dt) > 0.02  # really refined, not the integer lag


def test_lag_survives_noise_and_a_nan_warm_up():
    dt = 0.01
    rng = np.random.default_rng(8)
    x = _lowpass_noise(60000, dt, 0.5, rng)
    est = _delayed(x, dt, 0.8) + 0.5 * rng.standard_normal(x.size)
    est[:3000] = np.nan
    assert lag_seconds(est, x, dt) == pytest.approx(0.8, abs=0.02)


def test_lag_beyond_the_search_window_is_nan():
    dt = 0.1
    # AR(1) noise (20-s correlation time): its correlation falls monotonically away
    # from the true lag, so inside a window that excludes it the maximum is on the edge.
    a = math.exp(-dt / 20.0)
    x = scipy.signal.lfilter([1.0], [1.0, -a], np.random.default_rng(9).standard_normal(20000))
    assert math.isnan(lag_seconds(np.roll(x, 80), x, dt, max_lag_s=5.0))
    assert lag_seconds(np.roll(x, 80), x, dt, max_lag_s=10.0) == pytest.approx(8.0, abs=0.01)


def test_lag_errors():
    x = np.random.default_rng(0).standard_normal(100)
    with pytest.raises(InputDataError, match="dt"):
        lag_seconds(x, x, 0.0)
    with pytest.raises(InputDataError, match="shorter than one sample"):
        lag_seconds(x, x, 0.1, max_lag_s=0.01)
    with pytest.raises(InputDataError, match="gap-free"):
        lag_seconds(x[:10], x[:10], 0.1)
    with pytest.raises(InputDataError, match="constant"):
        lag_seconds(np.ones(100), x, 0.1)


# --- coherence and transfer function ------------------------------------------------------


@pytest.mark.parametrize("sigma", [0.5, 1.0, 2.0])
def test_band_coherence_of_signal_plus_independent_noise(sigma):
    rng = np.random.default_rng(21)
    dt, n = 0.05, 120_000
    x = rng.standard_normal(n)
    est = x + sigma * rng.standard_normal(n)
    expected = 1.0 / (1.0 + sigma**2)  # white signal and noise: same at every frequency
    for lo, hi in COHERENCE_BANDS_HZ.values():
        assert band_coherence(est, x, dt, lo, hi) == pytest.approx(expected, abs=0.03)


def test_band_coherence_separates_bands_with_band_limited_noise():
    rng = np.random.default_rng(22)
    dt, n = 0.05, 120_000
    x = rng.standard_normal(n)
    # Noise only above 0.15 Hz, of 3x the signal's spectral level there.
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[np.fft.rfftfreq(n, dt) < 0.15] = 0.0
    noise = np.fft.irfft(spec, n) * math.sqrt(3.0)
    est = x + noise
    low = band_coherence(est, x, dt, 0.02, 0.1)
    high = band_coherence(est, x, dt, 0.2, 0.5)
    assert low > 0.97
    assert high == pytest.approx(0.25, abs=0.03)


def test_band_coherence_of_independent_signals_is_small():
    rng = np.random.default_rng(23)
    dt, n = 0.05, 120_000
    c = band_coherence(rng.standard_normal(n), rng.standard_normal(n), dt, 0.1, 0.5)
    assert c < 0.05


def test_band_coherence_errors():
    x = np.random.default_rng(0).standard_normal(4000)
    with pytest.raises(InputDataError, match="Nyquist"):
        band_coherence(x, x, 0.5, 0.1, 2.0)
    with pytest.raises(InputDataError, match="must exceed"):
        band_coherence(x, x, 0.05, 0.5, 0.1)
    with pytest.raises(InputDataError, match="no Welch bin"):
        band_coherence(x, x, 0.05, 0.021, 0.022, nperseg=64)
    with pytest.raises(InputDataError, match="nperseg"):
        band_coherence(x, x, 0.05, 0.1, 0.5, nperseg=10**6)


# --- error by frequency band -------------------------------------------------------------


def test_band_error_puts_each_sine_in_its_band_and_splits_the_variance():
    dt = 0.01
    t = np.arange(0.0, 660.0, dt)
    rng = np.random.default_rng(31)
    # one tone per default band (amplitude a -> rms a / sqrt 2), plus a little white noise
    tones = {"0-0.02": (0.4, 0.005), "0.02-0.1": (0.3, 0.05), "0.1-0.5": (0.2, 0.3),
             "0.5-1": (0.1, 0.7), "1-nyquist": (0.05, 3.0)}
    err = sum(a * np.sin(2 * np.pi * f * t + f) for a, f in tones.values())
    err = err + 0.005 * rng.standard_normal(t.size)
    true = 12.0 + np.sin(2 * np.pi * 0.01 * t)
    r = band_error_rms(true + err + 0.3, true, dt)  # the +0.3 bias is in no band
    assert list(r) == [*tones, "total"]
    for key, (a, _) in tones.items():
        assert r[key] == pytest.approx(a / math.sqrt(2.0), rel=0.03, abs=2e-3), key
    assert r["total"] == pytest.approx(np.std(err), rel=1e-9)
    # Parseval: the bands tile the spectrum, so their variances add up to the total
    assert math.fsum(v * v for k, v in r.items() if k != "total") == pytest.approx(
        r["total"] ** 2, rel=1e-9)


def test_band_error_of_white_noise_is_proportional_to_bandwidth():
    rng = np.random.default_rng(32)
    dt, n = 0.05, 200_000
    x = rng.standard_normal(n)
    r = band_error_rms(x, np.zeros(n), dt, bands=[(0.1, 0.5), (2.0, 4.0), (5.0, None)])
    nyq = 0.5 / dt
    for key, width in (("0.1-0.5", 0.4), ("2-4", 2.0), ("5-nyquist", nyq - 5.0)):
        assert r[key] == pytest.approx(math.sqrt(width / nyq), rel=0.05), key


def test_band_error_default_bands_tile_the_spectrum():
    assert ERROR_BANDS_HZ[0][0] == 0.0 and ERROR_BANDS_HZ[-1][1] is None
    for (_, hi), (lo, _) in zip(ERROR_BANDS_HZ[:-1], ERROR_BANDS_HZ[1:], strict=True):
        assert hi == lo


def test_band_error_errors():
    x = np.random.default_rng(0).standard_normal(4000)
    with pytest.raises(InputDataError, match="Nyquist"):
        band_error_rms(x, 0 * x, 0.5, bands=[(0.1, 2.0)])
    with pytest.raises(InputDataError, match="without overlap"):
        band_error_rms(x, 0 * x, 0.05, bands=[(0.1, 0.5), (0.3, 0.8)])
    with pytest.raises(InputDataError, match="without overlap"):
        band_error_rms(x, 0 * x, 0.05, bands=[(0.5, 0.1)])
    with pytest.raises(InputDataError, match="pairs"):
        band_error_rms(x, 0 * x, 0.05, bands=[0.1, 0.5])
    with pytest.raises(InputDataError, match="no bands"):
        band_error_rms(x, 0 * x, 0.05, bands=[])
    with pytest.raises(InputDataError, match="no frequency bin"):
        band_error_rms(x, 0 * x, 0.05, bands=[(0.021, 0.022)])
    y = x.copy()
    y[:3990] = np.nan
    with pytest.raises(InputDataError):
        band_error_rms(y, 0 * x, 0.05)


def test_coherence_spectrum_default_resolution_is_0p01_hz():
    x = np.random.default_rng(1).standard_normal(60000)
    c = coherence_spectrum(x, x, 0.01)
    assert float(c.frequency[1] - c.frequency[0]) == pytest.approx(0.01)
    assert np.allclose(c.values[1:], 1.0)


def test_coherence_does_not_depend_on_float_noise_in_dt():
    # a sample time read back from float time stamps (median of np.diff) is 0.01 - 1e-14:
    # it must give the same segments, so the same band coherence, as 0.01 exactly
    rng = np.random.default_rng(4)
    n = 60001
    x = rng.normal(size=n)
    y = scipy.signal.lfilter([0.2], [1, -0.8], x) + rng.normal(size=n)
    dt = float(np.median(np.diff(np.arange(n) * 0.01 + 60.0)))
    assert dt != 0.01
    a = band_coherence(x, y, 0.01, 0.1, 0.5)
    b = band_coherence(x, y, dt, 0.1, 0.5)
    assert a == pytest.approx(b, abs=1e-12)
    assert coherence_spectrum(x, y, dt).attrs["nperseg"] == 10000


def test_transfer_function_of_a_scaled_delay():
    rng = np.random.default_rng(31)
    dt, n, gain, delay = 0.05, 2**16, 0.8, 0.2
    x = rng.standard_normal(n)
    tf = transfer_function_estimate(gain * _delayed(x, dt, delay), x, dt)
    band = (tf.frequency > 0.02) & (tf.frequency < 2.0)
    f = tf.frequency.values[band]
    assert np.allclose(tf.gain.values[band], gain, rtol=0.01)
    assert np.allclose(tf.phase.values[band], -2 * np.pi * f * delay, atol=0.02)
    assert np.all(tf.coherence.values[band] > 0.99)


def test_transfer_function_gain_is_not_biased_by_output_noise():
    rng = np.random.default_rng(32)
    dt, n = 0.05, 2**17
    x = rng.standard_normal(n)
    tf = transfer_function_estimate(x + rng.standard_normal(n), x, dt)
    band = (tf.frequency > 0.05) & (tf.frequency < 5.0)
    assert float(tf.gain[band].mean()) == pytest.approx(1.0, abs=0.02)
    assert float(tf.coherence[band].mean()) == pytest.approx(0.5, abs=0.03)


# --- Table 5.3 and wind_metrics ----------------------------------------------------------------


def test_mean_comparison_entries():
    d = mean_comparison([18.0, 19.08], np.full((4, 3), 18.7), [18.36, np.nan, 18.36])
    assert d["effective_mean_mps"] == pytest.approx(18.54)
    assert d["rotor_plane_mean_mps"] == pytest.approx(18.7)
    assert d["hub_height_mean_mps"] == pytest.approx(18.36)
    assert d["effective_minus_rotor_plane_mps"] == pytest.approx(-0.16)
    assert d["hub_height_minus_rotor_plane_mps"] == pytest.approx(-0.34)
    no_field = mean_comparison([1.0], None, [2.0])
    assert math.isnan(no_field["rotor_plane_mean_mps"])
    with pytest.raises(InputDataError, match="effective"):
        mean_comparison([np.nan], None, [1.0])


def test_wind_metrics_of_an_offset_delayed_estimate():
    dt = 0.05
    rng = np.random.default_rng(41)
    true = 14.0 + 1.5 * _lowpass_noise(24000, dt, 1.0, rng)
    est = _delayed(true - 14.0, dt, 0.4) + 14.3
    m = wind_metrics(est, true, dt)
    assert list(m) == ["wind_rmse_mps", "wind_bias_mps", "wind_correlation", "wind_lag_s",
                       "coherence_low", "coherence_mid"]
    assert m["wind_bias_mps"] == pytest.approx(0.3, abs=1e-9)
    assert m["wind_lag_s"] == pytest.approx(0.4, abs=0.005)
    # A pure delay keeps the coherence at 1 (it is a phase, not noise).
    assert m["coherence_low"] > 0.99 and m["coherence_mid"] > 0.98
    assert m["wind_correlation"] < 1.0
    assert m["wind_rmse_mps"] > 0.3


def test_wind_metrics_short_record_option():
    """A record too short for the 0.02-0.1 Hz band raises by default, gives NaN on request."""
    import math

    from towerwind.evaluate.metrics import wind_metrics
    from towerwind.exceptions import InputDataError

    rng = np.random.default_rng(3)
    true = 15 + np.cumsum(rng.normal(0, 0.05, 2000))
    est = true + rng.normal(0, 0.1, true.size)
    with pytest.raises(InputDataError):
        wind_metrics(est, true, 0.01)
    m = wind_metrics(est, true, 0.01, short_record="nan")
    assert math.isnan(m["coherence_low"]) and 0 < m["coherence_mid"] <= 1
    assert m["wind_rmse_mps"] == pytest.approx(0.1, rel=0.1)


def test_wind_metrics_of_a_steady_reference_keep_the_level_errors():
    # a steady-inflow record: the anemometer is constant; its offset is still measurable
    t = np.arange(20_000) * 0.01
    est = 11.0 + 0.3 + 0.05 * np.sin(2 * np.pi * 0.2 * t)
    with pytest.warns(UserWarning, match="reference wind is constant"):
        m = wind_metrics(est, np.full(t.size, 11.0), 0.01)
    assert m["wind_bias_mps"] == pytest.approx(0.3, abs=1e-3)
    assert m["wind_rmse_mps"] == pytest.approx(math.sqrt(0.3**2 + 0.05**2 / 2), rel=1e-3)
    for k in ("wind_correlation", "wind_lag_s", "coherence_low", "coherence_mid"):
        assert math.isnan(m[k]), k
