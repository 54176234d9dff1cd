"""Borrowed controllers, export file names, Reynolds numbers of decks."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.exceptions import ConfigurationError, PlausibilityWarning
from towerwind.turbine import load_turbine, write_turbine_yaml
from towerwind.turbine.checks import controller_mismatch


def test_own_controllers_fit():
    for name in ("windpact-1.5mw", "nrel-5mw"):
        assert controller_mismatch(load_turbine(name)) == []


def test_small_controller_on_big_rotor_flagged():
    big = load_turbine("nrel-5mw")
    msgs = controller_mismatch(big.replace(controller=load_turbine("windpact-1.5mw").controller))
    assert any("135 m/s" in m for m in msgs)
    assert any("far below" in m for m in msgs)


def test_big_controller_on_small_rotor_exceeds_betz():
    small = load_turbine("windpact-1.5mw")
    msgs = controller_mismatch(small.replace(controller=load_turbine("nrel-5mw").controller))
    assert any("Betz limit" in m for m in msgs)


@pytest.mark.parametrize("name", ["wp.json", "wp.txt", "wp"])
def test_export_refuses_non_yaml_names(tmp_path: Path, name: str):
    r = CliRunner().invoke(app, ["turbine", "export", "windpact-1.5mw", "--out",
                                 str(tmp_path / name)])
    assert isinstance(r.exception, ConfigurationError) and ".yaml" in str(r.exception)
    assert not (tmp_path / name).exists()


def test_export_with_borrowed_controller_warns_and_notes_it(tmp_path: Path):
    out = tmp_path / "t.yml"
    with pytest.warns(PlausibilityWarning, match="tip speed"):
        r = CliRunner().invoke(app, ["turbine", "export", "nrel-5mw", "--controller",
                                     "windpact-1.5mw", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "# WARNING: rated rotor speed" in out.read_text()


def test_builtin_reynolds_is_plain_number():
    for af in load_turbine("nrel-5mw").rotor.airfoils:
        assert af.reynolds == pytest.approx(0.75e6)


def test_deck_reynolds_not_scaled_twice(openfast_dir: Path):
    deck = openfast_dir / "WP1.5MW_U14_TIB_s2401" / "input_deck" / "WP1.5MW_U14_TIB_s2401.fst"
    res = [af.reynolds for af in load_turbine(deck).rotor.airfoils]
    assert all(1e5 <= r <= 1e8 for r in res), res


def test_old_yaml_with_scaled_reynolds_loads_with_one_warning(tmp_path: Path):
    p = write_turbine_yaml(load_turbine("nrel-5mw"), tmp_path / "t.yaml")
    d = yaml.safe_load(p.read_text())
    for af in d["rotor"]["airfoils"]:
        af["reynolds"] = 7.5e11
    p.write_text(yaml.safe_dump(d))
    with pytest.warns(PlausibilityWarning, match="10\\^6 too large") as rec:
        t = load_turbine(p)
    assert len([w for w in rec if issubclass(w.category, PlausibilityWarning)]) == 1
    assert t.rotor.airfoils[0].reynolds == 7.5e11
