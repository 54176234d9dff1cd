"""``towerwind estimate`` with peers: a clean stdout, and options that exclude each other.

ROSCO's compiled libdiscon writes status lines and warnings to file descriptor 1 (and
gfortran buffers them until its runtime exits when stdout is a pipe): with ``--json``
they must not reach stdout, whether it is a pipe (subprocess) or pytest's capture.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.io import read_record, write_record

#: Channels the CLI's default estimate (rotor-ekf), its scoring and ROSCO's EKF read.
CHANNELS = ("Wind1VelX", "BldPitch1", "RotSpeed", "GenSpeed", "GenTq", "GenPwr", "Azimuth",
            "TTDspFA", "YawBrTAxp", "NcIMUTAxs", "RtVAvgxh", "RtAeroFxh", "RtAeroMxh")


@pytest.fixture(scope="module")
def short_5mw(openfast_dir, tmp_path_factory):
    """The first 90 s of a 5 MW record (enough for ROSCO to print its status lines)."""
    src = openfast_dir / "NREL5MW_U14_TIB_s1401" / "NREL5MW_U14_TIB_s1401.outb"
    ds = read_record(src)
    ds = ds[[c for c in CHANNELS if c in ds]].sel(time=slice(0.0, 90.0))
    return write_record(ds, tmp_path_factory.mktemp("rec") / "s1401_90s.nc")


def _args(rec, out):
    return ["estimate", str(rec), "--turbine", "nrel-5mw", "--baseline", "rosco",
            "--t-min", "30", "--out", str(out), "--json"]


@pytest.mark.parametrize("stdout_to", ["file", "pipe"])
def test_rosco_json_is_the_whole_stdout(short_5mw, tmp_path, stdout_to):
    # gfortran buffers its stdout when it is a regular file, and writes it out at exit
    # (after the report): the case the acceptance tester hit; a pipe it writes at once
    pytest.importorskip("rosco")
    cmd = [sys.executable, "-c", "from towerwind.cli import app; app()",
           *_args(short_5mw, tmp_path / "e.nc")]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    sink = tmp_path / "stdout.txt"
    with open(sink, "w") as f:
        r = subprocess.run(cmd, stdout=f if stdout_to == "file" else subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, env=env, timeout=600)
    stdout = sink.read_text() if stdout_to == "file" else r.stdout
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(stdout)  # all of it: nothing of ROSCO's after the report
    assert np.isfinite(rep["baselines"]["rosco"]["wind_rmse_mps"])
    # ROSCO's chatter is moved to stderr, not lost
    assert "Generator speed" in r.stderr


def test_rosco_json_under_pytest_capture(short_5mw, tmp_path, capfd):
    pytest.importorskip("rosco")
    r = CliRunner().invoke(app, _args(short_5mw, tmp_path / "e.nc"))
    assert r.exit_code == 0, str(r.exception)
    rep = json.loads(r.stdout)
    assert "rosco" in rep["baselines"]
    cap = capfd.readouterr()
    # the process's file descriptor 1 (pytest's capture here) got none of it either
    assert "Generator speed" not in cap.out
    assert "Generator speed" in cap.err


def _record_file(tmp_path):
    t = np.arange(0.0, 100.0, 0.05)
    n = t.size
    ds = {"RotSpeed": (np.full(n, 12.1), "rpm"), "BldPitch1": (np.full(n, 5.0), "deg"),
          "GenTq": (np.full(n, 43.1), "kN-m"), "TTDspFA": (np.full(n, 0.3), "m"),
          "Wind1VelX": (np.full(n, 12.0), "m/s")}
    import xarray as xr

    rec = xr.Dataset({k: ("time", v, {"units": u}) for k, (v, u) in ds.items()},
                     coords={"time": t})
    return write_record(rec, tmp_path / "r.nc")


@pytest.mark.parametrize("extra, named", [
    (["--no-calibration", "--calibration-record", "CAL"], ("--no-calibration",
                                                           "--calibration-record")),
    (["--no-calibration", "--wind-reference", "LidarU"], ("--no-calibration",
                                                          "--wind-reference")),
    (["--deck", "DECK"], ("--deck", "--baseline welib")),
    (["--rosco-discon", "DECK"], ("--rosco-discon", "--baseline rosco")),
])
def test_options_that_exclude_each_other_are_refused(tmp_path, extra, named):
    rec = _record_file(tmp_path)
    deck = tmp_path / "wt.fst"
    deck.write_text("")
    extra = [str(rec) if a == "CAL" else str(deck) if a == "DECK" else a for a in extra]
    out = tmp_path / "e.nc"
    r = CliRunner().invoke(app, ["estimate", str(rec), "--turbine", "nrel-5mw", *extra,
                                 "--out", str(out)])
    assert r.exit_code != 0
    msg = str(r.exception) + r.output
    for option in named:
        assert option in msg
    assert not out.exists()  # refused before the work


def test_a_peer_that_fails_on_the_record_keeps_the_other_estimates(short_5mw, tmp_path,
                                                                   monkeypatch):
    # found usable before the run, failed on this record (ROSCO's EKF stuck at C_P <= 0):
    # the run used to stop with an error and lose every estimate
    from towerwind.estimate import peers

    pytest.importorskip("rosco")

    def stuck(*args, **kwargs):
        raise peers.PeerUnavailable("ROSCO's EKF stayed at C_P <= 0 on 97% of the record")

    monkeypatch.setattr(peers, "rosco_wind_estimate", stuck)
    r = CliRunner().invoke(app, _args(short_5mw, tmp_path / "e.nc"))
    assert r.exit_code == 0, r.output
    rep = json.loads(r.stdout[r.stdout.index("{"):])
    assert "stayed at C_P" in rep["baselines"]["rosco"]["unavailable"]
    assert np.isfinite(rep["baselines"]["rotor-ekf"]["wind_rmse_mps"])
    assert (tmp_path / "e.nc").is_file()
