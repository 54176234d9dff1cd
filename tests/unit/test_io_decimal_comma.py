"""CSV tables with decimal commas (European spreadsheets) and the units-row detection."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from towerwind.exceptions import InputDataError
from towerwind.io import read_record

_ROWS = [(0.0, 0.3999968, 401086.52), (0.01, 0.3999042, 380742.41),
         (0.02, 0.3996048, 363134.09), (0.03, 0.3992510, 350001.25)]


def _table(sep: str, decimal: str, units: str | None = None) -> str:
    lines = [sep.join(("Time", "TTDspFA", "RtAeroFxh"))]
    if units is not None:
        lines.append(units)
    for row in _ROWS:
        lines.append(sep.join(repr(v).replace(".", decimal) for v in row))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("sep", [";", "\t", " "])
def test_decimal_commas_are_read_and_the_first_row_kept(tmp_path, sep):
    p = tmp_path / "eu.csv"
    p.write_text(_table(sep, ","))
    ds = read_record(p)
    # the first data row ("0,0;0,39...") must not be taken for a units row
    assert ds.sizes["time"] == len(_ROWS)
    np.testing.assert_allclose(ds["time"].values, [r[0] for r in _ROWS], atol=1e-12)
    np.testing.assert_allclose(ds["RtAeroFxh"].values, [r[2] for r in _ROWS])
    assert ds["TTDspFA"].attrs["units"] == "m"  # from the channel table: no units row


def test_decimal_commas_after_a_units_row(tmp_path):
    p = tmp_path / "eu_units.csv"
    p.write_text(_table(";", ",", units="(s);(m);(kN)"))
    ds = read_record(p)
    assert ds.sizes["time"] == len(_ROWS)
    assert ds["RtAeroFxh"].attrs["units"] == "kN"
    np.testing.assert_allclose(ds["TTDspFA"].values, [r[1] for r in _ROWS])


def test_same_values_as_the_decimal_point_file(tmp_path):
    (tmp_path / "eu.csv").write_text(_table(";", ","))
    (tmp_path / "us.csv").write_text(_table(";", "."))
    a, b = read_record(tmp_path / "eu.csv"), read_record(tmp_path / "us.csv")
    for name in ("TTDspFA", "RtAeroFxh"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


@pytest.mark.parametrize("name,text,match", [
    # mixed decimal points and commas
    ("mixed.csv", "Time;TTDspFA\n0,0;0.5\n0,01;0.6\n0,02;0.7\n",
     r"mixed\.csv: numbers with a decimal comma \(e\.g\. '0,0'\) and with a decimal point"),
    # thousands grouping
    ("grouped.csv", "Time;RtAeroFxh\n0,0;401.086,5\n0,01;380.742,4\n0,02;363.134,1\n",
     r"points grouping thousands \(e\.g\. '401\.086,5'\)"),
    # three-digit fractions are ambiguous
    ("three.csv", "Time;GenPwr\n0;1,500\n1;1,502\n2;1,498\n",
     r"thousands separator .*ambiguous"),
    # decimal commas in a comma-separated file
    ("quoted.csv", 'Time,TTDspFA\n"0,0","0,5"\n"0,01","0,6"\n"0,02","0,7"\n',
     r"comma-separated file: the comma cannot be both"),
])
def test_ambiguous_decimal_commas_are_refused(tmp_path, name, text, match):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(InputDataError, match=match):
        read_record(p)


def test_text_time_with_a_decimal_comma_gets_a_hint(tmp_path):
    # Parquet stores the strings as they are: no separator to detect, only a hint to give
    p = tmp_path / "eu.parquet"
    pq.write_table(pa.table({"Time": ["0,0", "0,01", "0,02"], "TTDspFA": [0.1, 0.2, 0.3]}), p)
    with pytest.raises(InputDataError, match=r"not numeric .*'0,0' looks like a number with "
                                             r"a decimal comma"):
        read_record(p)


def test_a_real_units_row_is_still_detected(tmp_path):
    p = tmp_path / "units.csv"
    p.write_text("Time;TTDspFA\n(s);(mm)\n0.0;1.5\n0.01;1.6\n0.02;1.7\n")
    ds = read_record(p)
    assert ds["TTDspFA"].attrs["units"] == "mm" and ds.sizes["time"] == 3


def test_one_duplicate_time_is_singular(tmp_path):
    p = tmp_path / "dup.csv"
    p.write_text("Time,TTDspFA\n0.0,1\n0.01,2\n0.01,3\n0.02,4\n")
    with pytest.raises(InputDataError, match=r"has 1 duplicate time \(first t = 0\.01 s"):
        read_record(p)
