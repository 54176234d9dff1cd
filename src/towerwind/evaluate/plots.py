"""Evaluation figures (thesis Figs 5.2-5.8): field maps, spectra, time series, frequency response.

Every function returns a :class:`matplotlib.figure.Figure` built without
``pyplot`` (no global figure registry, Agg canvas); :func:`save_figure` writes it
atomically and releases it.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from towerwind.evaluate._atomic import atomic_write
from towerwind.exceptions import InputDataError

__all__ = [
    "plot_band_errors",
    "plot_correlation_map",
    "plot_mean_wind_map",
    "plot_spectra",
    "plot_time_series",
    "plot_transfer_function",
    "release_figure",
    "save_figure",
    "series_style",
]


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path, *, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG atomically (temporary file, then rename) and release it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or pathlib.Path
        Target ``.png`` file; its directory must exist.
    dpi : int, optional
        Resolution (default 110).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    try:
        return atomic_write(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi))
    finally:
        release_figure(fig)


def release_figure(fig: Figure) -> None:
    """Free a figure: close it in pyplot if pyplot manages it, else clear it."""
    if getattr(fig.canvas, "manager", None) is not None:
        import matplotlib.pyplot as plt

        plt.close(fig)
    else:
        fig.clear()


def _field_map(values: xr.DataArray, *, hub_height, rotor_radius, title, label, cmap,
               vmin=None, vmax=None) -> Figure:
    if set(values.dims) != {"y", "z"}:
        raise InputDataError(f"map: expected dims ('y', 'z'), got {values.dims}")
    v = values.transpose("z", "y")
    fig = _new_figure(6.0, 5.2)
    ax = fig.add_subplot()
    mesh = ax.pcolormesh(v["y"].values, v["z"].values, v.values, shading="nearest", cmap=cmap,
                         vmin=vmin, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label=label)
    if hub_height is not None:
        ax.plot([0.0], [hub_height], marker="+", color="k", markersize=10)
        if rotor_radius is not None:
            ax.add_patch(Circle((0.0, hub_height), rotor_radius, fill=False, color="k", lw=1.5))
    ax.set_aspect("equal")
    # TurbSim's +y points left when looking downwind; inverting the axis shows the
    # field as seen from upwind of the rotor looking downwind.
    ax.invert_xaxis()
    ax.set_xlabel("y (m), positive to the left looking downwind")
    ax.set_ylabel("height z (m)")
    ax.set_title(title)
    return fig


def plot_correlation_map(cmap: xr.DataArray, *, hub_height=None, rotor_radius=None,
                         title="Correlation with the wind field") -> Figure:
    """Map of correlation coefficients over the field with the rotor circle (Figs 5.3, 5.6).

    Parameters
    ----------
    cmap : xarray.DataArray (-), dims (``y``, ``z``)
        From :func:`towerwind.evaluate.correlation_map`.
    hub_height : float (m), optional
        Rotor centre height (marked with +).
    rotor_radius : float (m), optional
        Rotor radius; the circle is drawn when given with ``hub_height``.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _field_map(cmap, hub_height=hub_height, rotor_radius=rotor_radius, title=title,
                      label="correlation coefficient (-)", cmap="viridis", vmin=None, vmax=1.0)


def plot_mean_wind_map(mean_u: xr.DataArray, *, hub_height=None, rotor_radius=None,
                       title="Mean wind speed") -> Figure:
    """Map of the time-mean streamwise wind with the rotor circle (Fig. 5.2).

    Parameters
    ----------
    mean_u : xarray.DataArray (m/s), dims (``y``, ``z``)
        From :func:`towerwind.evaluate.mean_wind_map`.
    hub_height : float (m), optional
        Rotor centre height (marked with +).
    rotor_radius : float (m), optional
        Rotor radius; the circle is drawn when given with ``hub_height``.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _field_map(mean_u, hub_height=hub_height, rotor_radius=rotor_radius, title=title,
                      label="mean u (m/s)", cmap="plasma")


def series_style(i: int, n: int, *, lines: bool = True) -> dict:
    """Matplotlib style of series ``i`` of ``n``: distinct colours beyond ten series.

    Up to ten series take the default cycle (C0-C9). More would repeat it (the truth and an
    estimate in the same colour), so they take the 20 colours of ``tab20`` and, for lines
    beyond 20, a second line style.
    """
    if n <= 10:
        return {"color": f"C{i % 10}"}
    import matplotlib

    style: dict = {"color": matplotlib.colormaps["tab20"](i % 20)}
    if lines and i >= 20:
        style["linestyle"] = ("-", "--", ":", "-.")[(i // 20) % 4]
    return style


def plot_spectra(spectra: xr.Dataset, *, frequencies: Mapping[str, float] | None = None,
                 units="m/s", title="Power spectral density", f_max=None) -> Figure:
    """Log-log PSDs with turbine frequencies marked as labelled vertical lines (Figs 5.7-5.8).

    Parameters
    ----------
    spectra : xarray.Dataset
        One PSD per variable on ``frequency`` (Hz), e.g. from
        :func:`towerwind.evaluate.signal_spectra`.
    frequencies : mapping of str to float (Hz), optional
        Label -> frequency, e.g. from :func:`towerwind.evaluate.turbine_frequencies`.
    units : str, optional
        Units of the signals (the PSD axis shows units^2/Hz).
    title : str, optional
        Axes title.
    f_max : float (Hz), optional
        Upper end of the frequency axis (default: the Nyquist frequency).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not spectra.data_vars:
        raise InputDataError("plot_spectra: no spectrum to plot")
    f = spectra["frequency"].values
    pos = f > 0
    fig = _new_figure(7.5, 4.5)
    ax = fig.add_subplot()
    f_top = f_max if f_max is not None else f[-1]
    shown = pos & (f <= f_top)
    lows, highs = [], []
    n_series = len(spectra.data_vars)
    for k, (name, da) in enumerate(spectra.data_vars.items()):
        p = np.asarray(da.values, dtype=float)
        ax.loglog(f[pos], p[pos], label=str(name), lw=1.1, **series_style(k, n_series))
        vis = p[shown][np.isfinite(p[shown]) & (p[shown] > 0)]
        if vis.size:
            lows.append(vis.min())
            highs.append(vis.max())
    ax.set_xlim(f[pos][0], f_top)
    if lows:
        # Limit the axis to the shown band: spectra beyond f_max can fall to the
        # quantisation floor and would squeeze the interesting decades.
        ax.set_ylim(0.5 * min(lows), 3.0 * max(highs))
    for i, (label, fr) in enumerate((frequencies or {}).items()):
        ax.axvline(fr, color="0.35", ls="--", lw=0.9)
        # Alternate label heights so close lines (1P, tower FA) stay readable.
        ax.text(fr, 0.97 - 0.07 * (i % 3), f" {label} {fr:.3g} Hz", rotation=0,
                transform=ax.get_xaxis_transform(), va="top", ha="left", fontsize=8,
                bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none", "pad": 1})
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"PSD (({units})$^2$/Hz)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return fig


def plot_time_series(time, series: Mapping[str, object], *, ylabel: str, title="",
                     scale=1.0, t_window=None, zoom=None) -> Figure:
    """Several signals against time in one axes (Figs 5.4-5.5).

    Parameters
    ----------
    time : array_like of shape (n,) (s)
        Common time axis.
    series : mapping of str to array_like of shape (n,)
        Label -> signal; drawn in order (truth first reads best).
    ylabel : str
        Axis label, with units.
    title : str, optional
        Axes title.
    scale : float, optional
        Factor applied to every signal before plotting (e.g. 1e-3 for N -> kN).
    t_window : tuple of float (s), optional
        ``(t0, t1)``: plot only this part (whole record by default).
    zoom : tuple of float (s), optional
        ``(t0, t1)``: add a second axes showing this part enlarged.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InputDataError
        A series whose length differs from ``time``.
    """
    t = np.asarray(time, dtype=float)
    data = {}
    for label, y in series.items():
        y = np.asarray(y, dtype=float)
        if y.shape != t.shape:
            raise InputDataError(f"plot_time_series: {label} has {y.size} samples, time {t.size}")
        data[str(label)] = scale * y
    windows = [t_window] + ([tuple(zoom)] if zoom is not None else [])
    fig = _new_figure(9.0, 3.6 * len(windows))
    axes = np.atleast_1d(fig.subplots(len(windows), 1))
    for ax, win in zip(axes, windows, strict=True):
        sel = np.ones(t.shape, bool) if win is None else (t >= win[0]) & (t <= win[1])
        for k, (label, y) in enumerate(data.items()):
            ax.plot(t[sel], y[sel], lw=0.8, label=label, **series_style(k, len(data)))
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title(title)
    if zoom is not None:
        axes[0].axvspan(zoom[0], zoom[1], color="0.85", zorder=0)
    return fig


def plot_transfer_function(tf: xr.Dataset, *, title="Estimate / truth frequency response",
                           f_max=2.0) -> Figure:
    """Gain, phase and coherence of an H1 frequency-response estimate.

    Parameters
    ----------
    tf : xarray.Dataset
        From :func:`towerwind.evaluate.transfer_function_estimate` (``gain``,
        ``phase`` in rad, ``coherence`` on ``frequency`` in Hz).
    title : str, optional
        Figure title.
    f_max : float (Hz), optional
        Upper end of the frequency axis (default 2 Hz).

    Returns
    -------
    matplotlib.figure.Figure
    """
    f = tf["frequency"].values
    sel = (f > 0) & (f <= f_max)
    fig = _new_figure(7.5, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].loglog(f[sel], tf["gain"].values[sel])
    axes[0].axhline(1.0, color="0.5", lw=0.8)
    axes[0].set_ylabel("gain (-)")
    axes[1].semilogx(f[sel], np.degrees(tf["phase"].values[sel]))
    axes[1].set_ylabel("phase (deg)")
    axes[2].semilogx(f[sel], tf["coherence"].values[sel])
    axes[2].set_ylim(0.0, 1.02)
    axes[2].set_ylabel("coherence (-)")
    axes[2].set_xlabel("frequency (Hz)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(title)
    return fig


def plot_band_errors(errors: Mapping[str, Mapping[str, float]], *, ylabel="error RMS (m/s)",
                     title="Error by frequency band") -> Figure:
    """Grouped bars of each estimate's error RMS per frequency band.

    Parameters
    ----------
    errors : mapping of str to mapping of str to float
        Estimate name to :func:`towerwind.evaluate.band_error_rms` output (the
        ``"total"`` entry is left out of the bars and shown in the legend).
    ylabel, title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InputDataError
        No estimates, or estimates with different bands.
    """
    if not errors:
        raise InputDataError("plot_band_errors: no estimates")
    names = list(errors)
    bands = [k for k in errors[names[0]] if k != "total"]
    for n in names[1:]:
        if [k for k in errors[n] if k != "total"] != bands:
            raise InputDataError(f"plot_band_errors: {n!r} has other bands than {names[0]!r}")
    fig = _new_figure(max(6.0, 1.2 * len(bands) + 2.0) + 3.5, 4.0)
    ax = fig.subplots()
    x = np.arange(len(bands))
    w = 0.8 / len(names)
    for i, n in enumerate(names):
        vals = [errors[n][b] for b in bands]
        total = errors[n].get("total")
        label = n if total is None else f"{n} (total {total:.3g})"
        ax.bar(x + (i - 0.5 * (len(names) - 1)) * w, vals, w, label=label,
               **series_style(i, len(names), lines=False))
    ax.set_xticks(x, [f"{b} Hz" for b in bands])
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    # outside the axes: with many estimates an inside legend hides the bars
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(title)
    return fig
