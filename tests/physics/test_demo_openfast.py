"""``towerwind demo --openfast DIR`` on a subset of the shared OpenFAST v5 reference runs.

The identified tower mode is checked against OpenFAST's own modal results for the
WindPACT 1.5 MW (../shared/data/openfast/README.md §4), and a folder whose record
lacks a channel the chain needs must fail naming the channel and the file.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from towerwind.demo import run_demo
from towerwind.exceptions import InputDataError

ID_CASE = "WP1.5MW_U18_PRBS_s2803"
TEST_CASE = "WP1.5MW_U25_TI12_s2501"


@pytest.fixture(scope="module")
def subset(openfast_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("openfast_subset")
    for case in (ID_CASE, TEST_CASE):
        src = openfast_dir / case
        if not (src / f"{case}.outb").is_file():
            pytest.fail(f"reference record {src}/{case}.outb missing")
        (d / case).symlink_to(src, target_is_directory=True)
    return d


@pytest.fixture(scope="module")
def openfast_report(subset, tmp_path_factory):
    out = tmp_path_factory.mktemp("openfast_report")
    res = run_demo(out, quick=True, openfast=subset, progress=False)
    return out, res


def test_openfast_demo_identifies_the_openfast_tower(openfast_report):
    out, res = openfast_report
    assert res.complete and (out / "report.html").is_file()
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "openfast"
    assert ID_CASE in s["identification"]["record"]
    f = s["identification"]["tower_fa"]["frequency_hz"]
    # OpenFAST: 0.4007 Hz parked free decay, 0.3945-0.3968 Hz operating pluck (14-18 m/s)
    assert 0.38 < f < 0.415, f
    assert s["identification"]["vaf_percent"] > 50
    est = s["tests"][TEST_CASE]["estimates"]
    e = est["RtAeroFxh_rls_est"]["thrust_mean_abs_error_percent"]
    assert 0 < e < 40, e
    # the estimate must beat nothing less than a random guess: strong correlation with
    # AeroDyn's rotor-averaged inflow
    assert est["RtVAvgxh_rls_est"]["wind_correlation"] > 0.8
    # the 25 m/s record plays the thesis's test 2 in the comparison table
    row = next(r for r in s["thesis_comparison"] if r["quantity"].startswith("test 2")
               and "thrust error" in r["quantity"])
    assert row["towerwind"] == e


def test_steady_bem_thrust_is_close_to_aerodyn(openfast_report):
    s = json.loads((openfast_report[0] / "summary.json").read_text())
    bem = s["aero"]["bem_vs_record_thrust"]["RtVAvgxh"]
    # steady BEM vs AeroDyn (unsteady aero, dynamic inflow): a few to ~15 % (thesis Fig 2.7)
    assert 0 < bem["thrust_mean_abs_error_percent"] < 20, bem
    assert bem["correlation"] > 0.5, bem


def _broken_folder(openfast_dir, tmp_path, drop: str):
    from towerwind.io import read_record, time_slice, write_record

    src = openfast_dir / ID_CASE / f"{ID_CASE}.outb"
    ds = time_slice(read_record(src), 0.0, 120.0)
    d = tmp_path / "broken"
    (d / "case").mkdir(parents=True)
    path = d / "case" / "WP_PRBS_broken.nc"
    write_record(ds.drop_vars(drop), path)
    return d, path


def test_missing_channel_names_channel_and_file(openfast_dir, tmp_path):
    folder, path = _broken_folder(openfast_dir, tmp_path, "GenTq")
    out = tmp_path / "out"
    with pytest.raises(InputDataError) as err:
        run_demo(out, quick=True, openfast=folder, turbine="windpact-1.5mw", progress=False)
    msg = str(err.value)
    assert "GenTq" in msg and str(path) in msg, msg
    status = json.loads((out / "status.json").read_text())
    assert status["complete"] is False and "GenTq" in status["error"]
    assert not (out / "report.html").exists()


def test_missing_channel_cli_message(openfast_dir, tmp_path):
    folder, path = _broken_folder(openfast_dir, tmp_path, "TTDspFA")
    proc = subprocess.run(
        [sys.executable, "-c", "from towerwind.cli import main; main()", "demo", "--quick",
         "--openfast", str(folder), "--out", str(tmp_path / "out"), "--turbine",
         "windpact-1.5mw", "--no-progress"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "TTDspFA" in proc.stderr and path.name in proc.stderr, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr


def test_records_of_another_turbine_are_refused_before_any_work(openfast_dir, tmp_path):
    # WindPACT records with --turbine nrel-5mw used to be refused only after the aero,
    # the neural inverse and the identification (19 s)
    import json

    from typer.testing import CliRunner

    from towerwind.cli import app

    folder = tmp_path / "wp"
    folder.mkdir()
    for c in ("WP1.5MW_U14_TIB_s2401", "WP1.5MW_U18_PRBS_s2803"):
        (folder / c).symlink_to(openfast_dir / c)
    out = tmp_path / "demo"
    r = CliRunner().invoke(app, ["demo", "--openfast", str(folder), "--turbine", "nrel-5mw",
                                 "--out", str(out)])
    assert r.exit_code != 0
    assert "RotSpeed averages 20.4 rpm" in (r.output + str(r.exception))
    status = json.loads((out / "status.json").read_text())
    assert "identify" not in status["stages"]
