"""Published OpenFAST decks that are not built in, read with ``load_turbine``.

The decks and their rotor-performance tables ship in the rosco wheel (a dev dependency).
The independent reference for the rotor is the ROSCO toolbox's own ``Cp_Ct_Cq`` table of
each deck, computed with CCBlade (which models precurve); for the structure, the values
printed in the deck's files.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from towerwind.aero.surfaces import coefficient_surface, read_rosco_cp_ct_cq
from towerwind.exceptions import NotOperatingError, TurbineError
from towerwind.turbine import load_turbine
from towerwind.turbine.openfast import TurbineWarning

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cases() -> Path:
    import rosco

    p = Path(rosco.__file__).resolve().parent.parent / "Examples" / "Test_Cases"
    assert p.is_dir(), f"the rosco wheel no longer ships {p}"
    return p


def _load(path: Path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = load_turbine(path)
    return t, [str(w.message) for w in caught if issubclass(w.category, TurbineWarning)]


def _cp_rms(turbine, table: Path) -> float:
    ref = read_rosco_cp_ct_cq(table)
    tsr, pitch = ref["tsr"].values[::3], ref["pitch"].values[::3]
    ours = coefficient_surface(turbine, tsr, pitch)["CP"].transpose("tsr", "pitch").values
    theirs = ref["CP"].sel(tsr=tsr, pitch=pitch).transpose("tsr", "pitch").values
    keep = theirs > 0.05
    return float(np.sqrt(np.mean((ours - theirs)[keep] ** 2)))


def _simulate(fst: Path, out: Path, wind: float, *options: str):
    """`towerwind simulate --turbine fst` as a user runs it; the record it wrote."""
    from typer.testing import CliRunner

    from towerwind.cli import app
    from towerwind.io import read_record

    r = CliRunner().invoke(app, ["simulate", "--turbine", str(fst), "--wind-speed", str(wind),
                                 *options, "--out", str(out)])
    assert r.exit_code == 0, r.output
    return read_record(out)


def test_monopile_deck_reads_past_its_hydrodyn_and_warns_of_the_substructure(cases):
    # openfast-io 5.0 cannot parse this deck's HydroDyn file; towerwind never uses it
    fst = cases / "IEA-15-240-RWT" / "IEA-15-240-RWT-Monopile" / "IEA-15-240-RWT-Monopile.fst"
    t, msgs = _load(fst)
    assert t.rotor.tip_radius == pytest.approx(120.97, abs=0.01)
    assert t.controller.rated_power == pytest.approx(15e6)
    sub = [m for m in msgs if "SubDyn" in m]
    assert sub and "TowerBsHt" in sub[0] and "towerwind identify" in sub[0]
    # the IEA-15 blade is prebent upwind (about 4 m at the tip)
    assert t.rotor.precurve[-1] < -3.0


def test_old_elastodyn_blade_table_is_read_by_its_header(cases):
    # BAR_10's blade file has ElastoDyn's former PitchAxis column; read by position, the
    # mass density came out as the structural twist (negative outboard, so refused)
    t, _ = _load(cases / "BAR_10" / "BAR_10.fst")
    b = t.blade_structure
    assert b.mass_density[0] == pytest.approx(2256.538083024688)   # BMassDen, first station
    assert b.flap_stiffness[0] == pytest.approx(8.086298649334160e10)
    assert b.mass_density[-1] == pytest.approx(11.98150718774851)


def test_flap_tables_take_the_undeflected_one_and_cp_matches_roscos_table(cases):
    # AFTabMod = 3 with tables at UserProp -10, 0, +10 deg: AeroDyn runs UserProp 0; the
    # first table (the -10 deg flap) had given an RMS C_P error of 0.048
    t, msgs = _load(cases / "BAR_10" / "BAR_10.fst")
    assert any("UserProp 0" in m for m in msgs)
    assert _cp_rms(t, cases / "BAR_10" / "Cp_Ct_Cq.BAR_10.txt") < 0.006


def test_prebent_rotor_cp_matches_roscos_table(cases):
    # the 2.8-127 blade is prebent; without the precurve the RMS C_P error was 0.0045
    t, _ = _load(cases / "NREL_2p8_127" / "NREL-2p8-127.fst")
    assert np.any(t.rotor.precurve != 0)
    assert _cp_rms(t, cases / "NREL_2p8_127" / "NREL-2p8-127_Cp_Ct_Cq.txt") < 0.003


def test_marine_deck_is_refused_by_name(cases):
    with pytest.raises(TurbineError, match="marine hydrokinetic"):
        load_turbine(cases / "MHK_RM1" / "MHK_RM1_Floating.fst")


def test_rotor_ekf_starts_on_the_operating_branch_far_above_rated(cases, tmp_path):
    # BAR_10 (206-m rotor, rated near 8 m/s) at 25 m/s: started at the rated wind, the
    # ROSCO-style EKF settled at 2.5-3 m/s (RMSE 21.7 m/s in the quick demo); it now
    # starts from the first sample's steady torque balance, as the fused filter does
    from towerwind.estimate.rotor import RotorEKF
    from towerwind.io import channel_si

    fst = cases / "BAR_10" / "BAR_10.fst"
    ds = _simulate(fst, tmp_path / "bar25.nc", 25, "--ti", "0.1", "--duration", "90",
                   "--seed", "4")
    t, _ = _load(fst)
    ekf = RotorEKF(t)
    est = ekf.run(ds)["RtVAvgxh_rotor_est"].values
    keep = ds["time"].values >= 30
    err = est[keep] - ds["RtVAvgxh"].values[keep]
    assert float(np.sqrt(np.mean(err ** 2))) < 1.5
    # step after a plain reset starts the same way as run
    ekf.reset()
    rpm, pitch = ds["RotSpeed"].values, ds["BldPitch1"].values
    qg = channel_si(ds, "GenTq")  # N m
    first = ekf.step(float(rpm[0]), float(pitch[0]), float(qg[0]))  # rpm, deg, N m
    assert first == pytest.approx(est[0], rel=1e-9)
    # a record that starts stopped, and stops again: run restarts at each first operating
    # sample as step does (it had started at sample 0 at the rated rotor speed and never
    # restarted: RMSE 0.64 -> 0.90 m/s with 100 stopped samples in front)
    stopped = ds.copy(deep=True)
    rot = stopped["RotSpeed"].values
    rot[:100] = 0.0
    rot[4000:4100] = 0.0
    est2 = RotorEKF(t).run(stopped)["RtVAvgxh_rotor_est"].values
    assert np.all(np.isnan(est2[:100])) and np.all(np.isnan(est2[4000:4100]))
    online = RotorEKF(t).fit(stopped)
    for k in list(range(98, 400)) + list(range(4000, 4300)):  # each stop restarts
        if rot[k] > 0:
            assert online.step(float(rot[k]), float(pitch[k]), float(qg[k])) == pytest.approx(
                est2[k], rel=1e-9)
        else:
            with pytest.raises(NotOperatingError):
                online.step(float(rot[k]), float(pitch[k]), float(qg[k]))
    late = keep & ~np.isnan(est2)
    err2 = est2[late] - ds["RtVAvgxh"].values[late]
    assert float(np.sqrt(np.mean(err2 ** 2))) < 1.5


def test_olaf_and_beamdyn_decks_say_what_towerwind_models_instead(cases):
    _, msgs = _load(cases / "IEA-15-240-RWT" / "IEA-15-240-RWT-OLAF" / "IEA-15-240-RWT_OLAF.fst")
    assert any("OLAF" in m and "steady BEM" in m for m in msgs)
    _, msgs = _load(cases / "BAR_10" / "BAR_10.fst")
    assert any("BeamDyn" in m and "BAR_10_ElastoDyn_blade.dat" in m for m in msgs)


def test_a_deck_openfast_io_cannot_parse_names_the_file_and_the_version(cases, tmp_path):
    # a .fst with a line openfast-io does not expect, as 5MW_Land_Simulink's (NRotors,
    # CompSoil, MirrorRotor for openfast-io 5.0): the message said only "invalid literal
    # for int()"; and a broken ElastoDyn file is named as that file
    import shutil

    deck = tmp_path / "deck"
    shutil.copytree(cases / "NREL_2p8_127", deck)
    fst = deck / "NREL-2p8-127.fst"
    lines = fst.read_text().splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if "CompMooring" in line)
    fst.write_text("".join(lines[:k] + ["          F   MirrorRotor  - new switch\n"]
                           + lines[k:]))
    with pytest.raises(TurbineError, match=r"openfast-io \S+ could not read the main input "
                                           r"file \(\.fst\).*another OpenFAST version"):
        load_turbine(fst)
    fst.write_text("".join(lines))
    ed = deck / "NREL-2p8-127_ElastoDyn.dat"
    ed_lines = ed.read_text().splitlines(keepends=True)
    k = next(i for i, line in enumerate(ed_lines) if "TipRad" in line)
    ed.write_text("".join(ed_lines[:k] + ["   nonsense   TipRad\n"] + ed_lines[k + 1:]))
    with pytest.raises(TurbineError, match="not what OpenFAST expects .*nonsense"):
        load_turbine(fst)


def test_simulate_sizes_the_field_of_a_large_rotor_on_a_low_hub(cases, tmp_path):
    # IEA-15: 1.25 D = 310 m of grid around a 150-m hub reached below ground, and
    # `simulate --wind-speed` refused the deck, advising a grid option it does not have


    fst = cases / "IEA-15-240-RWT" / "IEA-15-240-RWT-Monopile" / "IEA-15-240-RWT-Monopile.fst"
    ds = _simulate(fst, tmp_path / "iea.nc", 12, "--ti", "0.1", "--duration", "30",
                   "--seed", "5")
    assert 4.0 < float(ds["RotSpeed"].values[-1]) < 9.0  # rpm, around the rated 7.56


def test_rosco_decks_pitch_regulates_where_kp_crosses_zero(cases, tmp_path):
    # BAR_10's DISCON takes PC_GS_KP through zero at 20.7 deg while PC_GS_KI keeps about a
    # third of its first value. One factor from KP for both gains had left the integral
    # action 10-40x too weak there: at 20 m/s the pitch stood still (20.86 +- 0.05 deg) and
    # the rotor ran from 6.8 to 8.1 rpm, 10.1 rpm with another seed (rated 7.88)


    fst = cases / "BAR_10" / "BAR_10.fst"
    ds = _simulate(fst, tmp_path / "bar20.nc", 20, "--duration", "150", "--seed", "32")
    keep = ds["time"].values >= 30
    rpm, pitch = ds["RotSpeed"].values[keep], ds["BldPitch1"].values[keep]
    t, _ = _load(fst)
    rated = t.controller.rated_rotor_speed_rpm
    assert float(np.std(pitch)) > 0.4
    # a pitch that moves with the wind, not one that alternates every step (the DISCON
    # form of the integral, KI(beta) times the integrated error, did on these schedules)
    assert float(np.median(np.abs(np.diff(pitch)))) < 0.02  # deg per 0.01-s step
    assert float(np.mean(rpm)) == pytest.approx(rated, rel=0.03)
    assert float(np.max(rpm)) < 1.15 * rated


@pytest.mark.parametrize("deck,wind", [("BAR_10/BAR_10.fst", 20.0),
                                       ("NREL_2p8_127/NREL-2p8-127.fst", 16.0)])
def test_rosco_pitch_loop_started_steady_stays_steady(cases, deck, wind):
    # steady wind, started at the steady state: the pitch must stay where it is. With the
    # integral in DISCON form it alternated between two values every 10-ms step (BAR_10:
    # 20.71 / 19.56 deg, the rate limit apart)
    from towerwind.sim import simulate, steady_wind_field

    t, _ = _load(cases / deck)
    ds = simulate(t, steady_wind_field(t, wind, shear_exponent=0.0), duration=20.0)
    pitch = ds["BldPitch1"].values[ds["time"].values >= 10.0]
    assert float(np.max(np.abs(np.diff(pitch)))) < 1e-3  # deg per step


def test_deck_notes_missing_discon_and_frozen_tower(cases, tmp_path):
    import shutil

    from typer.testing import CliRunner

    from towerwind.cli import app

    src = cases / "NREL_2p8_127"
    # the 2.8-127 deck runs with its tower DOFs off: its records have no tower motion
    _, msgs = _load(src / "NREL-2p8-127.fst")
    assert any("TwFADOF1, TwFADOF2 = False" in m for m in msgs)
    # a deck copied without its DISCON.IN: the message said the file was "not ROSCO"
    deck = tmp_path / "deck"
    shutil.copytree(src, deck)
    (deck / "NREL-2p8-127_DISCON.IN").unlink()
    with pytest.raises(TurbineError, match="file not found: .*NREL-2p8-127_DISCON.IN"):
        _load(deck / "NREL-2p8-127.fst")
    # an exported description keeps what reading the deck warned about
    out = tmp_path / "iea.yaml"
    fst = cases / "IEA-15-240-RWT" / "IEA-15-240-RWT-Monopile" / "IEA-15-240-RWT-Monopile.fst"
    r = CliRunner().invoke(app, ["turbine", "export", str(fst), "--out", str(out)])
    assert r.exit_code == 0, r.output
    head = out.read_text().split("\nname:")[0]
    assert "NOTE (from reading the deck)" in head and "SubDyn" in head


def test_a_slow_tower_is_not_called_a_spurious_mode(cases, tmp_path):
    # BAR_10's tower is at 0.153 Hz: 300 s after the start-up hold 47 periods, under the
    # 50 that flag a spurious slow mode; with the turbine known, its own modes say it is
    # the tower
    from towerwind.sysid import identify_tower
    from towerwind.sysid.tower import IdentificationWarning

    fst = cases / "BAR_10" / "BAR_10.fst"
    ds = _simulate(fst, tmp_path / "bar_id.nc", 16, "--duration", "360", "--seed", "7",
                   "--prbs-pitch", "0.5")
    t, _ = _load(fst)

    def slow_mode_warnings(**kw):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            identify_tower(ds, **kw)
        return [w for w in caught if issubclass(w.category, IdentificationWarning)
                and "probably not a tower mode" in str(w.message)]

    assert slow_mode_warnings()            # without the turbine: warned, as before
    assert not slow_mode_warnings(turbine=t)
