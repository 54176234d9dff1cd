"""Surface grids and operating-point plausibility (acceptance bugs: single values,
duplicates, unsorted grids, wrapped pitch, absurd rotor speeds)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.aero import (
    coefficient_surface,
    operating_point_warnings,
    plot_coefficient_contours,
    read_rosco_cp_ct_cq,
    rotor_loads,
    write_rosco_cp_ct_cq,
)
from towerwind.cli import app
from towerwind.exceptions import InputDataError, PlausibilityWarning

WP = "windpact-1.5mw"


def _run(*args):
    return CliRunner().invoke(app, list(args))


def test_unsorted_grid_gives_sorted_surface_equal_to_sorted_input():
    s = coefficient_surface(WP, [10.0, 5.0, 2.0], [5.0, 0.0])
    ref = coefficient_surface(WP, [2.0, 5.0, 10.0], [0.0, 5.0])
    assert list(s.tsr.values) == [2.0, 5.0, 10.0]
    assert list(s.pitch.values) == [0.0, 5.0]
    np.testing.assert_array_equal(s.CP.values, ref.CP.values)


@pytest.mark.parametrize("tsr, pitch", [([5.0, 5.0], [0.0]), ([5.0], [0.0, 0.0])])
def test_repeated_grid_value_refused(tsr, pitch):
    with pytest.raises(InputDataError, match="more than once"):
        coefficient_surface(WP, tsr, pitch)


@pytest.mark.parametrize("pitch", [400.0, -96.0])
def test_pitch_outside_range_refused_not_wrapped(pitch):
    with pytest.raises(InputDataError, match="95 deg"):
        rotor_loads(WP, 10.0, 20.0, pitch)


def test_feathered_and_parked_still_work():
    ds = rotor_loads(WP, 30.0, 0.0, 90.0)
    assert bool(ds.converged) and operating_point_warnings(WP, ds) == []


def test_rosco_writer_sorts_a_surface_given_unsorted(tmp_path):
    s = coefficient_surface(WP, np.linspace(3, 12, 5), np.linspace(0, 15, 4))
    shuffled = s.isel(tsr=[3, 0, 4, 1, 2], pitch=[2, 0, 3, 1])
    write_rosco_cp_ct_cq(shuffled, tmp_path / "t.txt")
    back = read_rosco_cp_ct_cq(tmp_path / "t.txt")
    np.testing.assert_allclose(back.CP.values, s.CP.values, atol=1e-6)
    assert np.all(np.diff(back.tsr.values) > 0) and np.all(np.diff(back.pitch.values) > 0)


def test_rosco_writer_refuses_single_pitch_and_warns_for_few(tmp_path):
    s = coefficient_surface(WP, np.linspace(3, 12, 5), [0.0, 5.0])
    with pytest.raises(InputDataError, match="at least 2"):
        write_rosco_cp_ct_cq(s.isel(pitch=[0]), tmp_path / "t.txt")
    with pytest.warns(PlausibilityWarning, match="at least 4"):
        write_rosco_cp_ct_cq(s, tmp_path / "t.txt")


def test_contour_plot_of_a_line_refused_clearly():
    s = coefficient_surface(WP, np.linspace(3, 12, 3), [0.0])
    with pytest.raises(InputDataError, match="at least 2 pitch"):
        plot_coefficient_contours(s)


def test_cli_single_value_writes_netcdf_only(tmp_path):
    r = _run("aero", "surface", "--tsr", "8", "--pitch", "0", "--out", str(tmp_path / "a"))
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["cp_ct_cq.nc"]


def test_cli_duplicate_refused_before_writing(tmp_path):
    r = _run("aero", "surface", "--tsr", "2:14:3", "--pitch", "0,0", "--out",
             str(tmp_path / "c"))
    assert r.exit_code != 0
    assert isinstance(r.exception, InputDataError) and "more than once" in str(r.exception)
    assert not (tmp_path / "c").exists()


def test_cli_unsorted_grid_netcdf_and_rosco_file_agree(tmp_path):
    out = tmp_path / "d"
    r = _run("aero", "surface", "--tsr", "12,3,9,6", "--pitch", "10,0,5,15", "--out", str(out))
    assert r.exit_code == 0, r.output
    nc = xr.load_dataset(out / "cp_ct_cq.nc")
    txt = read_rosco_cp_ct_cq(out / "Cp_Ct_Cq.txt")
    assert list(nc.tsr.values) == [3.0, 6.0, 9.0, 12.0] == list(txt.tsr.values)
    np.testing.assert_allclose(txt.CT.values, nc.CT.values, atol=1e-6)
    rosco = pytest.importorskip("rosco.toolbox.turbine")
    from rosco.toolbox.utilities import load_from_txt

    pitch_rad, tsr, cp, _, _ = load_from_txt(str(out / "Cp_Ct_Cq.txt"))
    perf = rosco.RotorPerformance(cp, pitch_rad, tsr)
    assert np.isfinite(perf.interp_surface(np.radians(2.0), 7.0))


def test_cli_point_absurd_rotor_speed_flagged():
    r = _run("aero", "point", "--wind-speed", "10", "--rotor-speed", "2000", "--pitch", "0",
             "--json")
    assert r.exit_code == 1
    assert '"plausible": false' in r.output and "Mach" in r.output


def test_cli_point_pitch_400_refused():
    r = _run("aero", "point", "--wind-speed", "10", "--rotor-speed", "20", "--pitch", "400")
    assert isinstance(r.exception, InputDataError) and "--pitch" in str(r.exception)


@pytest.mark.parametrize("u, rpm, pitch", [(3.0, 20.46, 0.0), (25.0, 20.46, 25.0),
                                           (11.0, 20.46, 0.0)])
def test_normal_operation_is_plausible(u, rpm, pitch):
    assert operating_point_warnings(WP, rotor_loads(WP, u, rpm, pitch)) == []


def test_surface_flags_points_beyond_momentum_theory():
    """A wide grid's high-TSR, low-pitch corner reaches C_T > 2 (momentum theory with Buhl's
    curve ends at a = 1, C_T = 2): those points are marked, the usual grid has none."""
    from towerwind.aero._plausibility import surface_plausibility

    wide = coefficient_surface("nrel-5mw", np.linspace(2.0, 25.0, 24), np.linspace(-5.0, 30.0, 8))
    ok = wide.plausible.values
    np.testing.assert_array_equal(ok, wide.CT.values <= 2.0)  # C_P stays below Betz here
    assert wide.attrs["n_implausible"] == int(np.count_nonzero(~ok)) > 0
    assert ok[wide.tsr.values < 10.0].all() and not ok[-1, 0]
    _, msgs = surface_plausibility(wide)
    assert len(msgs) == 1 and "C_T up to" in msgs[0] and "beyond momentum theory" in msgs[0]
    usual = coefficient_surface(WP, np.linspace(2.0, 14.0, 12), np.linspace(-2.0, 30.0, 8))
    assert bool(usual.plausible.all()) and surface_plausibility(usual)[1] == []


def test_surface_flags_a_power_coefficient_above_betz():
    from towerwind.aero._plausibility import CP_LIMIT, surface_plausibility

    s = coefficient_surface(WP, [5.0, 7.0], [0.0, 5.0])
    s["CP"][0, 1] = 0.7
    ok, msgs = surface_plausibility(s)
    assert not ok[0, 1] and ok.sum() == 3
    assert any("Betz" in m and f"{CP_LIMIT:.3f}" in m for m in msgs)


def test_cli_surface_warns_about_implausible_points(tmp_path):
    r = _run("aero", "surface", "--turbine", "nrel-5mw", "--tsr", "2:25:12", "--pitch",
             "-5:10:4", "--out", str(tmp_path / "s"))
    assert r.exit_code == 0, r.output
    assert "beyond momentum theory" in r.output and "not physical" in r.output
    ds = xr.open_dataset(tmp_path / "s" / "cp_ct_cq.nc")
    assert "plausible" in ds and not bool(ds.plausible.all())
