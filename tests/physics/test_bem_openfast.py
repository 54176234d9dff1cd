"""Steady BEM against OpenFAST v5 steady-wind operating points (openfast/README.md §2).

The "pluck" runs hold steady uniform wind with the controller active; means over
t >= 60 s. OpenFAST is aeroelastic and unsteady where we are rigid and steady:
flexible blades (5MW tip deflection 5.2 m at 11 m/s), unsteady airfoil
aerodynamics (UA_Mod 3), Pitt/Peters skewed wake for the 5-deg tilt, tower
potential flow (5MW), AeroDyn's own high-induction curve (a_c = 0.35). Measured
(docs/aero.md), with the steady state of AeroDyn's UA as the polar (round 10): our
thrust is 4.8-5.1 % (WindPACT) and 3.6-5.2 % (5MW) above RtAeroFxh, power 2.4-8.0 %
above GenPwr/GenEff (static tables: 5MW thrust 7.3-10.7 %, power 7.7-7.8 %); with
the WindPACT rotor read from the OpenFAST deck itself (17 AeroDyn nodes,
AIDrag/TIDrag off, AeroDyn's fixed inductions on the hub and tip nodes) thrust
+0.2-0.6 %, power +0.2-0.7 %.
The bounds below are those envelopes rounded up, one-sided because every
neglected effect lowers the loads; the ratios between operating points, where
the offsets largely cancel, are held to 3 % (measured 0.6-2.5 %).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from towerwind.aero import rotor_loads
from towerwind.turbine import load_turbine

CASES = {
    "windpact-1.5mw": ["WP1.5MW_pluck_U14", "WP1.5MW_pluck_U18"],
    "nrel-5mw": ["NREL5MW_pluck_U11", "NREL5MW_pluck_U14", "NREL5MW_pluck_U18"],
}
#: (thrust, power) upper bounds of the relative excess of steady BEM over OpenFAST
BOUNDS = {"windpact-1.5mw": (0.06, 0.09), "nrel-5mw": (0.06, 0.07)}

_CHANNELS = ("Wind1VelX", "RotSpeed", "BldPitch1", "RtAeroFxh", "GenPwr")


def _means(path):
    from openfast_io.FAST_output_reader import FASTOutputFile

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        df = FASTOutputFile(str(path)).toDataFrame()
    cols = {c.split("_[")[0]: c for c in df.columns}
    keep = df[cols["Time"]] >= 60.0
    return {k: float(df.loc[keep, cols[k]].mean()) for k in _CHANNELS}


@pytest.fixture(scope="module")
def operating_points(openfast_dir):
    out = {}
    for name, cases in CASES.items():
        out[name] = []
        for case in cases:
            path = openfast_dir / "modal" / case / f"{case}.outb"
            assert path.is_file(), f"missing OpenFAST reference {path}"
            out[name].append(_means(path))
    return out


def _bem(turbine, m):
    return rotor_loads(turbine, m["Wind1VelX"], m["RotSpeed"], m["BldPitch1"],
                       include_shaft_tilt=True)


@pytest.mark.parametrize("name", list(CASES))
def test_thrust_and_power_close_to_openfast(name, operating_points):
    t = load_turbine(name)
    t_bound, p_bound = BOUNDS[name]
    for m in operating_points[name]:
        ds = _bem(t, m)
        assert bool(ds.converged)
        dt = float(ds.thrust) / m["RtAeroFxh"] - 1.0
        mech = m["GenPwr"] * 1e3 / t.drivetrain.generator_efficiency
        dp = float(ds.power) / mech - 1.0
        assert 0.0 < dt < t_bound, f"{name} U={m['Wind1VelX']:.1f}: thrust {dt:+.2%}"
        assert 0.0 < dp < p_bound, f"{name} U={m['Wind1VelX']:.1f}: power {dp:+.2%}"


@pytest.mark.parametrize("name", list(CASES))
def test_thrust_ratios_between_operating_points(name, operating_points):
    t = load_turbine(name)
    pts = operating_points[name]
    ours = np.array([float(_bem(t, m).thrust) for m in pts])
    ref = np.array([m["RtAeroFxh"] for m in pts])
    np.testing.assert_allclose(ours[1:] / ours[:-1], ref[1:] / ref[:-1], rtol=0.03)


def test_windpact_deck_rotor_within_2_percent(openfast_dir, operating_points):
    # The rotor as AeroDyn sees it (its 17 nodes, AIDrag/TIDrag off, AeroDyn's fixed
    # inductions on the hub and tip nodes): thrust +0.5 / +0.4 %, power +0.2 / +0.1 %
    # at 14 / 18 m/s (before the fixed inductions: +3.3 / +4.8 % and +2.1 / +7.4 %).
    deck = openfast_dir / "WP1.5MW_U14_TIB_s2401" / "input_deck" / "WP1.5MW_U14_TIB_s2401.fst"
    t = load_turbine(deck)
    assert t.aero_options["drag_in_axial_induction"] is False
    for m in operating_points["windpact-1.5mw"]:
        ds = _bem(t, m)
        assert bool(ds.converged)
        assert float(ds.thrust) == pytest.approx(m["RtAeroFxh"], rel=0.02)
        mech = m["GenPwr"] * 1e3 / t.drivetrain.generator_efficiency
        assert float(ds.power) == pytest.approx(mech, rel=0.02)


def test_windpact_deck_rotor_tracks_aerodyn_on_a_turbulent_record(openfast_dir):
    # The deck's nodes on the hub and the tip take AeroDyn's fixed inductions. Before,
    # the tip node (F = 0) gave spurious roots in 4 % of these samples (torque up to
    # -3e9 N m) and the least-squares torque scale came out 0.000. Measured now:
    # thrust / torque scale 0.997 / 1.014, correlation 0.985 / 0.828.
    from towerwind.aero import pack_rotor, solve_bem
    from towerwind.io import channel_si, read_record

    case = "WP1.5MW_U14_TIB_s2401"
    t = load_turbine(openfast_dir / case / "input_deck" / f"{case}.fst")
    ds = read_record(openfast_dir / case / f"{case}.outb",
                     channels=["RtVAvgxh", "RotSpeed", "BldPitch1", "RtAeroFxh", "RtAeroMxh"])
    k = np.flatnonzero(ds["time"].values >= 60.0)[::5]
    sol = solve_bem(pack_rotor(t), channel_si(ds, "RtVAvgxh")[k],
                    channel_si(ds, "RotSpeed")[k], channel_si(ds, "BldPitch1")[k])
    F, Q = np.asarray(sol.thrust), np.asarray(sol.torque)
    Ft, Qt = channel_si(ds, "RtAeroFxh")[k], channel_si(ds, "RtAeroMxh")[k]
    assert np.all(np.asarray(sol.converged))
    assert float(np.dot(F, Ft) / np.dot(F, F)) == pytest.approx(1.0, abs=0.03)
    assert float(np.dot(Q, Qt) / np.dot(Q, Q)) == pytest.approx(1.0, abs=0.04)
    assert np.corrcoef(F, Ft)[0, 1] > 0.97
    assert np.corrcoef(Q, Qt)[0, 1] > 0.8


@pytest.mark.parametrize("source", ["deck", "built-in"])
def test_high_pitch_loads_track_aerodyn_with_the_unsteady_models_steady_polars(openfast_dir,
                                                                               source):
    # WindPACT at 25 m/s (pitch 22-34 deg): the outer blade works at -7 to -12 deg, where
    # the s826 table's lift is steeper than its UA constant C_nalpha, so AeroDyn's UA
    # (UA_Mod 3) settles to the attached line there, not to the table. With the static
    # tables the AeroDyn / BEM ratio grew with pitch, 1.03 -> 1.35 in thrust and
    # 1.07 -> 1.79 in torque (least squares 1.133 / 1.250 for the deck, 1.084 / 1.120
    # for the built-in); measured now 1.00 / 1.04 (deck) and 0.95 / 0.92 (built-in), and
    # the high-to-low pitch ratio 1.14 -> 0.99.
    from towerwind.aero import pack_rotor, solve_bem
    from towerwind.io import channel_si, read_record

    case = "WP1.5MW_U25_TI12_s2501"
    t = load_turbine(openfast_dir / case / "input_deck" / f"{case}.fst"
                     if source == "deck" else "windpact-1.5mw")
    ds = read_record(openfast_dir / case / f"{case}.outb",
                     channels=["RtVAvgxh", "RotSpeed", "BldPitch1", "RtAeroFxh", "RtAeroMxh"])
    k = np.flatnonzero(ds["time"].values >= 60.0)[::5]
    pitch = channel_si(ds, "BldPitch1")[k]
    sol = solve_bem(pack_rotor(t), channel_si(ds, "RtVAvgxh")[k],
                    channel_si(ds, "RotSpeed")[k], pitch)
    F, Q = np.asarray(sol.thrust), np.asarray(sol.torque)
    Ft, Qt = channel_si(ds, "RtAeroFxh")[k], channel_si(ds, "RtAeroMxh")[k]
    assert np.all(np.asarray(sol.converged))
    kT, kQ = float(np.dot(F, Ft) / np.dot(F, F)), float(np.dot(Q, Qt) / np.dot(Q, Q))
    assert abs(kT - 1.0) < 0.06 and abs(kQ - 1.0) < 0.10, (kT, kQ)
    # and the ratio no longer depends on the pitch: highest against lowest third
    lo, hi = pitch < np.quantile(pitch, 1 / 3), pitch > np.quantile(pitch, 2 / 3)
    ratio = [float(Ft[m].sum() / F[m].sum()) for m in (lo, hi)]
    assert abs(ratio[1] / ratio[0] - 1.0) < 0.04, ratio
