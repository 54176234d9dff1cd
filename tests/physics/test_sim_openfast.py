"""The simulator against the OpenFAST v5 reference runs (README of the shared data).

Modal truth (section 4), steady operating points (section 2), operating plucks (aeroelastic
damping) and the two turbulent cases with their own TurbSim field (section 3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import welch

from towerwind.io import read_record
from towerwind.sim import build_structure, modal_analysis, simulate
from towerwind.sysid.modal import fit_free_decay
from towerwind.turbine import load_turbine
from towerwind.wind import read_bts

# --------------------------------------------------------------------------- modal truth
FREE_DECAY = [  # README section 4: free decay, parked, aero off (matrix pencil)
    ("nrel-5mw", "NREL5MW_freedecay_parked", 0.3244, 0.00352, 0.3154, 0.00350),
    ("windpact-1.5mw", "WP1.5MW_freedecay_parked", 0.4007, 0.01318, 0.4002, 0.01319),
]


@pytest.mark.parametrize("name,case,f_fa,z_fa,f_ss,z_ss", FREE_DECAY)
def test_parked_free_decay(openfast_dir, name, case, f_fa, z_fa, f_ss, z_ss):
    ref = read_record(openfast_dir / "modal" / case / f"{case}.outb", channels=["TTDspFA",
                                                                               "TTDspSS"])
    x0, y0 = float(ref.TTDspFA[0]), float(ref.TTDspSS[0])
    ds = simulate(name, None, duration=60.0, parked=True, aerodynamics=False,
                  initial_conditions={"TTDspFA": x0, "TTDspSS": y0})
    assert float(ds.TTDspFA[0]) == pytest.approx(x0)
    f, z = fit_free_decay(ds.time.values, ds.TTDspFA.values, f_fa)
    assert f == pytest.approx(f_fa, rel=0.02)
    assert z == pytest.approx(z_fa, rel=0.30)
    f, z = fit_free_decay(ds.time.values, ds.TTDspSS.values, f_ss)
    assert f == pytest.approx(f_ss, rel=0.02)
    assert z == pytest.approx(z_ss, rel=0.30)


@pytest.mark.parametrize("name,fa2,flap", [
    ("nrel-5mw", 2.9161, (0.6663, 0.6751, 0.6883)),
    ("windpact-1.5mw", 2.7898, (1.2139, 1.2311, 1.2575)),
])
def test_parked_modes_against_linearisation(name, fa2, flap):
    """2nd tower fore-aft and first blade flap modes of the parked linearisation (README 4)."""
    modes = modal_analysis(build_structure(load_turbine(name)))
    f_fa2 = [m["frequency_hz"] for m in modes if m["dof"] == "fa2"]
    f_flap = sorted(m["frequency_hz"] for m in modes if m["dof"].startswith("flap"))
    assert len(f_fa2) == 1 and len(f_flap) == 3
    # one flap mode per blade: the 2nd tower mode sees too much of the blade inertia for
    # the 5MW (its blades' 2nd flap modes at ~2 Hz are not modelled); reported in docs/sim.md
    assert f_fa2[0] == pytest.approx(fa2, rel=0.10)
    np.testing.assert_allclose(f_flap, flap, rtol=0.03)


# --------------------------------------------------------------------------- steady points
STEADY = [  # README section 2: U, pitch deg, rpm, GenPwr kW, RtAeroFxh kN, TTDspFA m
    ("nrel-5mw", 14.0, 7.93, 12.100, 5000.0, 461.9, 0.2537),
    ("nrel-5mw", 18.0, 14.47, 12.100, 5000.0, 340.1, 0.1924),
    ("windpact-1.5mw", 14.0, 12.17, 20.463, 1500.0, 135.9, 0.1854),
    ("windpact-1.5mw", 18.0, 18.88, 20.463, 1500.0, 106.4, 0.1379),
]


def _steady(name, u):
    ds = simulate(name, u, duration=30.0)
    return ds.sel(time=slice(10.0, None)).mean()


@pytest.mark.parametrize("name,u,pitch,rpm,power,thrust,x", STEADY)
def test_steady_operating_point_above_rated(name, u, pitch, rpm, power, thrust, x):
    s = _steady(name, u)
    assert float(s.RotSpeed) == pytest.approx(rpm, rel=0.03)
    assert float(s.GenPwr) == pytest.approx(power, rel=0.03)
    assert abs(float(s.BldPitch1) - pitch) < 1.0
    assert float(s.RtAeroFxh) / 1e3 == pytest.approx(thrust, rel=0.05)
    assert float(s.TTDspFA) == pytest.approx(x, rel=0.05)


def test_steady_operating_point_below_rated():
    """NREL 5MW, 11 m/s (region 2.5): speed and pitch as OpenFAST.

    The steady BEM gives C_P = 0.483 at OpenFAST's TSR 7.14 and 0 deg (WT_Perf's published
    maximum 0.482 at 7.55), AeroDyn with unsteady aerodynamics and flexible blades 0.459, so
    power and thrust come out ~8 % higher here; the region-2.5 torque line is steep, so the
    rotor speed barely moves.
    """
    s = _steady("nrel-5mw", 11.0)
    assert float(s.RotSpeed) == pytest.approx(11.828, rel=0.03)
    assert abs(float(s.BldPitch1) - 0.0) < 1.0
    assert float(s.GenPwr) == pytest.approx(4250.0, rel=0.10)
    assert float(s.RtAeroFxh) / 1e3 == pytest.approx(652.3, rel=0.10)
    assert float(s.TTDspFA) == pytest.approx(0.356, rel=0.10)


# --------------------------------------------------------------------------- plucks
PLUCKS = [  # README section 4, operating pluck, steady wind, fit 3-30 s (matrix pencil)
    ("nrel-5mw", 11.0, 0.3409, 0.0597),
    ("nrel-5mw", 14.0, 0.3427, 0.0766),
    ("nrel-5mw", 18.0, 0.3408, 0.0838),
    ("windpact-1.5mw", 14.0, 0.3968, 0.0905),
    ("windpact-1.5mw", 18.0, 0.3945, 0.0842),
]


@pytest.mark.parametrize("name,u,f_ref,z_ref", PLUCKS)
def test_operating_pluck_aeroelastic_damping(name, u, f_ref, z_ref):
    """Tower released from undeflected in steady wind: aerodynamic damping of the 1st FA mode."""
    ds = simulate(name, u, duration=30.0, initial_conditions={"TTDspFA": 0.0})
    s = ds.sel(time=slice(3.0, 30.0))
    f, z = fit_free_decay(s.time.values, s.TTDspFA.values, f_ref)
    assert f == pytest.approx(f_ref, rel=0.03)
    assert z == pytest.approx(z_ref, rel=0.30)
    assert z > 5 * 0.0132  # far above the structural damping: the rotor damps the tower


# --------------------------------------------------------------------------- turbulence
TURBULENT = {"nrel-5mw": "NREL5MW_U14_TIB_s1401", "windpact-1.5mw": "WP1.5MW_U14_TIB_s2401"}


@pytest.fixture(scope="module", params=sorted(TURBULENT))
def turbulent(request, openfast_dir):
    name = request.param
    case = TURBULENT[name]
    field = read_bts(openfast_dir / case / f"{case}.bts")
    ds = simulate(name, field, duration=660.0)
    ref = read_record(openfast_dir / case / f"{case}.outb")
    a = ds.sel(time=slice(60.0, None))
    b = ref.sel(time=slice(60.0, None)).interp(time=a.time)
    return name, a, b


def test_turbulent_wind_is_aligned_with_openfast(turbulent):
    _, a, b = turbulent
    # same field, same InflowWind time convention: Wind1VelX up to the int16 quantisation
    assert float(np.sqrt(np.mean((a.Wind1VelX - b.Wind1VelX) ** 2))) < 0.01
    assert float(np.corrcoef(a.RtVAvgxh, b.RtVAvgxh)[0, 1]) > 0.97


@pytest.mark.parametrize("channel", ["RtAeroFxh", "TTDspFA", "GenPwr"])
def test_turbulent_statistics(turbulent, channel):
    _, a, b = turbulent
    x, y = a[channel].values, b[channel].values
    assert x.mean() == pytest.approx(y.mean(), rel=0.05)
    assert x.std() == pytest.approx(y.std(), rel=0.15)
    assert np.corrcoef(x, y)[0, 1] > 0.8


def test_turbulent_spectral_peaks(turbulent):
    name, a, b = turbulent
    f1p = float(b.RotSpeed.mean()) / 60.0

    def peak(ds, ch, lo, hi):
        f, p = welch(ds[ch].values - ds[ch].values.mean(), fs=100.0, nperseg=8192)
        m = (f >= lo) & (f <= hi)
        return f[m][np.argmax(p[m])]

    t = load_turbine(name)
    f_fa = {"nrel-5mw": 0.342, "windpact-1.5mw": 0.385}[name]  # README 4, turbulent PSDs
    checks = [("TTDspFA", 0.25, 0.5, f_fa), ("RtAeroFxh", 2.5 * f1p, 3.5 * f1p, 3 * f1p),
              ("OoPDefl1", 0.5 * f1p, 1.5 * f1p, f1p)]
    for ch, lo, hi, expect in checks:
        fs, fo = peak(a, ch, lo, hi), peak(b, ch, lo, hi)
        assert fs == pytest.approx(fo, rel=0.05), ch
        assert fs == pytest.approx(expect, rel=0.08), ch
    # the blade flap mode (fixed frame: flap +- 1P) is in the tip deflection of both
    flap = [m["frequency_hz"] for m in modal_analysis(build_structure(t), rotor_speed=2 * math.pi
                                                      * f1p) if m["dof"].startswith("flap")]
    lo, hi = 0.8 * min(flap), 1.2 * max(flap)
    assert peak(a, "OoPDefl1", lo, hi) == pytest.approx(peak(b, "OoPDefl1", lo, hi), rel=0.1)
