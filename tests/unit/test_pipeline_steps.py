"""Unit checks of the reusable chain steps in ``towerwind.pipeline`` and of OpenFAST discovery."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import xarray as xr

from towerwind import pipeline as pl
from towerwind.demo import discover_openfast, thesis_comparison
from towerwind.exceptions import InputDataError


def _record(n=1000, dt=0.01):
    t = np.arange(n) * dt
    return xr.Dataset({"TTDspFA": ("time", np.sin(t), {"units": "m"}),
                       "RotSpeed": ("time", np.full(n, 20.0), {"units": "rpm"})},
                      coords={"time": t}, attrs={"source": "synthetic.nc", "dt": dt})


def test_record_at_dt_takes_every_kth_sample():
    ds = _record()
    out = pl.record_at_dt(ds, 0.03)
    np.testing.assert_allclose(out["time"].values, ds["time"].values[::3])
    np.testing.assert_array_equal(out["TTDspFA"].values, ds["TTDspFA"].values[::3])
    assert out.attrs["dt"] == pytest.approx(0.03)
    assert pl.record_at_dt(ds, 0.01) is ds


def test_record_at_dt_refuses_a_non_multiple():
    with pytest.raises(InputDataError, match="synthetic.nc"):
        pl.record_at_dt(_record(), 0.025)


def _two_mode_model(dt=0.02):
    from towerwind.sysid import StateSpaceModel

    blocks = []
    for f, z in ((0.4, 0.02), (2.7, 0.03)):
        w = 2 * np.pi * f
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]))
    ac = scipy.linalg.block_diag(*blocks)
    a = scipy.linalg.expm(ac * dt)
    n = a.shape[0]
    return StateSpaceModel(A=a, B=np.ones((n, 1)) * dt, C=np.array([[1.0, 0, 1.0, 0]]),
                           D=np.zeros((1, 1)), K=np.zeros((n, 1)), dt=dt,
                           innovation_cov=np.eye(1), process_cov=np.eye(n) * 1e-6,
                           input_names=("RtAeroFxh",), output_names=("TTDspFA",))


def test_identified_tower_modes_picks_the_modes_nearest_the_expected_ones():
    m = _two_mode_model()
    d = pl.identified_tower_modes(m, near_hz=0.39, second_near_hz=2.6)
    assert d["tower_fa"]["frequency_hz"] == pytest.approx(0.4, rel=1e-3)
    assert d["tower_fa"]["damping_ratio"] == pytest.approx(0.02, rel=1e-2)
    assert d["tower_fa2"]["frequency_hz"] == pytest.approx(2.7, rel=1e-3)
    assert len(d["modes"]) == 2
    # with one mode expected near both, the second is not reported twice
    d = pl.identified_tower_modes(m, near_hz=0.4, second_near_hz=0.41)
    assert d["tower_fa2"] is None
    # a mode far from the expected one is not passed off as it
    d = pl.identified_tower_modes(m, near_hz=0.4, second_near_hz=1.3)
    assert d["tower_fa2"] is None and d["tower_fa"] is not None


def test_bem_thrust_comparison_converts_units():
    from towerwind.aero import rotor_loads

    n = 40
    rng = np.random.default_rng(3)
    U = rng.uniform(14.0, 20.0, n)
    rpm = rng.uniform(19.0, 21.0, n)
    pitch = rng.uniform(10.0, 20.0, n)
    thrust = np.asarray(rotor_loads("windpact-1.5mw", U, rpm, pitch)["thrust"].values)
    t = np.arange(n) * 0.1
    ds = xr.Dataset({"RtVAvgxh": ("time", U, {"units": "m/s"}),
                     "RotSpeed": ("time", rpm, {"units": "rpm"}),
                     "BldPitch1": ("time", pitch, {"units": "deg"}),
                     "RtAeroFxh": ("time", thrust, {"units": "N"})},
                    coords={"time": t}, attrs={"source": "synthetic"})
    m, series = pl.bem_thrust_comparison(ds, "windpact-1.5mw", t_min=0.0, step_s=0.1)
    assert m["thrust_mean_abs_error_percent"] < 1e-6
    assert m["n_samples"] == n
    np.testing.assert_allclose(series["RtAeroFxh_bem"].values, thrust, rtol=1e-9)
    with pytest.raises(InputDataError, match="Wind1VelX"):
        pl.bem_thrust_comparison(ds, "windpact-1.5mw", wind_channel="Wind1VelX")


def test_run_estimators_rejects_unknown_keywords():
    with pytest.raises(TypeError, match="bogus"):
        pl.run_estimators(_record(), "windpact-1.5mw", None, bogus=1)


def test_simulate_case_rejects_unknown_keywords():
    from towerwind.wind import generate_field

    field = generate_field(mean_wind_speed=18.0, hub_height=84.29, grid_width=90.0, ny=5,
                           duration=20.0, dt=0.25, turbulence_intensity=0.1, seed=1)
    with pytest.raises(TypeError, match="not_an_option"):
        pl.simulate_case("windpact-1.5mw", 18.0, 0.1, 5.0, 1, field=field, not_an_option=1)


def test_case_field_covers_duration_and_convection():
    f = pl.case_field("windpact-1.5mw", 20.0, 0.12, 30.0, 4, grid_points=5, dt=0.25,
                      grid_width=100.0)
    span = float(f["time"].values[-1] - f["time"].values[0])
    assert span >= 30.0 + 100.0 / 20.0
    assert f.attrs["turbulence_intensity"] == pytest.approx(0.12)
    assert float(f["y"].max() - f["y"].min()) == pytest.approx(100.0)


def test_discover_openfast_pairs_records_fields_and_decks(tmp_path):
    a = tmp_path / "WP_U18_PRBS_s1"
    b = tmp_path / "WP_U25_s2"
    for d in (a, b):
        (d / "input_deck").mkdir(parents=True)
    (a / "WP_U18_PRBS_s1.outb").write_bytes(b"")
    (a / "WP_U18_PRBS_s1.csv").write_text("")  # same run exported: the binary wins
    (a / "WP_U18_PRBS_s1.bts").write_bytes(b"")
    (a / "input_deck" / "WP_U18_PRBS_s1.fst").write_text("")
    (b / "WP_U25_s2.outb").write_bytes(b"")
    (b / "WP_U25_s2_wind_u.npz").write_bytes(b"")
    cases = {c.name: c for c in discover_openfast(tmp_path)}
    assert set(cases) == {"WP_U18_PRBS_s1", "WP_U25_s2"}
    c = cases["WP_U18_PRBS_s1"]
    assert c.prbs and c.record.suffix == ".outb" and c.field.suffix == ".bts"
    assert c.deck.name == "WP_U18_PRBS_s1.fst"
    c = cases["WP_U25_s2"]
    assert not c.prbs and c.field.name == "WP_U25_s2_wind_u.npz" and c.deck is None


def test_discover_openfast_bad_folder(tmp_path):
    with pytest.raises(InputDataError, match="not a directory"):
        discover_openfast(tmp_path / "nope")
    with pytest.raises(InputDataError, match="no record"):
        discover_openfast(tmp_path)


def test_thesis_comparison_takes_values_from_the_run():
    results = {
        "mode": "simulated",
        "identify": {"tower_fa": {"frequency_hz": 0.123, "damping_ratio": 0.045},
                     "tower_fa2": None, "vaf_percent": 91.0, "vaf_validation_percent": 88.0},
        "modal": {"tower_fa": {"frequency_hz": 0.4, "damping_ratio": 0.013}, "tower_fa2": None},
        "tests": {"test1": {"case": {"wind_speed": 18.0}, "evaluation": {
            "estimates": {"RtAeroFxh_rls_est": {"thrust_mean_abs_error_percent": 11.1}},
            "mean_comparison": {"RtVAvgxh_rls-nn_est": {"effective_mean_mps": 17.9,
                                                         "rotor_plane_mean_mps": 18.1,
                                                         "hub_height_mean_mps": 18.2}}}}},
    }
    rows = {r["quantity"]: r for r in thesis_comparison(results)}
    r = rows["1st FA frequency, identified (Hz)"]
    assert (r["thesis"], r["towerwind"]) == (0.3804, 0.123)
    r = rows["test 1 (18 m/s, TI 16 %): thrust error, mean |F̂-F|/mean |F| (%)"]
    assert (r["thesis"], r["towerwind"]) == (13.8, 11.1)
    assert rows["test 1 (18 m/s, TI 16 %): mean hub-height wind (m/s)"]["towerwind"] == 18.2
    # no record plays test 2: its towerwind cells stay empty, never borrowed from test 1
    t2 = [r for q, r in rows.items() if q.startswith("test 2")]
    assert t2 and all(r["towerwind"] is None for r in t2)
    assert rows["VAF, recorded thrust input, independent records (%)"]["towerwind"] == 88.0


def test_mixed_folder_keeps_one_turbines_records(tmp_path):
    from towerwind.demo.runner import _select_turbine_cases

    for name in ("NREL5MW_U14_PRBS_s1", "WP1.5MW_U18_PRBS_s2", "WP1.5MW_U25_s3", "other_run"):
        (tmp_path / name).mkdir()
        (tmp_path / name / f"{name}.outb").write_bytes(b"")
    cases = discover_openfast(tmp_path)
    kept, family = _select_turbine_cases(cases, None)
    assert family == "windpact-1.5mw"
    assert {c.name for c in kept} == {"WP1.5MW_U18_PRBS_s2", "WP1.5MW_U25_s3", "other_run"}
    kept, family = _select_turbine_cases(cases, "nrel-5mw")
    assert family == "nrel-5mw"
    assert {c.name for c in kept} == {"NREL5MW_U14_PRBS_s1", "other_run"}
