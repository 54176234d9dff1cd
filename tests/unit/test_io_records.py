"""Unit tests of towerwind.io: formats, validation, round trips, SI conversion."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from towerwind.exceptions import InputDataError
from towerwind.io import (
    CHANNELS,
    channel_info,
    channel_si,
    check_record,
    read_record,
    record_from_arrays,
    require_channels,
    si_conversion,
    time_slice,
    write_record,
)


def _record(n: int = 201, dt: float = 0.01) -> xr.Dataset:
    rng = np.random.default_rng(1)
    t = np.arange(n) * dt
    return record_from_arrays(
        t,
        {"RtAeroFxh": 4e5 + 1e4 * rng.standard_normal(n),
         "TTDspFA": 0.2 + 0.01 * rng.standard_normal(n),
         "RotSpeed": 12.0 + 0.1 * rng.standard_normal(n),
         "TwrBsMyt": 4e4 + rng.standard_normal(n)},
        source="synthetic",
    )


def test_record_from_arrays_units_from_table_and_attrs():
    ds = _record()
    assert ds["RtAeroFxh"].attrs["units"] == "N"
    assert ds["TwrBsMyt"].attrs["units"] == "kN-m"
    assert ds["RotSpeed"].attrs["units"] == "rpm"
    assert ds["time"].attrs["units"] == "s"
    assert ds.attrs["source"] == "synthetic"
    assert ds.attrs["dt"] == pytest.approx(0.01, rel=1e-12)


@pytest.mark.parametrize(
    ("time", "match"),
    [
        ([0.0, 0.01, 0.01, 0.02], "duplicate"),
        ([0.0, 0.01, 0.03, 0.04], "not uniformly sampled"),
        ([0.0, 0.02, 0.01, 0.03], "not increasing"),
        ([0.0, np.nan, 0.02, 0.03], "non-finite"),
        ([0.0], "at least 2"),
    ],
)
def test_bad_time_is_rejected_naming_file_and_channel(time, match):
    with pytest.raises(InputDataError, match=match) as info:
        record_from_arrays(time, {"TTDspFA": np.zeros(len(time))}, source="f.csv")
    assert "f.csv" in str(info.value) and "'Time'" in str(info.value)


def test_nan_in_channel_names_channel_time_and_file():
    y = np.zeros(10)
    y[4] = np.nan
    with pytest.raises(InputDataError, match=r"f\.outb: channel 'TTDspFA' has 1 NaN.*t = 0\.4"):
        record_from_arrays(np.arange(10) * 0.1, {"TTDspFA": y}, source="f.outb")


def test_length_mismatch():
    with pytest.raises(InputDataError, match="'TTDspFA' has 3 samples"):
        record_from_arrays(np.arange(4) * 0.1, {"TTDspFA": np.zeros(3)})


@pytest.mark.parametrize("ext", [".nc", ".parquet"])
def test_lossless_round_trip(tmp_path, ext):
    ds = _record()
    ds["TTDspFA"].attrs["long_name"] = "tower-top FA displacement"
    ds["count"] = ("time", np.arange(ds.sizes["time"], dtype=np.int32), {"units": "-"})
    ds.attrs.update({"case": "X", "U": 14.0, "seed": 1401, "parked": False,
                     "settings": {"a": 1, "b": [1.5, 2.5]}, "missing": None})
    path = write_record(ds, tmp_path / f"rec{ext}")
    back = read_record(path)
    assert list(back.data_vars) == list(ds.data_vars)
    for name in ds.data_vars:
        assert back[name].dtype == ds[name].dtype
        np.testing.assert_array_equal(back[name].values, ds[name].values)
        assert back[name].attrs == ds[name].attrs
    np.testing.assert_array_equal(back["time"].values, ds["time"].values)
    expected = dict(ds.attrs, source=str(path))
    assert back.attrs == expected


@pytest.mark.parametrize("ext", [".nc", ".parquet"])
def test_read_selected_channels_and_missing(tmp_path, ext):
    path = write_record(_record(), tmp_path / f"rec{ext}")
    ds = read_record(path, channels=["TTDspFA"])
    assert list(ds.data_vars) == ["TTDspFA"]
    with pytest.raises(InputDataError, match=r"rec\..*missing channel\(s\) 'Nope'"):
        read_record(path, channels=["TTDspFA", "Nope"])


def test_write_rejects_other_formats(tmp_path):
    with pytest.raises(InputDataError, match=r"\.csv"):
        write_record(_record(), tmp_path / "x.csv")


def test_csv_with_units_row(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("Time,RtAeroFxh,TTDspFA,TwrBsMyt\n(s),(N),(m),(kN-m)\n"
                 "0.0,1.0,0.1,5\n0.01,2.0,0.2,6\n0.02,3.0,0.3,7\n")
    ds = read_record(p)
    assert ds["TwrBsMyt"].attrs["units"] == "kN-m"
    np.testing.assert_allclose(ds["RtAeroFxh"].values, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(channel_si(ds, "TwrBsMyt"), [5e3, 6e3, 7e3])
    assert ds.attrs["dt"] == pytest.approx(0.01)


def test_csv_openfast_io_dataframe_headers(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("Time_[s],GenPwr_[kW],Custom_[m/s^2]\n0,1,2\n0.1,3,4\n0.2,5,6\n")
    ds = read_record(p)
    assert ds["GenPwr"].attrs["units"] == "kW"
    assert ds["Custom"].attrs["units"] == "m/s^2"
    np.testing.assert_allclose(channel_si(ds, "GenPwr"), [1e3, 3e3, 5e3])


def test_time_in_milliseconds_is_converted_and_a_non_time_unit_refused(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("Time_[ms],RotSpeed_[rpm]\n0,12\n10,12\n20,12\n")
    ds = read_record(p)
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.01, 0.02])
    assert ds.attrs["dt"] == pytest.approx(0.01)
    q = tmp_path / "u.csv"
    q.write_text("Time,RotSpeed\n(ms),(rpm)\n0,12\n10,12\n")
    assert read_record(q).attrs["dt"] == pytest.approx(0.01)
    bad = tmp_path / "b.csv"
    bad.write_text("Time_[rpm],RotSpeed_[rpm]\n0,12\n1,12\n")
    with pytest.raises(InputDataError, match="b.csv: column 'Time' has unit 'rpm'"):
        read_record(bad)


def test_write_record_creates_missing_directories(tmp_path):
    p = write_record(_record(), tmp_path / "a" / "b" / "r.nc")
    assert p.exists() and read_record(p).sizes["time"] == 201


def test_csv_without_units_takes_table_units(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("Time,RotSpeed,Other\n0,12,1\n0.1,12,1\n")
    ds = read_record(p)
    assert ds["RotSpeed"].attrs["units"] == "rpm"
    assert ds["Other"].attrs["units"] == ""
    with pytest.raises(InputDataError, match="r.csv: channel 'Other' has no 'units'"):
        channel_si(ds, "Other")


def test_csv_text_time_rounding_is_regridded(tmp_path):
    # 0.00625 s printed with 4 decimals: jitter of 0.8 % of dt must be accepted
    t = np.arange(50) * 0.00625
    p = tmp_path / "r.csv"
    p.write_text("Time,TTDspFA\n" + "".join(f"{x:.4f},{0.1:.3f}\n" for x in t))
    ds = read_record(p)
    d = np.diff(ds["time"].values)
    np.testing.assert_allclose(d, d[0], rtol=1e-9)
    np.testing.assert_allclose(d[0], 0.00625, rtol=1e-4)
    assert ds.attrs["dt"] == pytest.approx(d[0], rel=1e-9)


def test_csv_gap_and_duplicate_named(tmp_path):
    p = tmp_path / "gap.csv"
    p.write_text("Time,TTDspFA\n0,1\n0.1,1\n0.3,1\n0.4,1\n")
    with pytest.raises(InputDataError, match=r"gap\.csv.*not uniformly sampled.*t = 0\.1"):
        read_record(p)
    p = tmp_path / "dup.csv"
    p.write_text("Time,TTDspFA\n0,1\n0.1,1\n0.1,1\n0.2,1\n")
    with pytest.raises(InputDataError, match=r"dup\.csv.*duplicate"):
        read_record(p)


def test_csv_nan_is_rejected(tmp_path):
    p = tmp_path / "nan.csv"
    p.write_text("Time,TTDspFA,RtAeroFxh\n0,1,1\n0.1,,1\n0.2,1,1\n")
    with pytest.raises(InputDataError, match=r"nan\.csv: channel 'TTDspFA' has 1 NaN"):
        read_record(p)
    # a NaN in a channel not asked for does not matter
    assert list(read_record(p, channels=["RtAeroFxh"]).data_vars) == ["RtAeroFxh"]


def test_csv_without_time_column(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("t,TTDspFA\n0,1\n0.1,1\n")
    with pytest.raises(InputDataError, match="no 'Time' column"):
        read_record(p)


def test_ascii_out_file(tmp_path):
    # layout of OpenFAST's text output: 6 header lines, names, units in parentheses, data
    p = tmp_path / "case.out"
    lines = ["", "Predictions were generated by OpenFAST", "", "",
             "FAST test case", "",
             "Time\tRtAeroFxh\tTTDspFA", "(s)\t(N)\t(m)"]
    lines += [f"{k * 0.0125:.4f}\t{1e5 + k:.1f}\t{0.1 * k:.4f}" for k in range(20)]
    p.write_text("\n".join(lines) + "\n")
    ds = read_record(p)
    assert ds["RtAeroFxh"].attrs["units"] == "N" and ds["TTDspFA"].attrs["units"] == "m"
    assert ds.attrs["dt"] == pytest.approx(0.0125, rel=1e-9)
    np.testing.assert_allclose(ds["TTDspFA"].values[:3], [0.0, 0.1, 0.2])


def test_unknown_extension_and_missing_file(tmp_path):
    p = tmp_path / "x.xlsx"
    p.write_text("nope")
    with pytest.raises(InputDataError, match=r"x\.xlsx: unknown record format"):
        read_record(p)
    with pytest.raises(FileNotFoundError, match="absent.outb"):
        read_record(tmp_path / "absent.outb")


def test_corrupt_outb(tmp_path):
    p = tmp_path / "bad.outb"
    p.write_bytes(b"\x04\x00\x0a\x00")
    with pytest.raises(InputDataError, match=r"bad\.outb: cannot read as OpenFAST output"):
        read_record(p)


def test_require_channels_names_missing_and_file():
    ds = _record()
    require_channels(ds, ["TTDspFA", "RtAeroFxh"])
    with pytest.raises(InputDataError) as info:
        require_channels(ds, ["TTDspFA", "YawBrTAxp", "Wind1VelX"], source="run.outb")
    msg = str(info.value)
    assert "run.outb" in msg and "'YawBrTAxp'" in msg and "'Wind1VelX'" in msg
    assert "'TTDspFA'" not in msg.split("(available")[0]


@pytest.mark.parametrize(
    ("units", "value", "si"),
    [("kN", 2.0, 2000.0), ("kN-m", 3.0, 3000.0), ("kW", 5.0, 5000.0),
     ("deg", 180.0, np.pi), ("rpm", 60.0, 2 * np.pi), ("deg/s", 90.0, np.pi / 2),
     ("m/s^2", 1.5, 1.5), ("m", 0.25, 0.25), ("N", 7.0, 7.0), ("N-m", 8.0, 8.0),
     ("-", 0.4, 0.4)],
)
def test_channel_si(units, value, si):
    ds = record_from_arrays([0.0, 1.0], {"X": [value, value]}, {"X": units})
    np.testing.assert_allclose(channel_si(ds, "X"), [si, si], rtol=1e-15)


def test_channel_si_does_not_alias_dataset():
    ds = _record()
    v = channel_si(ds, "TTDspFA")
    v[:] = 0.0
    assert np.all(ds["TTDspFA"].values != 0.0)


def test_channel_si_unknown_unit_and_missing_units():
    ds = record_from_arrays([0.0, 1.0], {"X": [1, 2]}, {"X": "furlong"})
    with pytest.raises(InputDataError, match="channel 'X': unknown unit 'furlong'"):
        channel_si(ds, "X")
    ds2 = ds.copy()
    ds2["X"].attrs = {}
    with pytest.raises(InputDataError, match="'X' has no 'units'"):
        channel_si(ds2, "X")
    ds3 = _record()
    ds3["TwrBsMyt"].attrs = {}
    np.testing.assert_allclose(channel_si(ds3, "TwrBsMyt"), 1e3 * ds3["TwrBsMyt"].values)


def test_si_conversion_and_table():
    assert si_conversion("(kN-m)") == ("N m", 1e3)
    assert channel_info("RtAeroFxh").units == "N"
    assert "rotor weight" in channel_info("RotThrust").meaning
    with pytest.raises(InputDataError, match="'Bogus' is not in"):
        channel_info("Bogus")
    assert {"TTDspFA", "YawBrTAxp", "TwrBsMyt", "RtAeroFxh", "RtVAvgxh"} <= set(CHANNELS)


def test_time_slice():
    ds = _record(n=1001, dt=0.1)
    s = time_slice(ds)
    assert float(s["time"][0]) == pytest.approx(60.0)
    assert s.attrs == ds.attrs
    s2 = time_slice(ds, 10.0, 20.0)
    assert s2.sizes["time"] == 101
    with pytest.raises(InputDataError,
                       match=r"synthetic: time slice t >= 200 s keeps no sample .*0\.\.100 s"):
        time_slice(ds, 200.0)
    with pytest.raises(InputDataError, match=r"t_max is before t_min"):
        time_slice(ds, 30.0, 20.0)
    with pytest.raises(InputDataError, match=r"20 s <= t <= 20\.05 s keeps only 1 sample"):
        time_slice(ds, 20.0, 20.05)


def test_check_record_on_edited_dataset():
    ds = _record()
    ds["TTDspFA"][5] = np.inf
    with pytest.raises(InputDataError, match="'TTDspFA' has 1 NaN/inf"):
        check_record(ds)
    with pytest.raises(InputDataError, match="no 'time' coordinate"):
        check_record(xr.Dataset({"a": ("x", [1.0, 2.0])}))


def test_field_units_convert_and_an_unknown_unit_names_the_file(tmp_path):
    t = np.arange(0.0, 1.0, 0.01)
    p = tmp_path / "field.csv"
    np.savetxt(p, np.column_stack([t, np.full(t.size, 450.0), np.full(t.size, 36.0)]),
               delimiter=",", header="Time_[s],TTDspFA_[mm],Wind1VelX_[km/h]", comments="")
    ds = read_record(p)
    assert channel_si(ds, "TTDspFA")[0] == pytest.approx(0.45)
    assert channel_si(ds, "Wind1VelX")[0] == pytest.approx(10.0)
    q = tmp_path / "odd.csv"
    np.savetxt(q, np.column_stack([t, t]), delimiter=",", header="Time_[s],TTDspFA_[furlong]",
               comments="")
    with pytest.raises(InputDataError, match=r"odd\.csv: channel 'TTDspFA': unknown unit"):
        channel_si(read_record(q), "TTDspFA")


def test_parquet_field_metadata_units_are_read(tmp_path):
    # pyarrow writers can carry a unit per field ({"units": "rad/s"}) instead of in the
    # column name; it used to be ignored, so rad/s was taken for rpm and refused
    import pyarrow as pa
    import pyarrow.parquet as pq

    from towerwind.io import channel_si

    n = 200
    t = np.arange(n) * 0.01
    schema = pa.schema([pa.field("Time", pa.float64(), metadata={"units": "s"}),
                        pa.field("RotSpeed", pa.float64(), metadata={"units": "rad/s"}),
                        pa.field("GenTq", pa.float64(), metadata={b"unit": b"kN-m"}),
                        pa.field("TTDspFA", pa.float64())])
    p = tmp_path / "meta_units.parquet"
    pq.write_table(pa.table([t, np.full(n, 1.267), np.full(n, 43.0), np.full(n, 0.3)],
                            schema=schema), p)
    ds = read_record(p)
    assert ds["RotSpeed"].attrs["units"] == "rad/s" and ds["GenTq"].attrs["units"] == "kN-m"
    assert ds["TTDspFA"].attrs["units"] == "m"  # no metadata: the OpenFAST unit
    assert channel_si(ds, "RotSpeed")[0] == pytest.approx(1.267)
    assert channel_si(ds, "GenTq")[0] == pytest.approx(43.0e3)
    # a unit in the name and another in the metadata: one of them is wrong
    schema = pa.schema([pa.field("Time", pa.float64()),
                        pa.field("RotSpeed [rpm]", pa.float64(), metadata={"units": "rad/s"})])
    pq.write_table(pa.table([t, np.full(n, 12.1)], schema=schema), p)
    with pytest.raises(InputDataError, match="names the unit 'rpm' but its Parquet field "
                                             "metadata says 'rad/s'"):
        read_record(p)


def test_parquet_unit_spellings_that_agree_are_accepted(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = 100
    t = np.arange(n) * 0.01
    schema = pa.schema([pa.field("Time", pa.float64()),
                        pa.field("GenTq [kNm]", pa.float64(), metadata={"units": "kN-m"}),
                        pa.field("RotSpeed [RPM]", pa.float64(), metadata={"units": "rpm"}),
                        pa.field("Other [V]", pa.float64(), metadata={"units": "mV"})])
    p = tmp_path / "spell.parquet"
    pq.write_table(pa.table([t, np.full(n, 43.0), np.full(n, 12.1), np.ones(n)],
                            schema=schema), p)
    ds = read_record(p, channels=["GenTq", "RotSpeed"])  # 'Other' is not asked for
    assert set(ds.data_vars) == {"GenTq", "RotSpeed"}
    with pytest.raises(InputDataError, match="'Other \\[V\\]' names the unit 'V'"):
        read_record(p)
