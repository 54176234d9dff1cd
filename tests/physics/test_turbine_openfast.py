"""Turbines read from OpenFAST decks agree with what ElastoDyn itself reports (.ED.sum)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from towerwind.exceptions import TurbineError
from towerwind.turbine import load_turbine, read_pitch_ipt
from towerwind.turbine.identity import fingerprint_difference
from towerwind.turbine.openfast import TurbineWarning

CASES = {
    "windpact-1.5mw": "WP1.5MW_U14_TIB_s2401",
    "nrel-5mw": "NREL5MW_U14_TIB_s1401",
}


def _ed_sum(path: Path) -> dict[str, float]:
    text = path.read_text()
    out = {}
    for key, pat in {
        "rotor_mass": r"Rotor Mass\s+\(kg\)\s+([\d.]+)",
        "rotor_inertia": r"Rotor Inertia\s+\(kg-m\^2\)\s+([\d.]+)",
        "tower_mass": r"Tower Mass\s+\(kg\)\s+([\d.]+)",
        "tower_top_mass": r"Tower-top Mass\s+\(kg\)\s+([\d.]+)",
        "hub_height": r"Hub-Height\s+\(m\)\s+([\d.]+)",
    }.items():
        out[key] = float(re.search(pat, text).group(1))
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_builtin_mass_properties_match_elastodyn(name: str, openfast_dir: Path):
    case = CASES[name]
    ref = _ed_sum(openfast_dir / case / f"{case}.ED.sum")
    t = load_turbine(name)
    # ElastoDyn integrates on its own node grid; trapezoid on the input stations is within 1 %
    assert t.drivetrain.rotor_inertia == pytest.approx(ref["rotor_inertia"], rel=0.01)
    assert t.rotor_mass == pytest.approx(ref["rotor_mass"], rel=0.02)
    assert t.tower.mass == pytest.approx(ref["tower_mass"], rel=0.01)
    assert t.tower_top_mass == pytest.approx(ref["tower_top_mass"], rel=0.02)
    assert t.rotor.hub_height == pytest.approx(ref["hub_height"], abs=0.01)


def test_read_windpact_deck_directly(openfast_dir: Path):
    case = CASES["windpact-1.5mw"]
    t = load_turbine(openfast_dir / case / "input_deck" / f"{case}.fst")
    assert t.rotor.n_blades == 3 and t.rotor.tip_radius == 35.0
    # AeroDyn nodes at root and tip: 17 stations spanning 1.75 .. 35 m
    assert t.rotor.radius[0] == pytest.approx(1.75) and t.rotor.radius[-1] == pytest.approx(35.0)
    assert t.controller.rated_rotor_speed_rpm == pytest.approx(20.463)
    assert t.controller.rated_generator_torque == pytest.approx(8376.58)
    assert t.drivetrain.generator_efficiency == pytest.approx(0.95)
    # the AeroDyn polars equal the thesis tables (data README: checked value by value)
    thesis = load_turbine("windpact-1.5mw")
    for a, b in zip(t.rotor.airfoils[1:], thesis.rotor.airfoils[1:], strict=True):
        np.testing.assert_allclose(np.interp(b.alpha_deg, a.alpha_deg, a.cl), b.cl, atol=1e-6)


def test_pitch_ipt_gains(openfast_dir: Path):
    g = read_pitch_ipt(openfast_dir / "WP1.5MW_U14_TIB_s2401" / "input_deck" / "pitch.ipt")
    # TF1 2.22 deg/(rpm s) and TF2 5.14 deg/rpm, converted to rad/(rad/s)
    assert g["ki"] == pytest.approx(2.22 * 30 / 180)
    assert g["kp"] == pytest.approx(5.14 * 30 / 180)
    # power-law schedule 0.213 theta^-0.5 equals 1 at its start (0.0454 rad)
    assert g["schedule_factor"][0] == pytest.approx(1.0, rel=0.01)


def test_dll_controller_of_a_builtin_deck_is_the_builtins(openfast_dir: Path):
    # the 5MW deck's baseline DISCON cannot be read, but the deck is the built-in
    # turbine, whose controller is that DISCON's: used, and said
    case = CASES["nrel-5mw"]
    fst = openfast_dir / case / "input_deck" / f"{case}.fst"
    with pytest.warns(TurbineWarning, match="VSContrl|built-in turbine 'nrel-5mw'"):
        t = load_turbine(fst)
    assert t.controller.rated_power == load_turbine("nrel-5mw").controller.rated_power
    assert fingerprint_difference(t.fingerprint(), load_turbine("nrel-5mw").fingerprint()) is None
    t = load_turbine(fst, controller=load_turbine("nrel-5mw").controller)
    assert t.controller.rated_power == 5.0e6
    assert t.aero_options["drag_in_axial_induction"] is False


def test_dll_controller_of_another_turbine_needs_explicit_settings(openfast_dir: Path,
                                                                  tmp_path: Path):
    # the same deck with a 10 % longer tower is no built-in: its DLL stays unreadable
    case = CASES["nrel-5mw"]
    deck = tmp_path / "deck"
    shutil.copytree(openfast_dir / case / "input_deck", deck)
    ed = deck / "NRELOffshrBsline5MW_Onshore_ElastoDyn.dat"
    text = ed.read_text()
    new = re.sub(r"^(\s*)87\.6(\s+TowerHt)", r"\g<1>96.36\2", text, count=1, flags=re.M)
    assert new != text
    ed.write_text(new)
    with pytest.raises(TurbineError, match="VSContrl=5.*controller="):
        load_turbine(deck / f"{case}.fst")


def test_missing_deck():
    with pytest.raises(TurbineError, match="not found"):
        load_turbine("/nonexistent/model.fst")
