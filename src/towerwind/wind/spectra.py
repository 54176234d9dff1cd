"""IEC 61400-1 (ed. 3) turbulence parameters, Kaimal spectra and the exponential coherence.

Equations (IEC 61400-1:2005, annex B, and TurbSim's ``IECKAI`` model):

* Normal turbulence model: ``sigma_1 = I_ref (0.75 V_hub + 5.6)`` with ``I_ref`` = 0.16 / 0.14 /
  0.12 for classes A / B / C. An explicit turbulence intensity ``TI`` gives ``sigma_1 = TI V_hub``
  (TurbSim's ``IECturbc`` = number).
* ``sigma_2 = 0.8 sigma_1``, ``sigma_3 = 0.5 sigma_1``.
* Longitudinal scale parameter ``Lambda_1 = 0.7 z_hub`` for ``z_hub < 60 m``, else 42 m; integral
  scales ``L_k = 8.1, 2.7, 0.66 Lambda_1`` for u, v, w; coherence scale ``L_c = 8.1 Lambda_1``.
* One-sided Kaimal spectrum ``S_k(f) = 4 sigma_k^2 (L_k/V) / (1 + 6 f L_k/V)^(5/3)``; its integral
  over ``0 <= f < inf`` is ``sigma_k^2``.
* u coherence ``Coh(r, f) = exp(-12 sqrt((f r/V)^2 + (0.12 r/L_c)^2))``.

>>> p = iec_turbulence_parameters(14.0, 90.0, turbulence_class="B")
>>> round(p.sigma[0], 4), round(p.length_scale[0], 1)
(2.254, 340.2)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from towerwind.exceptions import ConfigurationError

#: Reference turbulence intensity I_ref of the IEC 61400-1 ed. 3 turbulence classes.
IEC_TURBULENCE_CLASSES = {"A": 0.16, "B": 0.14, "C": 0.12}

#: IEC coherence decrement and the coherence scale factor.
IEC_COHERENCE_DECREMENT = 12.0
IEC_COHERENCE_SCALE_FACTOR = 0.12


class TurbulenceParameters(NamedTuple):
    """Kaimal/IEC parameters of one field.

    Attributes
    ----------
    mean_wind_speed : float (m/s)
        Mean hub-height wind speed ``V_hub``.
    sigma : tuple of 3 float (m/s)
        Standard deviations of u, v, w.
    length_scale : tuple of 3 float (m)
        Kaimal integral length scales ``L_1, L_2, L_3`` of u, v, w.
    coherence_scale : float (m)
        ``L_c`` of the u coherence.
    turbulence_intensity : float (-)
        ``sigma_1 / V_hub``.
    """

    mean_wind_speed: float
    sigma: tuple[float, float, float]
    length_scale: tuple[float, float, float]
    coherence_scale: float
    turbulence_intensity: float


def _finite_positive(value, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise ConfigurationError(f"{name} must be finite and > 0, got {value!r}")
    return x


def ntm_standard_deviation(mean_wind_speed: float, reference_intensity: float) -> float:
    """Longitudinal standard deviation of the IEC normal turbulence model.

    Parameters
    ----------
    mean_wind_speed : float (m/s)
        Mean hub-height wind speed ``V_hub``.
    reference_intensity : float (-)
        ``I_ref`` (0.16, 0.14, 0.12 for classes A, B, C).

    Returns
    -------
    float (m/s)
        ``sigma_1 = I_ref (0.75 V_hub + 5.6)``.

    >>> round(ntm_standard_deviation(14.0, 0.14), 3)
    2.254
    """
    v = _finite_positive(mean_wind_speed, "mean_wind_speed")
    i_ref = _finite_positive(reference_intensity, "reference_intensity")
    return i_ref * (0.75 * v + 5.6)


def iec_turbulence_parameters(
    mean_wind_speed: float,
    hub_height: float,
    *,
    turbulence_intensity: float | None = None,
    turbulence_class: str | None = None,
) -> TurbulenceParameters:
    """IEC 61400-1 ed. 3 Kaimal parameters for one hub-height wind speed.

    Parameters
    ----------
    mean_wind_speed : float (m/s)
        Mean hub-height wind speed.
    hub_height : float (m)
        Hub height above ground (sets ``Lambda_1``).
    turbulence_intensity : float (-), optional
        Explicit ``sigma_1 / V_hub`` (e.g. 0.16). Exclusive with ``turbulence_class``.
    turbulence_class : {"A", "B", "C"}, optional
        IEC class of the normal turbulence model. Exclusive with ``turbulence_intensity``.

    Returns
    -------
    TurbulenceParameters

    Raises
    ------
    ConfigurationError
        Neither or both of ``turbulence_intensity`` / ``turbulence_class``, unknown class,
        non-positive speed, height or intensity.
    """
    v = _finite_positive(mean_wind_speed, "mean_wind_speed")
    zh = _finite_positive(hub_height, "hub_height")
    if (turbulence_intensity is None) == (turbulence_class is None):
        raise ConfigurationError(
            "give exactly one of turbulence_intensity and turbulence_class, got "
            f"turbulence_intensity={turbulence_intensity!r}, turbulence_class={turbulence_class!r}"
        )
    if turbulence_class is not None:
        key = str(turbulence_class).strip().upper()
        if key not in IEC_TURBULENCE_CLASSES:
            raise ConfigurationError(
                f"turbulence_class must be one of {sorted(IEC_TURBULENCE_CLASSES)}, "
                f"got {turbulence_class!r}"
            )
        sigma1 = ntm_standard_deviation(v, IEC_TURBULENCE_CLASSES[key])
    else:
        ti = _finite_positive(turbulence_intensity, "turbulence_intensity")
        if ti > 1.0:
            raise ConfigurationError(
                f"turbulence_intensity is a fraction (0.16 = 16 %), got {turbulence_intensity!r}"
            )
        sigma1 = ti * v
    lam1 = 0.7 * min(zh, 60.0)
    return TurbulenceParameters(
        mean_wind_speed=v,
        sigma=(sigma1, 0.8 * sigma1, 0.5 * sigma1),
        length_scale=(8.1 * lam1, 2.7 * lam1, 0.66 * lam1),
        coherence_scale=8.1 * lam1,
        turbulence_intensity=sigma1 / v,
    )


def kaimal_spectrum(frequency, sigma: float, length_scale: float, mean_wind_speed: float):
    """One-sided Kaimal power spectral density (IEC 61400-1 ed. 3, eq. B.14).

    Parameters
    ----------
    frequency : array_like (Hz)
        Frequencies ``f >= 0``.
    sigma : float (m/s)
        Standard deviation of the component.
    length_scale : float (m)
        Integral length scale ``L_k``.
    mean_wind_speed : float (m/s)
        Mean hub-height wind speed ``V_hub``.

    Returns
    -------
    ndarray (m^2/s^2/Hz)
        ``4 sigma^2 (L/V) / (1 + 6 f L/V)^(5/3)``.

    >>> float(kaimal_spectrum(0.0, 1.0, 10.0, 10.0))
    4.0
    """
    f = np.asarray(frequency, dtype=float)
    tau = length_scale / mean_wind_speed
    return 4.0 * sigma**2 * tau / (1.0 + 6.0 * f * tau) ** (5.0 / 3.0)


def kaimal_band_variance(f_low, f_high, sigma: float, length_scale: float, mean_wind_speed: float):
    """Variance of the Kaimal spectrum between two frequencies (exact integral).

    Parameters
    ----------
    f_low, f_high : array_like (Hz)
        Band limits, ``0 <= f_low <= f_high`` (``np.inf`` allowed).
    sigma, length_scale, mean_wind_speed
        As in :func:`kaimal_spectrum`.

    Returns
    -------
    ndarray (m^2/s^2)
        ``sigma^2 [(1 + 6 f_low L/V)^(-2/3) - (1 + 6 f_high L/V)^(-2/3)]``.

    >>> float(kaimal_band_variance(0.0, np.inf, 2.0, 100.0, 10.0))
    4.0
    """
    tau = length_scale / mean_wind_speed
    lo = (1.0 + 6.0 * np.asarray(f_low, dtype=float) * tau) ** (-2.0 / 3.0)
    hi = (1.0 + 6.0 * np.asarray(f_high, dtype=float) * tau) ** (-2.0 / 3.0)
    return sigma**2 * (lo - hi)


def coherence_decay_rate(frequency, mean_wind_speed: float, coherence_scale: float):
    """Decay rate ``a(f)`` of the IEC coherence ``Coh = exp(-a(f) r)``.

    The IEC coherence depends on frequency only through this scalar:
    ``a(f) = 12 sqrt((f/V)^2 + (0.12/L_c)^2)``.

    Parameters
    ----------
    frequency : array_like (Hz)
    mean_wind_speed : float (m/s)
    coherence_scale : float (m)
        ``L_c``.

    Returns
    -------
    ndarray (1/m)
    """
    f = np.asarray(frequency, dtype=float)
    return IEC_COHERENCE_DECREMENT * np.hypot(
        f / mean_wind_speed, IEC_COHERENCE_SCALE_FACTOR / coherence_scale
    )


def iec_coherence(frequency, separation, mean_wind_speed: float, coherence_scale: float):
    """IEC 61400-1 ed. 3 exponential coherence of u between two points.

    Parameters
    ----------
    frequency : array_like (Hz)
    separation : array_like (m)
        Distance ``r`` between the points in the y–z plane (broadcast with ``frequency``).
    mean_wind_speed : float (m/s)
        ``V_hub``.
    coherence_scale : float (m)
        ``L_c = 8.1 Lambda_1``.

    Returns
    -------
    ndarray (-)
        ``exp(-12 sqrt((f r/V)^2 + (0.12 r/L_c)^2))``.

    >>> float(iec_coherence(0.0, 0.0, 10.0, 340.0))
    1.0
    """
    r = np.asarray(separation, dtype=float)
    return np.exp(-coherence_decay_rate(frequency, mean_wind_speed, coherence_scale) * r)


__all__ = [
    "IEC_TURBULENCE_CLASSES",
    "TurbulenceParameters",
    "coherence_decay_rate",
    "iec_coherence",
    "iec_turbulence_parameters",
    "kaimal_band_variance",
    "kaimal_spectrum",
    "ntm_standard_deviation",
]
