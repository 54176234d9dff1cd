"""Messages of ``towerwind evaluate``: the file given, the record it was estimated from."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.evaluate import evaluate_record, read_estimates
from towerwind.exceptions import InputDataError

DT = 0.05
ORIGIN = "field/original_record.csv"


def _estimates(tmp_path, *, truth: bool = True, n: int = 4000, seed: int = 3):
    """An estimate file as `towerwind estimate` writes it: source = its input record."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    wind = 10.0 + np.cumsum(rng.standard_normal(n)) * 0.02
    data = {"RtVAvgxh_fused_est": ("time", wind + 0.1, {"units": "m/s"}),
            "Wind1VelX": ("time", wind + 0.2 * rng.standard_normal(n), {"units": "m/s"})}
    if truth:
        data["RtVAvgxh"] = ("time", wind, {"units": "m/s"})
    ds = xr.Dataset(data, coords={"time": ("time", t, {"units": "s"})},
                    attrs={"source": ORIGIN})
    path = tmp_path / "est.nc"
    ds.to_netcdf(path)
    return path


def test_read_estimates_names_the_file_and_keeps_the_origin(tmp_path):
    ds = read_estimates(_estimates(tmp_path))
    assert ds.attrs["source"] == str(tmp_path / "est.nc")
    assert ds.attrs["estimated_from"] == ORIGIN


def test_t_min_past_the_end_names_the_file_given(tmp_path):
    path = _estimates(tmp_path)
    with pytest.raises(InputDataError) as info:
        evaluate_record(read_estimates(path), tmp_path / "out", t_min=5000.0)
    msg = str(info.value)
    assert msg.startswith(f"{path} (estimated from {ORIGIN}): no sample at t >= t_min = 5000 s")
    assert "at least 16" in msg and "spans 0-199.95 s" in msg


def test_cli_message_names_the_file_given(tmp_path):
    path = _estimates(tmp_path, truth=False)
    result = CliRunner().invoke(app, ["evaluate", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code != 0
    msg = str(result.exception)
    assert msg.startswith(f"{path} (estimated from {ORIGIN}): none of its 1 estimate(s) "
                          "(RtVAvgxh_fused_est)")
    assert "no wind truth (rotor_effective_wind or RtVAvgxh)" in msg
    assert "skipped: {" not in msg  # no raw dict dump


def test_a_record_without_estimates_says_what_to_pass(tmp_path):
    ds = xr.Dataset({"RtVAvgxh": ("time", np.ones(100), {"units": "m/s"})},
                    coords={"time": np.arange(100) * DT}, attrs={"source": "raw.outb"})
    with pytest.raises(InputDataError, match=r"^raw\.outb holds no estimate .*towerwind "
                                             r"estimate"):
        evaluate_record(ds, tmp_path, t_min=0.0)


def test_a_failing_metric_names_the_file_and_the_pair(tmp_path):
    path = _estimates(tmp_path)
    ds = read_estimates(path)
    ds["RtVAvgxh_fused_est"][:] = np.nan
    with pytest.raises(InputDataError,
                       match=r"est\.nc \(estimated from .*\): RtVAvgxh_fused_est against "
                             r"RtVAvgxh: "):
        evaluate_record(ds, tmp_path / "out", t_min=0.0)


def _field(tmp_path, hub_u, t):
    """A 3 x 3 field whose hub point follows ``hub_u`` (given on the record's times ``t``)."""
    offset = -40.0 / 10.0  # InflowWind: -(grid width / 2) / U
    nt = t.size + 100
    t_field = np.arange(nt) * DT
    rng = np.random.default_rng(11)
    u = 10.0 + rng.standard_normal((nt, 3, 3)).astype(np.float32)
    u[:, 1, 1] = np.interp(t_field + offset, t, hub_u)
    path = tmp_path / "wind_u.npz"
    np.savez(path, u=u, y=np.array([-40.0, 0.0, 40.0]), z=np.array([50.0, 90.0, 130.0]),
             dt=DT, t=t_field, hub_height=90.0, u_hub_mean_header=10.0, periodic=False,
             sim_time_offset_s=offset)
    return path


@pytest.mark.parametrize("same", [True, False])
def test_a_field_of_another_simulation_is_refused(tmp_path, same):
    path = _estimates(tmp_path)
    ds = read_estimates(path)
    t = ds["time"].values
    other = 10.0 + np.random.default_rng(99).standard_normal(t.size)
    field = _field(tmp_path, ds["Wind1VelX"].values if same else other, t)
    run = lambda: evaluate_record(ds, tmp_path / "out", field=field, rotor_radius=40.0,  # noqa: E731
                                  hub_height=90.0, t_min=0.0)
    if same:
        assert run()["correlation_maps"]["Wind1VelX"]["at_hub"] > 0.99
        return
    with pytest.raises(InputDataError, match=r"wind field .*wind_u\.npz does not match "
                                             r".*est\.nc \(estimated from .*rho = "):
        run()
