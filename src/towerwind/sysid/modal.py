"""Modal parameters of discrete state-space models."""

from __future__ import annotations

import numpy as np

__all__ = ["modes_of"]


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
        response ``|C v w^H B| / |1 - |lambda||``, the resonant residue).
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
    modes.sort(key=lambda d: d["frequency_hz"])
    return modes
