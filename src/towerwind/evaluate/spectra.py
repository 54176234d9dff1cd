"""Power spectra of wind signals and the turbine frequencies to mark (thesis Figs 5.7-5.8)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import scipy.signal
import xarray as xr

from towerwind.evaluate._checks import contiguous_valid, positive_scalar
from towerwind.exceptions import InputDataError

__all__ = ["power_spectral_density", "signal_spectra", "turbine_frequencies"]

# 100-s Welch segments: 0.01 Hz resolution resolves 1P of a 12-rpm rotor (0.2 Hz)
# from the 1st tower mode (~0.34 Hz) while averaging ~11 segments over 600 s.
_DEFAULT_SEGMENT_S = 100.0


def power_spectral_density(x, dt, *, nperseg=None) -> xr.DataArray:
    """One-sided Welch power spectral density.

    Hann window, 50 % overlap, segment mean removed; the longest stretch of
    finite samples is used.

    Parameters
    ----------
    x : array_like of shape (n,) (unit)
        The signal.
    dt : float (s)
        Sample interval.
    nperseg : int, optional
        Samples per segment; default 100 s worth, capped at a quarter of the record.

    Returns
    -------
    xarray.DataArray (unit^2/Hz)
        PSD on coordinate ``frequency`` (Hz); attrs ``nperseg``, ``dt``. Its
        integral over frequency is the variance of ``x``.

    Raises
    ------
    InputDataError
        Fewer than 16 gap-free samples or a bad ``nperseg``.

    Examples
    --------
    >>> t = np.arange(20000) * 0.05
    >>> p = power_spectral_density(np.sin(2 * np.pi * 0.6 * t), 0.05)
    >>> float(p.frequency[int(np.argmax(p.values))])
    0.6
    """
    dt = positive_scalar(dt, "dt")
    a, _ = contiguous_valid(x, x, min_samples=16, what="power_spectral_density")
    if nperseg is None:
        nperseg = max(8, min(int(round(_DEFAULT_SEGMENT_S / dt)), a.size // 4))
    elif int(nperseg) != nperseg or not 8 <= nperseg <= a.size:
        raise InputDataError(f"nperseg = {nperseg!r}: expected an integer in 8..{a.size}")
    f, p = scipy.signal.welch(a, fs=1.0 / dt, window="hann", nperseg=int(nperseg),
                              detrend="constant")
    return xr.DataArray(p, coords={"frequency": ("frequency", f, {"units": "Hz"})},
                        dims="frequency", name="psd",
                        attrs={"nperseg": int(nperseg), "dt": dt})


def signal_spectra(signals: Mapping[str, object], dt, *, nperseg=None) -> xr.Dataset:
    """Welch PSDs of several signals on one frequency grid.

    Parameters
    ----------
    signals : mapping of str to array_like of shape (n,)
        Name -> signal, all sampled every ``dt`` (lengths may differ only if
        ``nperseg`` is given).
    dt : float (s)
        Sample interval.
    nperseg : int, optional
        Samples per segment; default 100 s worth, capped at a quarter of the
        shortest record.

    Returns
    -------
    xarray.Dataset
        One PSD variable per signal on coordinate ``frequency`` (Hz).

    Raises
    ------
    InputDataError
        No signal, or as :func:`power_spectral_density`.
    """
    if not signals:
        raise InputDataError("signal_spectra: no signal given")
    if nperseg is None:
        dt = positive_scalar(dt, "dt")
        shortest = min(np.asarray(v).size for v in signals.values())
        nperseg = max(8, min(int(round(_DEFAULT_SEGMENT_S / dt)), shortest // 4))
    psd = {name: power_spectral_density(v, dt, nperseg=nperseg) for name, v in signals.items()}
    first = next(iter(psd.values()))
    return xr.Dataset({name: ("frequency", p.values) for name, p in psd.items()},
                      coords={"frequency": first["frequency"]},
                      attrs={"nperseg": int(nperseg), "dt": float(dt)})


def turbine_frequencies(rotor_speed_rpm=None, *, n_blades=3, tower_fa_hz=None,
                        blade_hz=None) -> dict[str, float]:
    """Frequencies to mark on a wind or load spectrum.

    Parameters
    ----------
    rotor_speed_rpm : float (rpm), optional
        Mean rotor speed; gives 1P and the blade-passing frequency (``n_blades`` P).
    n_blades : int, optional
        Number of blades (default 3).
    tower_fa_hz : float (Hz), optional
        1st tower fore-aft natural frequency.
    blade_hz : float (Hz), optional
        Blade (1st flap) natural frequency.

    Returns
    -------
    dict of str to float (Hz)
        Label -> frequency, only for the values given: ``"1P"``, ``"3P"`` (for 3
        blades), ``"tower FA"``, ``"blade"``.

    Raises
    ------
    InputDataError
        A non-positive or non-finite value.

    Examples
    --------
    >>> {k: round(v, 3) for k, v in turbine_frequencies(12.0, tower_fa_hz=0.34).items()}
    {'1P': 0.2, '3P': 0.6, 'tower FA': 0.34}
    """
    out: dict[str, float] = {}
    if rotor_speed_rpm is not None:
        p1 = positive_scalar(rotor_speed_rpm, "rotor_speed_rpm") / 60.0
        nb = int(n_blades)
        if nb != n_blades or nb < 1:
            raise InputDataError(f"n_blades = {n_blades!r}: expected a positive integer")
        out["1P"] = p1
        if nb > 1:
            out[f"{nb}P"] = nb * p1
    if tower_fa_hz is not None:
        out["tower FA"] = positive_scalar(tower_fa_hz, "tower_fa_hz")
    if blade_hz is not None:
        out["blade"] = positive_scalar(blade_hz, "blade_hz")
    return {k: float(v) for k, v in out.items() if math.isfinite(v)}
