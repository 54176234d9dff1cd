"""Controller kernels against independent re-implementations of the published algorithms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerwind.exceptions import ConfigurationError
from towerwind.sim import _kernels as K
from towerwind.sim.controller import controller_settings, pack_controller, torque_law
from towerwind.turbine import load_turbine

RPM = math.pi / 30


@pytest.fixture(scope="module")
def nrel():
    return load_turbine("nrel-5mw")


@pytest.fixture(scope="module")
def windpact():
    return load_turbine("windpact-1.5mw")


def test_styles_are_picked_from_the_description(nrel, windpact):
    assert controller_settings(nrel).style == "baseline"
    assert controller_settings(windpact).style == "ach"
    with pytest.raises(ConfigurationError, match="style"):
        controller_settings(nrel, style="rosco")
    with pytest.raises(ConfigurationError, match="dt"):
        controller_settings(nrel, dt=-1.0)


def test_baseline_torque_law_constants_match_discon(nrel):
    """Jonkman et al. (2009), DISCON: VS_RtGnSp = 121.6805 rad/s, VS_SySp = RtGnSp / 1.1."""
    s = controller_settings(nrel)
    assert s.w_rated_torque == pytest.approx(121.6805, rel=1e-4)
    assert s.w_synchronous == pytest.approx(121.6805 / 1.1, rel=1e-4)
    assert s.k_optimal == pytest.approx(2.332287, rel=1e-5)       # VS_Rgn2K, N m/(rad/s)^2
    assert s.rated_power_mech == pytest.approx(5296610.0, rel=1e-5)  # VS_RtPwr
    assert s.max_torque == pytest.approx(47402.91, rel=1e-5)       # VS_MaxTq
    # region 2 meets the slip line at VS_TrGnSp (continuous torque)
    w = s.w_transition
    assert s.k_optimal * w**2 == pytest.approx(s.slope25 * (w - s.w_synchronous), rel=1e-9)


@pytest.mark.parametrize("name", ["nrel-5mw", "windpact-1.5mw"])
def test_kernel_torque_law_matches_numpy_twin(name):
    s = controller_settings(load_turbine(name))
    pc = pack_controller(s, 0.01)
    w = np.linspace(0.0, 1.2 * s.w_rated_torque, 2001)
    for pitch in (0.0, math.radians(0.5), math.radians(5.0)):
        k = np.array([K.torque_law(pc, wi, pitch) for wi in w])
        np.testing.assert_allclose(k, torque_law(s, w, pitch), rtol=1e-12, atol=1e-9)


def test_baseline_torque_regions(nrel):
    s = controller_settings(nrel)
    tq = lambda rpm, pitch=0.0: float(torque_law(s, rpm * RPM, pitch))  # noqa: E731
    assert tq(600.0) == 0.0                                   # region 1, below cut-in 670 rpm
    assert 0.0 < tq(700.0) < tq(860.0)                        # region 1.5 ramp
    assert tq(1000.0) == pytest.approx(0.0255764 * 1000.0**2, rel=1e-6)  # k n^2, N m/rpm^2
    assert tq(1170.0) == pytest.approx(5296610.0 / (1170 * RPM), rel=1e-6)   # constant power
    assert tq(1100.0, math.radians(2.0)) == pytest.approx(5296610.0 / (1100 * RPM))  # pitched
    assert tq(1000.0, math.radians(2.0)) == pytest.approx(47402.91, rel=1e-6)  # VS_MaxTq


def test_windpact_torque_is_servodyn_simple_vs(windpact):
    s = controller_settings(windpact)
    tq = lambda rpm: float(torque_law(s, rpm * RPM))  # noqa: E731
    assert tq(1500.0) == pytest.approx(0.002585 * 1500.0**2, rel=1e-9)
    n_rated = 20.463 * 87.965  # the pitch set point on the HSS
    assert tq(n_rated + 0.01) == pytest.approx(8376.58)
    assert tq(2000.0) == pytest.approx(8376.58)               # constant torque above rated
    # essentially no slip: the law is continuous across the rated speed
    assert abs(tq(n_rated - 0.01) - tq(n_rated + 0.01)) < 2.0


def _discon_twin(s, speeds_hss, dt, pitch0):
    """Jonkman (2009) baseline pitch law, written from the report (LSS-referred gains)."""
    G = s.gearbox_ratio
    kp, ki = s.kp / G, s.ki / G  # DISCON's PC_KP, PC_KI act on the HSS speed error
    gk0 = np.interp(pitch0, s.gain_schedule_pitch, s.gain_schedule_factor)
    integ = pitch0 / (gk0 * ki)
    wf = speeds_hss[0]
    cmd = pitch0
    pitch = pitch0
    alpha = math.exp(-dt * s.filter_corner)
    out = []
    for w in speeds_hss:
        wf = (1 - alpha) * w + alpha * wf
        gk = np.interp(cmd, s.gain_schedule_pitch, s.gain_schedule_factor)
        err = wf - s.w_reference_lss * G
        integ = min(max(integ + err * dt, s.min_pitch / (gk * ki)), s.max_pitch / (gk * ki))
        c = min(max(gk * (kp * err + ki * integ), s.min_pitch), s.max_pitch)
        c = pitch + min(max(c - pitch, -s.max_pitch_rate * dt), s.max_pitch_rate * dt)
        cmd = min(max(c, s.min_pitch), s.max_pitch)
        pitch = cmd
        out.append(cmd)
    return np.array(out)


def test_baseline_pitch_law_matches_discon_twin(nrel):
    s = controller_settings(nrel, dt=0.01)
    pc = pack_controller(s, 0.01)
    rng = np.random.default_rng(3)
    n = 3000
    w_ref = s.w_reference_lss * s.gearbox_ratio
    speeds = w_ref * (1 + 0.03 * np.sin(np.arange(n) * 0.01 * 0.7) + 0.005 * rng.standard_normal(n))
    pitch0 = math.radians(8.0)
    cs = np.zeros(K.CS_SIZE)
    cs[K.CS_T_LAST] = -0.01
    cs[K.CS_OMEGA_F] = speeds[0]
    cs[K.CS_CMD] = pitch0
    gk = float(K.gain_schedule(pc, pitch0))
    cs[K.CS_INTEG] = pitch0 / (gk * s.ki)
    got = []
    for i in range(n):
        K.controller_step(pc, cs, i * 0.01, speeds[i], speeds[i] / s.gearbox_ratio,
                          cs[K.CS_CMD])
        got.append(cs[K.CS_CMD])
    want = _discon_twin(s, speeds, 0.01, pitch0)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)
    assert np.ptp(want) > math.radians(1.0)  # the sequence exercised the loop


def test_ach_pitch_law_steady_rates(windpact):
    """PitchCntrl_ACH: integral ramp ki GS e, proportional kp GS e, back-calculation windup."""
    s = controller_settings(windpact)
    pc = pack_controller(s, 0.005)
    h = 0.025
    pitch0 = math.radians(12.0)
    gs = float(K.gain_schedule(pc, pitch0))
    assert gs == pytest.approx(0.213 * pitch0**-0.5, rel=2e-3)   # pitch.ipt power law
    cs = np.zeros(K.CS_SIZE)
    cs[K.CS_T_LAST] = -h
    cs[K.CS_INTEG] = pitch0
    cs[K.CS_CMD] = pitch0
    e = 0.5 * RPM  # constant overspeed
    cs[K.CS_OMEGA_F] = s.w_reference_lss + e  # speed filter at rest
    for i in range(400):  # 10 s: the derivative filter (20 ms) has settled
        K.controller_step(pc, cs, i * h, 0.0, s.w_reference_lss + e, pitch0)
    t_end = 399 * h + h
    expect = pitch0 + s.ki * gs * e * t_end + s.kp * gs * e
    assert cs[K.CS_CMD] == pytest.approx(expect, rel=1e-6)
    # pinned below fine pitch: the integrator is pulled back, the demand stays at the limit
    for i in range(400, 2400):
        K.controller_step(pc, cs, i * h, 0.0, s.w_reference_lss - 2.0 * RPM, pitch0)
    assert cs[K.CS_CMD] == pytest.approx(s.min_pitch)
    # back calculation: ki u1 = aw GS * excess at equilibrium
    excess = cs[K.CS_AWIND]
    assert excess == pytest.approx(s.ki * (-2.0 * RPM) / pc.aw_gain, rel=1e-3)


def test_pack_controller_period_on_the_grid(nrel):
    from towerwind.sim.controller import effective_period

    # a controller period between two simulation steps rounds up to whole steps
    assert effective_period(controller_settings(nrel, dt=0.0125), 0.01) == pytest.approx(0.02)
    assert effective_period(controller_settings(nrel, dt=0.001), 0.01) == pytest.approx(0.01)
    assert effective_period(controller_settings(nrel), 0.01) == pytest.approx(
        nrel.controller.dt)
