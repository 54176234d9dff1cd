"""Excitation signals for identification experiments (thesis section 3.5.2).

>>> import numpy as np
>>> p = random_binary_signal(np.arange(0.0, 1.0, 0.1), amplitude_deg=0.5, clock_s=0.2, seed=2803)
>>> p.tolist()
[-0.5, -0.5, 0.5, 0.5, -0.5, -0.5, -0.5, -0.5, -0.5, -0.5]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from towerwind.exceptions import ConfigurationError

__all__ = ["PitchPerturbation", "random_binary_signal"]


def random_binary_signal(time, amplitude_deg: float = 0.5, clock_s: float = 0.2,
                         seed: int | None = None) -> np.ndarray:
    """Random binary signal: +-amplitude, a new equiprobable sign every clock interval.

    Value ``k`` applies for ``k clock <= t < (k + 1) clock`` from ``t = 0``; the signs are
    ``2 b - 1`` with ``b = numpy.random.default_rng(seed).integers(0, 2, size=n)`` drawn at
    once, the convention of the OpenFAST PRBS reference cases (their ``pitch_prbs.txt`` is
    reproduced exactly for the same seed and length).

    Parameters
    ----------
    time : array_like (s)
        Sample times, >= 0.
    amplitude_deg : float (deg)
        Amplitude (>= 0).
    clock_s : float (s)
        Clock interval (> 0).
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    ndarray (deg)
        The signal at ``time``.

    Raises
    ------
    ConfigurationError
        Negative amplitude, non-positive clock, negative times.
    """
    t = np.asarray(time, dtype=float)
    a = float(amplitude_deg)
    c = float(clock_s)
    if not np.isfinite(a) or a < 0:
        raise ConfigurationError(f"amplitude_deg must be >= 0, got {amplitude_deg!r}")
    if not np.isfinite(c) or c <= 0:
        raise ConfigurationError(f"clock_s must be > 0, got {clock_s!r}")
    if t.size and (not np.all(np.isfinite(t)) or t.min() < 0):
        raise ConfigurationError("random_binary_signal needs finite times >= 0")
    k = np.floor(t / c + 1e-9).astype(np.int64)
    n = int(k.max()) + 1 if k.size else 0
    bits = np.random.default_rng(seed).integers(0, 2, size=n)
    return (2.0 * bits[k] - 1.0) * a


@dataclass(frozen=True)
class PitchPerturbation:
    """Random binary collective-pitch perturbation added to the controller's demand.

    Parameters
    ----------
    amplitude_deg : float (deg)
        Amplitude; the signal is +-amplitude (thesis: 0.5 deg).
    clock_s : float (s)
        Clock interval (0.2 s in the OpenFAST PRBS reference cases).
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.
    """

    amplitude_deg: float = 0.5
    clock_s: float = 0.2
    seed: int | None = None

    def __post_init__(self) -> None:
        if not np.isfinite(self.amplitude_deg) or self.amplitude_deg < 0:
            raise ConfigurationError(f"amplitude_deg must be >= 0, got {self.amplitude_deg!r}")
        if not np.isfinite(self.clock_s) or self.clock_s <= 0:
            raise ConfigurationError(f"clock_s must be > 0, got {self.clock_s!r}")

    def signal(self, time) -> np.ndarray:
        """The perturbation (deg) at ``time`` (s)."""
        return random_binary_signal(time, self.amplitude_deg, self.clock_s, self.seed)
