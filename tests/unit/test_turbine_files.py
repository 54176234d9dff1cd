"""Turbine descriptions: built-ins, YAML round trip and clear errors on bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from towerwind.exceptions import TurbineError
from towerwind.turbine import (
    builtin_turbine_path,
    list_builtin_turbines,
    load_turbine,
    read_polar_csv,
    write_turbine_yaml,
)


def test_builtins_listed_and_load():
    assert {"windpact-1.5mw", "nrel-5mw"} <= set(list_builtin_turbines())
    for name in list_builtin_turbines():
        t = load_turbine(name)
        assert t.name == name
        r = t.rotor
        assert np.all((r.radius >= r.hub_radius) & (r.radius <= r.tip_radius))
        # the element lengths tile the blade span
        assert np.isclose(r.element_length.sum(), r.tip_radius - r.hub_radius, rtol=1e-3)


def test_builtin_name_is_case_insensitive():
    assert load_turbine("WindPACT-1.5MW").rotor.tip_radius == 35.0


def test_yaml_round_trip(tmp_path: Path):
    t = load_turbine("nrel-5mw")
    p = write_turbine_yaml(t, tmp_path / "copy.yaml")
    t2 = load_turbine(p)
    np.testing.assert_allclose(t2.rotor.chord, t.rotor.chord)
    np.testing.assert_allclose(t2.tower.fa_stiffness, t.tower.fa_stiffness)
    np.testing.assert_allclose(
        t2.controller.gain_schedule_factor, t.controller.gain_schedule_factor
    )
    assert t2.aero_options == t.aero_options
    for a, b in zip(t.rotor.airfoils, t2.rotor.airfoils, strict=True):
        np.testing.assert_allclose(a.cl, b.cl)


def _edited(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load(builtin_turbine_path("windpact-1.5mw").read_text())
    edit(data)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_missing_file_named():
    with pytest.raises(TurbineError, match="not found.*nope.yaml"):
        load_turbine("nope.yaml")


def test_unknown_name_lists_builtins():
    with pytest.raises(TurbineError, match="windpact-1.5mw"):
        load_turbine("vestas-v999")


def test_station_outside_blade(tmp_path: Path):
    def edit(d):
        d["rotor"]["radius"][-1] = 40.0

    with pytest.raises(TurbineError, match=r"bad\.yaml.*radius\[14\]=40 m is outside"):
        load_turbine(_edited(tmp_path, edit))


def test_negative_chord(tmp_path: Path):
    def edit(d):
        d["rotor"]["chord"][3] = -1.0

    with pytest.raises(TurbineError, match=r"bad\.yaml.*chord\[3\]=-1 m must be > 0"):
        load_turbine(_edited(tmp_path, edit))


def test_non_monotonic_polar(tmp_path: Path):
    def edit(d):
        a = d["rotor"]["airfoils"][1]["alpha_deg"]
        a[10], a[11] = a[11], a[10]

    with pytest.raises(TurbineError, match=r"airfoils\[1\].*alpha_deg must be strictly increasing"):
        load_turbine(_edited(tmp_path, edit))


def test_polar_not_covering_full_circle(tmp_path: Path):
    def edit(d):
        af = d["rotor"]["airfoils"][2]
        for k in ("alpha_deg", "cl", "cd"):
            af[k] = af[k][5:-5]

    with pytest.raises(TurbineError, match=r"airfoils\[2\].*must cover -180\.\.180 deg, got -130"):
        load_turbine(_edited(tmp_path, edit))


def test_unknown_key_rejected(tmp_path: Path):
    def edit(d):
        d["tower"]["heigth"] = 80.0

    with pytest.raises(TurbineError, match=r"tower: unknown key\(s\) 'heigth'"):
        load_turbine(_edited(tmp_path, edit))


def test_missing_section(tmp_path: Path):
    def edit(d):
        del d["drivetrain"]

    with pytest.raises(TurbineError, match="missing required section 'drivetrain'"):
        load_turbine(_edited(tmp_path, edit))


def test_efficiency_given_in_percent(tmp_path: Path):
    def edit(d):
        d["drivetrain"]["generator_efficiency"] = 95.0

    with pytest.raises(TurbineError, match="generator_efficiency is a fraction.*percent"):
        load_turbine(_edited(tmp_path, edit))


def test_polar_csv_errors(tmp_path: Path):
    p = tmp_path / "polar.csv"
    p.write_text("alpha_deg,cl\n-180,0\n180,0\n")
    with pytest.raises(TurbineError, match="polar.csv: missing column 'cd'"):
        read_polar_csv(p)
    with pytest.raises(TurbineError, match="polar file not found"):
        read_polar_csv(tmp_path / "none.csv")


def test_polar_file_reference(tmp_path: Path, shared_data: Path):
    """A YAML may point to polar CSV files instead of inline tables."""
    import shutil

    def edit(d):
        d["rotor"]["airfoils"][1] = {"name": "s818", "polar_file": "airfoil2.csv",
                                     "unsteady": {"alpha0_deg": -5.31, "c_nalpha": 6.1,
                                                  "cd0": 0.0082}}

    p = _edited(tmp_path, edit)
    shutil.copy(shared_data / "windpact15" / "airfoil2.csv", tmp_path / "airfoil2.csv")
    t = load_turbine(p)
    ref = np.genfromtxt(shared_data / "windpact15" / "airfoil2.csv", delimiter=",", names=True)
    np.testing.assert_allclose(t.rotor.airfoils[1].cl, ref["cl"])
    assert t.rotor.airfoils[1].unsteady["c_nalpha"] == 6.1  # kept next to a polar file


def test_unsupported_suffix(tmp_path: Path):
    p = tmp_path / "turbine.json"
    p.write_text("{}")
    with pytest.raises(TurbineError, match="unsupported turbine file type '.json'"):
        load_turbine(p)


def test_unknown_keyword_for_builtin():
    with pytest.raises(TypeError, match="unrecognized keyword"):
        load_turbine("nrel-5mw", colour="red")
