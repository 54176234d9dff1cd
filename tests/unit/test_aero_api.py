"""Public aero API: validation, keywords, broadcasting, output layout, files, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.aero import (
    aero_flags,
    coefficient_surface,
    element_loads,
    pack_rotor,
    plot_coefficient_contours,
    plot_tsr_slices,
    power_coefficient,
    quadrature_weights,
    read_rosco_cp_ct_cq,
    rotor_loads,
    thrust_coefficient,
    torque_coefficient,
    write_rosco_cp_ct_cq,
)
from towerwind.exceptions import ConfigurationError, ConvergenceError, InputDataError
from towerwind.turbine import load_turbine


@pytest.fixture(scope="module")
def wp():
    return load_turbine("windpact-1.5mw")


@pytest.fixture(scope="module")
def small_surface(wp):
    return coefficient_surface(wp, np.linspace(3, 12, 6), np.linspace(-2, 20, 5))


# ---------------------------------------------------------------------------- validation

@pytest.mark.parametrize(("kwargs", "name"), [
    ({"wind_speed": -3.0}, "wind_speed"),
    ({"wind_speed": 0.0}, "wind_speed"),
    ({"wind_speed": np.nan}, "wind_speed"),
    ({"wind_speed": [10.0, np.inf]}, "wind_speed"),
    ({"rotor_speed_rpm": -1.0}, "rotor_speed_rpm"),
    ({"rotor_speed_rpm": np.nan}, "rotor_speed_rpm"),
    ({"pitch_deg": np.nan}, "pitch_deg"),
    ({"pitch_deg": "ten"}, "pitch_deg"),
])
def test_bad_inputs_raise_input_data_error_naming_the_argument(wp, kwargs, name):
    args = {"wind_speed": 10.0, "rotor_speed_rpm": 18.0, "pitch_deg": 0.0, **kwargs}
    with pytest.raises(InputDataError, match=name):
        rotor_loads(wp, **args)


def test_bad_value_is_in_the_message(wp):
    with pytest.raises(InputDataError, match=r"wind_speed\[1\]=-2"):
        rotor_loads(wp, [10.0, -2.0], 18.0, 0.0)


def test_air_density_checked(wp):
    with pytest.raises(InputDataError, match="air_density"):
        rotor_loads(wp, 10.0, 18.0, 0.0, air_density=-1.0)
    with pytest.raises(InputDataError, match="air_density"):
        rotor_loads(wp, 10.0, 18.0, 0.0, air_density=[1.2, 1.3])


def test_unknown_keyword_raises_type_error(wp):
    with pytest.raises(TypeError):
        rotor_loads(wp, 10.0, 18.0, 0.0, rho=1.2)
    with pytest.raises(TypeError):
        coefficient_surface(wp, [5.0], [0.0], pitch_unit="rad")
    with pytest.raises(TypeError):
        pack_rotor(wp, density=1.2)


def test_inputs_that_do_not_broadcast(wp):
    with pytest.raises(InputDataError, match="broadcast"):
        rotor_loads(wp, [8.0, 9.0, 10.0], [10.0, 12.0], 0.0)


def test_bad_quadrature_and_hub_form(wp):
    with pytest.raises(ConfigurationError, match="quadrature"):
        rotor_loads(wp, 10.0, 18.0, 0.0, quadrature="simpson")
    with pytest.raises(ConfigurationError, match="hub_loss_denominator"):
        pack_rotor(wp, hub_loss_denominator="tip")


def test_aero_options(wp):
    assert aero_flags(wp.replace(aero_options={})).tolist() == [1, 1, 1, 1, 1]
    flags = aero_flags(wp.replace(aero_options={"tip_loss": False}))
    assert flags.tolist() == [0, 1, 1, 1, 1]
    with pytest.raises(ConfigurationError, match="tiploss"):
        aero_flags(wp.replace(aero_options={"tiploss": False}))
    with pytest.raises(ConfigurationError, match="hub_loss"):
        aero_flags(wp.replace(aero_options={"hub_loss": "yes"}))


def test_turbine_argument_checked():
    with pytest.raises(InputDataError, match="turbine"):
        rotor_loads(42, 10.0, 18.0, 0.0)


def test_coefficient_surface_rejects_2d_tsr(wp):
    with pytest.raises(InputDataError, match="tsr"):
        coefficient_surface(wp, np.ones((2, 2)), [0.0])
    with pytest.raises(InputDataError, match="tsr"):
        coefficient_surface(wp, [-1.0, 5.0], [0.0])


# ---------------------------------------------------------------------------- layout

def test_scalar_inputs_give_scalar_dataset(wp):
    ds = rotor_loads(wp, 18.0, 20.46, 10.0)
    for v in ("thrust", "torque", "power", "CT", "CP", "CQ", "tsr", "converged"):
        assert ds[v].dims == ()
    assert ds.thrust.attrs["units"] == "N" and ds.power.attrs["units"] == "W"
    assert ds.torque.attrs["units"] == "N m"
    assert ds.converged.dtype == bool
    assert ds.attrs["turbine"] == "windpact-1.5mw"


def test_numpy_broadcasting_dims(wp):
    ds = rotor_loads(wp, [8.0, 10.0, 12.0], 18.0, 0.0)
    assert ds.thrust.dims == ("point",) and ds.thrust.size == 3
    ds2 = rotor_loads(wp, np.array([[8.0], [10.0]]), 18.0, [0.0, 5.0, 10.0])
    assert ds2.thrust.dims == ("point_0", "point_1") and ds2.thrust.shape == (2, 3)
    # each point equals its own scalar evaluation
    one = rotor_loads(wp, 10.0, 18.0, 5.0)
    assert float(ds2.thrust[1, 1]) == float(one.thrust)


def test_dataarray_inputs_keep_dims_and_coords(wp):
    u = xr.DataArray([9.0, 11.0, 13.0], dims="time", coords={"time": [0.0, 0.1, 0.2]})
    pitch = xr.DataArray([0.0, 4.0], dims="case")
    ds = rotor_loads(wp, u, 18.0, pitch)
    assert set(ds.thrust.dims) == {"time", "case"}
    np.testing.assert_array_equal(ds.time.values, [0.0, 0.1, 0.2])
    with pytest.raises(InputDataError, match="DataArray"):
        rotor_loads(wp, u, [17.0, 18.0, 19.0], 0.0)


def test_power_is_torque_times_speed_and_coefficients_consistent(wp):
    ds = rotor_loads(wp, [7.0, 11.0, 15.0], [14.0, 20.0, 20.46], [0.0, 2.0, 9.0])
    omega = ds.rotor_speed.values * np.pi / 30
    np.testing.assert_allclose(ds.power.values, ds.torque.values * omega, rtol=1e-14)
    np.testing.assert_allclose(ds.CP.values, ds.CQ.values * ds.tsr.values, rtol=1e-12)
    R, rho, u = 35.0, 1.225, ds.wind_speed.values
    np.testing.assert_allclose(ds.CT.values, ds.thrust.values / (0.5 * rho * np.pi * R**2 * u**2))


def test_air_density_override_scales_loads_not_coefficients(wp):
    a = rotor_loads(wp, 12.0, 18.0, 3.0)
    b = rotor_loads(wp, 12.0, 18.0, 3.0, air_density=1.0)
    assert float(b.thrust) == pytest.approx(float(a.thrust) / 1.225, rel=1e-12)
    assert float(b.CT) == pytest.approx(float(a.CT), rel=1e-12)


def test_per_element_output(wp):
    ds = rotor_loads(wp, [10.0, 12.0], 18.0, 0.0, per_element=True)
    assert ds.fn.dims == ("point", "element") and ds.fn.shape == (2, 15)
    np.testing.assert_array_equal(ds.radius.values, wp.rotor.radius)
    thrust = 3 * (ds.fn * xr.DataArray(wp.rotor.element_length, dims="element")).sum("element")
    np.testing.assert_allclose(thrust.values, ds.thrust.values, rtol=1e-12)


def test_quadrature_weights(wp):
    np.testing.assert_array_equal(quadrature_weights(wp), wp.rotor.element_length)
    w = quadrature_weights(wp, "trapezoid")
    rot = wp.rotor
    # zero load at hub and tip: the two end intervals count half
    half_ends = 0.5 * (rot.radius[0] - rot.hub_radius + rot.tip_radius - rot.radius[-1])
    assert w.sum() == pytest.approx(rot.tip_radius - rot.hub_radius - half_ends)
    assert w[0] == pytest.approx(0.5 * (rot.radius[1] - rot.hub_radius))
    # node-based rotors (stations on hub and tip): both rules coincide
    t5 = load_turbine("nrel-5mw")
    np.testing.assert_allclose(quadrature_weights(t5, "trapezoid"), quadrature_weights(t5),
                               rtol=1e-4)


def test_element_loads_wrapper(wp):
    r = wp.rotor.radius
    ds = element_loads(wp, 12.0, 2.0 * r, 3.0)
    assert ds.fn.dims == ("element",) and ds.converged.all()
    ds2 = element_loads(wp, np.array([[10.0], [12.0]]), 2.0 * r, 3.0)
    assert ds2.fn.dims == ("point_0", "element")
    np.testing.assert_allclose(ds2.fn.values[1], ds.fn.values)
    with pytest.raises(InputDataError, match="element"):
        element_loads(wp, 12.0, np.ones(4), 3.0)
    with pytest.raises(InputDataError, match="vx"):
        element_loads(wp, np.nan, 10.0, 3.0)


def test_coefficient_surface_layout(small_surface):
    s = small_surface
    assert s.CP.dims == ("tsr", "pitch") and s.CP.shape == (6, 5)
    assert s.pitch.attrs["units"] == "deg"
    assert s.converged.all() and s.attrs["n_not_converged"] == 0
    assert s.attrs["wind_speed"] == pytest.approx(11.6)


def test_conveniences_match_surface(wp, small_surface):
    lam = small_surface.tsr.values[2]
    beta = small_surface.pitch.values[3]
    for fn, var in ((thrust_coefficient, "CT"), (power_coefficient, "CP"),
                    (torque_coefficient, "CQ")):
        got = float(fn(wp, lam, beta))
        assert got == pytest.approx(float(small_surface[var][2, 3]), rel=1e-10)


# ---------------------------------------------------------------------------- files

def test_rosco_file_layout_and_round_trip(small_surface, tmp_path):
    p = write_rosco_cp_ct_cq(small_surface, tmp_path / "Cp_Ct_Cq.txt")
    lines = p.read_text().splitlines()
    assert lines[0].startswith("# ----- Rotor performance tables for the windpact-1.5mw")
    assert lines[2] == ""
    assert lines[3] == "# Pitch angle vector, 5 entries - x axis (matrix columns) (deg)"
    assert lines[5] == "# TSR vector, 6 entries - y axis (matrix rows) (-)"
    assert lines[7] == "# Wind speed vector - z axis (m/s)"
    assert lines[9] == "" and lines[10] == "# Power coefficient" and lines[11] == ""
    assert len(lines[12].split()) == 5
    assert lines[18] == "" and lines[19] == "# Thrust coefficient"
    back = read_rosco_cp_ct_cq(p)
    np.testing.assert_allclose(back.pitch.values, small_surface.pitch.values, rtol=1e-5)
    np.testing.assert_allclose(back.tsr.values, small_surface.tsr.values, rtol=1e-5)
    for v in ("CP", "CT", "CQ"):
        np.testing.assert_allclose(back[v].values, small_surface[v].values, atol=1e-6)
    assert back.attrs["wind_speed"] == pytest.approx(11.6)


def test_rosco_writer_refuses_unconverged(small_surface, tmp_path):
    bad = small_surface.copy(deep=True)
    bad["converged"][0, 0] = False
    with pytest.raises(ConvergenceError, match="1 of 30"):
        write_rosco_cp_ct_cq(bad, tmp_path / "x.txt")
    write_rosco_cp_ct_cq(bad, tmp_path / "x.txt", allow_unconverged=True)
    with pytest.raises(InputDataError, match="CT"):
        write_rosco_cp_ct_cq(bad.drop_vars("CT"), tmp_path / "y.txt")


def test_rosco_reader_errors(tmp_path):
    with pytest.raises(InputDataError, match="cannot read"):
        read_rosco_cp_ct_cq(tmp_path / "missing.txt")
    (tmp_path / "bad.txt").write_text("# nothing here\n")
    with pytest.raises(InputDataError, match="not a ROSCO"):
        read_rosco_cp_ct_cq(tmp_path / "bad.txt")


def test_netcdf_round_trip(small_surface, tmp_path):
    small_surface.to_netcdf(tmp_path / "s.nc")
    with xr.open_dataset(tmp_path / "s.nc") as back:
        xr.testing.assert_allclose(back[["CT", "CP", "CQ"]], small_surface[["CT", "CP", "CQ"]])
        assert back.converged.dtype == bool
        assert back.attrs["turbine"] == "windpact-1.5mw"


def test_plots_write_png(small_surface, tmp_path):
    f1 = plot_coefficient_contours(small_surface, path=tmp_path / "c.png")
    f2 = plot_tsr_slices(small_surface, (0.0, 10.0), path=tmp_path / "s.png")
    assert len(f1.axes) >= 2 and len(f2.axes) == 2
    assert (tmp_path / "c.png").stat().st_size > 1000
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"


# ---------------------------------------------------------------------------- CLI

def test_cli_point_json():
    from towerwind.cli import app

    res = CliRunner().invoke(app, ["aero", "point", "--wind-speed", "18", "--rotor-speed",
                                   "20.46", "--pitch", "10", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert set(d) == {"thrust_N", "torque_Nm", "power_W", "CT", "CP", "CQ", "tsr", "converged",
                      "plausible", "warnings", "polars"}
    assert d["plausible"] is True and d["warnings"] == []
    ds = rotor_loads("windpact-1.5mw", 18.0, 20.46, 10.0)
    assert d["thrust_N"] == pytest.approx(float(ds.thrust)) and d["converged"] is True
    assert d["polars"].startswith("static tables; UA steady state for s818_2703")


def test_cli_point_static_polars():
    from towerwind.cli import app

    # at 28 deg of pitch the outer blade is at negative lift, where the two polars differ
    args = ["aero", "point", "--wind-speed", "25", "--rotor-speed", "20.46", "--pitch", "28",
            "--json"]
    ua = json.loads(CliRunner().invoke(app, args).output)
    static = json.loads(CliRunner().invoke(app, [*args, "--static-polars"]).output)
    t = load_turbine("windpact-1.5mw")
    off = t.replace(aero_options={**t.aero_options, "unsteady_steady_state": False})
    assert static["polars"] == "static tables"
    assert static["thrust_N"] == pytest.approx(float(rotor_loads(off, 25.0, 20.46, 28.0).thrust))
    assert ua["thrust_N"] > 1.05 * static["thrust_N"]


def test_cli_surface_writes_files(tmp_path):
    from towerwind.cli import app

    out = tmp_path / "aero"
    res = CliRunner().invoke(app, ["aero", "surface", "--tsr", "3:12:4", "--pitch", "0,5,10",
                                   "--out", str(out)])
    assert res.exit_code == 0, res.output
    for f in ("cp_ct_cq.nc", "Cp_Ct_Cq.txt", "cp_ct_contours.png", "cp_ct_tsr_slices.png"):
        assert (out / f).is_file()
    assert read_rosco_cp_ct_cq(out / "Cp_Ct_Cq.txt").CP.shape == (4, 3)


def test_cli_bad_range(tmp_path):
    from towerwind.cli import app

    res = CliRunner().invoke(app, ["aero", "surface", "--tsr", "3:12", "--out", str(tmp_path)])
    assert res.exit_code != 0


def test_precurve_of_a_straight_coned_blade_is_its_precone():
    # one geometry written twice: a straight blade coned by 6 deg, and an unconed blade
    # whose stations sit at r cos(6 deg) with a precurve r sin(6 deg) (slope tan 6 deg),
    # its elements cos(6 deg) shorter along the unconed axis. Same loads.
    t = load_turbine("nrel-5mw")
    rot = t.rotor
    cone = np.radians(-6.0)
    straight = t.replace(rotor=rot.replace(precone_deg=-6.0))
    c, s = np.cos(cone), np.sin(cone)
    curved = t.replace(rotor=rot.replace(
        precone_deg=0.0, radius=rot.radius * c, hub_radius=rot.hub_radius * c,
        tip_radius=rot.tip_radius * c, element_length=rot.element_length * c,
        precurve=rot.radius * s))
    a = rotor_loads(straight, [8.0, 11.0, 16.0], [9.0, 11.5, 12.1], [0.0, 0.5, 10.0])
    b = rotor_loads(curved, [8.0, 11.0, 16.0], [9.0, 11.5, 12.1], [0.0, 0.5, 10.0])
    np.testing.assert_allclose(b["thrust"].values, a["thrust"].values, rtol=1e-10)
    np.testing.assert_allclose(b["torque"].values, a["torque"].values, rtol=1e-10)
    # and the precurve matters: the same stations without it carry more thrust
    flat = t.replace(rotor=curved.rotor.replace(precurve=None))
    assert np.all(rotor_loads(flat, 11.0, 11.5, 0.5)["thrust"].values
                  > 1.005 * a["thrust"].values[1])


def test_precurve_is_checked_and_kept_in_turbine_files(tmp_path):
    from towerwind.exceptions import TurbineError
    from towerwind.turbine.files import write_turbine_yaml

    t = load_turbine("windpact-1.5mw")
    rot = t.rotor
    with pytest.raises(TurbineError, match="precurve has 3 values, radius has 15"):
        rot.replace(precurve=[0.0, 1.0, 2.0])
    with pytest.raises(TurbineError, match="not an offset in metres"):
        rot.replace(precurve=np.full(rot.radius.size, 1000.0))
    bent = t.replace(rotor=rot.replace(precurve=-0.002 * (rot.radius - rot.hub_radius) ** 2))
    path = write_turbine_yaml(bent, tmp_path / "bent.yaml")
    back = load_turbine(path)
    np.testing.assert_allclose(back.rotor.precurve, bent.rotor.precurve, rtol=1e-9)  # 10 digits
    assert "precurve" not in load_turbine("windpact-1.5mw").rotor.to_dict()


def test_precurve_angle_orients_the_elements_as_aerodyns_blcrvang():
    # AeroDyn orients its elements by BlCrvAng; given as the precurve's slope it is the
    # default, given as zero (an aerodynamic-centre offset, as on the NREL 5MW deck) the
    # elements keep the precone
    t = load_turbine("nrel-5mw")
    rot = t.rotor
    x = -1.0e-3 * (rot.radius - rot.hub_radius) ** 2  # 3.8 m at the tip, as the IEA-15
    slope = np.degrees(np.arctan(np.gradient(x, rot.radius)))
    a = rotor_loads(t.replace(rotor=rot.replace(precurve=x)), 11.0, 11.5, 0.5)
    b = rotor_loads(t.replace(rotor=rot.replace(precurve=x, precurve_angle_deg=slope)),
                    11.0, 11.5, 0.5)
    c = rotor_loads(t.replace(rotor=rot.replace(precurve=x,
                                                precurve_angle_deg=np.zeros_like(x))),
                    11.0, 11.5, 0.5)
    assert float(b["thrust"]) == pytest.approx(float(a["thrust"]), rel=1e-12)
    assert float(c["thrust"]) > 1.005 * float(a["thrust"])
    from towerwind.exceptions import TurbineError

    with pytest.raises(TurbineError, match="degrees"):
        rot.replace(precurve=x, precurve_angle_deg=np.full(rot.radius.size, 90.0))


def test_removing_the_precurve_straightens_the_blade_angles_included():
    t = load_turbine("nrel-5mw")
    rot = t.rotor
    x = -1.0e-3 * (rot.radius - rot.hub_radius) ** 2
    bent = rot.replace(precurve=x, precurve_angle_deg=np.degrees(np.arctan(
        np.gradient(x, rot.radius))))
    straight = bent.replace(precurve=None)
    assert straight.precurve_angle_deg is None
    np.testing.assert_allclose(straight.local_cone_rad(), np.radians(rot.precone_deg))


def test_precurve_on_a_coned_blade_pins_both_signs():
    # a straight blade coned -6 deg, written as precone -3 deg plus a precurve of slope
    # tan(-3 deg) on stations s = rho cos 3 deg: the same positions (radial s cos 6/cos 3,
    # axial 2 s sin(-3)), cones and element lengths. Either sign flipped (the projected
    # radius r cos(pc) - x sin(pc), or the local cone pc + atan(dx/dr)) breaks it.
    t = load_turbine("nrel-5mw")
    rot = t.rotor
    c3 = np.cos(np.radians(3.0))
    straight = t.replace(rotor=rot.replace(precone_deg=-6.0))
    s = rot.radius * c3
    written = t.replace(rotor=rot.replace(
        precone_deg=-3.0, radius=s, hub_radius=rot.hub_radius * c3,
        tip_radius=rot.tip_radius * c3, element_length=rot.element_length * c3,
        precurve=s * np.tan(np.radians(-3.0))))
    args = ([8.0, 11.0, 16.0], [9.0, 11.5, 12.1], [0.0, 0.5, 10.0])
    a, b = rotor_loads(straight, *args), rotor_loads(written, *args)
    np.testing.assert_allclose(b["thrust"].values, a["thrust"].values, rtol=1e-10)
    np.testing.assert_allclose(b["torque"].values, a["torque"].values, rtol=1e-10)
