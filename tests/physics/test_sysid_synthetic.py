"""Identification against analytic truth: modal towers, random systems, closed loop, MIMO."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from towerwind.sysid import fit_one_mode_oe, identify_n4sid, identify_pbsid
from towerwind.sysid._kernels import simulate_state_space
from towerwind.sysid.synthetic import modal_tower, two_mode_tower_data


@pytest.fixture(autouse=True)
def _one_blas_thread():
    # small dense problems: threaded BLAS only thrashes on the shared 2-core machines
    with threadpool_limits(1):
        yield


@pytest.mark.parametrize("n_samples", [10_000, 100_000])
@pytest.mark.parametrize("identify", [identify_n4sid, identify_pbsid])
def test_two_mode_tower_recovered(n_samples, identify):
    u, y, truth = two_mode_tower_data(n_samples, seed=11)
    model = identify(u, y, truth["dt"])
    assert model.order == 4
    md = model.modes()
    assert len(md) == 2
    for d, fn, zeta in zip(md, truth["frequency_hz"], truth["damping_ratio"], strict=True):
        assert d["frequency_hz"] == pytest.approx(fn, rel=0.005)
        assert d["damping_ratio"] == pytest.approx(zeta, rel=0.10)
    a, b, c, _ = (truth[k] for k in "ABCD")
    dc_true = (c @ np.linalg.solve(np.eye(4) - a, b))[0, 0]
    assert model.dc_gain()[0, 0] == pytest.approx(dc_true, rel=0.02)
    assert model.vaf(u, y) > 99.9  # 1 % noise -> 99.99 % at best


def test_gram_and_qr_factorizations_agree():
    u, y, _ = two_mode_tower_data(10_000, seed=2)
    mg = identify_n4sid(u, y, 0.01, order=4, horizon=130)
    mq = identify_n4sid(u, y, 0.01, order=4, horizon=130, factorization="qr")
    fg = [d["frequency_hz"] for d in mg.modes()]
    fq = [d["frequency_hz"] for d in mq.modes()]
    np.testing.assert_allclose(fg, fq, rtol=1e-6)
    np.testing.assert_allclose(mg.meta["singular_values"][:6], mq.meta["singular_values"][:6],
                               rtol=1e-6)


@st.composite
def stable_systems(draw):
    n_pairs = draw(st.integers(1, 2))
    blocks, b, c = [], [], []
    for _ in range(n_pairs):
        r = draw(st.floats(0.5, 0.95))
        th = draw(st.floats(0.2, 2.6))
        blocks.append(r * np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]]))
        b += [draw(st.floats(0.5, 2.0)), draw(st.floats(-2.0, 2.0))]
        c += [draw(st.sampled_from([-1.0, 1.0])) * draw(st.floats(0.5, 2.0)), 0.0]
    n = 2 * n_pairs
    a = np.zeros((n, n))
    for i, blk in enumerate(blocks):
        a[2 * i:2 * i + 2, 2 * i:2 * i + 2] = blk
    d = draw(st.floats(-1.0, 1.0))
    return a, np.array(b)[:, None], np.array(c)[None, :], np.array([[d]])


@settings(max_examples=8, deadline=None)
@given(stable_systems(), st.integers(0, 2**31 - 1))
def test_noise_free_identification_recovers_transfer_function(system, seed):
    a, b, c, d = system
    n = a.shape[0]
    u = np.random.default_rng(seed).standard_normal(3000)
    y = simulate_state_space(a, b, c, d, u[:, None], np.zeros(n))[0][:, 0]
    # no mean removal: with a start-up transient the means are not exactly related by G(1)
    model = identify_n4sid(u, y, 1.0, order=n, horizon=12, factorization="qr", refine="none",
                           detrend="none")
    f = np.linspace(0.01, 0.49, 25)
    z = np.exp(2j * np.pi * f)
    ref = np.array([(c @ np.linalg.solve(zi * np.eye(n) - a, b) + d)[0, 0] for zi in z])
    got = model.frequency_response(f)[:, 0, 0]
    assert np.max(np.abs(got - ref)) < 1e-6 * np.max(np.abs(ref))


def _closed_loop(n_samples, seed, dt=0.05, fn=0.35, zeta_s=0.01, zeta_cl=0.08, gain=1e-6,
                 disturbance=2.0):
    """SDOF tower whose thrust includes aerodynamic damping: u = F_wind - c_a * velocity.

    Structural truth zeta_s; the loop (c_a) raises the damping to zeta_cl. An unmeasured
    force d (tilt moments, gravity...) drives the same structure, so the noise re-enters
    the input through the velocity feedback: the identification data are closed loop.
    """
    rng = np.random.default_rng(seed)
    a, b, c, _ = modal_tower([fn], [zeta_s], [gain], dt)
    w = 2 * np.pi * fn
    c_a = 2 * w * (zeta_cl - zeta_s) / (w * w * gain)
    from scipy.signal import lfilter

    f_wind = lfilter([0.2], [1.0, -0.8], rng.standard_normal(n_samples))
    f_wind *= 1e5 / f_wind.std()
    dist = disturbance * 1e5 * rng.standard_normal(n_samples)
    x = np.zeros(2)
    u = np.empty(n_samples)
    y = np.empty(n_samples)
    for k in range(n_samples):
        u[k] = f_wind[k] - c_a * x[1]
        y[k] = x[0]
        x = a @ x + b[:, 0] * (u[k] + dist[k])
    return u, y + 1e-3 * y.std() * rng.standard_normal(n_samples), (fn, zeta_s, zeta_cl)


@pytest.mark.parametrize("seed", [0, 1])
def test_closed_loop_bias_and_pbsid_remedy(seed):
    u, y, (fn, zeta_s, zeta_cl) = _closed_loop(100_000, seed)
    z_n4 = identify_n4sid(u, y, 0.05, order=2, feedthrough=False).modes()[0]["damping_ratio"]
    m_pb = identify_pbsid(u, y, 0.05, order=2, feedthrough=False)
    z_pb = m_pb.modes()[0]["damping_ratio"]
    z_oe = fit_one_mode_oe(u, y, 0.05).meta["physical"]["damping_ratio"]
    # open-loop methods are biased (OE towards the closed-loop damping), PBSID is not
    assert abs(z_pb - zeta_s) < 0.2 * zeta_s
    assert abs(z_pb - zeta_s) < 0.5 * abs(z_n4 - zeta_s)
    assert z_oe > 2 * zeta_s
    assert m_pb.modes()[0]["frequency_hz"] == pytest.approx(fn, rel=0.005)


def test_one_mode_baseline_recovers_open_loop_truth():
    rng = np.random.default_rng(5)
    a, b, c, d = modal_tower([0.4], [0.03], [2e-7], 0.05)
    u = 4e5 + 5e4 * rng.standard_normal(12_000)
    y = simulate_state_space(a, b, c, d, u[:, None], np.linalg.solve(np.eye(2) - a, b[:, 0]
                                                                        * 4e5))[0][:, 0]
    y += 0.01 * y.std() * rng.standard_normal(y.size)
    m = fit_one_mode_oe(u, y, 0.05)
    assert m.meta["physical"]["frequency_hz"] == pytest.approx(0.4, rel=0.002)
    assert m.meta["physical"]["damping_ratio"] == pytest.approx(0.03, rel=0.05)
    assert m.meta["physical"]["stiffness"] == pytest.approx(1 / 2e-7, rel=0.02)


def test_mimo_shapes_and_response():
    rng = np.random.default_rng(8)
    dt = 0.05
    a1, b1, c1, _ = modal_tower([0.4, 1.3], [0.03, 0.05], [1.0, 0.3], dt)
    b = np.column_stack([b1[:, 0], b1[:, 0] * np.array([1.0, 0.5, -1.0, 0.2])])
    c = np.vstack([c1, [[0.5, 0.0, 1.0, 0.3]]])
    d = np.zeros((2, 2))
    u = rng.standard_normal((20_000, 2))
    y = simulate_state_space(a1, b, c, d, u, np.zeros(4))[0]
    y += 0.01 * y.std(axis=0) * rng.standard_normal(y.shape)
    for identify in (identify_n4sid, identify_pbsid):
        m = identify(u, y, dt, order=4, horizon=20, input_names=["F1", "F2"],
                     output_names=["x1", "x2"])
        assert m.B.shape == (4, 2) and m.C.shape == (2, 4) and m.K.shape == (4, 2)
        assert m.innovation_cov.shape == (2, 2)
        f = np.array([0.05, 0.4, 1.3])
        z = np.exp(2j * np.pi * f * dt)
        ref = np.array([c @ np.linalg.solve(zi * np.eye(4) - a1, b) for zi in z])
        got = m.frequency_response(f)
        assert np.max(np.abs(got - ref)) < 0.03 * np.max(np.abs(ref))
        assert m.simulate(u).shape == (20_000, 2)
