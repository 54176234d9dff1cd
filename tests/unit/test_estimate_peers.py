"""Peer estimators (towerwind.estimate.peers): inputs, deck discovery, clear failures.

The peers themselves (rosco, welib) are optional packages; their runs on OpenFAST
records are in tests/physics/test_estimate_peers_openfast.py.
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.aero import read_rosco_cp_ct_cq
from towerwind.cli import app
from towerwind.estimate import AeroSurface, peers
from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.turbine import load_turbine


@pytest.fixture(scope="module")
def five_mw():
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t, tsr=np.linspace(2, 14, 25),
                                    pitch_deg=np.arange(-2.0, 26.0, 2.0))
    return t, surf


def _record(T=2000, dt=0.01):
    t = np.arange(T) * dt
    f = 0.3
    ch = {"TTDspFA": (0.3 + 0.05 * np.sin(2 * np.pi * f * t), "m"),
          "NcIMUTAxs": (-(2 * np.pi * f) ** 2 * 0.05 * np.sin(2 * np.pi * f * t), "m/s^2"),
          "RotSpeed": (np.full(T, 12.1), "rpm"), "GenTq": (np.full(T, 43.1), "kN-m"),
          "BldPitch1": (np.full(T, 8.0), "deg"), "Azimuth": ((t * 72.6) % 360, "deg")}
    return xr.Dataset({k: ("time", v, {"units": u}) for k, (v, u) in ch.items()},
                      coords={"time": t})


def test_welib_inputs_write_what_welib_reads(five_mw, tmp_path):
    t, surf = five_mw
    ds = _record()
    base, meas = peers.welib_inputs(ds, tmp_path, surf, t, accel_noise=0.08, seed=3)
    # the aerodynamic map is the turbine's BEM surface in ROSCO's format
    m = read_rosco_cp_ct_cq(f"{base}_CPCTCQ.txt")
    lam, bet = 7.0, 4.0
    cp = float(m["CP"].interp(tsr=lam, pitch=bet))
    assert cp == pytest.approx(float(surf.torque_coefficient(lam, bet)) * lam, rel=0.02)
    df = pd.read_csv(meas)
    # welib converts BldPitch1 from degrees twice: the file holds radians
    assert np.allclose(df["BldPitch1_[deg]"], np.radians(8.0))
    # accelerometer noise as asked, seeded
    e = df["NcIMUTAxs_[m/s^2]"].to_numpy() - ds["NcIMUTAxs"].values
    assert np.std(e) == pytest.approx(0.08, rel=0.08)
    _, meas2 = peers.welib_inputs(ds, tmp_path / "b", surf, t, accel_noise=0.08, seed=3)
    assert np.array_equal(pd.read_csv(meas2)["NcIMUTAxs_[m/s^2]"], df["NcIMUTAxs_[m/s^2]"])
    # NcIMUTVxs (absent from the records) is the deflection rate: analytic derivative
    tt = ds["time"].values
    v = 0.05 * 2 * np.pi * 0.3 * np.cos(2 * np.pi * 0.3 * tt)
    assert np.allclose(df["NcIMUTVxs_[m/s]"].to_numpy()[1:-1], v[1:-1], atol=1e-4)


def test_operating_table_is_the_steady_curve(five_mw):
    t, surf = five_mw
    op = peers._operating_table(surf, t)
    U, pitch, rpm, Q = op.T
    P = Q * rpm * np.pi / 30
    c = t.controller
    above = pitch > 0
    assert above.any() and (~above).any()
    # region 3: rated power at the rated rotor speed; region 2: below it
    assert np.allclose(P[above], c.rated_power, rtol=0.02)
    assert np.allclose(rpm[above], c.rated_rotor_speed_rpm)
    assert np.all(P[~above] <= c.rated_power * 1.001)
    assert np.all(np.diff(pitch[above]) >= 0)


def test_find_openfast_deck(tmp_path):
    case = tmp_path / "case"
    (case / "input_deck").mkdir(parents=True)
    rec = case / "case.outb"
    rec.write_bytes(b"")
    assert peers.find_openfast_deck(rec) is None
    fst = case / "input_deck" / "case.fst"
    fst.write_text("")
    assert peers.find_openfast_deck(rec) == fst
    other = tmp_path / "other.fst"
    other.write_text("")
    assert peers.find_openfast_deck(rec, other) == other
    assert peers.find_openfast_deck(None) is None


def test_missing_packages_say_so(monkeypatch, five_mw, tmp_path):
    t, surf = five_mw
    ds = _record()
    for mod in ("welib", "welib.kalman", "welib.kalman.TN"):
        monkeypatch.setitem(sys.modules, mod, None)
    with pytest.raises(peers.PeerUnavailable, match="welib"):
        peers.welib_wind_estimate(ds, tmp_path / "x.fst", surf, t)
    with pytest.raises(ValueError, match="start_time"):
        peers.welib_wind_estimate(ds, tmp_path / "x.fst", surf, t, start_time=-1.0)
    ds = ds.assign(GenSpeed=ds["RotSpeed"] * 97, Wind1VelX=("time", np.full(2000, 12.0),
                                                            {"units": "m/s"}))
    for mod in ("rosco", "rosco.toolbox", "rosco.toolbox.control_interface"):
        monkeypatch.setitem(sys.modules, mod, None)
    with pytest.raises(peers.PeerUnavailable, match="rosco"):
        peers.rosco_wind_estimate(ds)


def test_missing_channel_is_named(five_mw, tmp_path):
    t, surf = five_mw
    ds = _record().drop_vars("NcIMUTAxs")
    with pytest.raises(InputDataError, match="NcIMUTAxs"):
        peers.welib_inputs(ds, tmp_path, surf, t)
    with pytest.raises(InputDataError, match="Wind1VelX"):
        peers.rosco_wind_estimate(_record())


def test_welib_falls_back_to_the_tower_top_accelerometer(five_mw, tmp_path):
    # records without the nacelle IMU (towerwind's simulator, field data) feed welib the
    # tower-top fore-aft acceleration, with a warning; the IMU channel wins when present
    t, surf = five_mw
    ds = _record().rename({"NcIMUTAxs": "YawBrTAxp"})
    with pytest.warns(UserWarning, match="YawBrTAxp"):
        _, meas = peers.welib_inputs(ds, tmp_path, surf, t, accel_noise=0.0)
    df = pd.read_csv(meas)
    assert np.allclose(df["NcIMUTAxs_[m/s^2]"], ds["YawBrTAxp"].values)
    both = _record().assign(YawBrTAxp=("time", np.zeros(2000), {"units": "m/s^2"}))
    assert peers.welib_accelerometer(both) == "NcIMUTAxs"
    assert peers.welib_accelerometer(_record().drop_vars("NcIMUTAxs")) == "NcIMUTAxs"


def test_dropouts_are_refused(five_mw, tmp_path):
    t, surf = five_mw
    ds = _record()
    ds["NcIMUTAxs"][100] = np.nan
    with pytest.raises(InputDataError, match="NcIMUTAxs.*NaN"):
        peers.welib_inputs(ds, tmp_path, surf, t)
    ds = _record()
    tt = ds["time"].values.copy()
    tt[500:] += 0.003
    with pytest.raises(InputDataError, match="uniformly sampled"):
        peers.welib_inputs(ds.assign_coords(time=tt), tmp_path, surf, t)


def test_discon_edit():
    txt = "0   ! LoggingLevel - {0: write no debug files}\n1  ! WE_Mode - x\n"
    out = peers._set_discon(txt, "LoggingLevel", "1")
    assert out.splitlines()[0].startswith("1   ! LoggingLevel")
    assert out.splitlines()[1] == "1  ! WE_Mode - x"
    with pytest.raises(InputDataError, match="OL_Mode"):
        peers._set_discon(txt, "OL_Mode", "1")


def test_cli_unknown_baseline(tmp_path):
    p = tmp_path / "r.nc"
    _record().to_netcdf(p)
    r = CliRunner().invoke(app, ["estimate", str(p), "--turbine", "nrel-5mw", "--baseline",
                                 "foo", "--out", str(tmp_path / "e.nc")])
    assert r.exit_code != 0
    assert "choose from rosco, welib" in str(r.exception) + r.output


def test_cli_baselines_reach_the_report(monkeypatch, tmp_path):
    """--baseline plumbing: a peer's wind/thrust go to the dataset and the JSON report."""
    import json

    ds = _record(T=12000)
    T = ds.sizes["time"]
    truth = 12.0 + np.sin(2 * np.pi * 0.05 * ds["time"].values)
    ds = ds.assign(RtVAvgxh=("time", truth, {"units": "m/s"}),
                   Wind1VelX=("time", truth + 0.5, {"units": "m/s"}),
                   RtAeroFxh=("time", np.full(T, 7e5), {"units": "N"}),
                   GenSpeed=("time", np.full(T, 1173.7), {"units": "rpm"}))
    p = tmp_path / "r.nc"
    ds.to_netcdf(p)
    seen = {}

    def fake_welib(d, fst, surf, turbine, **kw):
        seen["fst"] = fst
        return d["RtVAvgxh"].values + 0.1, np.full(d.sizes["time"], 7.7e5), 1e-3

    monkeypatch.setattr(peers, "welib_wind_estimate", fake_welib)
    monkeypatch.setattr(peers, "rosco_wind_estimate", lambda d, **kw: d["RtVAvgxh"].values - 0.2)
    # the plumbing only: the DISCON.IN check (needs rosco) is tested below
    monkeypatch.setattr(peers, "rosco_files", lambda discon, turbine: (None, "DISCON.IN", None))
    deck = tmp_path / "wt.fst"
    deck.write_text("")
    out = tmp_path / "e.nc"
    r = CliRunner().invoke(app, ["estimate", str(p), "--turbine", "nrel-5mw", "--baseline",
                                 "welib", "--baseline", "rosco", "--deck", str(deck),
                                 "--out", str(out), "--json"])
    assert r.exit_code == 0, str(r.exception) + r.output
    rep = json.loads(r.output[r.output.index("{"):])
    assert seen["fst"] == deck
    b = rep["baselines"]
    assert b["welib"]["wind_bias_mps"] == pytest.approx(0.1, abs=1e-6)
    assert b["welib"]["thrust_mean_abs_error_percent"] == pytest.approx(10.0, rel=1e-6)
    assert b["rosco"]["wind_bias_mps"] == pytest.approx(-0.2, abs=1e-6)
    assert b["welib"]["samples_per_second"] > 0
    est = xr.open_dataset(out)
    assert {"RtVAvgxh_welib_est", "RtAeroFxh_welib_est", "RtVAvgxh_rosco_est"} <= set(est)
    est.close()


def _discon(path, radius, gearbox):
    path.write_text(f"{radius:.3f}   ! WE_BladeRadius - Blade length [m]\n"
                    f"{gearbox:.1f}    ! WE_GearboxRatio - Gearbox ratio [-]\n"
                    '"perf.txt"   ! PerfFileName - performance tables\n')
    (path.parent / "perf.txt").write_text("")
    return path


def test_discon_of_another_turbine_is_named(tmp_path):
    five, wp = load_turbine("nrel-5mw"), load_turbine("windpact-1.5mw")
    d5 = _discon(tmp_path / "DISCON.IN", 63.0, 97.0)
    assert peers.discon_turbine_mismatch(d5, five) is None
    why = peers.discon_turbine_mismatch(d5, wp)
    assert "WE_BladeRadius is 63 m" in why and "35 m" in why
    # the gearbox ratio is checked too (same rotor radius, another drivetrain)
    (tmp_path / "g").mkdir()
    dg = _discon(tmp_path / "g" / "DISCON.IN", 35.0, 97.0)
    assert "WE_GearboxRatio" in peers.discon_turbine_mismatch(dg, wp)
    assert peers.discon_turbine_mismatch(_discon(dg, 35.2, 88.0), wp) is None  # within 2 %


def test_rosco_refuses_the_5mw_discon_for_another_turbine(tmp_path):
    pytest.importorskip("rosco")
    wp = load_turbine("windpact-1.5mw")
    # the wheel's default DISCON.IN is the NREL 5MW's: fine for it, refused for WindPACT
    assert peers.rosco_files(None, load_turbine("nrel-5mw"))[1].name == "DISCON.IN"
    with pytest.raises(peers.PeerUnavailable, match="--rosco-discon PATH"):
        peers.rosco_files(None, wp)
    with pytest.raises(ConfigurationError, match="not a DISCON.IN of windpact-1.5mw"):
        peers.rosco_files(_discon(tmp_path / "DISCON.IN", 63.0, 97.0), wp)
    assert peers.rosco_files(_discon(tmp_path / "DISCON.IN", 35.0, 87.965), wp)[1] \
        == tmp_path / "DISCON.IN"


def _csv_record(tmp_path, T=1400, dt=0.05):
    ds = _record(T=T, dt=dt)
    truth = np.full(T, 12.0)
    ds = ds.assign(RtVAvgxh=("time", truth, {"units": "m/s"}),
                   Wind1VelX=("time", truth, {"units": "m/s"}),
                   GenSpeed=("time", np.full(T, 1173.7), {"units": "rpm"}))
    p = tmp_path / "rec.csv"
    df = pd.DataFrame({"Time": ds["time"].values} | {k: ds[k].values for k in ds.data_vars})
    df.to_csv(p, index=False)
    return p


def test_cli_rosco_on_windpact_without_discon_is_refused_before_the_work(tmp_path):
    pytest.importorskip("rosco")
    rec = _csv_record(tmp_path)
    out = tmp_path / "e.nc"
    r = CliRunner().invoke(app, ["estimate", str(rec), "--turbine", "windpact-1.5mw",
                                 "--baseline", "rosco", "--t-min", "10", "--out", str(out)])
    assert r.exit_code != 0
    msg = str(r.exception) + r.output
    assert "--baseline rosco" in msg and "--rosco-discon PATH" in msg and "NREL 5MW" in msg
    assert not out.exists()


def test_cli_welib_without_deck_says_how_to_give_one(tmp_path):
    rec = _csv_record(tmp_path)
    out = tmp_path / "e.nc"
    r = CliRunner().invoke(app, ["estimate", str(rec), "--turbine", "nrel-5mw",
                                 "--baseline", "welib", "--t-min", "10", "--out", str(out)])
    assert r.exit_code != 0
    msg = " ".join((str(r.exception) + r.output).split())  # rich may wrap lines
    assert "got None" not in msg
    for how in ("--deck PATH", "--turbine PATH.fst", "next to the record", "input_deck"):
        assert how in msg
    assert not out.exists()
    r = CliRunner().invoke(app, ["estimate", str(rec), "--turbine", "nrel-5mw", "--baseline",
                                 "welib", "--deck", str(tmp_path / "no.fst"), "--t-min", "10",
                                 "--out", str(out)])
    assert r.exit_code != 0 and "no such file" in str(r.exception) + r.output


def test_welib_without_deck_says_how_to_give_one(five_mw):
    pytest.importorskip("welib.kalman.TN")
    t, surf = five_mw
    with pytest.raises(peers.PeerUnavailable, match="--deck PATH.*--turbine PATH.fst"):
        peers.welib_wind_estimate(_record(), None, surf, t)
