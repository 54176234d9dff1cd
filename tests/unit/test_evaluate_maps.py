"""Field maps of towerwind.evaluate: time alignment, correlation, rotor disk, npz reading."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from towerwind.evaluate import (
    as_wind_field,
    correlation_map,
    correlation_map_summary,
    field_simulation_time,
    mean_wind_map,
    rotor_disk_mask,
    rotor_disk_mean_wind,
)
from towerwind.exceptions import InputDataError

DT = 0.05
OFFSET = -5.0  # slice 0 reaches the rotor at t_sim = -5 s
Y = np.linspace(-40.0, 40.0, 9)
Z = np.linspace(50.0, 130.0, 9)
HUB = 90.0


def _smooth_noise(n, rng, f_cut=0.5):
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[np.fft.rfftfreq(n, DT) > f_cut] = 0.0
    x = np.fft.irfft(spec, n)
    return x / x.std()


def _field(u):
    return xr.Dataset(
        {"u": (("time", "y", "z"), u)},
        coords={"time": np.arange(u.shape[0]) * DT, "y": Y, "z": Z},
        attrs={"hub_height": HUB, "time_offset_s": OFFSET},
    )


@pytest.fixture(scope="module")
def known_field():
    """u = 12 + s(t) + sigma(y, z) n_yz(t) with independent n: rho(s, u) = 1/sqrt(1 + sigma^2)."""
    rng = np.random.default_rng(2)
    nt = 8000
    s = _smooth_noise(nt, rng)
    sigma = 0.1 + 0.02 * (np.abs(Y)[:, None] + np.abs(Z - HUB)[None, :])
    noise = rng.standard_normal((nt, Y.size, Z.size))
    u = 12.0 + s[:, None, None] + sigma[None] * noise
    return _field(u), s, sigma


def test_field_simulation_time_adds_the_offset(known_field):
    field, _, _ = known_field
    t = field_simulation_time(field)
    assert t[0] == pytest.approx(OFFSET)
    assert t[1] - t[0] == pytest.approx(DT)
    assert field_simulation_time(field, time_offset_s=0.0)[0] == 0.0


def test_correlation_map_matches_theory(known_field):
    field, s, sigma = known_field
    sim_t = field_simulation_time(field)
    cmap = correlation_map(s, sim_t, field)
    expected = 1.0 / np.sqrt(1.0 + sigma**2)
    assert cmap.dims == ("y", "z")
    assert np.allclose(cmap.values, expected, atol=0.02)
    assert cmap.attrs["n_samples"] == s.size


def test_correlation_map_interpolates_a_finer_signal_onto_field_times(known_field):
    field, s, sigma = known_field
    sim_t = field_simulation_time(field)
    # The signal at 5x the field rate (exactly interpolating the smooth s), on sim time.
    fine_t = np.arange(sim_t[0], sim_t[-1], DT / 5)
    fine_s = np.interp(fine_t, sim_t, s)
    cmap = correlation_map(fine_s, fine_t, field)
    assert np.allclose(cmap.values, 1.0 / np.sqrt(1.0 + sigma**2), atol=0.02)


def test_wrong_time_alignment_lowers_the_correlation(known_field):
    field, s, _ = known_field
    sim_t = field_simulation_time(field)
    right = correlation_map(s, sim_t, field).sel(y=0.0, z=HUB)
    # The same signal interpreted with the field's raw time (offset ignored).
    wrong = correlation_map(s, sim_t, field, time_offset_s=0.0).sel(y=0.0, z=HUB)
    assert float(right) > 0.98
    assert float(wrong) < 0.5


def test_correlation_map_time_window_and_nan_signal(known_field):
    field, s, _ = known_field
    sim_t = field_simulation_time(field)
    s_nan = s.copy()
    s_nan[:1000] = np.nan
    cmap = correlation_map(s_nan, sim_t, field, t_min=100.0)
    assert cmap.attrs["t_first"] >= 100.0
    assert cmap.attrs["n_samples"] == int(np.sum(sim_t >= 100.0))
    with pytest.raises(InputDataError, match="overlap"):
        correlation_map(s, sim_t + 1e4, field)
    with pytest.raises(InputDataError, match="increasing"):
        correlation_map(s, sim_t[::-1], field)
    with pytest.raises(InputDataError, match="constant"):
        correlation_map(np.ones_like(s), sim_t, field)


def test_rotor_disk_mask_points():
    y = np.array([-30.0, -20.0, 0.0, 20.0])
    z = np.array([60.0, 70.0, 90.0, 111.0])
    m = rotor_disk_mask(y, z, 90.0, 20.0)
    assert bool(m.sel(y=0.0, z=90.0)) and bool(m.sel(y=20.0, z=90.0))
    assert bool(m.sel(y=0.0, z=70.0))
    assert not bool(m.sel(y=0.0, z=111.0)) and not bool(m.sel(y=-20.0, z=70.0))
    assert not bool(m.sel(y=-30.0, z=90.0))
    with pytest.raises(InputDataError, match="rotor_radius"):
        rotor_disk_mask(y, z, 90.0, -1.0)


def test_rotor_disk_mean_and_mean_map_of_a_known_field():
    nt = 50
    t = np.arange(nt) * DT
    # u = z/10 + time ramp: the mean over a symmetric disk is HUB/10 + ramp.
    u = np.broadcast_to(Z[None, None, :] / 10.0, (nt, Y.size, Z.size)) + t[:, None, None]
    field = _field(np.array(u))
    disk = rotor_disk_mean_wind(field, HUB, 30.0)
    assert np.allclose(disk.values, HUB / 10.0 + t)
    assert disk["time"].values[0] == pytest.approx(OFFSET)
    mean_u = mean_wind_map(field, t_min=OFFSET + 10 * DT)
    assert np.allclose(mean_u.sel(y=0.0).values, Z / 10.0 + t[10:].mean())
    with pytest.raises(InputDataError, match="no wind-field grid point"):
        rotor_disk_mean_wind(field, 500.0, 1.0)


def test_correlation_map_summary_inside_outside():
    values = np.full((Y.size, Z.size), 0.2)
    inside = rotor_disk_mask(Y, Z, HUB, 25.0).values
    values[inside] = 0.8
    values[4, 4] = 0.95
    cmap = xr.DataArray(values, coords={"y": Y, "z": Z}, dims=("y", "z"))
    s = correlation_map_summary(cmap, hub_height=HUB, rotor_radius=25.0)
    assert s["max"] == pytest.approx(0.95) and s["at_hub"] == pytest.approx(0.95)
    assert (s["y_at_max"], s["z_at_max"]) == (0.0, HUB)
    n_in = int(inside.sum())
    assert s["mean_inside_rotor"] == pytest.approx((0.8 * (n_in - 1) + 0.95) / n_in)
    assert s["mean_outside_rotor"] == pytest.approx(0.2)
    assert math.isnan(correlation_map_summary(cmap, hub_height=HUB)["mean_inside_rotor"])


def test_as_wind_field_reads_the_shared_npz_layout(tmp_path):
    nt = 20
    u = np.random.default_rng(0).random((nt, Y.size, Z.size)).astype(np.float32)
    path = tmp_path / "case_wind_u.npz"
    # InflowWind's offset -(grid width / 2) / U = -40 m / 8 m/s = OFFSET.
    np.savez(path, u=u, y=Y, z=Z, dt=DT, t=np.arange(nt) * DT, hub_height=HUB,
             u_hub_mean_header=8.0, periodic=False, sim_time_offset_s=OFFSET)
    field = as_wind_field(path)
    assert field["u"].dims == ("time", "y", "z")
    assert np.array_equal(field["u"].values, u)
    assert field_simulation_time(field)[3] == pytest.approx(OFFSET + 3 * DT)
    assert field.attrs["hub_height"] == HUB


def test_as_wind_field_errors(tmp_path):
    with pytest.raises(InputDataError, match="does not exist"):
        as_wind_field(tmp_path / "missing.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, y=Y, z=Z)
    with pytest.raises(InputDataError, match="lacks"):  # towerwind.wind's own check
        as_wind_field(bad)
    (tmp_path / "x.txt").write_text("1")
    with pytest.raises(InputDataError, match="suffix"):
        as_wind_field(tmp_path / "x.txt")
    with pytest.raises(InputDataError, match="dims"):
        as_wind_field(xr.Dataset({"u": (("t", "y"), np.zeros((2, 2)))}))
