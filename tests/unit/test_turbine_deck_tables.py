"""How the deck reader picks one airfoil table out of several (AeroDyn's AFTabMod)."""

from __future__ import annotations

import numpy as np

from towerwind.turbine.openfast import _select_tables, _table_by_header


def _table(re: float, prop: float, cl_offset: float) -> dict:
    alpha = [-10.0, 0.0, 10.0]
    return {"Re": re, "UserProp": prop, "Alpha": alpha,
            "Cl": [cl_offset - 1.0, cl_offset, cl_offset + 1.0], "Cd": [0.02, 0.01, 0.02],
            "Cm": None}


def test_userprop_tables_take_the_undeflected_one_or_interpolate_to_it():
    tabs = [_table(1e7, -10.0, -0.5), _table(1e7, 0.0, 0.0), _table(1e7, 10.0, 0.5)]
    chosen, notes = _select_tables({"AFTabMod": 3, "af_data": [tabs]}, [None])
    assert chosen[0] is tabs[1] and "UserProp 0" in notes[0]
    # no table at 0: linear between -10 and +5
    tabs = [_table(1e7, -10.0, -0.5), _table(1e7, 5.0, 0.25)]
    chosen, notes = _select_tables({"AFTabMod": 3, "af_data": [tabs]}, [None])
    w = 10.0 / 15.0
    np.testing.assert_allclose(chosen[0]["Cl"], (1 - w) * np.array([-1.5, -0.5, 0.5])
                               + w * np.array([-0.75, 0.25, 1.25]))
    assert "blended" in notes[0]


def test_reynolds_tables_interpolate_in_log_re_and_first_table_otherwise():
    tabs = [_table(1e6, 0.0, 0.0), _table(1e8, 0.0, 1.0)]
    chosen, _ = _select_tables({"AFTabMod": 2, "af_data": [tabs]}, [1e7])
    np.testing.assert_allclose(chosen[0]["Cl"], [-0.5, 0.5, 1.5])  # half way in log Re
    chosen, _ = _select_tables({"AFTabMod": 2, "af_data": [tabs]}, [5e9])
    assert chosen[0] is tabs[1]  # beyond the tables: the nearest, not extrapolated
    chosen, notes = _select_tables({"AFTabMod": 1, "af_data": [tabs]}, [1e7])
    assert chosen[0] is tabs[0] and "AFTabMod 1" in notes[0]
    chosen, notes = _select_tables({"AFTabMod": 2, "af_data": [tabs[:1]]}, [1e7])
    assert chosen[0] is tabs[0] and notes == []


def test_distributed_table_is_read_by_header_names(tmp_path):
    p = tmp_path / "blade.dat"
    p.write_text("---- DISTRIBUTED BLADE PROPERTIES ----\n"
                 "BlFract PitchAxis StrcTwst BMassDen FlpStff EdgStff\n"
                 "(-) (-) (deg) (kg/m) (Nm^2) (Nm^2)\n"
                 "0.0 0.5 13.3 678.9 1.8e10 1.9e10\n"
                 "1.0 0.3 -0.1 10.3 1.7e5 5.0e5\n")
    cols = _table_by_header(p, "BlFract", 2)
    assert cols["BMassDen"] == [678.9, 10.3]
    assert cols["PitchAxis"] == [0.5, 0.3]
    assert _table_by_header(p, "BlFract", 3) is None  # fewer rows than the count: not guessed
    assert _table_by_header(p, "HtFract", 2) is None  # not this file's table


def test_reynolds_tables_without_their_reynolds_number_take_the_first():
    tabs = [_table(0.0, 0.0, 0.0), _table(1e8, 0.0, 1.0)]
    chosen, notes = _select_tables({"AFTabMod": 2, "af_data": [tabs]}, [1e7])
    assert chosen[0] is tabs[0] and "not every table gives its Re" in notes[0]
