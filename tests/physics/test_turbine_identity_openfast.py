"""Every shared OpenFAST deck loads (or says how to), and decks of one turbine are one turbine.

B2: the PRBS decks' ServoDyn ``DLL_InFile`` (``pitch_prbs.txt``) is not a ROSCO
DISCON.IN; openfast-io used to fail on it ("list index out of range"). B1: a model
identified with one case's deck is accepted with another case's deck of the same
turbine and with the built-in, and refused with the other turbine.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.estimate.tower import TowerModel
from towerwind.exceptions import ModelError
from towerwind.turbine import load_turbine
from towerwind.turbine.identity import fingerprint_difference
from towerwind.turbine.openfast import TurbineWarning

pytestmark = [pytest.mark.openfast]

WP_CASES = ["WP1.5MW_U14_TIB_s2401", "WP1.5MW_U25_TI12_s2501", "WP1.5MW_U18_PRBS_s2803"]
NREL_CASES = ["NREL5MW_U11_TIB_s1101", "NREL5MW_U14_TIB_s1401", "NREL5MW_U14_TIB_s1402",
              "NREL5MW_U14_PRBS_s1403"]


def _deck(openfast_dir: Path, case: str) -> Path:
    p = openfast_dir / case / "input_deck" / f"{case}.fst"
    if not p.is_file():
        pytest.fail(f"deck {p} missing")
    return p


@pytest.mark.parametrize("case", WP_CASES)
def test_windpact_decks_load_as_the_builtin(openfast_dir, case):
    fst = _deck(openfast_dir, case)
    if "PRBS" in case:
        with pytest.warns(TurbineWarning, match=r"PCMode=5.*pitch_prbs.txt.*pitch.ipt"):
            t = load_turbine(fst)
    else:
        t = load_turbine(fst)
    assert t.name == case
    assert fingerprint_difference(t.fingerprint(),
                                  load_turbine("windpact-1.5mw").fingerprint()) is None


@pytest.mark.parametrize("case", NREL_CASES)
def test_nrel_decks_say_how_to_give_the_controller(openfast_dir, case):
    # these decks are the built-in 5MW, whose controller is then used (with this warning)
    fst = _deck(openfast_dir, case)
    with pytest.warns(TurbineWarning, match="built-in turbine 'nrel-5mw'") as rec:
        load_turbine(fst)
    msg = " ".join(str(w.message) for w in rec if "built-in" in str(w.message))
    assert "list index out of range" not in msg and "VSContrl=5" in msg
    assert f"towerwind turbine export {fst} --controller nrel-5mw --out" in msg
    if "PRBS" in case:
        assert "DLL_InFile='pitch_prbs.txt'" in msg
    t = load_turbine(fst, controller=load_turbine("nrel-5mw").controller)
    assert fingerprint_difference(t.fingerprint(),
                                  load_turbine("nrel-5mw").fingerprint()) is None


def test_cli_show_and_export_prbs_deck(openfast_dir, tmp_path):
    fst = _deck(openfast_dir, "NREL5MW_U14_PRBS_s1403")
    run = CliRunner().invoke
    r = run(app, ["turbine", "show", str(fst), "--controller", "nrel-5mw"])
    assert r.exit_code == 0, r.exception
    assert "R=63 m" in r.output and "5 MW" in r.output
    out = tmp_path / "t.yaml"
    r = run(app, ["turbine", "export", str(fst), "--controller", "nrel-5mw", "--out",
                  str(out)])
    assert r.exit_code == 0, r.exception
    assert load_turbine(out).name == "NREL5MW_U14_PRBS_s1403"
    with pytest.warns(TurbineWarning):
        r = run(app, ["turbine", "show", str(_deck(openfast_dir, "WP1.5MW_U18_PRBS_s2803"))])
    assert r.exit_code == 0, r.exception
    assert "R=35 m" in r.output


def test_model_of_one_deck_fits_other_decks_of_the_turbine(openfast_dir):
    t14 = load_turbine(_deck(openfast_dir, "WP1.5MW_U14_TIB_s2401"))
    t25 = load_turbine(_deck(openfast_dir, "WP1.5MW_U25_TI12_s2501"))
    m = TowerModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.02,
                   output_names=("TTDspFA",), turbine=t14.name, source="m.json",
                   meta={"provenance": {"turbine": t14.name,
                                        "turbine_fingerprint": t14.fingerprint()}})
    m.check_compatible(turbine=t25)
    m.check_compatible(turbine=str(_deck(openfast_dir, "WP1.5MW_U25_TI12_s2501")))  # a path
    m.check_compatible(turbine="windpact-1.5mw")
    with pytest.raises(ModelError, match="'WP1.5MW_U14_TIB_s2401', not 'nrel-5mw'.*tip"):
        m.check_compatible(turbine=load_turbine("nrel-5mw"))
    legacy = TowerModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.02,
                        output_names=("TTDspFA",), turbine="windpact-1.5mw")
    legacy.check_compatible(turbine=t25)
