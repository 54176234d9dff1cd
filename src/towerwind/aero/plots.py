"""Plots of coefficient surfaces (matplotlib, object API: no pyplot state)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from towerwind.aero.surfaces import _check_surface
from towerwind.exceptions import InputDataError

__all__ = ["plot_coefficient_contours", "plot_tsr_slices"]


def _save(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, dpi=120)
    return fig


def _need_values(s: xr.Dataset, dims: tuple[str, ...], plot: str) -> None:
    """Refuse a surface too small for ``plot`` before matplotlib fails obscurely."""
    for dim in dims:
        if s[dim].size < 2:
            raise InputDataError(f"{plot} needs at least 2 {dim} values, the surface has "
                                 f"{s[dim].size}")


def plot_coefficient_contours(surface: xr.Dataset, *, path: str | Path | None = None,
                              levels: int = 21) -> Figure:
    """Filled contours of C_P and C_T over tip-speed ratio (x) and pitch (y).

    C_P is clipped below at 0 for the colour scale (negative power is shown as
    the lowest level); unconverged points, if any, are marked with crosses.

    Parameters
    ----------
    surface : xarray.Dataset
        From :func:`towerwind.aero.coefficient_surface`.
    path : str or path, optional
        Also save the figure there (PNG by suffix).
    levels : int, optional
        Number of contour levels.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InputDataError
        Fewer than 2 TSR or pitch values (no area to contour).
    """
    s = _check_surface(surface)
    _need_values(s, ("tsr", "pitch"), "a contour plot")
    lam = s.tsr.values
    beta = s.pitch.values
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, var, label in ((axes[0], "CP", "$C_P$"), (axes[1], "CT", "$C_T$")):
        z = np.asarray(s[var].values, dtype=float).T
        if var == "CP":
            z = np.clip(z, 0.0, None)
        cs = ax.contourf(lam, beta, z, levels=levels, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=label)
        if var == "CP":
            k = np.unravel_index(int(np.nanargmax(z)), z.shape)
            lab = (f"max {z[k]:.3f} at $\\lambda$={lam[k[1]]:.2f}, "
                   f"$\\beta$={beta[k[0]]:.1f}°")
            ax.plot(lam[k[1]], beta[k[0]], "w*", ms=10, label=lab)
            ax.legend(loc="upper right", fontsize=8)
        if "converged" in s and not bool(s.converged.all()):
            bad = ~np.asarray(s.converged.values).T
            bb, ll = np.meshgrid(beta, lam, indexing="ij")
            ax.plot(ll[bad], bb[bad], "rx", ms=4)
        ax.set_xlabel("tip-speed ratio $\\lambda$ (-)")
        ax.set_title(f"{label} ({s.attrs.get('turbine', '')})")
    axes[0].set_ylabel("pitch $\\beta$ (deg)")
    return _save(fig, path)


def plot_tsr_slices(surface: xr.Dataset, pitch_deg: Sequence[float] = (0.0, 5.0, 10.0, 20.0),
                    *, path: str | Path | None = None) -> Figure:
    """C_P and C_T against tip-speed ratio at a few pitch angles.

    Parameters
    ----------
    surface : xarray.Dataset
        From :func:`towerwind.aero.coefficient_surface`.
    pitch_deg : sequence of float (deg), optional
        Pitch angles to show; each is drawn at the nearest grid pitch.
    path : str or path, optional
        Also save the figure there.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InputDataError
        Fewer than 2 TSR values (no curve to draw).
    """
    s = _check_surface(surface)
    _need_values(s, ("tsr",), "a TSR-slice plot")
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    # several requested angles can share the nearest grid pitch: draw each curve once
    shown = dict.fromkeys(float(s.pitch.sel(pitch=float(b), method="nearest"))
                          for b in pitch_deg)
    for b in shown:
        sl = s.sel(pitch=b)
        lab = f"$\\beta$ = {float(sl.pitch):.1f}°"
        axes[0].plot(s.tsr.values, sl.CP.values, label=lab)
        axes[1].plot(s.tsr.values, sl.CT.values, label=lab)
    axes[0].axhline(16 / 27, color="k", ls=":", lw=1, label="Betz 16/27")
    for ax, lab in ((axes[0], "$C_P$ (-)"), (axes[1], "$C_T$ (-)")):
        ax.set_xlabel("tip-speed ratio $\\lambda$ (-)")
        ax.set_ylabel(lab)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylim(bottom=max(-0.2, float(np.nanmin(s.CP.values))))
    fig.suptitle(f"{s.attrs.get('turbine', '')}: steady BEM")
    return _save(fig, path)
