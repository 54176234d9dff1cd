"""``towerwind simulate``: output checked first, field hub height, the simulated span."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from towerwind.cli import app
from towerwind.cli.simulate import check_field_hub, simulated_end_note
from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.turbine import load_turbine


def test_bad_out_fails_before_simulating(tmp_path):
    (tmp_path / "afile").write_text("x")
    res = CliRunner().invoke(app, ["simulate", "--wind-speed", "18", "--duration", "400",
                                   "--out", str(tmp_path / "afile" / "x.nc")])
    assert isinstance(res.exception, ConfigurationError)
    assert "afile is a file" in str(res.exception)


def _field(hub: float) -> xr.Dataset:
    return xr.Dataset({"u": (("time", "y", "z"), np.full((2, 3, 3), 10.0))},
                      coords={"time": [0.0, 1.0], "y": [-60.0, 0.0, 60.0],
                              "z": [hub - 60, hub, hub + 60]}, attrs={"hub_height": hub})


def test_field_of_another_hub_height_is_refused():
    wp = load_turbine("windpact-1.5mw")  # hub 84.29 m; the 5 MW's TurbSim box is at 90 m
    with pytest.raises(InputDataError, match="hub height 90 m.*84.29 m"):
        check_field_hub(_field(90.0), "nrel5mw.bts", wp)
    check_field_hub(_field(84.29 * 1.015), "close.bts", wp)  # within evaluate's 2 %
    no_hub = _field(90.0)
    del no_hub.attrs["hub_height"]
    check_field_hub(no_hub, "unknown.nc", wp)


def _record(n_steps: int, dt: float) -> xr.Dataset:
    return xr.Dataset(coords={"time": np.arange(n_steps + 1) * dt})


def test_the_summary_says_when_the_duration_is_not_whole_steps():
    assert simulated_end_note(_record(1000, 0.01), 10.0, 0.01) == ""
    note = simulated_end_note(_record(1299, 0.0077), 10.0, 0.0077)
    assert "t = 10.0023 s" in note and "1299 steps" in note


def test_cli_reports_the_simulated_end_time(tmp_path):
    res = CliRunner().invoke(app, ["simulate", "--wind-speed", "12", "--ti", "0",
                                   "--duration", "1", "--dt", "0.0077", "--no-flap",
                                   "--out", str(tmp_path / "r.nc")])
    assert res.exit_code == 0, res.output
    assert "simulated to t = 1.001 s" in res.output
    t = xr.load_dataset(tmp_path / "r.nc")["time"].values
    assert t[-1] == pytest.approx(1.001)


def test_a_borrowed_controller_is_warned_before_simulating(tmp_path):
    """The 5 MW rotor with the WindPACT's controller (tip speed 135 m/s): a warning."""
    from towerwind.exceptions import PlausibilityWarning
    from towerwind.turbine import write_turbine_yaml

    big, wp = load_turbine("nrel-5mw"), load_turbine("windpact-1.5mw")
    path = write_turbine_yaml(big.replace(name="5mw-wp-ctrl", controller=wp.controller),
                              tmp_path / "odd.yaml")
    with pytest.warns(PlausibilityWarning, match="odd.yaml: the controller may not fit"):
        CliRunner().invoke(app, ["simulate", "--turbine", str(path), "--wind-speed", "14",
                                 "--duration", "1", "--out", str(tmp_path / "x.nc")],
                           catch_exceptions=True)
