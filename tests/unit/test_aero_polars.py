"""The steady state of AeroDyn's Beddoes-Leishman UA, against its defining equations."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from towerwind.aero import effective_airfoils, pack_rotor, rotor_loads, ua_steady_coefficients
from towerwind.exceptions import ConfigurationError, TurbineError
from towerwind.turbine import Airfoil, builtin_turbine_path, load_turbine, write_turbine_yaml
from towerwind.turbine.openfast import _ua_constants, _ua_mode_has_steady_state, _ua_radial_range

A0, CNA, CD0 = -2.0, 6.0, 0.01  # deg, 1/rad, -


def _kirchhoff_cl(alpha_deg, f):
    # a polar built from the model's own flat plate with separation point f(alpha), drag
    # at cd0: C_n = C_n,alpha (alpha - alpha0) ((1 + sqrt f) / 2)^2 and C_c from the same f
    a = np.radians(alpha_deg)
    lin = CNA * (a - np.radians(A0))
    cn = lin * 0.25 * (1 + np.sqrt(f)) ** 2
    cc = lin * np.tan(a) * np.sqrt(f)
    return cn * np.cos(a) + cc * np.sin(a), cn * np.sin(a) - cc * np.cos(a) + CD0


def test_a_polar_consistent_with_the_constants_comes_back_unchanged():
    alpha = np.linspace(-30.0, 30.0, 241)
    f = np.clip(1.0 - ((alpha - A0) / 32.0) ** 2, 0.3, 1.0)  # separation grows with |alpha|
    cl, cd = _kirchhoff_cl(alpha, f)
    cl_u, cd_u = ua_steady_coefficients(alpha, cl, cd, alpha0_deg=A0, c_nalpha=CNA, cd0=CD0)
    np.testing.assert_allclose(cl_u, cl, atol=1e-12)
    np.testing.assert_allclose(cd_u, cd, atol=1e-12)


def test_lift_beyond_the_attached_line_is_clipped_to_it():
    # a negative-lift branch steeper than C_nalpha (the WindPACT s826 case) and lift of
    # the wrong sign between the table's zero-lift angle and alpha0: f = 1, C_n on the line
    alpha = np.array([-8.0, -6.0, -3.0, -2.5])
    cl = np.array([-0.9, -0.7, 0.05, 0.02])  # line: -0.63, -0.42, -0.105, -0.052
    cd = np.full(4, CD0)
    cl_u, cd_u = ua_steady_coefficients(alpha, cl, cd, alpha0_deg=A0, c_nalpha=CNA, cd0=CD0)
    a = np.radians(alpha)
    lin = CNA * (a - np.radians(A0))
    cn_u = cl_u * np.cos(a) + (cd_u - CD0) * np.sin(a)
    np.testing.assert_allclose(cn_u, lin, rtol=1e-10)
    assert np.all(np.abs(cl_u[:2]) < np.abs(cl[:2]))


def test_static_polar_beyond_the_cutout_and_a_cosine_blend_below_it():
    alpha = np.array([-170.0, -60.0, -45.0, -42.5, -38.0, 50.0, 120.0])
    cl = np.array([0.6, -0.9, -1.05, -1.1, -1.1, 1.05, -0.5])
    cd = np.array([0.05, 1.5, 1.0, 0.9, 0.8, 1.2, 1.4])
    cl_u, cd_u = ua_steady_coefficients(alpha, cl, cd, alpha0_deg=A0, c_nalpha=CNA, cd0=CD0)
    full = ua_steady_coefficients(alpha, cl, cd, alpha0_deg=A0, c_nalpha=CNA, cd0=CD0,
                                  cutout_deg=180.0)
    out = np.abs(alpha) >= 45.0
    np.testing.assert_array_equal(cl_u[out], cl[out])
    np.testing.assert_array_equal(cd_u[out], cd[out])
    np.testing.assert_allclose(cl_u[3], 0.5 * (cl[3] + full[0][3]), rtol=1e-12)  # half way
    np.testing.assert_allclose(cl_u[4], full[0][4], rtol=1e-12)  # 7 deg below: UA only


def test_the_bem_uses_the_ua_polar_unless_switched_off():
    t = load_turbine("windpact-1.5mw")
    assert all(a.unsteady is not None for a in t.rotor.airfoils[1:])
    assert t.rotor.airfoils[0].unsteady is None  # the cylinder: AeroDyn runs no UA on it
    off = t.replace(aero_options={**t.aero_options, "unsteady_steady_state": False})
    eff = effective_airfoils(t)
    assert eff[0] is t.rotor.airfoils[0]
    assert effective_airfoils(off) == tuple(off.rotor.airfoils)
    s826 = eff[3]
    assert s826.unsteady is None and s826.alpha_deg.size > 900  # 0.1 deg within +-45 deg
    # on the table the outer airfoil has c_l(-10 deg) = -0.64; the UA line gives -0.37
    assert np.interp(-10.0, s826.alpha_deg, s826.cl) == pytest.approx(-0.370, abs=0.005)
    np.testing.assert_array_equal(pack_rotor(off).cl_tab[3, :57], t.rotor.airfoils[3].cl)
    # high pitch (the outer blade at negative lift): the UA polar brakes less
    on = float(rotor_loads(t, 25.0, 20.46, 28.0).thrust)
    static = float(rotor_loads(off, 25.0, 20.46, 28.0).thrust)
    assert on > 1.05 * static


def test_unsteady_constants_round_trip_and_bad_values_are_named(tmp_path):
    t = load_turbine("windpact-1.5mw")
    t2 = load_turbine(write_turbine_yaml(t, tmp_path / "wp.yaml"))
    assert [a.unsteady for a in t2.rotor.airfoils] == [a.unsteady for a in t.rotor.airfoils]
    assert t2.aero_options["unsteady_steady_state"] is True
    base = dict(name="x", alpha_deg=[-180, 0, 180], cl=[0, 0, 0], cd=[1, 1, 1])
    with pytest.raises(TurbineError, match="unsteady: unknown key.*alpha0"):
        Airfoil(**base, unsteady={"alpha0": -2.0, "c_nalpha": 6.0, "cd0": 0.01})
    with pytest.raises(TurbineError, match="unsteady: missing 'cd0'"):
        Airfoil(**base, unsteady={"alpha0_deg": -2.0, "c_nalpha": 6.0})
    with pytest.raises(TurbineError, match="c_nalpha must be > 0"):
        Airfoil(**base, unsteady={"alpha0_deg": -2.0, "c_nalpha": 0.0, "cd0": 0.01})
    data = yaml.safe_load(builtin_turbine_path("windpact-1.5mw").read_text())
    data["aero_options"]["unsteady_steady_state"] = "yes"
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigurationError, match="unsteady_steady_state.*true/false"):
        pack_rotor(load_turbine(tmp_path / "bad.yaml"))


def test_deck_reader_takes_the_constants_and_the_ua_switch():
    table = {"InclUAdata": True, "alpha0": -6.61, "C_nalpha": 6.16567, "Cd0": 0.0067,
             "eta_e": 1.0, "UACutout": '"Default"'}
    assert _ua_constants(table) == {"alpha0_deg": -6.61, "c_nalpha": 6.16567, "cd0": 0.0067,
                                    "eta_e": 1.0, "cutout_deg": 45.0}
    assert _ua_constants({**table, "C_nalpha": 0.0}) is None  # cylinders: AeroDyn skips UA
    assert _ua_constants({**table, "alpha0": "default"}) is None  # derived by AeroDyn: static
    assert _ua_constants({**table, "InclUAdata": False}) is None
    assert _ua_mode_has_steady_state({"UA_Mod": 3, "FLookup": True})
    assert not _ua_mode_has_steady_state({"UA_Mod": 3, "FLookup": False})
    assert not _ua_mode_has_steady_state({"UA_Mod": 0})
    assert not _ua_mode_has_steady_state({"UA_Mod": 4, "FLookup": True})
    assert _ua_mode_has_steady_state({"AFAeroMod": 2})  # before OpenFAST v4
    ua = Airfoil(name="a", alpha_deg=[-180, 0, 180], cl=[0, 0, 0], cd=[1, 1, 1],
                 unsteady=_ua_constants(table))
    afs, ids = _ua_radial_range({"UAStartRad": 0.2, "UAEndRad": 0.9}, (ua,),
                                np.zeros(4, int), np.array([0.1, 0.5, 0.85, 0.95]))
    assert ids.tolist() == [1, 0, 0, 1] and afs[1].unsteady is None and len(afs) == 2


def test_a_stored_calibration_remembers_its_polars_and_warns_when_they_change():
    import warnings

    from _tower_models import one_mode_tower_model

    from towerwind.estimate.pipeline import model_calibration, store_calibration
    from towerwind.exceptions import PlausibilityWarning

    t = load_turbine("nrel-5mw")
    model = one_mode_tower_model()
    store_calibration(model, {"thrust_scale": 0.976, "torque_scale": 1.003},
                      record="s1403.outb", turbine=t)
    assert model.meta["calibration"]["aero_polars"].startswith("static tables; UA steady")
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        cal, _ = model_calibration(model, t)  # same polars: silent
    assert cal["thrust_scale"] == 0.976 and "aero_polars" not in cal
    static = t.replace(aero_options={**t.aero_options, "unsteady_steady_state": False})
    with pytest.warns(PlausibilityWarning, match="k_T = 0.976.*UA steady state.*now uses "
                                                 "'static tables'.*Recalibrate"):
        model_calibration(model, static)
    # a model file from before the polars were recorded was calibrated on the static tables
    # (and carries no BEM signature either)
    del model.meta["calibration"]["aero_polars"]
    del model.meta["calibration"]["aero_signature"]
    with pytest.warns(PlausibilityWarning, match="made with the BEM on 'static tables'"):
        model_calibration(model, t)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        model_calibration(model, static)


def test_a_calibration_made_with_another_rotor_description_is_flagged(tmp_path):
    import warnings

    # same fingerprint and polars, other rotor stations: the WindPACT deck and built-in
    # differ so (C_T by 1.9 %), and their scales by 5 %; a 3 % longer chord stands in here
    from _tower_models import one_mode_tower_model

    from towerwind.estimate.pipeline import model_calibration, store_calibration
    from towerwind.exceptions import PlausibilityWarning

    t = load_turbine("windpact-1.5mw")
    model = one_mode_tower_model()
    store_calibration(model, {"thrust_scale": 0.948, "torque_scale": 0.943},
                      record="s2803.outb", turbine=t)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        model_calibration(model, t)
    other = t.replace(rotor=t.rotor.replace(chord=1.03 * t.rotor.chord))
    with pytest.warns(PlausibilityWarning, match="another description of this turbine.*C_T "
                                                 "differs by up to"):
        cal, source = model_calibration(model, other)
    assert cal["thrust_scale"] == 0.948 and "another description" in source
    # an identification record that cannot recalibrate (no wind reference): the stored
    # scales are kept with the warning, not dropped for none
    rec = tmp_path / "ident.csv"
    rec.write_text("Time_[s],TTDspFA_[m]\n" + "".join(f"{k * 0.02},0.1\n" for k in range(500)))
    model.meta["provenance"] = {"source": str(rec)}
    with pytest.warns(PlausibilityWarning, match="recalibrating"):
        cal, source = model_calibration(model, other)
    assert cal is not None and cal["thrust_scale"] == 0.948 and "another description" in source
