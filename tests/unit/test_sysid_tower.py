"""Hammerstein tower helpers: thrust input from a channel or the BEM, units, provenance."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest
import xarray as xr
from threadpoolctl import threadpool_limits

from towerwind.exceptions import InputDataError
from towerwind.io import record_from_arrays
from towerwind.sysid import (
    TILT_INPUT,
    bem_thrust_input,
    identify_tower,
    rotor_tilt_moment,
    tower_signals,
)
from towerwind.sysid.synthetic import two_mode_tower_data


@pytest.fixture(autouse=True)
def _one_blas_thread():
    # small dense problems: threaded BLAS only thrashes on the shared 2-core machines
    with threadpool_limits(1):
        yield


def _record():
    u, y, _ = two_mode_tower_data(6000, dt=0.05, seed=4)
    t = np.arange(u.size) * 0.05
    rng = np.random.default_rng(0)
    return record_from_arrays(t, {
        "RtAeroFxh": u, "TTDspFA": y, "TwrBsMyt": 80.0 * u / 1e3,
        "RtVAvgxh": 14 + rng.standard_normal(u.size), "Wind1VelX": 14 + rng.standard_normal(
            u.size), "RotSpeed": np.full(u.size, 12.1), "BldPitch1": np.full(u.size, 8.0),
    }, source="synthetic.outb")


@pytest.fixture
def fake_aero(monkeypatch):
    """Stand-in for towerwind.aero.rotor_loads (the contract of docs/dev/interfaces.md)."""
    calls = {}

    def rotor_loads(turbine, wind_speed, rotor_speed_rpm, pitch_deg, *, air_density=None):
        calls.update(turbine=turbine, wind=wind_speed, rpm=rotor_speed_rpm, pitch=pitch_deg)
        thrust = 1e3 * np.asarray(wind_speed) ** 2
        return xr.Dataset({"thrust": ("time", thrust),
                           "converged": ("time", np.ones(thrust.size, bool))})

    mod = types.ModuleType("towerwind.aero")
    mod.rotor_loads = rotor_loads
    monkeypatch.setitem(sys.modules, "towerwind.aero", mod)
    return calls


def test_bem_input_passes_openfast_units(fake_aero):
    ds = _record()
    sentinel = object()
    thrust = bem_thrust_input(ds, sentinel, wind_channel="Wind1VelX")
    np.testing.assert_allclose(fake_aero["rpm"], 12.1)
    np.testing.assert_allclose(fake_aero["pitch"], 8.0)
    np.testing.assert_allclose(fake_aero["wind"], ds["Wind1VelX"].values)
    assert fake_aero["turbine"] is sentinel
    np.testing.assert_allclose(thrust, 1e3 * ds["Wind1VelX"].values ** 2)


def test_bem_input_requires_channels_and_turbine(fake_aero):
    ds = _record().drop_vars("BldPitch1")
    with pytest.raises(InputDataError, match="synthetic.outb: missing channel.*'BldPitch1'"):
        bem_thrust_input(ds, object())
    with pytest.raises(InputDataError, match="needs a turbine"):
        tower_signals(_record(), input="bem", t_min=0.0)


def test_tower_signals_si_and_window():
    u, y, dt, info = tower_signals(_record(), output="TwrBsMyt", t_min=60.0, t_max=200.0)
    assert dt == pytest.approx(0.05)
    assert info["output_units"] == "N m" and info["input_units"] == "N"
    assert info["t_range"] == pytest.approx([60.0, 200.0])
    np.testing.assert_allclose(y, 80.0 * u, rtol=1e-12)  # kN-m converted to N m


def test_identify_tower_provenance_and_feedthrough_default():
    m = identify_tower(_record(), decimate=1, t_min=10.0, turbine="NREL-5MW-demo")
    prov = m.meta["provenance"]
    assert prov["source"] == "synthetic.outb"
    assert prov["channels"] == {"input": "RtAeroFxh", "output": "TTDspFA"}
    assert prov["turbine"] == "NREL-5MW-demo" and prov["t_range"][0] == pytest.approx(10.0)
    assert m.meta["settings"]["feedthrough"] is False  # displacement output
    np.testing.assert_array_equal(m.D, 0.0)
    m2 = identify_tower(_record(), output="TwrBsMyt", decimate=1, order=4)
    assert m2.meta["settings"]["feedthrough"] is True
    with pytest.raises(InputDataError, match="method"):
        identify_tower(_record(), method="arx")


def test_rotor_tilt_moment_projects_root_moments_on_the_vertical():
    t = np.arange(400) * 0.05
    psi = np.deg2rad(37.0 + 72.0 * t)  # 12 rpm
    tilt = 1500.0 + 300.0 * np.sin(0.4 * t)  # kN m, a nodding load
    collective = 900.0  # kN m, the same on every blade: no tilt
    data = {"Azimuth": np.rad2deg(psi) % 360.0}
    for i in range(3):
        # a tilt moment M appears on blade i as (2/3) M cos(psi_i) (sum of cos^2 = 3/2)
        data[f"RootMyc{i + 1}"] = collective + 2.0 / 3.0 * tilt * np.cos(
            psi + np.deg2rad(120.0 * i))
    ds = record_from_arrays(t, data, units={"Azimuth": "deg", "RootMyc1": "kN-m",
                                            "RootMyc2": "kN-m", "RootMyc3": "kN-m"})
    np.testing.assert_allclose(rotor_tilt_moment(ds), tilt * 1e3, rtol=1e-9)


def test_two_input_signals_and_model_names():
    ds = _record()
    n = ds.sizes["time"]
    extra = {f"RootMyc{i + 1}": np.full(n, 100.0 + i) for i in range(3)}
    extra["Azimuth"] = np.arange(n) * 3.7 % 360.0
    ds = ds.assign({k: ("time", v, {"units": "deg" if k == "Azimuth" else "kN-m"})
                    for k, v in extra.items()})
    u, y, _, info = tower_signals(ds, input=["RtAeroFxh", TILT_INPUT], t_min=0.0)
    assert u.shape == (n, 2) and y.shape == (n,)
    assert info["input"] == ["RtAeroFxh", TILT_INPUT] and info["input_units"] == ["N", "N-m"]
    with pytest.raises(InputDataError, match="RootMyc"):
        tower_signals(_record(), input=["RtAeroFxh", TILT_INPUT], t_min=0.0)
