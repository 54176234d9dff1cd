"""towerwind.io against the shared OpenFAST v5 references (stats from each case's summary)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from towerwind.io import channel_si, read_record, time_slice, write_record

pytestmark = pytest.mark.openfast

CASES = ["NREL5MW_U14_TIB_s1401", "WP1.5MW_U18_PRBS_s2803"]


@pytest.mark.parametrize("case", CASES)
def test_outb_matches_summary_statistics(openfast_dir, case):
    folder = openfast_dir / case
    summary = json.loads((folder / f"{case}_summary.json").read_text())
    ds = read_record(folder / f"{case}.outb")
    assert ds.sizes["time"] == summary["n_samples"]
    assert ds.attrs["dt"] == pytest.approx(summary["dt_out"], rel=1e-9)
    # units exactly as listed by the case ("Name [unit]")
    listed = dict(c[:-1].split(" [") for c in summary["channels"])
    assert listed.pop("Time") == ds["time"].attrs["units"]
    assert {k: ds[k].attrs["units"] for k in listed} == listed
    s = time_slice(ds, 60.0)
    for name, st in summary["stats_t_ge_60s"].items():
        x = s[name].values
        assert x.mean() == pytest.approx(st["mean"], rel=1e-9, abs=1e-12), name
        assert x.std() == pytest.approx(st["std"], rel=1e-9, abs=1e-12), name
        assert x.min() == pytest.approx(st["min"], rel=1e-9, abs=1e-12), name
        assert x.max() == pytest.approx(st["max"], rel=1e-9, abs=1e-12), name


def test_rotthrust_vs_aerodynamic_thrust_in_si(openfast_dir):
    # README §3.1: RotThrust [kN] exceeds RtAeroFxh [N] by ~95-100 kN for the 5MW (rotor weight)
    case = "NREL5MW_U14_TIB_s1401"
    ds = time_slice(read_record(openfast_dir / case / f"{case}.outb",
                                channels=["RotThrust", "RtAeroFxh", "RotSpeed"]))
    diff = channel_si(ds, "RotThrust") - channel_si(ds, "RtAeroFxh")
    assert 90e3 < diff.mean() < 105e3
    # 12.1 rpm rated = 1.267 rad/s
    assert channel_si(ds, "RotSpeed").mean() == pytest.approx(12.09 * np.pi / 30, rel=2e-3)


def test_windpact_has_no_nacyaw_and_round_trips(openfast_dir, tmp_path):
    case = "WP1.5MW_U25_TI12_s2501"
    ds = read_record(openfast_dir / case / f"{case}.outb")
    assert "NacYaw" not in ds and "TTDspFA" in ds
    small = ds.isel(time=slice(0, 5000))
    for ext in (".nc", ".parquet"):
        back = read_record(write_record(small, tmp_path / f"wp{ext}"))
        for name in small.data_vars:
            np.testing.assert_array_equal(back[name].values, small[name].values)
            assert back[name].attrs["units"] == small[name].attrs["units"]
