"""An OpenFAST deck running ROSCO, read with its DISCON.IN (towerwind.turbine.rosco).

The NREL 2.8-127 deck shipped in the rosco wheel (a dev dependency): a land-based
turbine that is not built in, whose controller is ROSCO through ServoDyn's DLL. Its
DISCON.IN gives the controller; the independent check is ROSCO's own tuning: at 7 m/s
the region-2 law with its VS_Rgn2K must hold the rotor near its VS_TSRopt on
towerwind's BEM rotor, and at 14 m/s the pitch loop must hold VS_RtPwr at PC_RefSpd.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.turbine import load_turbine
from towerwind.turbine.openfast import TurbineWarning
from towerwind.turbine.rosco import discon_of, read_discon

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def deck() -> Path:
    import rosco

    p = (Path(rosco.__file__).resolve().parent.parent / "Examples" / "Test_Cases"
         / "NREL_2p8_127" / "NREL-2p8-127.fst")
    assert p.is_file(), f"the rosco wheel no longer ships {p}"
    return p


def test_rosco_deck_loads_with_its_discon(deck):
    with pytest.warns(TurbineWarning, match="ROSCO DISCON.IN NREL-2p8-127_DISCON.IN"):
        t = load_turbine(deck)
    d = read_discon(discon_of(t))
    assert t.controller.rated_power == d["VS_RtPwr"]
    assert t.controller.rated_rotor_speed_rpm == pytest.approx(
        d["PC_RefSpd"] * 30 / math.pi / t.drivetrain.gearbox_ratio)
    assert t.rotor.tip_radius == pytest.approx(d["WE_BladeRadius"], rel=1e-3)


@pytest.mark.parametrize("wind", [7.0, 14.0])
def test_rosco_deck_closed_loop_holds_rosco_tuning(deck, tmp_path, wind):
    out = tmp_path / f"sim_{wind:g}.nc"
    r = CliRunner().invoke(app, ["simulate", "--turbine", str(deck), "--wind-speed", str(wind),
                                 "--ti", "0.05", "--duration", "150", "--seed", "3",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    with pytest.warns(TurbineWarning):
        t = load_turbine(deck)
    d = read_discon(discon_of(t))
    ds = xr.open_dataset(out)
    keep = ds["time"].values >= 60
    om = float(ds["RotSpeed"].values[keep].mean()) * math.pi / 30
    if wind < 10:
        tsr = om * t.rotor.tip_radius / float(ds["RtVAvgxh"].values[keep].mean())
        assert tsr == pytest.approx(d["VS_TSRopt"], rel=0.05)
    else:
        assert om * 30 / math.pi == pytest.approx(t.controller.rated_rotor_speed_rpm, rel=0.02)
        assert float(np.mean(ds["GenPwr"].values[keep])) * 1e3 == pytest.approx(
            d["VS_RtPwr"], rel=0.02)


def test_rosco_baseline_uses_the_decks_discon_and_says_when_its_ekf_is_stuck(deck, tmp_path):
    # far above rated the rosco interface's 10 m/s start sits where the deck's Cp table
    # gives C_P <= 0 and ROSCO's EKF never leaves it: reported as no estimate, not scored
    # as one (it had given "RMSE 14.6 m/s")
    from towerwind.estimate.peers import PeerUnavailable, rosco_files, rosco_wind_estimate
    from towerwind.io import read_record

    with pytest.warns(TurbineWarning):
        t = load_turbine(deck)
    assert rosco_files(turbine=t)[1] == discon_of(t)
    out = tmp_path / "sim25.nc"
    r = CliRunner().invoke(app, ["simulate", "--turbine", str(deck), "--wind-speed", "25",
                                 "--ti", "0.1", "--duration", "60", "--seed", "2",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    with pytest.raises(PeerUnavailable, match="stayed at C_P <= 0"):
        rosco_wind_estimate(read_record(out), turbine=t)


def test_demo_takes_no_openfast_reference_modes_for_another_63m_rotor(deck):
    # the 2.8-127 has the 5 MW's 63-m rotor: its demo report showed the 5 MW's OpenFAST
    # modes next to its own; the reference is now chosen by the whole fingerprint
    from towerwind.demo.runner import _reference_name

    with pytest.warns(TurbineWarning):
        t = load_turbine(deck)
    assert _reference_name(t) is None
    assert _reference_name(load_turbine("nrel-5mw")) == "nrel-5mw"
    assert _reference_name(load_turbine("windpact-1.5mw")) == "windpact-1.5mw"
