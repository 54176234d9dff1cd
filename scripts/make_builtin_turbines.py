"""Regenerate the built-in turbine YAML files from the shared reference material.

Run from the project root::

    python scripts/make_builtin_turbines.py ../shared/data

- windpact-1.5mw: the thesis blade (Table A.1, 15 elements) and polars (Tables A.2-A.5)
  from ``windpact15/``; structure, masses, drivetrain, tower (the substituted
  WP1.5A08V03 tower) and controller (ServoDyn simple VS + pitch.ipt) from the
  OpenFAST WindPACT deck.
  The deck's unsteady-airfoil constants go with the thesis polars of the same names.
- nrel-5mw: everything from the OpenFAST NREL 5MW deck; the controller constants
  are those of the baseline DISCON (Jonkman et al. 2009, NREL/TP-500-38060, table 7-1),
  which is compiled code and so cannot be read from the deck.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from towerwind.turbine import (
    Controller,
    Rotor,
    read_openfast_deck,
    read_polar_csv,
    write_turbine_yaml,
)

OUT = Path(__file__).resolve().parents[1] / "src" / "towerwind" / "turbine" / "data"


def windpact(shared: Path) -> None:
    case = "WP1.5MW_U14_TIB_s2401"
    deck = shared / "openfast" / case / "input_deck" / f"{case}.fst"
    t = read_openfast_deck(deck, name="windpact-1.5mw")
    wp = shared / "windpact15"
    blade = np.genfromtxt(wp / "blade.csv", delimiter=",", names=True)
    names = ["cylinder", "s818_2703", "s825_2103", "s826_1603"]
    airfoils = tuple(read_polar_csv(wp / f"airfoil{i + 1}.csv", name=names[i]) for i in range(4))
    # the same airfoils as the deck's: carry its unsteady-airfoil constants (AeroDyn ran
    # UA_Mod 3 in every reference record), so the BEM uses UA's steady-state polar
    ua = {a.name: a.unsteady for a in t.rotor.airfoils}
    airfoils = tuple(a.replace(source="", unsteady=ua.get(a.name)) for a in airfoils)
    rotor = Rotor(
        n_blades=3,
        hub_radius=1.75,
        tip_radius=35.0,
        radius=blade["r_m"],
        element_length=blade["dr_m"],
        chord=blade["chord_m"],
        twist_deg=blade["twist_deg"],
        airfoil_id=blade["airfoil_id"].astype(int) - 1,
        airfoils=airfoils,
        precone_deg=t.rotor.precone_deg,
        shaft_tilt_deg=t.rotor.shaft_tilt_deg,
        overhang=t.rotor.overhang,
        hub_height=t.rotor.hub_height,
    )
    c = t.controller
    ctrl = c.replace(
        cut_in_wind_speed=3.0,
        rated_wind_speed=11.6,
        cut_out_wind_speed=25.0,
        source="",
    )
    t = t.replace(
        rotor=rotor,
        controller=ctrl,
        description=(
            "WindPACT 1.5 MW: thesis blade and polars (Saberi Nasrabad 2016, App. A); "
            "structure, tower (substituted WP1.5A08V03 tower), drivetrain and controller "
            "(ServoDyn simple VS, PitchCntrl_ACH pitch.ipt) of the OpenFAST r-test deck."
        ),
        source="",
        # the thesis and CCBlade reference include drag in the induction
        aero_options={**t.aero_options, "drag_in_axial_induction": True,
                      "drag_in_tangential_induction": True},
    )
    write_turbine_yaml(t, OUT / "windpact-1.5mw.yaml", header=_header("windpact-1.5mw"))


def nrel5mw(shared: Path) -> None:
    case = "NREL5MW_U14_TIB_s1401"
    deck = shared / "openfast" / case / "input_deck" / f"{case}.fst"
    kk = 6.302336  # deg, PC_KK = 0.1099965 rad
    pitch = np.linspace(0.0, 90.0, 91)
    ctrl = Controller(
        rated_power=5.0e6,
        rated_rotor_speed_rpm=1173.7 / 97.0,
        rated_generator_torque=43093.55,
        region2_gain=0.0255764,
        cut_in_generator_speed_rpm=670.0,
        region2_start_generator_speed_rpm=871.0,
        rated_slip_percent=10.0,
        torque_mode="constant_power",
        region3_min_pitch_deg=1.0,
        pitch_kp=0.01882681 * 97.0,
        pitch_ki=0.008068634 * 97.0,
        gain_schedule_pitch_deg=pitch,
        gain_schedule_factor=1.0 / (1.0 + pitch / kk),
        min_pitch_deg=0.0,
        max_pitch_deg=90.0,
        max_pitch_rate_deg_s=8.0,
        pitch_actuator_time_constant=0.0,
        speed_filter_corner_hz=0.25,
        dt=0.01,  # DISCON acts every OpenFAST step (PC_DT = DT); the record step here
        cut_in_wind_speed=3.0,
        rated_wind_speed=11.4,
        cut_out_wind_speed=25.0,
    )
    t = read_openfast_deck(deck, name="nrel-5mw", controller=ctrl)
    # the deck's BlCrvAC are aerodynamic-centre offsets (up to 0.12 m, BlCrvAng = 0), not a
    # prebend: the built-in keeps the straight blade it always had (projected radii differ
    # by under 5 mm)
    t = t.replace(rotor=t.rotor.replace(precurve=None))
    t = t.replace(
        description=(
            "NREL 5 MW land-based reference turbine (Jonkman et al. 2009) from the OpenFAST "
            "v5 deck; baseline DISCON controller constants."
        ),
        source="",
    )
    write_turbine_yaml(t, OUT / "nrel-5mw.yaml", header=_header("nrel-5mw"))


def _header(name: str) -> str:
    return (
        f"towerwind turbine description: {name}\n"
        "Units: SI (m, kg, s, N, W); angles in degrees; speeds in rpm where the key says so.\n"
        "Copy this file and edit it to describe your own turbine; load it with\n"
        "towerwind.turbine.load_turbine('my-turbine.yaml') or --turbine my-turbine.yaml.\n"
        "Keys are the fields of towerwind.turbine.model (see their docstrings).\n"
        "Generated by scripts/make_builtin_turbines.py."
    )


if __name__ == "__main__":
    shared = Path(sys.argv[1] if len(sys.argv) > 1 else "../shared/data").resolve()
    windpact(shared)
    nrel5mw(shared)
    print("wrote", *sorted(p.name for p in OUT.glob("*.yaml")))
