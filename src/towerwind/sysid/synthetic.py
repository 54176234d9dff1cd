"""Analytic test systems for the identification: modal towers with known truth."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla

from towerwind.sysid._kernels import simulate_state_space

__all__ = ["modal_tower", "two_mode_tower_data"]


def modal_tower(frequencies_hz: Sequence[float], damping_ratios: Sequence[float],
                static_gains: Sequence[float], dt: float) -> tuple[np.ndarray, ...]:
    """Exact zero-order-hold discretisation of a SISO tower of uncoupled modes.

    Mode i: ``q'' + 2 zeta_i w_i q' + w_i^2 q = w_i^2 g_i F``; output ``y = sum q_i``,
    so ``g_i`` is the static deflection per unit force of mode i (m/N).

    Parameters
    ----------
    frequencies_hz : sequence of float (Hz)
        Undamped natural frequencies.
    damping_ratios : sequence of float (-)
    static_gains : sequence of float (m/N)
    dt : float (s)
        Sample time.

    Returns
    -------
    A, B, C, D : ndarray
        Discrete-time matrices, shapes (2k, 2k), (2k, 1), (1, 2k), (1, 1).
    """
    k = len(frequencies_hz)
    ac = np.zeros((2 * k, 2 * k))
    bc = np.zeros((2 * k, 1))
    cc = np.zeros((1, 2 * k))
    for i, (fn, z, g) in enumerate(zip(frequencies_hz, damping_ratios, static_gains,
                                       strict=True)):
        w = 2 * np.pi * fn
        ac[2 * i, 2 * i + 1] = 1.0
        ac[2 * i + 1, 2 * i] = -w * w
        ac[2 * i + 1, 2 * i + 1] = -2 * z * w
        bc[2 * i + 1, 0] = w * w * g
        cc[0, 2 * i] = 1.0
    big = np.zeros((3 * k, 3 * k))
    big[:2 * k, :2 * k] = ac * dt
    big[:2 * k, 2 * k:2 * k + 1] = bc * dt
    e = sla.expm(big[: 2 * k + 1, : 2 * k + 1])
    return e[:2 * k, :2 * k], e[:2 * k, 2 * k:2 * k + 1], cc, np.zeros((1, 1))


def two_mode_tower_data(n_samples: int, *, dt: float = 0.01, noise_fraction: float = 0.01,
                        seed: int = 0, frequencies_hz: Sequence[float] = (0.40, 2.70),
                        damping_ratios: Sequence[float] = (0.03, 0.03),
                        static_gains: Sequence[float] = (1.6e-7, 1.6e-8),
                        mean_thrust: float = 4.0e5, broadband_std: float = 5.0e4,
                        prbs_amplitude: float = 2.0e4, prbs_clock: float = 0.2,
                        ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Thrust/deflection record of a 2-mode tower (issue #4 synthetic truth).

    Thrust = mean + broadband Gaussian noise (white, low-passed at 5 Hz by a
    first-order filter) + a random binary perturbation (``+-prbs_amplitude``, new sign
    every ``prbs_clock`` s). Deflection = tower response + white Gaussian noise of
    ``noise_fraction`` times the std of the noise-free response.

    Parameters
    ----------
    n_samples : int
    dt : float, optional (s)
    noise_fraction : float, optional (-)
    seed : int, optional
        Seed of ``numpy.random.default_rng``.
    frequencies_hz, damping_ratios, static_gains : sequence of float, optional
        Modal truth (Hz, -, m/N).
    mean_thrust, broadband_std, prbs_amplitude : float, optional (N)
    prbs_clock : float, optional (s)

    Returns
    -------
    u : ndarray of shape (n_samples,) (N)
    y : ndarray of shape (n_samples,) (m)
    truth : dict
        ``frequency_hz``, ``damping_ratio``, ``A``, ``B``, ``C``, ``D``, ``dt``.
    """
    rng = np.random.default_rng(seed)
    a, b, c, d = modal_tower(frequencies_hz, damping_ratios, static_gains, dt)
    alpha = np.exp(-2 * np.pi * 5.0 * dt)
    white = rng.standard_normal(n_samples)
    from scipy.signal import lfilter

    broad = lfilter([1 - alpha], [1, -alpha], white)
    broad *= broadband_std / broad.std()
    n_bits = int(np.ceil(n_samples * dt / prbs_clock)) + 1
    bits = rng.integers(0, 2, n_bits) * 2.0 - 1.0
    prbs = prbs_amplitude * bits[np.floor(np.arange(n_samples) * dt / prbs_clock + 1e-9)
                                 .astype(np.int64)]
    u = mean_thrust + broad + prbs
    # start from the static deflection of the mean thrust: no start-up transient
    x0 = np.linalg.solve(np.eye(a.shape[0]) - a, b[:, 0] * mean_thrust)
    y0, _ = simulate_state_space(a, b, c, d, u[:, None], x0)
    y_clean = y0[:, 0]
    y = y_clean + noise_fraction * y_clean.std() * rng.standard_normal(n_samples)
    truth = {"frequency_hz": list(frequencies_hz), "damping_ratio": list(damping_ratios),
             "A": a, "B": b, "C": c, "D": d, "dt": dt}
    return u, y, truth
