"""Readers against files written here from the documented formats (not by the reader's library)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from towerwind.exceptions import InputDataError
from towerwind.wind import read_bts, read_wind_npz


def _write_bts(path, uvw, twr, dz, dy, dt, u_hub, z_hub, z_bottom, file_id=7, text="test"):
    """TurbSim binary format (TurbSim user's guide, full-field binary): header, then per time
    step int16 (component fastest, then y, then z) for the grid, followed by the tower points."""
    nt, ny, nz = uvw.shape[1:]
    ntwr = twr.shape[2]
    slope = np.zeros(3, np.float32)
    offset = np.zeros(3, np.float32)
    for k in range(3):
        lo = min(uvw[k].min(), twr[k].min() if ntwr else np.inf)
        hi = max(uvw[k].max(), twr[k].max() if ntwr else -np.inf)
        slope[k] = 65535.0 / (hi - lo)
        offset[k] = -32768.0 - slope[k] * lo
    with open(path, "wb") as fh:
        fh.write(struct.pack("<h4i", file_id, nz, ny, ntwr, nt))
        fh.write(struct.pack("<6f", dz, dy, dt, u_hub, z_hub, z_bottom))
        fh.write(struct.pack("<6f", slope[0], offset[0], slope[1], offset[1], slope[2], offset[2]))
        fh.write(struct.pack("<i", len(text)) + text.encode())
        for it in range(nt):
            grid = np.empty((nz, ny, 3), np.int16)
            for k in range(3):
                grid[:, :, k] = np.round(uvw[k, it].T * slope[k] + offset[k]).astype(np.int16)
            fh.write(grid.tobytes())
            tw = np.empty((ntwr, 3), np.int16)
            for k in range(3):
                tw[:, k] = np.round(twr[k, it] * slope[k] + offset[k]).astype(np.int16)
            fh.write(tw.tobytes())
    return slope


def _pattern(nt=6, ny=5, nz=4):
    it, iy, iz = np.meshgrid(np.arange(nt), np.arange(ny), np.arange(nz), indexing="ij")
    u = 10.0 + 0.5 * iy + 0.25 * iz + 0.125 * it
    return np.stack([u, 0.3 * iy - 0.1 * it, -0.2 * iz + 0.05 * it])


@pytest.mark.parametrize(("file_id", "periodic"), [(7, 0), (8, 1)])
def test_read_bts_orientation_and_header(tmp_path, file_id, periodic):
    uvw = _pattern()
    twr = np.stack([np.full((6, 2), 9.0), np.zeros((6, 2)), np.full((6, 2), 0.1)])
    twr[0, :, 1] = 8.0
    path = tmp_path / "f.bts"
    slope = _write_bts(path, uvw, twr, dz=10.0, dy=12.0, dt=0.05, u_hub=11.0, z_hub=90.0,
                       z_bottom=75.0, file_id=file_id)
    ds = read_bts(path)
    assert ds.u.dims == ("time", "y", "z") and ds.u.shape == (6, 5, 4)
    for k, c in enumerate("uvw"):
        np.testing.assert_allclose(ds[c].values, uvw[k], atol=1.0 / slope[k])
    np.testing.assert_allclose(ds.y.values, 12.0 * np.arange(5) - 24.0)
    np.testing.assert_allclose(ds.z.values, 75.0 + 10.0 * np.arange(4))
    np.testing.assert_allclose(ds.time.values, 0.05 * np.arange(6))
    np.testing.assert_allclose(ds.z_tower.values, [75.0, 65.0])
    np.testing.assert_allclose(ds.u_tower.values[:, 1], 8.0, atol=1.0 / slope[0])
    a = ds.attrs
    assert a["hub_height"] == 90.0 and a["mean_wind_speed"] == 11.0
    assert a["periodic"] == periodic
    assert a["time_offset_s"] == pytest.approx(0.0 if periodic else -24.0 / 11.0)
    assert a["description"] == "test"


def test_read_bts_errors(tmp_path):
    with pytest.raises(InputDataError, match="does not exist"):
        read_bts(tmp_path / "missing.bts")
    bad = tmp_path / "empty.bts"
    bad.write_bytes(b"")
    with pytest.raises(InputDataError, match="empty.bts"):
        read_bts(bad)
    trunc = tmp_path / "trunc.bts"
    _write_bts(trunc, _pattern(), np.zeros((3, 6, 0)), 10.0, 12.0, 0.05, 11.0, 90.0, 75.0)
    trunc.write_bytes(trunc.read_bytes()[:-50])
    with pytest.raises(InputDataError, match="trunc.bts"):
        read_bts(trunc)


def _npz(path, **override):
    u = _pattern()[0].astype(np.float32)
    y = 12.0 * np.arange(5) - 24.0
    data = dict(u=u, y=y, z=75.0 + 10.0 * np.arange(4), dt=0.05, hub_height=90.0,
                u_hub_mean_header=11.0, periodic=False, seed=42,
                sim_time_offset_s=-24.0 / 11.0, u_tower=np.full((6, 2), 9.0, np.float32))
    data.update(override)
    data = {k: v for k, v in data.items() if v is not None}
    np.savez(path, **data)
    return u


def test_read_wind_npz(tmp_path):
    path = tmp_path / "case_wind_u.npz"
    u = _npz(path)
    ds = read_wind_npz(path)
    np.testing.assert_array_equal(ds.u.values, u)
    assert "v" not in ds and "w" not in ds and ds.attrs["components"] == "u"
    assert ds.attrs["seed"] == 42 and ds.attrs["time_offset_s"] == pytest.approx(-24.0 / 11.0)
    np.testing.assert_allclose(ds.z_tower.values, [75.0, 65.0])


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"dt": None}, "lacks key"),
        ({"sim_time_offset_s": -3.0}, "sim_time_offset_s"),
        ({"y": np.arange(3.0)}, "shape"),
        ({"dt": 0.0}, "dt"),
        ({"u": np.full((6, 5, 4), np.nan, np.float32)}, "non-finite"),
    ],
)
def test_read_wind_npz_errors(tmp_path, override, match):
    path = tmp_path / "bad.npz"
    _npz(path, **override)
    with pytest.raises(InputDataError, match=match):
        read_wind_npz(path)
    with pytest.raises(InputDataError, match="does not exist"):
        read_wind_npz(tmp_path / "nope.npz")
