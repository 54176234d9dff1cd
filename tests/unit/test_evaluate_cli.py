"""``towerwind evaluate`` and evaluate_record on a synthetic record with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.evaluate import band_error_rms, estimate_pairs, evaluate_record
from towerwind.exceptions import InputDataError

DT = 0.05
U = 8.0
Y = np.linspace(-40.0, 40.0, 9)
Z = np.linspace(50.0, 130.0, 9)
HUB = 90.0
OFFSET = -(Y[-1] - Y[0]) / 2 / U  # InflowWind: -(grid width / 2) / U = -5 s
RADIUS = 30.0


def _smooth(n, rng, f_cut):
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[np.fft.rfftfreq(n, DT) > f_cut] = 0.0
    x = np.fft.irfft(spec, n)
    return x / x.std()


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """Field npz + record .nc: est = truth delayed 0.3 s, thrust est = 1.1 x truth."""
    tmp = tmp_path_factory.mktemp("evaluate_case")
    rng = np.random.default_rng(7)
    nt = 8300
    common = _smooth(nt, rng, 0.5)
    local = np.stack([_smooth(nt, rng, 1.0) for _ in range(Y.size * Z.size)], axis=1)
    dist = np.hypot(Y[:, None], Z[None, :] - HUB).ravel()
    u = U + common[:, None] + (0.2 + dist / 40.0) * local  # decorrelates away from the hub
    u = u.reshape(nt, Y.size, Z.size).astype(np.float32)
    np.savez(tmp / "wind_u.npz", u=u, y=Y, z=Z, dt=DT, t=np.arange(nt) * DT, hub_height=HUB,
             u_hub_mean_header=U, periodic=False, sim_time_offset_s=OFFSET)

    t = np.arange(0.0, 400.0, DT)
    t_sim_field = np.arange(nt) * DT + OFFSET
    inside = np.hypot(Y[:, None], Z[None, :] - HUB) <= RADIUS
    disk = u[:, inside].mean(axis=1)
    truth = np.interp(t, t_sim_field, disk)
    hub = np.interp(t, t_sim_field, u[:, 4, 4])
    f = np.fft.rfftfreq(t.size, DT)
    est = np.fft.irfft(np.fft.rfft(truth - U) * np.exp(-2j * np.pi * f * 0.3), t.size) + U
    thrust = 4.0e5 + 3.0e4 * (truth - U)
    ds = xr.Dataset(
        {"RtVAvgxh": ("time", truth, {"units": "m/s"}),
         "RtVAvgxh_est": ("time", est, {"units": "m/s"}),
         "Wind1VelX": ("time", hub, {"units": "m/s"}),
         "RtAeroFxh": ("time", thrust, {"units": "N"}),
         "RtAeroFxh_est": ("time", 1.1 * thrust, {"units": "N"}),
         "RotSpeed": ("time", np.full(t.size, 12.0), {"units": "rpm"})},
        coords={"time": ("time", t, {"units": "s"})},
    )
    ds.to_netcdf(tmp / "est.nc")
    return tmp, ds


def test_cli_writes_figures_summary_and_report(case, tmp_path):
    tmp, _ = case
    out = tmp_path / "out"
    result = CliRunner().invoke(app, [
        "evaluate", str(tmp / "est.nc"), "--field", str(tmp / "wind_u.npz"),
        "--rotor-radius", str(RADIUS), "--hub-height", str(HUB), "--t-min", "60",
        "--tower-fa-hz", "0.34", "--out", str(out)])
    assert result.exit_code == 0, result.output + repr(result.exception)
    s = json.loads((out / "summary.json").read_text())
    est = s["estimates"]
    assert set(est) == {"RtVAvgxh_est", "RtAeroFxh_est", "Wind1VelX_vs_RtVAvgxh"}
    assert est["RtAeroFxh_est"]["thrust_mean_abs_error_percent"] == pytest.approx(10.0)
    assert est["RtAeroFxh_est"]["thrust_bias_percent"] == pytest.approx(10.0)
    wind = est["RtVAvgxh_est"]
    assert wind["truth"] == "RtVAvgxh" and wind["n_samples"] == int(340 / DT)
    assert wind["wind_lag_s"] == pytest.approx(0.3, abs=0.01)
    assert wind["wind_bias_mps"] == pytest.approx(0.0, abs=0.02)
    assert wind["coherence_low"] > 0.99
    assert est["Wind1VelX_vs_RtVAvgxh"]["baseline"] is True
    assert s["frequencies_hz"] == pytest.approx({"1P": 0.2, "3P": 0.6, "tower FA": 0.34})
    # The hub point of the field is Wind1VelX itself: alignment of field and record.
    hub_map = s["correlation_maps"]["Wind1VelX"]
    assert hub_map["at_hub"] > 0.999 and (hub_map["y_at_max"], hub_map["z_at_max"]) == (0, HUB)
    disk_map = s["correlation_maps"]["RtVAvgxh"]
    assert disk_map["mean_inside_rotor"] > disk_map["mean_outside_rotor"]
    mc = s["mean_comparison"]["RtVAvgxh_est"]
    assert mc["effective_minus_rotor_plane_mps"] == pytest.approx(0.0, abs=0.02)
    for name in s["figures"].values():
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert {"mean_wind_map.png", "wind_spectra.png", "correlation_Wind1VelX.png",
            "timeseries_RtAeroFxh_est.png"} <= set(s["figures"].values())
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(s["figures"])
    assert "summary.json" in result.output


def test_without_field_there_are_no_maps(case, tmp_path):
    _, ds = case
    s = evaluate_record(ds, tmp_path, t_min=60.0)
    assert s["correlation_maps"] == {} and "mean_wind_map" not in s["figures"]
    assert s["mean_comparison"]["RtVAvgxh_est"]["rotor_plane_mean_mps"] is None
    assert any("no wind field" in n for n in s["notes"])


def test_wind_error_by_band_is_reported_for_every_wind_estimate(case, tmp_path):
    _, ds = case
    s = evaluate_record(ds, tmp_path, t_min=60.0)
    bands = s["wind_error_by_band"]
    assert set(bands) == {"RtVAvgxh_est", "Wind1VelX_vs_RtVAvgxh"}
    keep = ds["time"].values >= 60.0
    truth = ds["RtVAvgxh"].values[keep]
    direct = band_error_rms(ds["RtVAvgxh_est"].values[keep], truth, DT)
    assert bands["RtVAvgxh_est"] == pytest.approx(direct)
    for v in bands.values():
        assert sum(x * x for k, x in v.items() if k != "total") == pytest.approx(
            v["total"] ** 2, rel=1e-9)
    # est is the truth delayed by tau = 0.3 s: its error spectrum is 4 sin^2(pi f tau)
    # times the truth's, band by band (up to the edges of the scored window)
    est = bands["RtVAvgxh_est"]
    x = truth - truth.mean()
    f = np.fft.rfftfreq(x.size, DT)
    p = np.abs(np.fft.rfft(x)) ** 2 / x.size**2 * 2.0
    for key, lo, hi in (("0.02-0.1", 0.02, 0.1), ("0.1-0.5", 0.1, 0.5), ("0.5-1", 0.5, 1.0)):
        sel = (f >= lo) & (f < hi)
        expected = np.sqrt(np.sum(4.0 * np.sin(np.pi * f[sel] * 0.3) ** 2 * p[sel]))
        assert est[key] == pytest.approx(expected, rel=0.1), key
    assert est["1-nyquist"] < 0.1 * est["total"]
    assert s["figures"]["wind_error_bands"] == "wind_error_bands.png"
    assert (tmp_path / "wind_error_bands.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_record_without_estimates_is_an_error(case, tmp_path):
    _, ds = case
    with pytest.raises(InputDataError, match="holds no estimate"):
        evaluate_record(ds.drop_vars(["RtVAvgxh_est", "RtAeroFxh_est"]), tmp_path)
    with pytest.raises(InputDataError, match="t_min"):
        evaluate_record(ds, tmp_path, t_min=1e4)


def test_pairing_rule_and_units():
    t = np.arange(100) * 0.1
    x = np.sin(t)
    ds = xr.Dataset(
        {"wind_est": ("time", x, {"units": "m/s"}),
         "rotor_effective_wind": ("time", x, {"units": "m/s"}),
         "RtVAvgxh": ("time", x, {"units": "m/s"}),
         "RtVAvgxh_est": ("time", x, {"units": "m/s"}),
         "thrust_est": ("time", x, {"units": "kN"}),
         "RtAeroFxh": ("time", x, {"units": "N"}),
         "pitch_est": ("time", x, {"units": "deg"}),
         "Wind1VelX": ("time", x, {"units": "m/s"})},
        coords={"time": t})
    pairs, skipped = estimate_pairs(ds)
    got = {(p.key, p.truth, p.kind) for p in pairs}
    assert got == {("wind_est", "rotor_effective_wind", "wind"),
                   ("RtVAvgxh_est", "RtVAvgxh", "wind"),
                   ("thrust_est", "RtAeroFxh", "thrust"),
                   ("Wind1VelX_vs_rotor_effective_wind", "rotor_effective_wind", "wind"),
                   ("Wind1VelX_vs_RtVAvgxh", "RtVAvgxh", "wind")}
    assert set(skipped) == {"pitch_est"}


def test_thrust_in_kn_is_converted(tmp_path):
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 200.0, 0.05)
    f = 4.0e5 + 1.0e4 * rng.standard_normal(t.size)
    ds = xr.Dataset({"RtAeroFxh": ("time", f, {"units": "N"}),
                     "RtAeroFxh_est": ("time", 1.02e-3 * f, {"units": "kN"})},
                    coords={"time": t})
    s = evaluate_record(ds, tmp_path, t_min=0.0)
    assert s["estimates"]["RtAeroFxh_est"]["thrust_mean_abs_error_percent"] == pytest.approx(2.0)


def test_field_without_turbine_takes_the_rotor_from_the_files_fingerprint(case, tmp_path):
    # `towerwind estimate` names its turbine in the estimate file by fingerprint; evaluate
    # --field without --turbine used to average the field without a rotor radius
    tmp, ds = case
    fp = {"n_blades": 3, "tip_radius": RADIUS, "hub_height": HUB, "rated_power": 5e6,
          "rated_rotor_speed_rpm": 12.0}
    ds2 = ds.copy()
    ds2.attrs["turbine_fingerprint"] = json.dumps(fp)
    ds2.to_netcdf(tmp_path / "est_fp.nc")
    outs = {}
    for name, extra, src in (("explicit", ["--rotor-radius", str(RADIUS), "--hub-height",
                                           str(HUB)], tmp / "est.nc"),
                             ("fingerprint", [], tmp_path / "est_fp.nc")):
        out = tmp_path / name
        r = CliRunner().invoke(app, ["evaluate", str(src), "--field", str(tmp / "wind_u.npz"),
                                     "--t-min", "60", "--out", str(out), *extra])
        assert r.exit_code == 0, r.output + repr(r.exception)
        outs[name] = json.loads((out / "summary.json").read_text())
    a, b = outs["explicit"], outs["fingerprint"]
    assert b["mean_comparison"]["RtVAvgxh_est"]["rotor_plane_mean_mps"] == pytest.approx(
        a["mean_comparison"]["RtVAvgxh_est"]["rotor_plane_mean_mps"])
    assert b["correlation_maps"]["RtVAvgxh"]["mean_inside_rotor"] == pytest.approx(
        a["correlation_maps"]["RtVAvgxh"]["mean_inside_rotor"])
