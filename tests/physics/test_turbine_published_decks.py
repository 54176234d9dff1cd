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
from towerwind.exceptions import TurbineError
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
    from typer.testing import CliRunner

    from towerwind.cli import app
    from towerwind.estimate.rotor import RotorEKF
    from towerwind.io import channel_si, read_record

    fst = cases / "BAR_10" / "BAR_10.fst"
    out = tmp_path / "bar25.nc"
    r = CliRunner().invoke(app, ["simulate", "--turbine", str(fst), "--wind-speed", "25",
                                 "--ti", "0.1", "--duration", "90", "--seed", "4",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    ds = read_record(out)
    t, _ = _load(fst)
    ekf = RotorEKF(t)
    est = ekf.run(ds)["RtVAvgxh_rotor_est"].values
    keep = ds["time"].values >= 30
    err = est[keep] - ds["RtVAvgxh"].values[keep]
    assert float(np.sqrt(np.mean(err ** 2))) < 1.5
    # step after a plain reset starts the same way as run
    ekf.reset()
    first = ekf.step(float(ds["RotSpeed"].values[0]), float(ds["BldPitch1"].values[0]),
                     float(channel_si(ds, "GenTq")[0]))  # rpm, deg, N m
    assert first == pytest.approx(est[0], rel=1e-9)
