"""Turbine identity: fingerprints, model/turbine compatibility, evaluate checks, deck hints.

B1: a model identified with a turbine given as a path/YAML/deck stores the loaded
turbine's name and a physical fingerprint; ``TowerModel.check_compatible`` accepts any
turbine with the same physics (whatever its name) and refuses a different one naming
the differing quantity; models without a fingerprint keep the name comparison, with a
built-in name equal to a deck/YAML of that turbine.
B2: the controller error of a DLL deck names the DLL input file and the CLI way.
B12: ``towerwind evaluate --turbine/--field`` refuse another turbine and a field that
does not cover the rotor disc.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
import yaml
from threadpoolctl import threadpool_limits
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.cli.evaluate import check_estimate_turbine, check_field_covers_rotor
from towerwind.estimate.tower import TowerModel
from towerwind.exceptions import InputDataError, ModelError, TurbineError
from towerwind.io import record_from_arrays
from towerwind.sysid import identify_tower
from towerwind.sysid.synthetic import two_mode_tower_data
from towerwind.turbine import Drivetrain, load_turbine, write_turbine_yaml
from towerwind.turbine.identity import (
    fingerprint_difference,
    same_turbine,
    turbine_fingerprint,
)
from towerwind.turbine.openfast import _controller_from_deck


@pytest.fixture(scope="module")
def nrel():
    return load_turbine("nrel-5mw")


@pytest.fixture(scope="module")
def wp():
    return load_turbine("windpact-1.5mw")


def _model(turbine=None, fingerprint=None) -> TowerModel:
    meta = {"provenance": {"turbine": turbine}}
    if fingerprint is not None:
        meta["provenance"]["turbine_fingerprint"] = fingerprint
    return TowerModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.02,
                      output_names=("TTDspFA",), turbine=turbine, meta=meta,
                      source="m.json")


# ------------------------------------------------------------------ fingerprints
def test_fingerprint_tells_the_builtins_apart(nrel, wp):
    a, b = nrel.fingerprint(), turbine_fingerprint(wp)
    assert a["tip_radius"] == 63.0 and a["n_blades"] == 3
    assert fingerprint_difference(a, dict(a)) is None
    assert fingerprint_difference(a, b) == "tip radius 63 m vs 35 m"
    # within 2 %: the same turbine (e.g. hub height from the deck geometry)
    c = dict(a, hub_height=a["hub_height"] * 0.995)
    assert fingerprint_difference(a, c) is None
    assert "hub height" in fingerprint_difference(a, dict(a, hub_height=80.0))
    assert "number of blades" in fingerprint_difference(a, dict(a, n_blades=2))


def test_same_turbine_by_physics_not_name(nrel, wp):
    renamed = nrel.replace(name="NREL5MW_U14_TIB_s1401")
    assert same_turbine("nrel-5mw", renamed) == (True, None)
    ok, why = same_turbine(wp, renamed.replace(name="wp-named-5mw-b1"))
    assert not ok and why == "tip radius 35 m vs 63 m"


# ---------------------------------------------------------- B1 check_compatible
def test_model_with_fingerprint_accepts_same_turbine_of_any_name(nrel):
    m = _model("NREL5MW_U11_TIB_s1101", nrel.fingerprint())
    m.check_compatible(turbine=nrel)
    m.check_compatible(turbine=nrel.replace(name="NREL5MW_U14_TIB_s1401"))
    m.check_compatible(turbine="nrel-5mw")
    # the Turbine object is compared physically, whatever its name; a bare name that is
    # neither the model's, a built-in nor a file cannot be, so it is refused
    t = nrel.replace(name="my-5mw-copy-b1")
    m.check_compatible(turbine=t)
    with pytest.raises(ModelError, match="not 'my-5mw-copy-b1'"):
        m.check_compatible(turbine=t.name)


def test_model_with_fingerprint_refuses_other_physics(nrel, wp):
    m = _model("NREL5MW_U11_TIB_s1101", nrel.fingerprint())
    with pytest.raises(ModelError, match=r"'NREL5MW_U11_TIB_s1101', not 'nrel-5mw-but-wp'"
                                         r".*tip radius 63 m vs 35 m"):
        m.check_compatible(turbine=wp.replace(name="nrel-5mw-but-wp"))
    with pytest.raises(ModelError, match="not 'windpact-1.5mw'.*tip radius"):
        m.check_compatible(turbine="windpact-1.5mw")


def test_legacy_model_name_only(nrel, wp):
    m = _model("nrel-5mw")  # written before fingerprints
    m.check_compatible(turbine="nrel-5mw")
    m.check_compatible(turbine="NREL-5MW")
    m.check_compatible(turbine=nrel.replace(name="NREL5MW_U14_TIB_s1401"))  # deck of it
    with pytest.raises(ModelError, match="'nrel-5mw', not 'windpact-1.5mw'.*tip radius"):
        m.check_compatible(turbine=wp)
    with pytest.raises(ModelError, match="not 'some-unknown-turbine'"):
        m.check_compatible(turbine="some-unknown-turbine")
    # the raw --turbine path stored by old versions: compared by its stem
    old = _model("/data/nrel5mw.yaml")
    old.check_compatible(turbine="nrel5mw")
    _model(None).check_compatible(turbine=wp)


def _record():
    u, y, _ = two_mode_tower_data(3000, dt=0.05, seed=4)
    t = np.arange(u.size) * 0.05
    return record_from_arrays(t, {"RtAeroFxh": u, "TTDspFA": y}, source="synthetic.outb")


def test_identify_stores_loaded_name_and_fingerprint(tmp_path, wp, nrel):
    path = write_turbine_yaml(wp.replace(name="wp-yaml-b1"), tmp_path / "wp15.yaml")
    with threadpool_limits(1):
        sm = identify_tower(_record(), decimate=1, t_min=10.0, order=4, turbine=str(path))
    prov = sm.meta["provenance"]
    assert prov["turbine"] == "wp-yaml-b1"  # not 'wp15.yaml' / the path
    assert prov["turbine_fingerprint"]["tip_radius"] == 35.0
    back = TowerModel.load(sm.to_json(tmp_path / "m.json"))
    back.check_compatible(turbine=wp)  # the built-in of the same turbine
    back.check_compatible(turbine=wp.replace(name="WP1.5MW_U25_TI12_s2501"))
    with pytest.raises(ModelError, match="tip radius 35 m vs 63 m"):
        back.check_compatible(turbine=nrel)


# ------------------------------------------------------------- B2 deck messages
def test_dll_controller_message_names_infile_and_cli_way():
    v = {"ServoDyn": {"VSContrl": 5, "PCMode": 5, "DLL_FileName": "/d/DISCON_PRBS.so",
                      "DLL_InFile": "/d/pitch_prbs.txt"},
         "_discon_error": "IndexError: list index out of range"}
    dt = Drivetrain(gearbox_ratio=97.0, rotor_inertia=3.5e7, generator_inertia=534.0)
    from pathlib import Path

    with pytest.raises(TurbineError) as e:
        _controller_from_deck(v, Path("/d/deck.fst"), dt, 63.0)
    msg = str(e.value)
    assert "pitch_prbs.txt" in msg and "DISCON_PRBS.so" in msg
    assert "towerwind turbine export /d/deck.fst --controller nrel-5mw --out" in msg
    assert "controller=" in msg


def test_cli_turbine_export_with_controller(tmp_path):
    out = tmp_path / "t.yaml"
    r = CliRunner().invoke(app, ["turbine", "export", "windpact-1.5mw", "--controller",
                                 "nrel-5mw", "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = yaml.safe_load(out.read_text())
    assert d["controller"]["rated_power"] == 5.0e6 and d["rotor"]["tip_radius"] == 35.0
    r = CliRunner().invoke(app, ["turbine", "show", str(out)])
    assert r.exit_code == 0 and "R=35 m" in r.output


# ------------------------------------------------------------------- B12 evaluate
def _field(y_half, z_lo, z_hi, hub):
    y = np.linspace(-y_half, y_half, 7)
    z = np.linspace(z_lo, z_hi, 7)
    time = np.arange(0.0, 100.0, 0.5)
    u = 10.0 + np.random.default_rng(0).standard_normal((time.size, y.size, z.size))
    return xr.Dataset({"u": (("time", "y", "z"), u)},
                      coords={"time": time, "y": y, "z": z},
                      attrs={"hub_height": hub})


def test_evaluate_refuses_other_turbine(nrel, wp):
    ds = xr.Dataset(attrs={"turbine": "windpact-1.5mw"})
    check_estimate_turbine(ds, wp.replace(name="WP1.5MW_U14_TIB_s2401"), "est.nc")
    with pytest.raises(InputDataError, match="'windpact-1.5mw', not 'nrel-5mw'.*tip radius"):
        check_estimate_turbine(ds, nrel, "est.nc")
    fp = xr.Dataset(attrs={"turbine": "deck-x",
                           "turbine_fingerprint": json.dumps(nrel.fingerprint())})
    check_estimate_turbine(fp, nrel, "est.nc")
    with pytest.raises(InputDataError, match="cannot be compared physically"):
        check_estimate_turbine(xr.Dataset(attrs={"turbine": "deck-unknown-b12"}), nrel,
                               "est.nc")


def test_evaluate_refuses_field_not_covering_rotor():
    wp_field = _field(45.0, 39.29, 129.29, 84.29)
    check_field_covers_rotor(wp_field, "wp.npz", 35.0, 84.29)
    with pytest.raises(InputDataError, match=r"does not cover the rotor disc.*short by 18 m"):
        check_field_covers_rotor(wp_field, "wp.npz", 63.0, 90.0, check_hub=False)
    nrel_field = _field(72.5, 17.5, 162.5, 90.0)
    with pytest.raises(InputDataError, match="hub height 90 m.*84.29 m"):
        check_field_covers_rotor(nrel_field, "5mw.npz", 35.0, 84.29)
    check_field_covers_rotor(nrel_field, "5mw.npz", 35.0, 84.29, check_hub=False)


def test_cli_evaluate_checks_turbine_and_field(tmp_path):
    t = np.arange(0.0, 100.0, 0.1)
    est = xr.Dataset({"RtVAvgxh": ("time", 10 + np.sin(t), {"units": "m/s"}),
                      "RtVAvgxh_fused_est": ("time", 10 + np.sin(t), {"units": "m/s"})},
                     coords={"time": t}, attrs={"turbine": "windpact-1.5mw"})
    est.to_netcdf(tmp_path / "est.nc")
    _field(72.5, 17.5, 162.5, 90.0).to_netcdf(tmp_path / "f5.nc")
    _field(45.0, 39.29, 129.29, 84.29).to_netcdf(tmp_path / "fwp.nc")
    run = CliRunner().invoke
    r = run(app, ["evaluate", str(tmp_path / "est.nc"), "--out", str(tmp_path / "o1"),
                  "--turbine", "nrel-5mw"])
    assert r.exit_code != 0 and "tip radius" in str(r.exception)
    r = run(app, ["evaluate", str(tmp_path / "est.nc"), "--out", str(tmp_path / "o2"),
                  "--rotor-radius", "63", "--hub-height", "90", "--field",
                  str(tmp_path / "fwp.nc")])
    assert r.exit_code != 0 and "does not cover the rotor disc" in str(r.exception)
    r = run(app, ["evaluate", str(tmp_path / "est.nc"), "--out", str(tmp_path / "o3"),
                  "--turbine", "windpact-1.5mw", "--field", str(tmp_path / "f5.nc")])
    assert r.exit_code != 0 and "hub height 90 m" in str(r.exception)
    r = run(app, ["evaluate", str(tmp_path / "est.nc"), "--out", str(tmp_path / "o4"),
                  "--turbine", "windpact-1.5mw", "--field", str(tmp_path / "fwp.nc")])
    assert r.exit_code == 0, r.exception


def test_reading_a_deck_leaves_the_warning_filters_alone(openfast_dir):
    # openfast-io's first read imports ORBIT, which set filterwarnings("default") for the
    # whole process; a fresh interpreter shows it
    import subprocess
    import sys

    fst = openfast_dir / "WP1.5MW_U14_TIB_s2401" / "input_deck" / "WP1.5MW_U14_TIB_s2401.fst"
    code = ("import warnings\nfrom towerwind.turbine import load_turbine\n"
            f"load_turbine({str(fst)!r})\n"
            "print(any(f[0] == 'default' and f[2] is Warning for f in warnings.filters))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().splitlines()[-1] == "False"
