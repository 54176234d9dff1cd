"""Figures of the identification: singular values (thesis Fig 3.4), time/frequency fit (Fig 3.7)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from towerwind.sysid.model import StateSpaceModel

__all__ = ["plot_comparison", "plot_singular_values"]


def plot_singular_values(model: StateSpaceModel, path: str | Path | None = None, ax=None):
    """Singular values of the projection with the chosen order and the noise floor.

    Parameters
    ----------
    model : StateSpaceModel
        Identified model (``meta["singular_values"]`` and ``meta["order_selection"]``).
    path : str or pathlib.Path, optional
        Save the figure there (PNG/PDF/SVG by extension).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    sv = np.asarray(model.meta.get("singular_values", []), dtype=float)
    fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(6, 4))
    k = np.arange(1, sv.size + 1)
    ax.semilogy(k, sv, "o-", ms=4, label="singular values")
    n = model.order
    if n <= sv.size:
        ax.semilogy([n], [sv[n - 1]], "rs", ms=9, mfc="none", label=f"order {n}")
    floor = model.meta.get("order_selection", {}).get("floor")
    if floor:
        ax.axhline(floor, color="gray", ls="--", lw=1, label="noise floor (median of tail)")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value")
    ax.set_title(f"{model.meta.get('settings', {}).get('method', '')} projection")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig


def plot_comparison(model: StateSpaceModel, u: np.ndarray, y: np.ndarray,
                    path: str | Path | None = None, *, title: str = "", t0: float = 0.0):
    """Measured vs simulated output in time and frequency (amplitude spectrum).

    Parameters
    ----------
    model : StateSpaceModel
    u, y : ndarray of shape (N,)
        Physical input and output at the model's sample time.
    path : str or pathlib.Path, optional
    title : str, optional
    t0 : float, optional (s)
        Time of the first sample (axis labels).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    ysim = model.simulate(u, model.estimate_initial_state(u, y))
    y = np.asarray(y, dtype=float).ravel()
    ysim = np.asarray(ysim).ravel()
    t = t0 + model.dt * np.arange(y.size)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5))
    a1.plot(t, y, lw=0.8, label="measured")
    a1.plot(t, ysim, lw=0.8, label=f"simulated (VAF {float(np.mean(model.vaf(u, y))):.1f} %)")
    a1.set_xlabel("time (s)")
    a1.set_ylabel(f"{model.output_names[0]} ({model.output_units[0]})")
    a1.legend(loc="upper right")
    a1.set_title(title)
    f = np.fft.rfftfreq(y.size, model.dt)
    amp = lambda x: 2 * np.abs(np.fft.rfft(x - x.mean())) / x.size  # noqa: E731
    a2.loglog(f[1:], amp(y)[1:], lw=0.6, label="measured")
    a2.loglog(f[1:], amp(ysim)[1:], lw=0.6, label="simulated")
    a2.set_xlabel("frequency (Hz)")
    a2.set_ylabel(f"|{model.output_names[0]}(f)|")
    a2.grid(True, which="both", alpha=0.3)
    a2.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig
