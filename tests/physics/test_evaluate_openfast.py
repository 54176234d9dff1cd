"""Correlation maps on the OpenFAST v5 reference NREL5MW_U14_TIB_s1401 and its TurbSim field.

``Wind1VelX`` is InflowWind's undisturbed wind at the hub point on the tower axis,
i.e. the field's hub grid point seen at ``k dt + sim_time_offset_s``: its correlation
map must peak at ~1 exactly there (this validates the time alignment), and ignoring
the offset must shift it by the offset. ``RtVAvgxh`` averages the whole rotor, so its
correlation is spread over the disk (thesis §5.1, Fig. 5.6).
"""

from __future__ import annotations

import numpy as np
import pytest
from openfast_io.FAST_output_reader import FASTOutputFile

from towerwind.evaluate import (
    as_wind_field,
    correlation_map,
    correlation_map_summary,
    field_simulation_time,
    lag_seconds,
)

pytestmark = pytest.mark.openfast

CASE = "NREL5MW_U14_TIB_s1401"
ROTOR_RADIUS = 63.0
HUB_HEIGHT = 90.0
T_MIN = 60.0


@pytest.fixture(scope="module")
def record(openfast_dir):
    path = openfast_dir / CASE / f"{CASE}.outb"
    if not path.is_file():
        pytest.fail(f"reference record {path} missing")
    df = FASTOutputFile(str(path)).toDataFrame()
    cols = {c.split("_[")[0]: c for c in df.columns}
    return {name: df[cols[name]].to_numpy(dtype=float)
            for name in ("Time", "Wind1VelX", "RtVAvgxh")}


@pytest.fixture(scope="module")
def field(openfast_dir):
    path = openfast_dir / CASE / f"{CASE}_wind_u.npz"
    if not path.is_file():
        pytest.fail(f"reference wind field {path} missing")
    return as_wind_field(path)


def test_hub_anemometer_correlation_peaks_at_the_hub_grid_point(record, field):
    cmap = correlation_map(record["Wind1VelX"], record["Time"], field, t_min=T_MIN)
    s = correlation_map_summary(cmap, hub_height=HUB_HEIGHT, rotor_radius=ROTOR_RADIUS)
    assert s["y_at_max"] == 0.0 and s["z_at_max"] == pytest.approx(HUB_HEIGHT, abs=1e-3)
    assert s["at_hub"] > 0.999
    others = cmap.values.copy()
    others[np.unravel_index(np.nanargmax(others), others.shape)] = np.nan
    # The nearest grid neighbours are ~10 m away: clearly less correlated.
    assert np.nanmax(others) < 0.95
    assert cmap.attrs["n_samples"] >= int((600.0 - 1.0) / 0.05)


def test_ignoring_the_time_offset_misaligns_by_the_offset(record, field):
    offset = float(field.attrs["time_offset_s"])
    assert offset == pytest.approx(-5.1786, abs=1e-3)
    wrong = correlation_map(record["Wind1VelX"], record["Time"], field, t_min=T_MIN,
                            time_offset_s=0.0)
    assert float(wrong.sel(y=0.0).sel(z=HUB_HEIGHT, method="nearest")) < 0.9
    # On the field's raw time grid k*dt the hub point lags Wind1VelX by -offset.
    raw_t = field_simulation_time(field, time_offset_s=0.0)
    keep = (raw_t >= T_MIN) & (raw_t <= record["Time"][-1])
    hub_u = field["u"].sel(y=0.0).sel(z=HUB_HEIGHT, method="nearest").values[keep]
    anemometer = np.interp(raw_t[keep], record["Time"], record["Wind1VelX"])
    dt = float(raw_t[1] - raw_t[0])
    assert lag_seconds(hub_u, anemometer, dt, max_lag_s=10.0) == pytest.approx(-offset, abs=0.02)


def test_rotor_average_correlation_is_spread_over_the_disk(record, field):
    rotor = correlation_map(record["RtVAvgxh"], record["Time"], field, t_min=T_MIN)
    hub = correlation_map(record["Wind1VelX"], record["Time"], field, t_min=T_MIN)
    r = correlation_map_summary(rotor, hub_height=HUB_HEIGHT, rotor_radius=ROTOR_RADIUS)
    h = correlation_map_summary(hub, hub_height=HUB_HEIGHT, rotor_radius=ROTOR_RADIUS)
    assert r["mean_inside_rotor"] > r["mean_outside_rotor"] + 0.05
    assert np.hypot(r["y_at_max"], r["z_at_max"] - HUB_HEIGHT) <= ROTOR_RADIUS
    # A disk average is correlated more evenly with the disk than a single point is.
    assert r["mean_inside_rotor"] / r["max"] > h["mean_inside_rotor"] / h["max"] + 0.1
