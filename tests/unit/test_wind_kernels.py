"""numba field sampler against a NumPy/SciPy twin (RegularGridInterpolator)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.interpolate import RegularGridInterpolator

from towerwind.exceptions import InputDataError
from towerwind.wind import _kernels, sample_field

T0, DT, Y0, DY, Z0, DZ = -2.5, 0.2, -30.0, 7.5, 20.0, 5.0


def _grid(rng, dtype=np.float64, shape=(40, 9, 7)):
    a = rng.normal(10.0, 2.0, size=shape).astype(dtype)
    t = T0 + DT * np.arange(shape[0])
    y = Y0 + DY * np.arange(shape[1])
    z = Z0 + DZ * np.arange(shape[2])
    return a, t, y, z


def _twin(a, t, y, z, tq, yq, zq):
    """NumPy/SciPy twin: trilinear interpolation with clamping to the grid."""
    interp = RegularGridInterpolator((t, y, z), a.astype(float), method="linear")
    pts = np.column_stack([np.clip(tq, t[0], t[-1]), np.clip(yq, y[0], y[-1]),
                           np.clip(zq, z[0], z[-1])])
    return interp(pts)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_points_match_twin_inside(dtype):
    rng = np.random.default_rng(1)
    a, t, y, z = _grid(rng, dtype)
    n = 500
    tq = rng.uniform(t[0], t[-1], n)
    yq = rng.uniform(y[0], y[-1], n)
    zq = rng.uniform(z[0], z[-1], n)
    out = np.empty(n)
    flags = _kernels.sample_u_points(a, T0, DT, Y0, DY, Z0, DZ, False, tq, yq, zq, out)
    assert flags == 0
    np.testing.assert_allclose(out, _twin(a, t, y, z, tq, yq, zq), rtol=1e-6 if dtype == np.float32
                               else 1e-12)


def test_uvw_matches_three_u_calls():
    rng = np.random.default_rng(2)
    comps = [_grid(rng)[0] for _ in range(3)]
    _, t, y, z = _grid(rng)
    tq, yq, zq = 0.37, -3.1, 33.3
    got = _kernels.sample_uvw(*comps, T0, DT, Y0, DY, Z0, DZ, False, tq, yq, zq)
    for i in range(3):
        val, flag = _kernels.sample_u(comps[i], T0, DT, Y0, DY, Z0, DZ, False, tq, yq, zq)
        assert got[i] == pytest.approx(val)
        assert flag == 0
    assert got[3] == 0
    out = np.empty((1, 3))
    _kernels.sample_uvw_points(*comps, T0, DT, Y0, DY, Z0, DZ, False, np.array([tq]),
                               np.array([yq]), np.array([zq]), out)
    assert out[0] == pytest.approx(got[:3])


@pytest.mark.parametrize(
    ("tq", "yq", "zq", "flag"),
    [
        (T0 - 1.0, 0.0, 30.0, _kernels.OUTSIDE_TIME),
        (100.0, 0.0, 30.0, _kernels.OUTSIDE_TIME),
        (0.0, -31.0, 30.0, _kernels.OUTSIDE_Y),
        (0.0, 40.0, 30.0, _kernels.OUTSIDE_Y),
        (0.0, 0.0, 19.0, _kernels.OUTSIDE_Z),
        (0.0, 50.0, 60.0, _kernels.OUTSIDE_Y | _kernels.OUTSIDE_Z),
    ],
)
def test_outside_is_clamped_and_flagged(tq, yq, zq, flag):
    rng = np.random.default_rng(3)
    a, t, y, z = _grid(rng)
    val, got_flag = _kernels.sample_u(a, T0, DT, Y0, DY, Z0, DZ, False, tq, yq, zq)
    assert got_flag == flag
    assert val == pytest.approx(_twin(a, t, y, z, np.array([tq]), np.array([yq]),
                                      np.array([zq]))[0])


def test_nan_query_flag():
    a, *_ = _grid(np.random.default_rng(4))
    val, flag = _kernels.sample_u(a, T0, DT, Y0, DY, Z0, DZ, False, np.nan, 0.0, 30.0)
    assert np.isnan(val) and flag == _kernels.NAN_QUERY


def test_periodic_wraps_time():
    rng = np.random.default_rng(5)
    a, t, y, z = _grid(rng)
    nt = a.shape[0]
    period = nt * DT
    # Twin: append slice 0 after the last one, so the wrap interval is interpolated too.
    ext = np.concatenate([a, a[:1]], axis=0)
    text = T0 + DT * np.arange(nt + 1)
    tq = np.array([T0 + 0.5 * DT, T0 + (nt - 0.5) * DT, T0 + 3.3 * DT])
    yq = np.full(3, 1.0)
    zq = np.full(3, 31.0)
    expected = _twin(ext, text, y, z, tq, yq, zq)
    for shift in (0.0, period, -2 * period, 7 * period):
        out = np.empty(3)
        flags = _kernels.sample_u_points(a, T0, DT, Y0, DY, Z0, DZ, True, tq + shift, yq, zq, out)
        assert flags == 0
        np.testing.assert_allclose(out, expected, rtol=1e-9)


def _dataset(a, t, y, z, **attrs):
    base = {"mean_wind_speed": 10.0, "time_offset_s": T0, "periodic": 0, "source": "test"}
    base.update(attrs)
    return xr.Dataset({c: (("time", "y", "z"), a + i) for i, c in enumerate("uvw")},
                      coords={"time": t - T0, "y": y, "z": z}, attrs=base)


def test_sample_field_wrapper_frozen_turbulence_and_errors():
    rng = np.random.default_rng(6)
    a, t, y, z = _grid(rng)
    ds = _dataset(a, t, y, z)
    tq, yq, zq = np.array([0.3, 1.1]), np.array([0.0, 5.0]), np.array([30.0, 40.0])
    x = 4.0
    s = sample_field(ds, tq, yq, zq, x=x, components="uvw")
    twin = _twin(a, t, y, z, tq - x / 10.0, yq, zq)
    np.testing.assert_allclose(s.u.values, twin, rtol=1e-12)
    np.testing.assert_allclose(s.w.values, twin + 2.0, rtol=1e-12)
    assert s.u.attrs["units"] == "m/s"
    with pytest.raises(InputDataError, match="y outside"):
        sample_field(ds, tq, np.array([0.0, 99.0]), zq)
    clamped = sample_field(ds, tq, np.array([0.0, 99.0]), zq, outside="clamp")
    assert np.all(np.isfinite(clamped.u.values))
    with pytest.raises(InputDataError, match="time outside"):
        sample_field(ds, np.array([1e4]), 0.0, 30.0)
    with pytest.raises(TypeError):
        sample_field(ds, tq, yq, zq, nonsense=1)
    with pytest.raises(InputDataError, match="no component 'v'"):
        sample_field(ds.drop_vars(["v"]), tq, yq, zq, components="uvw")
