"""Rotor averages, hub point and time alignment against analytic fields."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.wind import (
    blade_node_positions,
    check_field_covers_rotor,
    disk_average_weights,
    hub_height_wind,
    rotor_effective_wind_speed,
)

U = 10.0
OFFSET = -7.0


def _field(func, nt=200, dt=0.1, ny=15, nz=13, width=140.0, height=130.0, hub=90.0, periodic=0):
    t = dt * np.arange(nt)
    y = np.linspace(-width / 2, width / 2, ny)
    z = hub + np.linspace(-height / 2, height / 2, nz)
    tt, yy, zz = np.meshgrid(t, y, z, indexing="ij")
    u = func(tt, yy, zz)
    return xr.Dataset(
        {"u": (("time", "y", "z"), u), "v": (("time", "y", "z"), 0.0 * u),
         "w": (("time", "y", "z"), 0.5 + 0.0 * u)},
        coords={"time": t, "y": y, "z": z},
        attrs={"hub_height": hub, "mean_wind_speed": U, "time_offset_s": OFFSET,
               "periodic": periodic, "source": "analytic"},
    )


def test_weights_sum_to_one_and_average_linear_field_exactly():
    y = np.linspace(-70, 70, 15)
    z = 90 + np.linspace(-65, 65, 13)
    w = disk_average_weights(y, z, 90.0, 63.0, 1.5)
    assert w.shape == (15, 13) and np.all(w >= 0) and w.sum() == pytest.approx(1.0)
    # Bilinear interpolation is exact for a linear field and the annulus is symmetric.
    yy, zz = np.meshgrid(y, z, indexing="ij")
    assert np.sum(w * (3.0 + 0.2 * yy + 0.05 * zz)) == pytest.approx(3.0 + 0.05 * 90.0, rel=1e-9)
    # Weights vanish outside the annulus' bounding cells.
    assert np.all(w[np.abs(yy) > 63.0 + 10.0] == 0.0)


def test_area_average_of_quadratic_matches_annulus_integral():
    # <(z - zh)^2> over r_h <= r <= R equals (R^2 + r_h^2)/4; linear interpolation of a
    # quadratic overestimates it by at most h^2/4 (h = grid step).
    R, rh = 63.0, 1.5
    ds = _field(lambda t, y, z: (z - 90.0) ** 2, nt=3, nz=27)
    got = rotor_effective_wind_speed(ds, 90.0, R, rh).values
    h = ds.z.values[1] - ds.z.values[0]
    exact = (R**2 + rh**2) / 4.0
    assert np.all(got >= exact - 1e-6) and np.all(got - exact <= h**2 / 4.0)


def test_area_time_coordinate_includes_offset_and_convection():
    ds = _field(lambda t, y, z: 5.0 + 0.3 * t)
    x = -5.0
    rews = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, x=x)
    np.testing.assert_allclose(rews.time.values, ds.time.values + OFFSET + x / U)
    assert rews.attrs["units"] == "m/s" and rews.time.attrs["units"] == "s"
    tq = np.array([-6.5, 0.0, 9.0])
    r2 = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, x=x, time=tq)
    # Slice k (u = 5 + 0.3 k dt) reaches x at k dt + OFFSET + x/U.
    np.testing.assert_allclose(r2.values, 5.0 + 0.3 * (tq - OFFSET - x / U), rtol=1e-12)
    with pytest.raises(InputDataError, match="simulation times"):
        rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, time=[100.0])


def test_hub_height_wind_frozen_turbulence_and_periodic_wrap():
    ds = _field(lambda t, y, z: 5.0 + 0.3 * t + 0.01 * z)
    tq = np.array([-5.0, 3.05, 10.0])
    hub = hub_height_wind(ds, time=tq, x=2.0)
    np.testing.assert_allclose(hub.values, 5.0 + 0.3 * (tq - OFFSET - 0.2) + 0.9, rtol=1e-12)
    assert hub.name == "Wind1VelX" and hub.attrs["units"] == "m/s"
    assert float(hub_height_wind(ds, component="w").mean()) == pytest.approx(0.5)
    per = _field(lambda t, y, z: np.sin(2 * np.pi * t / 20.0), periodic=1)
    per.attrs["time_offset_s"] = 0.0
    t = np.array([1.234, 1.234 + 20.0, 1.234 - 60.0])
    vals = hub_height_wind(per, time=t).values
    assert vals == pytest.approx(np.full(3, vals[0]))
    assert vals[0] == pytest.approx(np.sin(2 * np.pi * 1.234 / 20.0), abs=2e-3)
    with pytest.raises(InputDataError, match="outside"):
        hub_height_wind(ds, hub_height=500.0)


def test_blade_node_positions_follow_openfast_conventions():
    r = np.array([10.0])
    x, y, z = blade_node_positions([0.0, 90.0], r, 90.0)
    # Azimuth 0: blade 1 up; 90 deg later (clockwise looking downwind) it points to the right,
    # i.e. negative y (y is positive to the left looking downwind).
    assert (y[0, 0, 0], z[0, 0, 0]) == pytest.approx((0.0, 100.0))
    assert (y[1, 0, 0], z[1, 0, 0]) == pytest.approx((-10.0, 90.0))
    assert (y[0, 1, 0], z[0, 1, 0]) == pytest.approx((-10 * np.sin(2 * np.pi / 3),
                                                      90 + 10 * np.cos(2 * np.pi / 3)))
    # Nose-up tilt moves the upper blade downwind; positive precone moves every tip downwind.
    xt, _, zt = blade_node_positions([0.0], r, 90.0, x_apex=-5.0, shaft_tilt_deg=5.0)
    assert xt[0, 0, 0] == pytest.approx(-5.0 + 10 * np.sin(np.radians(5.0)))
    assert zt[0, 0, 0] == pytest.approx(90.0 + 10 * np.cos(np.radians(5.0)))
    xc, _, _ = blade_node_positions([0.0], r, 90.0, precone_deg=-2.5)
    assert np.all(xc < 0)


def test_blade_points_average_of_linear_shear_is_hub_value():
    ds = _field(lambda t, y, z: 8.0 + 0.04 * (z - 90.0) + 0.02 * y)
    t = np.linspace(0.0, 10.0, 37)
    az = 360.0 * t / 4.0
    rews = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, "blade_points", azimuth_deg=az,
                                      time=t, node_radii=np.linspace(1.5, 63.0, 19))
    np.testing.assert_allclose(rews.values, 8.0, atol=1e-10)
    shaft = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, "blade_points", azimuth_deg=az,
                                       time=t, shaft_tilt_deg=5.0, along_shaft=True)
    tau = np.radians(5.0)
    np.testing.assert_allclose(shaft.values, 8.0 * np.cos(tau) - 0.5 * np.sin(tau), atol=2e-3)
    da = xr.DataArray(az, coords={"time": t}, dims="time")
    from_da = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, "blade_points", azimuth_deg=da,
                                         node_radii=np.linspace(1.5, 63.0, 19))
    np.testing.assert_allclose(from_da.values, rews.values)


def test_blade_points_sees_each_node_at_its_own_convection_time():
    ds = _field(lambda t, y, z: 5.0 + 0.3 * t)
    t = np.array([0.0, 2.0])
    radii = np.linspace(1.5, 63.0, 19)
    rews = rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, "blade_points", azimuth_deg=[0, 45],
                                      time=t, x=-5.0, node_radii=radii, precone_deg=-2.5)
    # Coned nodes sit upwind of the apex by r sin(2.5 deg), so they see the field earlier.
    x_mean = -5.0 + radii.mean() * np.sin(np.radians(-2.5))
    np.testing.assert_allclose(rews.values, 5.0 + 0.3 * (t - OFFSET - x_mean / U), rtol=1e-12)


def test_check_field_covers_rotor():
    ds = _field(lambda t, y, z: 0 * t + 8.0, width=100.0, height=130.0)
    check_field_covers_rotor(ds, 90.0, 50.0)
    with pytest.raises(ConfigurationError, match=r"needs y \[-63, 63\] m and z \[27, 153\] m"):
        check_field_covers_rotor(ds, 90.0, 63.0)
    with pytest.raises(ConfigurationError, match="needs"):
        rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "lidar"}, "method"),
        ({"hub_radius": 70.0}, "hub_radius"),
        ({"tip_radius": -1.0}, "tip_radius"),
        ({"method": "blade_points"}, "azimuth_deg"),
        ({"method": "blade_points", "azimuth_deg": [0.0, 1.0]}, "time"),
        ({"outside": "extrapolate"}, "outside"),
    ],
)
def test_bad_arguments(kwargs, match):
    ds = _field(lambda t, y, z: 0 * t + 8.0)
    kw = {"hub_height": 90.0, "tip_radius": 63.0, "hub_radius": 1.5, **kwargs}
    with pytest.raises(ConfigurationError, match=match):
        rotor_effective_wind_speed(ds, **kw)
    with pytest.raises(TypeError):
        rotor_effective_wind_speed(ds, 90.0, 63.0, 1.5, n_blade=3)
