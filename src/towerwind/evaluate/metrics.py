"""Metrics of an estimate against its truth: thrust (thesis Table 5.2), wind, lag, coherence.

All functions take 1-D arrays (any array-like) and return plain floats (or an
``xarray.Dataset`` for the frequency responses). Samples where either signal is
not finite are ignored: point-wise metrics drop those pairs, the time-structured
ones (lag, coherence, transfer function) use the longest gap-free stretch. Too
few valid samples raise :class:`~towerwind.exceptions.InputDataError`.
The metric key names are those of ``docs/dev/interfaces.md``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.signal
import xarray as xr

from towerwind.evaluate._checks import (
    as_series,
    contiguous_valid,
    paired_valid,
    positive_scalar,
)
from towerwind.exceptions import InputDataError

__all__ = [
    "COHERENCE_BANDS_HZ",
    "ERROR_BANDS_HZ",
    "band_coherence",
    "band_error_rms",
    "bias",
    "coherence_spectrum",
    "correlation",
    "lag_seconds",
    "mean_comparison",
    "rmse",
    "thrust_mean_abs_error_percent",
    "thrust_metrics",
    "transfer_function_estimate",
    "wind_metrics",
]

#: Frequency bands (Hz) of the ``coherence_low`` and ``coherence_mid`` metrics.
COHERENCE_BANDS_HZ: dict[str, tuple[float, float]] = {
    "coherence_low": (0.02, 0.1),
    "coherence_mid": (0.1, 0.5),
}

#: Frequency bands (Hz) of :func:`band_error_rms`: the coherence bands, the slow part
#: below them (where the mean and the calibration live), the 3P / blade band and the rest
#: up to the Nyquist frequency (``None``). Together they split the error variance.
ERROR_BANDS_HZ: tuple[tuple[float, float | None], ...] = (
    (0.0, 0.02), (0.02, 0.1), (0.1, 0.5), (0.5, 1.0), (1.0, None),
)

# A gap-free stretch shorter than this cannot give a meaningful spectrum or lag.
_MIN_TIME_SERIES = 16


def thrust_mean_abs_error_percent(est, true) -> float:
    """Mean absolute thrust estimation error relative to the mean thrust (thesis Table 5.2).

    .. math:: e = 100 \\, \\frac{\\overline{|\\hat F - F|}}{\\overline{|F|}}

    Thesis Table 5.2 ("Mean value of effective thrust force estimation error":
    13.8 % for test #1, 7.3 % for test #2) reports this error in percent but the
    thesis text gives no formula. This is the reading used throughout towerwind:
    the mean absolute error divided by the mean absolute true thrust (a ratio of
    means, which, unlike the mean of point-wise ratios, stays bounded when the
    thrust passes near zero).

    Parameters
    ----------
    est : array_like of shape (n,) (N)
        Estimated thrust.
    true : array_like of shape (n,) (N)
        True (reference) thrust, e.g. OpenFAST ``RtAeroFxh``.

    Returns
    -------
    float (%)
        The error in percent.

    Raises
    ------
    InputDataError
        Fewer than 2 finite pairs, or the true thrust is zero throughout.

    Examples
    --------
    >>> thrust_mean_abs_error_percent([110.0, 90.0], [100.0, 100.0])
    10.0
    """
    e, t = paired_valid(est, true, min_samples=2, what="thrust_mean_abs_error_percent")
    scale = float(np.mean(np.abs(t)))
    if scale == 0.0:
        raise InputDataError("thrust_mean_abs_error_percent: true thrust is zero throughout")
    return float(100.0 * np.mean(np.abs(e - t)) / scale)


def rmse(est, true) -> float:
    """Root-mean-square error of ``est`` against ``true``.

    Parameters
    ----------
    est, true : array_like of shape (n,) (units of the signal)
        Estimate and truth on the same time grid.

    Returns
    -------
    float (units of the signal)
        ``sqrt(mean((est - true)**2))`` over the finite pairs.

    Raises
    ------
    InputDataError
        Fewer than 2 finite pairs or mismatched lengths.

    Examples
    --------
    >>> rmse([1.0, 3.0], [2.0, 2.0])
    1.0
    """
    e, t = paired_valid(est, true, min_samples=2, what="rmse")
    return float(np.sqrt(np.mean((e - t) ** 2)))


def bias(est, true) -> float:
    """Mean error ``mean(est - true)``: positive when the estimate is too high.

    Parameters
    ----------
    est, true : array_like of shape (n,) (units of the signal)
        Estimate and truth on the same time grid.

    Returns
    -------
    float (units of the signal)
        Mean of ``est - true`` over the finite pairs.

    Raises
    ------
    InputDataError
        Fewer than 2 finite pairs or mismatched lengths.

    Examples
    --------
    >>> bias([11.0, 13.0], [10.0, 12.0])
    1.0
    """
    e, t = paired_valid(est, true, min_samples=2, what="bias")
    return float(np.mean(e - t))


def correlation(est, true) -> float:
    """Pearson correlation coefficient, thesis eq. 5.1: ``Cov(A, B) / (sigma_A sigma_B)``.

    Parameters
    ----------
    est, true : array_like of shape (n,)
        The two signals on the same time grid.

    Returns
    -------
    float (-)
        Correlation in [-1, 1] over the finite pairs.

    Raises
    ------
    InputDataError
        Fewer than 3 finite pairs, mismatched lengths, or a constant signal
        (its correlation is undefined).

    Examples
    --------
    >>> round(correlation([1.0, 2.0, 3.0], [2.0, 4.0, 6.5]), 4)
    0.9979
    """
    e, t = paired_valid(est, true, min_samples=3, what="correlation")
    e = e - e.mean()
    t = t - t.mean()
    se = math.sqrt(float(np.dot(e, e)))
    st = math.sqrt(float(np.dot(t, t)))
    if se == 0.0 or st == 0.0:
        which = "est" if se == 0.0 else "true"
        raise InputDataError(f"correlation: {which} is constant, its correlation is undefined")
    return float(np.clip(np.dot(e, t) / (se * st), -1.0, 1.0))


def lag_seconds(est, true, dt, max_lag_s=5.0) -> float:
    """Time by which ``est`` lags ``true``, from the peak of their cross-correlation.

    The means are removed, the (biased) cross-correlation
    ``c[k] = sum_n est[n + k] true[n]`` is searched for its maximum within
    ``|k| dt <= max_lag_s`` and the peak is refined to a fraction of a sample by a
    parabola through the maximum and its two neighbours.

    Parameters
    ----------
    est, true : array_like of shape (n,)
        The two signals, sampled every ``dt``.
    dt : float (s)
        Sample interval.
    max_lag_s : float (s), optional
        Largest lag searched, either sign (default 5 s).

    Returns
    -------
    float (s)
        The lag, positive when the estimate lags (is late behind) the truth.
        NaN when the maximum lies on the edge of the search window, i.e. the lag
        is not resolved within ``max_lag_s``.

    Raises
    ------
    InputDataError
        Fewer than 16 gap-free samples, a constant signal, or ``dt``/``max_lag_s``
        not positive or shorter than one sample.

    Examples
    --------
    >>> t = np.arange(2000) * 0.1
    >>> truth = np.sin(2 * np.pi * 0.05 * t) + np.sin(2 * np.pi * 0.13 * t)
    >>> late = np.sin(2 * np.pi * 0.05 * (t - 0.7)) + np.sin(2 * np.pi * 0.13 * (t - 0.7))
    >>> round(lag_seconds(late, truth, 0.1), 1)
    0.7
    """
    dt = positive_scalar(dt, "dt")
    max_lag_s = positive_scalar(max_lag_s, "max_lag_s")
    e, t = contiguous_valid(est, true, min_samples=_MIN_TIME_SERIES, what="lag_seconds")
    max_lag = int(math.floor(max_lag_s / dt + 1e-9))
    if max_lag < 1:
        raise InputDataError(f"max_lag_s = {max_lag_s} s is shorter than one sample (dt = {dt} s)")
    max_lag = min(max_lag, e.size - 2)
    e = e - e.mean()
    t = t - t.mean()
    if not np.any(e) or not np.any(t):
        which = "est" if not np.any(e) else "true"
        raise InputDataError(f"lag_seconds: {which} is constant, no lag can be found")
    c = scipy.signal.correlate(e, t, mode="full", method="fft")
    lags = scipy.signal.correlation_lags(e.size, t.size, mode="full")
    window = np.abs(lags) <= max_lag
    c, lags = c[window], lags[window]
    k = int(np.argmax(c))
    if k == 0 or k == c.size - 1:
        return math.nan
    y0, y1, y2 = c[k - 1], c[k], c[k + 1]
    curvature = y0 - 2.0 * y1 + y2
    delta = 0.5 * (y0 - y2) / curvature if curvature < 0.0 else 0.0
    return float((lags[k] + delta) * dt)


def _default_nperseg(n: int, dt: float, f_lowest: float) -> int:
    # A Hann window's main lobe is +-2 bins wide: two bins below f_lowest keep the
    # band's lower edge clear of the mean (DC) leakage. The cap keeps at least 7
    # half-overlapping segments, since the coherence of independent signals is
    # biased upward by about 1/(number of segments).
    # The rounding tolerance keeps a sample time read back from float time stamps
    # (0.00999999999999 s for 0.01 s) from adding a sample to the segment: that would
    # change the number of half-overlapping segments of a typical record and move the
    # band coherence by a few hundredths.
    wanted = int(math.ceil(2.0 / (f_lowest * dt) * (1.0 - 1e-9)))
    return max(8, min(wanted, n // 4))


def _spectral_inputs(est, true, dt, nperseg, f_lowest, what):
    dt = positive_scalar(dt, "dt")
    e, t = contiguous_valid(est, true, min_samples=_MIN_TIME_SERIES, what=what)
    if nperseg is None:
        nperseg = _default_nperseg(e.size, dt, f_lowest)
    else:
        if int(nperseg) != nperseg or nperseg < 8:
            raise InputDataError(f"nperseg = {nperseg!r}: expected an integer >= 8")
        nperseg = int(nperseg)
        if nperseg > e.size:
            raise InputDataError(
                f"{what}: nperseg = {nperseg} exceeds the {e.size} gap-free samples"
            )
    return e, t, dt, nperseg


def coherence_spectrum(est, true, dt, *, nperseg=None) -> xr.DataArray:
    """Welch magnitude-squared coherence of ``est`` and ``true`` versus frequency.

    Hann window, 50 % overlap, segment means removed.

    Parameters
    ----------
    est, true : array_like of shape (n,)
        The two signals, sampled every ``dt``.
    dt : float (s)
        Sample interval.
    nperseg : int, optional
        Samples per Welch segment. Default: 100 s worth of samples (frequency
        resolution 0.01 Hz, so 0.02 Hz is two bins above zero), capped at a
        quarter of the record.

    Returns
    -------
    xarray.DataArray (-)
        ``coherence`` on coordinate ``frequency`` (Hz), attrs ``nperseg``, ``dt``.

    Raises
    ------
    InputDataError
        Too few gap-free samples or a bad ``nperseg``.
    """
    e, t, dt, nperseg = _spectral_inputs(est, true, dt, nperseg, 0.02, "coherence_spectrum")
    f, cxy = scipy.signal.coherence(e, t, fs=1.0 / dt, window="hann", nperseg=nperseg,
                                    detrend="constant")
    return xr.DataArray(
        cxy, coords={"frequency": ("frequency", f, {"units": "Hz"})}, dims="frequency",
        name="coherence", attrs={"units": "-", "nperseg": nperseg, "dt": dt},
    )


def band_coherence(est, true, dt, f_lo, f_hi, *, nperseg=None) -> float:
    """Mean Welch magnitude-squared coherence of ``est`` and ``true`` over a frequency band.

    For ``est = true + n`` with independent noise ``n`` the coherence is
    ``S_true / (S_true + S_n)``; 1 means a linear, noise-free relation.

    Parameters
    ----------
    est, true : array_like of shape (n,)
        The two signals, sampled every ``dt``.
    dt : float (s)
        Sample interval.
    f_lo, f_hi : float (Hz)
        Band edges (inclusive), ``0 < f_lo < f_hi <= 1/(2 dt)``.
    nperseg : int, optional
        Samples per Welch segment (Hann window, 50 % overlap). Default: the
        samples in ``2 / f_lo`` seconds (so ``f_lo`` lies two frequency bins above
        zero, clear of the Hann main lobe at 0 Hz), capped at a quarter of the
        record so that at least 7 segments are averaged -- the coherence estimate
        of independent signals is biased upward by about 1/(number of segments).

    Returns
    -------
    float (-)
        Mean coherence of the Welch bins with ``f_lo <= f <= f_hi``.

    Raises
    ------
    InputDataError
        Bad band, too few gap-free samples, or no frequency bin inside the band.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(20000)
    >>> round(band_coherence(x + rng.standard_normal(20000), x, 0.1, 0.5, 4.0), 1)
    0.5
    """
    f_lo = positive_scalar(f_lo, "f_lo")
    f_hi = positive_scalar(f_hi, "f_hi")
    if f_hi <= f_lo:
        raise InputDataError(f"band_coherence: f_hi = {f_hi} Hz must exceed f_lo = {f_lo} Hz")
    nyquist = 0.5 / positive_scalar(dt, "dt")
    if f_hi > nyquist * (1.0 + 1e-9):
        raise InputDataError(
            f"band_coherence: f_hi = {f_hi} Hz exceeds the Nyquist frequency {nyquist:g} Hz"
        )
    e, t, dt, nperseg = _spectral_inputs(est, true, dt, nperseg, f_lo, "band_coherence")
    f, cxy = scipy.signal.coherence(e, t, fs=1.0 / dt, window="hann", nperseg=nperseg,
                                    detrend="constant")
    # edges inclusive up to float noise in dt (a bin at 0.5 Hz stays in a 0.1-0.5 Hz band)
    tol = 1e-6 / (nperseg * dt)
    band = (f >= f_lo - tol) & (f <= f_hi + tol)
    if not band.any():
        raise InputDataError(
            f"band_coherence: no Welch bin in {f_lo}-{f_hi} Hz (resolution "
            f"{1.0 / (nperseg * dt):.3g} Hz from {nperseg} samples per segment); "
            "use a longer record or a larger nperseg"
        )
    return float(np.mean(cxy[band]))


def _band_key(lo: float, hi: float | None) -> str:
    return f"{lo:g}-{hi:g}" if hi is not None else f"{lo:g}-nyquist"


def band_error_rms(est, true, dt, bands=ERROR_BANDS_HZ) -> dict[str, float]:
    """RMS of the error ``est - true`` (mean removed) in frequency bands.

    Where in the spectrum an estimator loses accuracy. The band variances are sums of
    the periodogram of the whole gap-free stretch (one DFT, no window), so by Parseval
    their squares add up exactly to the error variance when the bands tile
    ``[0, Nyquist]`` (as the default does): a method better "across the spectrum" is
    lower in every band. The bias is :func:`bias`, in no band.

    Parameters
    ----------
    est, true : array_like of shape (n,)
        Estimate and truth on the same grid (same units, e.g. m/s or N).
    dt : float (s)
        Sample interval.
    bands : sequence of (f_lo, f_hi) (Hz)
        Increasing, non-overlapping bands, ``f_lo <= f < f_hi``; ``f_hi = None`` means
        up to and including the Nyquist frequency. Default :data:`ERROR_BANDS_HZ`.

    Returns
    -------
    dict of str to float
        ``"f_lo-f_hi"`` (``"1-nyquist"`` for an open band) to the error RMS in that band,
        in the units of the inputs; and ``"total"``, the error standard deviation.

    Raises
    ------
    InputDataError
        Bad bands, too few gap-free samples, or a band narrower than the record's
        frequency resolution ``1 / (n dt)``.

    Examples
    --------
    >>> t = np.arange(0, 600, 0.01)
    >>> e = 0.3 * np.sin(2 * np.pi * 0.25 * t)
    >>> r = band_error_rms(10 + e, np.full(t.size, 10.0), 0.01)
    >>> round(r["0.1-0.5"], 3), round(r["0.5-1"], 3)
    (0.212, 0.0)
    """
    dt = positive_scalar(dt, "dt")
    nyquist = 0.5 / dt
    try:
        spec = [(float(lo), None if hi is None else float(hi)) for lo, hi in bands]
    except (TypeError, ValueError) as exc:
        raise InputDataError(f"band_error_rms: bands must be (f_lo, f_hi) pairs in Hz, "
                             f"got {bands!r}") from exc
    if not spec:
        raise InputDataError("band_error_rms: no bands given")
    prev_hi = 0.0
    for lo, hi in spec:
        top = nyquist if hi is None else hi
        if not (np.isfinite(lo) and np.isfinite(top)) or lo < prev_hi - 1e-12 or top <= lo:
            raise InputDataError(f"band_error_rms: bands must increase without overlap and "
                                 f"have f_hi > f_lo, got {bands!r}")
        if top > nyquist * (1.0 + 1e-9):
            raise InputDataError(f"band_error_rms: band edge {top} Hz exceeds the Nyquist "
                                 f"frequency {nyquist:g} Hz")
        prev_hi = top
    e, t = contiguous_valid(est, true, min_samples=_MIN_TIME_SERIES, what="band_error_rms")
    err = e - t
    err = err - err.mean()
    n = err.size
    # one-sided periodogram normalised so that its sum is the variance (Parseval)
    power = np.abs(np.fft.rfft(err)) ** 2 / n**2
    power[1:(n + 1) // 2] *= 2.0
    f = np.fft.rfftfreq(n, dt)
    tol = 1e-9 / (n * dt)
    out: dict[str, float] = {}
    for lo, hi in spec:
        key = _band_key(lo, hi)
        sel = f >= lo - tol
        sel &= (f < hi - tol) if hi is not None else (f <= nyquist + tol)
        if lo <= 0.0:
            sel &= f > 0.0
        if not sel.any():
            raise InputDataError(
                f"band_error_rms: no frequency bin in {key} Hz: the {n} gap-free samples "
                f"resolve {1.0 / (n * dt):.3g} Hz; use a longer record or a wider band")
        out[key] = math.sqrt(float(np.sum(power[sel])))
    out["total"] = float(np.std(err))
    return out


def transfer_function_estimate(est, true, dt, *, nperseg=None) -> xr.Dataset:
    """Welch H1 estimate of the frequency response from ``true`` (input) to ``est`` (output).

    ``H1(f) = P_true,est(f) / P_true,true(f)`` with Welch cross- and auto-spectra
    (Hann window, 50 % overlap, segment means removed). H1 is unbiased by noise on
    the output (the estimate); a gain below 1 at high frequency shows the
    estimator's bandwidth, the phase slope its delay (``phase = -2 pi f tau``).

    Parameters
    ----------
    est : array_like of shape (n,)
        Output signal (the estimate).
    true : array_like of shape (n,)
        Input signal (the truth), same units and grid.
    dt : float (s)
        Sample interval.
    nperseg : int, optional
        Samples per Welch segment; default as :func:`coherence_spectrum`.

    Returns
    -------
    xarray.Dataset
        Coordinate ``frequency`` (Hz); variables ``gain`` (|H1|, est units per
        true unit), ``phase`` (rad, unwrapped, negative when the estimate lags),
        ``coherence`` (-); attrs ``nperseg``, ``dt``.

    Raises
    ------
    InputDataError
        Too few gap-free samples, a bad ``nperseg``, or a constant ``true``.
    """
    e, t, dt, nperseg = _spectral_inputs(est, true, dt, nperseg, 0.02,
                                         "transfer_function_estimate")
    fs = 1.0 / dt
    kw = {"fs": fs, "window": "hann", "nperseg": nperseg, "detrend": "constant"}
    f, pxx = scipy.signal.welch(t, **kw)
    _, pyy = scipy.signal.welch(e, **kw)
    # scipy's csd(x, y) is conj(X) Y, the H1 numerator for input x.
    _, pxy = scipy.signal.csd(t, e, **kw)
    if not np.any(pxx[1:] > 0.0):
        raise InputDataError("transfer_function_estimate: true is constant (zero input spectrum)")
    with np.errstate(divide="ignore", invalid="ignore"):
        h = pxy / pxx
        coh = np.abs(pxy) ** 2 / (pxx * pyy)
    phase = np.full(h.shape, np.nan)
    ok = np.isfinite(h)
    phase[ok] = np.unwrap(np.angle(h[ok]))
    freq = {"frequency": ("frequency", f, {"units": "Hz"})}
    return xr.Dataset(
        {
            "gain": ("frequency", np.abs(h), {"units": "-", "long_name": "|H1| = |Pxy/Pxx|"}),
            "phase": ("frequency", phase, {"units": "rad", "long_name": "arg H1, unwrapped"}),
            "coherence": ("frequency", np.clip(coh, 0.0, 1.0), {"units": "-"}),
        },
        coords=freq,
        attrs={"nperseg": nperseg, "dt": dt, "estimator": "H1 = Pxy / Pxx (Welch, Hann, 50 %)"},
    )


def _finite_mean(x, name: str) -> float:
    if x is None:
        return math.nan
    a = as_series(np.ravel(np.asarray(x, dtype=float)), name)
    a = a[np.isfinite(a)]
    if a.size == 0:
        raise InputDataError(f"mean_comparison: {name} has no finite sample")
    return float(a.mean())


def mean_comparison(effective, rotor_plane, hub_height_wind) -> dict[str, float]:
    """Mean wind speeds compared as in thesis Table 5.3.

    Thesis Table 5.3 compares the mean of the (estimated) effective wind speed with
    the mean wind speed over the rotor plane and the mean hub-height wind speed
    (test #1: 18.54, 18.7, 18.36 m/s).

    Parameters
    ----------
    effective : array_like (m/s)
        Effective wind speed time series (e.g. the estimate).
    rotor_plane : array_like (m/s) or None
        Wind over the rotor plane: a time series of the rotor-disk average, or the
        field values inside the disk (any shape, all samples are averaged). None
        when no field is available (its entries are then NaN).
    hub_height_wind : array_like (m/s)
        Hub-height wind speed time series (e.g. ``Wind1VelX``).

    Returns
    -------
    dict of str to float (m/s)
        ``effective_mean_mps``, ``rotor_plane_mean_mps``, ``hub_height_mean_mps``,
        ``effective_minus_rotor_plane_mps``, ``hub_height_minus_rotor_plane_mps``.
        Each mean ignores non-finite samples.

    Raises
    ------
    InputDataError
        An input without any finite sample.

    Examples
    --------
    >>> d = mean_comparison([18.5, 18.6], [18.7], [18.3, 18.4])
    >>> round(d["effective_minus_rotor_plane_mps"], 2)
    -0.15
    """
    eff = _finite_mean(effective, "effective")
    rp = _finite_mean(rotor_plane, "rotor_plane")
    hub = _finite_mean(hub_height_wind, "hub_height_wind")
    return {
        "effective_mean_mps": eff,
        "rotor_plane_mean_mps": rp,
        "hub_height_mean_mps": hub,
        "effective_minus_rotor_plane_mps": eff - rp,
        "hub_height_minus_rotor_plane_mps": hub - rp,
    }


def wind_metrics(est, true, dt, *, short_record: str = "raise") -> dict[str, float]:
    """All wind-speed metrics of an estimate against its truth (keys of ``interfaces.md``).

    Parameters
    ----------
    est : array_like of shape (n,) (m/s)
        Estimated (rotor-effective) wind speed.
    true : array_like of shape (n,) (m/s)
        Reference wind speed on the same grid.
    dt : float (s)
        Sample interval.
    short_record : {"raise", "nan"}
        What a coherence band the record is too short to resolve gives: an
        ``InputDataError`` (default) or NaN (campaigns of short cases).

    Returns
    -------
    dict of str to float
        ``wind_rmse_mps`` (m/s), ``wind_bias_mps`` (m/s, est - true),
        ``wind_correlation`` (-), ``wind_lag_s`` (s, positive when the estimate
        lags; NaN when not resolved within 5 s), ``coherence_low`` (-, mean over
        0.02-0.1 Hz), ``coherence_mid`` (-, mean over 0.1-0.5 Hz).

    Raises
    ------
    InputDataError
        As the individual metrics, e.g. a record too short for 0.02 Hz.

    Warns
    -----
    UserWarning
        When either signal is constant (steady inflow): RMSE and bias are computed,
        correlation, lag and coherence are NaN.

    See Also
    --------
    rmse, bias, correlation, lag_seconds, band_coherence
    """
    if short_record not in ("raise", "nan"):
        raise TypeError(f"short_record must be 'raise' or 'nan', got {short_record!r}")
    out = {
        "wind_rmse_mps": rmse(est, true),
        "wind_bias_mps": bias(est, true),
    }
    e, t = paired_valid(est, true, min_samples=3, what="wind_metrics")
    flat = [name for name, x in (("estimate", e), ("reference", t)) if np.ptp(x) == 0.0]
    if flat:
        # a steady-inflow record (a pluck or step test, a constant anemometer) still has
        # a level error worth reporting; only the metrics of the fluctuations are undefined
        warnings.warn(f"wind_metrics: the {' and the '.join(flat)} wind is constant: "
                      "correlation, lag and coherence are undefined (NaN)", stacklevel=2)
        out.update(wind_correlation=math.nan, wind_lag_s=math.nan,
                   **{key: math.nan for key in COHERENCE_BANDS_HZ})
        return out
    out["wind_correlation"] = correlation(est, true)
    out["wind_lag_s"] = lag_seconds(est, true, dt)
    for key, (lo, hi) in COHERENCE_BANDS_HZ.items():
        try:
            out[key] = band_coherence(est, true, dt, lo, hi)
        except InputDataError:
            if short_record == "raise":
                raise
            out[key] = math.nan
    return out


def thrust_metrics(est, true) -> dict[str, float]:
    """All thrust metrics of an estimate against its truth (keys of ``interfaces.md``).

    Parameters
    ----------
    est : array_like of shape (n,) (N)
        Estimated rotor thrust.
    true : array_like of shape (n,) (N)
        Reference thrust (OpenFAST ``RtAeroFxh``, N) on the same grid.

    Returns
    -------
    dict of str to float
        ``thrust_mean_abs_error_percent`` (%, thesis Table 5.2, see
        :func:`thrust_mean_abs_error_percent`), ``thrust_rmse_N`` (N),
        ``thrust_bias_percent`` (%, mean(est - true) / mean|true| x 100).

    Raises
    ------
    InputDataError
        Fewer than 2 finite pairs or a true thrust of zero throughout.
    """
    e, t = paired_valid(est, true, min_samples=2, what="thrust_metrics")
    scale = float(np.mean(np.abs(t)))
    if scale == 0.0:
        raise InputDataError("thrust_metrics: true thrust is zero throughout")
    return {
        "thrust_mean_abs_error_percent": thrust_mean_abs_error_percent(e, t),
        "thrust_rmse_N": rmse(e, t),
        "thrust_bias_percent": float(100.0 * np.mean(e - t) / scale),
    }
