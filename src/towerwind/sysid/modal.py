"""Modal parameters of discrete state-space models."""

from __future__ import annotations

import numpy as np

__all__ = ["fit_free_decay", "modes_of"]


#: An identified mode this damped, or within 2 % of the Nyquist frequency, fits the noise,
#: not the structure: the towers' modes have 1-5 % damping (about 14 % where the
#: drivetrain or blades couple in), the real poles of a subspace model have 100 %
STRUCTURAL_DAMPING_MAX = 0.3


def is_structural(mode: dict, dt: float) -> bool:
    """Whether a mode of :func:`modes_of` can be a structural one (see
    :data:`STRUCTURAL_DAMPING_MAX`)."""
    return (mode["damping_ratio"] < STRUCTURAL_DAMPING_MAX
            and mode["frequency_hz"] < 0.98 * 0.5 / dt)


def modes_of(a: np.ndarray, b: np.ndarray, c: np.ndarray, dt: float) -> list[dict]:
    """Natural frequency, damping ratio, shape and participation of each mode.

    Poles ``lambda`` of ``A`` map to continuous time by ``s = log(lambda) / dt`` (exact for
    a zero-order-hold discretisation); ``f_n = |s| / 2 pi``, ``zeta = -Re(s) / |s|``. A
    complex pair is one mode (reported once, ``Im s > 0``); a real pole is a mode with
    ``zeta = 1`` (``zeta > 1`` impossible for one pole; a negative real discrete pole has
    no continuous equivalent and is reported with ``frequency_hz`` at Nyquist).

    Parameters
    ----------
    a, b, c : ndarray
        Discrete matrices, shapes (n, n), (n, m), (l, n).
    dt : float (s)

    Returns
    -------
    list of dict, sorted by frequency
        ``frequency_hz`` (Hz), ``damping_ratio`` (-), ``pole`` (discrete, [re, im]),
        ``stable`` (bool), ``mode_shape`` (|C v| per output, normalised to max 1),
        ``participation`` (share of the mode in the sum over modes of its peak
        response ``|C v w^H B| / |1 - |lambda||``, the resonant residue), ``structural``
        (bool, :func:`is_structural`: False for the heavily damped and Nyquist poles that
        an identified model also has).
    """
    lam, vr = np.linalg.eig(a)
    vl = np.linalg.inv(vr)  # rows are left eigenvectors scaled so that vl @ vr = I
    modes = []
    total = 0.0
    for i, li in enumerate(lam):
        tol = 1e-10 * max(1.0, abs(li))
        if li.imag < -tol:
            continue  # the conjugate of a pair reported with Im > 0 (A is real)
        if abs(li.imag) <= tol and li.real <= 0:
            s = complex(np.log(abs(li) + 1e-300), np.pi) / dt
        else:
            s = np.log(complex(li.real, max(li.imag, 0.0))) / dt
        wn = abs(s)
        zeta = -s.real / wn if wn > 0 else 1.0
        shape = np.abs(c @ vr[:, i])
        resid = float(np.abs(np.outer(c @ vr[:, i], vl[i] @ b)).max()) / max(
            abs(1.0 - abs(li)), 1e-12)
        total += resid
        modes.append({
            "frequency_hz": float(wn / (2 * np.pi)),
            "damping_ratio": float(zeta),
            "pole": [float(li.real), float(li.imag)],
            "stable": bool(abs(li) < 1.0),
            "mode_shape": (shape / shape.max() if shape.max() > 0 else shape).tolist(),
            "participation": resid,
        })
    for md in modes:
        md["participation"] = md["participation"] / total if total > 0 else 0.0
        md["structural"] = is_structural(md, dt)
    modes.sort(key=lambda d: d["frequency_hz"])
    return modes


def fit_free_decay(time, x, frequency_guess_hz: float) -> tuple[float, float]:
    """Natural frequency and damping ratio of a free decay (pluck) record.

    Least-squares fit of ``c + A exp(-zeta w t) cos(w sqrt(1 - zeta^2) t + phi)``
    (``w = 2 pi f_n``), started from several phases so the fit cannot lock on a poor one.

    Parameters
    ----------
    time : array_like (s)
    x : array_like
        The decaying signal (e.g. ``TTDspFA``, m).
    frequency_guess_hz : float (Hz)
        Starting value of the natural frequency.

    Returns
    -------
    (float, float)
        Natural frequency (Hz) and damping ratio (-).

    Raises
    ------
    ConvergenceError
        When no start converges.
    """
    from scipy.optimize import curve_fit

    from towerwind.exceptions import ConvergenceError

    t = np.asarray(time, dtype=float)
    t = t - t[0]
    x = np.asarray(x, dtype=float)

    def model(t, c, a, z, f, ph):
        w = 2 * np.pi * f
        return c + a * np.exp(-z * w * t) * np.cos(w * np.sqrt(1 - z * z) * t + ph)

    best = None
    for ph in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        try:
            p, _ = curve_fit(model, t, x, p0=[x.mean(), np.ptp(x) / 2, 0.02,
                                              frequency_guess_hz, ph], maxfev=20000)
        except RuntimeError:
            continue
        r = float(np.sum((model(t, *p) - x) ** 2))
        if best is None or r < best[0]:
            best = (r, p)
    if best is None:
        raise ConvergenceError("fit_free_decay: no damped-sinusoid fit converged")
    return float(best[1][3]), abs(float(best[1][2]))
