"""Unit tests of towerwind.io: NaN policy, junk/text columns, float and datetime times."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.io import (
    RecordWarning,
    check_record,
    read_record,
    record_from_arrays,
    write_record,
)

EPOCH = 1.7e9  # s, float64 resolution 2.4e-7 s
N = 400


def _epoch_times(n: int = N, dt: float = 0.01) -> np.ndarray:
    return EPOCH + np.arange(n) * dt


def _write_csv(path, header: str, rows) -> None:
    path.write_text(header + "\n" + "".join(r + "\n" for r in rows))


def _nan_record() -> xr.Dataset:
    y = np.linspace(0.0, 1.0, 50)
    y[[3, 17]] = np.nan
    return record_from_arrays(np.arange(50) * 0.02, {"TTDspFA": y, "RotSpeed": np.full(50, 12.0)},
                              source="nan-synthetic", nan="keep")


# --------------------------------------------------------------------------- 1. NaN policy
def test_nan_keep_keeps_nan_turns_inf_into_nan_and_counts(tmp_path):
    p = tmp_path / "n.csv"
    _write_csv(p, "Time,TTDspFA,RtAeroFxh,RotSpeed",
               ["0,1,1,12", "0.1,,1,12", "0.2,nan,inf,12", "0.3,1,-inf,12"])
    ds = read_record(p, nan="keep")
    np.testing.assert_array_equal(ds["TTDspFA"].values, [1.0, np.nan, np.nan, 1.0])
    np.testing.assert_array_equal(ds["RtAeroFxh"].values, [1.0, 1.0, np.nan, np.nan])
    assert ds.attrs["nan_counts"] == {"TTDspFA": 2, "RtAeroFxh": 2}
    json.dumps(ds.attrs["nan_counts"])
    with pytest.raises(InputDataError, match=r"n\.csv: channel 'TTDspFA' has 2 NaN"):
        read_record(p)


def test_nan_keep_without_nan_gives_empty_counts(tmp_path):
    p = tmp_path / "ok.csv"
    _write_csv(p, "Time,TTDspFA", ["0,1", "0.1,2"])
    assert read_record(p, nan="keep").attrs["nan_counts"] == {}
    assert "nan_counts" not in read_record(p).attrs


def test_nan_keep_does_not_accept_a_nan_time(tmp_path):
    p = tmp_path / "t.csv"
    _write_csv(p, "Time,TTDspFA", ["0,1", "nan,2", "0.2,3"])
    with pytest.raises(InputDataError, match=r"t\.csv: channel 'Time' has 1 non-finite"):
        read_record(p, nan="keep")


def test_check_record_nan_policy():
    ds = _nan_record()
    with pytest.raises(InputDataError, match="nan-synthetic: channel 'TTDspFA' has 2 NaN"):
        check_record(ds)
    ds.attrs.pop("nan_counts")
    ds["RotSpeed"][4] = np.inf
    assert check_record(ds, nan="keep") == pytest.approx(0.02)
    assert "nan_counts" not in ds.attrs  # a check does not modify its argument


@pytest.mark.parametrize("bad", ["drop", "Keep", "", None])
def test_unknown_nan_policy_is_a_configuration_error(tmp_path, bad):
    p = tmp_path / "ok.csv"
    _write_csv(p, "Time,TTDspFA", ["0,1", "0.1,2"])
    with pytest.raises(ConfigurationError, match="'raise', 'keep'"):
        read_record(p, nan=bad)
    with pytest.raises(ConfigurationError, match="'raise', 'keep'"):
        check_record(_nan_record(), nan=bad)


# --------------------------------------------------------------------------- 2. write NaN
@pytest.mark.parametrize("ext", [".nc", ".parquet"])
def test_round_trip_with_nan(tmp_path, ext):
    ds = _nan_record()
    path = write_record(ds, tmp_path / f"rec{ext}")
    back = read_record(path, nan="keep")
    assert list(back.data_vars) == list(ds.data_vars)
    for name in ds.data_vars:
        assert back[name].dtype == ds[name].dtype
        np.testing.assert_array_equal(back[name].values, ds[name].values)  # NaN == NaN here
        assert back[name].attrs == ds[name].attrs
    np.testing.assert_array_equal(back["time"].values, ds["time"].values)
    assert back.attrs == dict(ds.attrs, source=str(path))
    assert back.attrs["nan_counts"] == {"TTDspFA": 2}
    with pytest.raises(InputDataError, match=r"rec\..*channel 'TTDspFA' has 2 NaN"):
        read_record(path)


def test_write_record_still_validates_time(tmp_path):
    ds = _nan_record()
    t = ds["time"].values.copy()
    t[10] = t[9]
    bad = ds.assign_coords(time=("time", t))
    with pytest.raises(InputDataError, match="duplicate"):
        write_record(bad, tmp_path / "bad.nc")


# --------------------------------------------------------------------------- 3. junk columns
def test_trailing_separator_columns_dropped_silently(tmp_path):
    p = tmp_path / "trail.csv"
    _write_csv(p, "Time,TTDspFA,", ["0,1,", "0.1,2,", "0.2,3,"])
    q = tmp_path / "trail_units.csv"
    _write_csv(q, "Time;TTDspFA;", ["(s);(m);", "0;1;", "0.1;2;"])
    r = tmp_path / "trail_data_only.csv"
    _write_csv(r, "Time,TTDspFA", ["0,1,", "0.1,2,", "0.2,3,"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for path in (p, q, r):
            ds = read_record(path)
            assert list(ds.data_vars) == ["TTDspFA"]
            np.testing.assert_allclose(ds["time"].values[:2], [0.0, 0.1])
    assert read_record(q)["TTDspFA"].attrs["units"] == "m"


def test_empty_unnamed_parquet_column_dropped_silently(tmp_path):
    p = tmp_path / "u.parquet"
    pd.DataFrame({"Time": np.arange(5) * 0.1, "TTDspFA": np.ones(5),
                  "Unnamed: 2": np.full(5, np.nan)}).to_parquet(p)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert list(read_record(p).data_vars) == ["TTDspFA"]


def test_text_column_dropped_with_warning_unless_requested(tmp_path):
    p = tmp_path / "text.csv"
    _write_csv(p, "Time,TTDspFA,Status", ["0,1,ok", "0.1,2,ok", "0.2,3,fault"])
    with pytest.warns(RecordWarning, match=r"text\.csv: column 'Status' is not numeric"):
        ds = read_record(p)
    assert list(ds.data_vars) == ["TTDspFA"]
    with pytest.raises(InputDataError, match=r"text\.csv: column 'Status' is not numeric"):
        read_record(p, channels=["TTDspFA", "Status"])
    with warnings.catch_warnings():  # not asked for: no warning
        warnings.simplefilter("error")
        assert list(read_record(p, channels=["TTDspFA"]).data_vars) == ["TTDspFA"]


def test_parquet_text_and_datetime_columns_dropped_with_warning(tmp_path):
    p = tmp_path / "mixed.parquet"
    n = 6
    pd.DataFrame({"Time": np.arange(n) * 0.1, "TTDspFA": np.ones(n),
                  "Label": ["a"] * n,
                  "Stamp": pd.date_range("2024-01-01", periods=n, freq="100ms")}).to_parquet(p)
    with pytest.warns(RecordWarning) as rec:
        ds = read_record(p)
    msgs = " ".join(str(w.message) for w in rec)
    assert "'Label'" in msgs and "'Stamp'" in msgs
    assert list(ds.data_vars) == ["TTDspFA"]
    with pytest.raises(InputDataError, match="column 'Stamp' is not numeric"):
        read_record(p, channels=["Stamp"])


def test_record_warning_is_a_user_warning():
    assert issubclass(RecordWarning, UserWarning)


# --------------------------------------------------------------------------- 4a. float time
def test_epoch_seconds_parquet_at_100_hz(tmp_path):
    # clock times are re-based to the first sample: at 1.7e9 s float64 resolves only
    # 2.4e-7 s, and every interval (np.diff) would carry that rounding
    p = tmp_path / "epoch.parquet"
    pd.DataFrame({"Time": _epoch_times(), "TTDspFA": np.ones(N)}).to_parquet(p)
    ds = read_record(p)
    assert ds.attrs["dt"] == 0.01
    np.testing.assert_array_equal(ds["time"].values, np.arange(N) * 0.01)
    assert ds.attrs["clock_offset_s"] == pytest.approx(EPOCH, abs=1e-6)
    assert "time_origin" not in ds.attrs  # Unix, GPS or LabVIEW seconds: not guessed
    d = np.diff(ds["time"].values)
    assert np.abs(d - ds.attrs["dt"]).max() < 1e-14  # another record's dt compares exactly


def test_epoch_seconds_csv_at_100_hz(tmp_path):
    p = tmp_path / "epoch.csv"
    _write_csv(p, "Time,TTDspFA", [f"{t:.2f},1.0" for t in _epoch_times()])
    ds = read_record(p)
    assert ds.attrs["dt"] == pytest.approx(0.01, rel=1e-8)
    assert ds.sizes["time"] == N


def test_epoch_seconds_in_memory_and_netcdf_round_trip(tmp_path):
    ds = record_from_arrays(_epoch_times(), {"TTDspFA": np.ones(N)})
    assert ds.attrs["dt"] == pytest.approx(0.01, rel=1e-8)
    assert check_record(ds) == pytest.approx(0.01, rel=1e-8)
    assert ds["time"].values[0] == 0.0 and ds.attrs["clock_offset_s"] == pytest.approx(EPOCH)
    back = read_record(write_record(ds, tmp_path / "epoch.nc"))
    np.testing.assert_allclose(back["time"].values, ds["time"].values, rtol=0, atol=1e-9)
    assert back.attrs["clock_offset_s"] == pytest.approx(EPOCH)
    # an epoch-time NetCDF written elsewhere is re-based on reading as well
    raw = ds.assign_coords(time=ds["time"].values + EPOCH)
    raw.attrs.pop("clock_offset_s")
    raw.to_netcdf(tmp_path / "raw.nc")
    again = read_record(tmp_path / "raw.nc")
    assert again["time"].values[0] == 0.0 and again.attrs["dt"] == 0.01


def test_float32_time_passes_and_is_regridded(tmp_path):
    p = tmp_path / "f32.parquet"
    t = (np.arange(N) * 0.01).astype(np.float32)
    pd.DataFrame({"Time": t, "TTDspFA": np.ones(N)}).to_parquet(p)
    ds = read_record(p)
    assert ds.attrs["dt"] == pytest.approx(0.01, rel=1e-6)
    d = np.diff(ds["time"].values)
    np.testing.assert_allclose(d, d[0], rtol=1e-9)
    q = tmp_path / "f32.nc"
    xr.Dataset({"TTDspFA": ("time", np.ones(N))},
               coords={"time": ("time", t, {"units": "s"})}).to_netcdf(q, engine="h5netcdf")
    assert read_record(q).attrs["dt"] == pytest.approx(0.01, rel=1e-6)


@pytest.mark.parametrize(
    ("edit", "match"),
    [("gap", r"not uniformly sampled: interval 0\.02 s at t = 1700000000\.99"),
     ("duplicate", "duplicate"),
     ("swap", "not increasing")],
)
def test_epoch_gap_duplicate_and_swap_still_refused(tmp_path, edit, match):
    t = _epoch_times()
    if edit == "gap":
        t = np.delete(t, 100)
    elif edit == "duplicate":
        t[101] = t[100]
    else:
        t[[100, 101]] = t[[101, 100]]
    p = tmp_path / "bad.parquet"
    pd.DataFrame({"Time": t, "TTDspFA": np.ones(t.size)}).to_parquet(p)
    with pytest.raises(InputDataError, match=rf"bad\.parquet: channel 'Time' .*{match}"):
        read_record(p)
    q = tmp_path / "bad.csv"
    _write_csv(q, "Time,TTDspFA", [f"{x:.2f},1.0" for x in t])
    with pytest.raises(InputDataError, match=rf"bad\.csv: channel 'Time' .*{match}"):
        read_record(q)


def test_integer_epoch_nanoseconds_are_not_seconds(tmp_path):
    p = tmp_path / "ns.parquet"
    ns = 1_700_000_000_000_000_000 + np.arange(10, dtype=np.int64) * 10_000_000
    pd.DataFrame({"Time": ns, "TTDspFA": np.ones(10)}).to_parquet(p)
    with pytest.raises(InputDataError, match=r"ns\.parquet: channel 'Time' reaches .*not seconds"):
        read_record(p)
    q = tmp_path / "ns.nc"
    xr.Dataset({"TTDspFA": ("time", np.ones(10))},
               coords={"time": ("time", ns, {"units": "nanoseconds since 1970-01-01"})}
               ).to_netcdf(q, engine="h5netcdf")
    ds = read_record(q)
    assert ds.attrs["dt"] == pytest.approx(0.01)
    assert ds.attrs["time_origin"] == "2023-11-14T22:13:20"


# --------------------------------------------------------------------------- 4b. datetime time
def test_datetime64_parquet_time(tmp_path):
    p = tmp_path / "dt.parquet"
    stamps = pd.date_range("2024-05-01T10:00:00", periods=N, freq="10ms")
    pd.DataFrame({"Time": stamps, "TTDspFA": np.ones(N)}).to_parquet(p)
    ds = read_record(p)
    assert ds["time"].values[0] == 0.0 and ds["time"].dtype == np.float64
    assert ds.attrs["dt"] == pytest.approx(0.01, rel=1e-9)
    assert ds.attrs["time_origin"] == "2024-05-01T10:00:00"
    tz = tmp_path / "tz.parquet"
    pd.DataFrame({"Time": stamps.tz_localize("UTC"), "TTDspFA": np.ones(N)}).to_parquet(tz)
    assert read_record(tz).attrs["time_origin"] == "2024-05-01T10:00:00+00:00"


def test_iso_string_csv_time(tmp_path):
    p = tmp_path / "iso.csv"
    stamps = pd.date_range("2024-05-01T10:00:00.5", periods=50, freq="50ms")
    _write_csv(p, "Time,TTDspFA", [f"{s.isoformat()},1.0" for s in stamps])
    ds = read_record(p)
    assert ds["time"].values[0] == 0.0
    assert ds.attrs["dt"] == pytest.approx(0.05, rel=1e-9)
    assert ds.attrs["time_origin"] == "2024-05-01T10:00:00.500000"


@pytest.mark.parametrize(
    ("units", "values", "dt", "origin"),
    [("milliseconds since 2024-01-01", np.arange(20, dtype=np.int64) * 10 + 1000, 0.01,
      "2024-01-01T00:00:01"),
     ("seconds since 2024-01-01 06:00:00", 30.0 + np.arange(20) * 0.0125, 0.0125,
      "2024-01-01T06:00:30"),
     ("ms", np.arange(20) * 10.0, 0.01, None)],
)
def test_netcdf_time_units(tmp_path, units, values, dt, origin):
    p = tmp_path / "cf.nc"
    xr.Dataset({"TTDspFA": ("time", np.ones(values.size))},
               coords={"time": ("time", values, {"units": units})}
               ).to_netcdf(p, engine="h5netcdf")
    ds = read_record(p)
    assert ds["time"].values[0] == pytest.approx(0.0 if origin else values[0] * 1e-3)
    assert ds.attrs["dt"] == pytest.approx(dt, rel=1e-9)
    assert ds["time"].attrs["units"] == "s"
    assert ds.attrs.get("time_origin") == origin


def test_datetime_record_written_by_xarray_and_round_trip(tmp_path):
    stamps = pd.date_range("2024-02-29T23:59:59", periods=30, freq="100ms")
    raw = xr.Dataset({"TTDspFA": ("time", np.arange(30.0))}, coords={"time": stamps.values})
    p = tmp_path / "xr.nc"
    raw.to_netcdf(p, engine="h5netcdf")  # CF-encoded by xarray
    ds = read_record(p)
    assert ds.attrs["time_origin"] == "2024-02-29T23:59:59"
    assert ds.attrs["dt"] == pytest.approx(0.1)
    assert check_record(raw, source="mem") == pytest.approx(0.1)  # datetime64 coordinate
    back = read_record(write_record(ds, tmp_path / "back.parquet"))
    assert back.attrs["time_origin"] == ds.attrs["time_origin"]
    np.testing.assert_array_equal(back["time"].values, ds["time"].values)


# --------------------------------------------------------------------------- 4c. time units
def test_netcdf_time_with_a_non_time_unit_is_refused(tmp_path):
    p = tmp_path / "rpm.nc"
    xr.Dataset({"TTDspFA": ("time", np.ones(5))},
               coords={"time": ("time", np.arange(5.0), {"units": "rpm"})}
               ).to_netcdf(p, engine="h5netcdf")
    with pytest.raises(InputDataError, match=r"rpm\.nc: variable 'time' has unit 'rpm', "
                                             "which is not a time unit"):
        read_record(p)


def test_table_time_with_a_non_time_unit_is_refused(tmp_path):
    p = tmp_path / "m.csv"
    _write_csv(p, "Time,TTDspFA", ["(m),(m)", "0,1", "1,1"])
    with pytest.raises(InputDataError, match=r"m\.csv: column 'Time' has unit 'm'"):
        read_record(p)


@pytest.mark.parametrize("times, dt", [
    (EPOCH + np.arange(400) * 30.0, 30.0),              # coarse float clock: no regrid needed
    ((1_700_000_000 + np.arange(400) * 1).astype(np.int64), 1.0),   # integer epoch seconds
    (2.0e7 + np.arange(400) * 1.0, 1.0),               # seconds of the year
    (EPOCH + np.arange(200) / 60.0, 1.0 / 60.0),       # 60 Hz: a whole rate, not a decimal
])
def test_clock_times_always_start_at_zero(times, dt):
    ds = record_from_arrays(times, {"TTDspFA": np.ones(times.size)})
    assert ds["time"].values[0] == 0.0
    assert ds.attrs["clock_offset_s"] == pytest.approx(float(times[0]))
    assert ds.attrs["dt"] == pytest.approx(dt, rel=1e-12)
    np.testing.assert_allclose(np.diff(ds["time"].values), dt, rtol=1e-9)
