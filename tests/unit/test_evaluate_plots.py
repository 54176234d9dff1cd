"""Figures of towerwind.evaluate: content (circle, marks) and atomic PNG output."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from matplotlib.image import imread
from matplotlib.patches import Circle

from towerwind.evaluate import (
    plot_correlation_map,
    plot_mean_wind_map,
    plot_spectra,
    plot_time_series,
    plot_transfer_function,
    save_figure,
    signal_spectra,
    transfer_function_estimate,
)
from towerwind.exceptions import InputDataError

Y = np.linspace(-60.0, 60.0, 7)
Z = np.linspace(30.0, 150.0, 7)


def _map():
    return xr.DataArray(np.random.default_rng(0).random((Y.size, Z.size)),
                        coords={"y": Y, "z": Z}, dims=("y", "z"))


def _assert_png(path, width_px, height_px):
    img = imread(path)
    assert img.shape[:2] == (height_px, width_px)
    assert np.ptp(img[..., :3]) > 0  # not blank


def test_correlation_map_draws_the_rotor_circle(tmp_path):
    fig = plot_correlation_map(_map(), hub_height=90.0, rotor_radius=35.0)
    circles = [p for p in fig.axes[0].patches if isinstance(p, Circle)]
    assert len(circles) == 1
    assert circles[0].center == (0.0, 90.0) and circles[0].radius == 35.0
    assert fig.axes[0].xaxis_inverted()  # seen looking downwind: +y to the left
    path = save_figure(fig, tmp_path / "corr.png", dpi=50)
    _assert_png(path, 300, 260)
    assert [p.name for p in tmp_path.iterdir()] == ["corr.png"]  # no temporary left


def test_mean_map_without_radius_has_no_circle(tmp_path):
    fig = plot_mean_wind_map(_map(), hub_height=90.0)
    assert not [p for p in fig.axes[0].patches if isinstance(p, Circle)]
    save_figure(fig, tmp_path / "mean.png", dpi=40)
    with pytest.raises(InputDataError, match="dims"):
        plot_mean_wind_map(_map().rename(y="a"))


def test_spectra_marks_frequencies_with_labels(tmp_path):
    rng = np.random.default_rng(1)
    spectra = signal_spectra({"hub": rng.standard_normal(4000), "est": rng.standard_normal(4000)},
                             0.05)
    marks = {"1P": 0.2, "3P": 0.6, "tower FA": 0.34}
    fig = plot_spectra(spectra, frequencies=marks)
    ax = fig.axes[0]
    vertical = sorted(line.get_xdata()[0] for line in ax.lines
                      if len(set(line.get_xdata())) == 1)
    assert vertical == pytest.approx(sorted(marks.values()))
    texts = " ".join(t.get_text() for t in ax.texts)
    assert all(label in texts for label in marks)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["hub", "est"]
    save_figure(fig, tmp_path / "psd.png", dpi=40)


def test_time_series_and_transfer_function_figures(tmp_path):
    t = np.arange(2000) * 0.05
    x = np.sin(0.3 * t)
    fig = plot_time_series(t, {"truth": x, "estimate": 1.1 * x}, ylabel="m/s", zoom=(10, 20))
    assert len(fig.axes) == 2
    assert np.allclose(fig.axes[0].lines[1].get_ydata(), 1.1 * x)
    save_figure(fig, tmp_path / "ts.png", dpi=40)
    with pytest.raises(InputDataError, match="samples"):
        plot_time_series(t, {"bad": x[:10]}, ylabel="m/s")
    tf = transfer_function_estimate(x + 0.1 * np.cos(3 * t), x, 0.05, nperseg=256)
    fig = plot_transfer_function(tf)
    assert len(fig.axes) == 3
    save_figure(fig, tmp_path / "tf.png", dpi=40)


def test_save_figure_failure_leaves_no_partial_file(tmp_path):
    fig = plot_mean_wind_map(_map())
    with pytest.raises(InputDataError, match="does not exist"):
        save_figure(fig, tmp_path / "missing_dir" / "x.png")
    assert list(tmp_path.iterdir()) == []


def test_many_series_keep_distinct_colours():
    # with more than ten estimates the default cycle repeats: the truth and one estimate
    # were drawn in the same colour (acceptance dry run, 13 series from evaluate)
    import matplotlib.colors as mcolors

    from towerwind.evaluate.plots import plot_band_errors

    f = np.linspace(0.0, 5.0, 50)
    names = [f"s{i}" for i in range(13)]
    spec = xr.Dataset({n: ("frequency", np.exp(-f) + i) for i, n in enumerate(names)},
                      coords={"frequency": f})
    fig = plot_spectra(spec)
    cols = {mcolors.to_hex(line.get_color()) for line in fig.axes[0].get_lines()
            if line.get_label() in names}
    assert len(cols) == 13
    t = np.arange(10.0)
    fig = plot_time_series(t, {n: t + i for i, n in enumerate(names)}, ylabel="u")
    cols = {mcolors.to_hex(line.get_color()) for line in fig.axes[0].get_lines()}
    assert len(cols) == 13
    fig = plot_band_errors({n: {"0-1": 0.1 * i, "1-2": 0.2, "total": 0.3} for i, n in
                            enumerate(names)})
    bars = {mcolors.to_hex(c.patches[0].get_facecolor()) for c in fig.axes[0].containers}
    assert len(bars) == 13
