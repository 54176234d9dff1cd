"""DynamicCorrection: kernel vs NumPy twin, fit recovery, zero static gain, bad input."""

from __future__ import annotations

import time

import numpy as np
import pytest

from towerwind.estimate import _kernels as kn
from towerwind.estimate.correction import DynamicCorrection
from towerwind.exceptions import ConfigurationError, InputDataError


def _twin(base, X, lags, coef):
    """NumPy twin: base + r_k sum_ij c_ij (x_i[k] - x_i[k - L_j]), past before 0 = x_i[0],
    faded in over the history, r_k = min(1, (k + 1) / (max L + 1))."""
    T, m = X.shape
    corr = np.zeros(T)
    for i in range(m):
        for j, L in enumerate(lags):
            past = np.concatenate([np.full(L, X[0, i]), X[:T - L, i]])
            corr += coef[i, j] * (X[:, i] - past)
    return np.array(base, float) + np.minimum(1.0, np.arange(1, T + 1) / (max(lags) + 1)) * corr


def _signals(T=4000, m=3, seed=0):
    rng = np.random.default_rng(seed)
    X = np.cumsum(rng.normal(size=(T, m)), axis=0) * 0.1
    base = 10.0 + rng.normal(size=T)
    return base, X


def test_kernel_matches_numpy_twin_and_step_matches_predict():
    base, X = _signals()
    dc = DynamicCorrection(lags_s=(0.01, 0.05, 0.3), inputs=("a", "b", "c"))
    rng = np.random.default_rng(1)
    truth = base + rng.normal(size=base.size)
    dc.fit(base, X, truth, 0.01)
    ref = _twin(base, X, dc.lags_, dc.coef_)
    np.testing.assert_allclose(dc.predict(base, X), ref, rtol=0, atol=1e-12)
    dc.reset()
    online = np.array([dc.step(base[k], X[k]) for k in range(200)])
    np.testing.assert_allclose(online, ref[:200], rtol=0, atol=1e-12)


def test_fit_recovers_known_coefficients():
    base, X = _signals(T=20000)
    lags = np.array([2, 7, 30])
    c_true = np.array([[0.5, -0.2, 0.1], [0.0, 0.3, -0.4], [1.0, 0.0, 0.2]])
    truth = _twin(base, X, lags, c_true)
    dc = DynamicCorrection(lags_s=tuple(lags * 0.01), inputs=("a", "b", "c"), ridge=0.0)
    dc.fit(base, X, truth, 0.01)
    np.testing.assert_allclose(dc.coef_, c_true, atol=1e-8)
    assert dc.fit_rmse_["after"] < 1e-8 < dc.fit_rmse_["before"]


def test_constant_inputs_leave_the_estimate_unchanged():
    # zero static gain: the correction never moves the mean of the estimate
    base, X = _signals()
    dc = DynamicCorrection(inputs=("a", "b", "c")).fit(base, X, base + X[:, 0], 0.01)
    Xc = np.tile([3.0, -1.0, 0.2], (500, 1))
    b = np.full(500, 12.5)
    np.testing.assert_allclose(dc.predict(b, Xc), b, atol=1e-12)


def test_round_trip_and_refusals():
    base, X = _signals()
    dc = DynamicCorrection(inputs=("a", "b", "c")).fit(base, X, base + X[:, 1], 0.01)
    dc2 = DynamicCorrection.from_dict(dc.to_dict())
    np.testing.assert_allclose(dc2.predict(base, X), dc.predict(base, X), atol=1e-12)
    with pytest.raises(ConfigurationError, match="sample time"):
        dc.check_dt(0.005, source="rec.outb")
    with pytest.raises(ConfigurationError, match="not fitted"):
        DynamicCorrection().predict(base, X)
    with pytest.raises(ConfigurationError, match="lags_s"):
        DynamicCorrection(lags_s=(0.0, 0.1), inputs=("a", "b", "c")).fit(base, X, base, 0.01)
    with pytest.raises(ConfigurationError, match="shorter than one sample"):
        DynamicCorrection(lags_s=(0.001,), inputs=("a", "b", "c")).fit(base, X, base, 0.01)
    with pytest.raises(InputDataError, match="inputs"):
        DynamicCorrection(inputs=("a", "b")).fit(base, X, base, 0.01)
    with pytest.raises(InputDataError, match="truth has"):
        DynamicCorrection(inputs=("a", "b", "c")).fit(base, X, base[:-1], 0.01)
    with pytest.raises(InputDataError, match="usable samples"):
        DynamicCorrection(inputs=("a", "b", "c")).fit(base[:50], X[:50], base[:50], 0.01)
    with pytest.raises(InputDataError, match="coef shape"):
        DynamicCorrection.from_dict({**dc.to_dict(), "coef": [[1.0]]})
    with pytest.raises(TypeError, match="unrecognized"):
        DynamicCorrection(lag=1)


def test_online_step_is_faster_than_a_numpy_reference():
    base, X = _signals(T=3000)
    dc = DynamicCorrection(inputs=("a", "b", "c")).fit(base, X, base + X[:, 2], 0.01)
    dc.reset()
    dc.step(base[0], X[0])  # compile / warm
    n = 2000
    t0 = time.perf_counter()
    for k in range(n):
        dc.step(base[k], X[k])
    t_step = (time.perf_counter() - t0) / n
    # NumPy reference of the same per-sample work: a ring buffer and a dot product
    ring = np.zeros((3, dc.lags_.max() + 1))
    t0 = time.perf_counter()
    for k in range(n):
        ring = np.roll(ring, 1, axis=1)
        ring[:, 0] = X[k]
        _ = base[k] + np.sum(dc.coef_ * (ring[:, :1] - ring[:, dc.lags_]))
    t_ref = (time.perf_counter() - t0) / n
    assert t_step < t_ref, (t_step, t_ref)
    # the run kernel allocates nothing per sample: same result in place
    out = np.empty(base.size)
    kn.correction_run(dc._const, np.zeros(dc._nwork), base, np.ascontiguousarray(X), out)
    np.testing.assert_allclose(out, dc.predict(base, X), atol=1e-12)


def test_modal_tower_identification_recovers_a_known_mode():
    import xarray as xr

    from towerwind.estimate.tower import _modal_matrices, identify_modal_tower

    dt, T = 0.01, 60000
    rng = np.random.default_rng(3)
    F = 4e5 + np.convolve(rng.normal(size=T), np.ones(30) / 30, mode="same") * 3e5
    Ad, Bd = _modal_matrices(0.34, 0.06, dt)
    x = np.zeros(2)
    q = np.empty(T)
    for k in range(T):  # NumPy twin of the 2-state model
        q[k] = x[0]
        x = Ad @ x + Bd[:, 0] * (F[k] - 4e5)
    y = 0.25 + 6e-7 * q
    ds = xr.Dataset({"RtAeroFxh": ("time", F, {"units": "N"}),
                     "TTDspFA": ("time", y, {"units": "m"})},
                    coords={"time": np.arange(T) * dt})
    m = identify_modal_tower(ds, t_min=10.0)
    assert m.meta["frequency_hz"] == pytest.approx(0.34, rel=2e-3)
    assert m.meta["damping_ratio"] == pytest.approx(0.06, rel=2e-2)
    assert m.meta["gain_m_per_N"] == pytest.approx(6e-7, rel=1e-2)
    assert m.meta["vaf_percent"] > 99.0
    with pytest.raises(InputDataError, match="YawBrTAxp"):
        identify_modal_tower(ds, output="YawBrTAxp")


def test_pitch_activity_separates_a_random_binary_perturbation_from_control():
    # +-0.5 deg random binary signal, 0.2 s clock: about 62 % of its variance lies above
    # 1 Hz (sinc^2 spectrum), so an ideal high-pass gives 0.5 * sqrt(0.62) = 0.39 deg rms
    from towerwind.estimate.correction import pitch_activity_deg

    dt = 0.01
    rng = np.random.default_rng(3)
    t = np.arange(60000) * dt
    prbs = 0.5 * np.repeat(rng.choice([-1.0, 1.0], t.size // 20), 20)
    control = 3.0 * np.sin(2 * np.pi * 0.1 * t) + 1.0 * np.sin(2 * np.pi * 0.3 * t)
    a_prbs = pitch_activity_deg(np.radians(control + prbs), dt)
    a_ctrl = pitch_activity_deg(np.radians(control), dt)
    assert 0.33 < a_prbs < 0.45, a_prbs
    assert a_ctrl < 0.01, a_ctrl
    assert np.isnan(pitch_activity_deg(np.radians(control[:10]), dt))


def _pitch_case(T=60000, dt=0.01, seed=5):
    """Wind-like estimate, rotor speed and a controller pitch that follows the wind."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) * dt
    wind = 14 + np.cumsum(rng.normal(size=T)) * 0.01
    wind -= np.convolve(wind - 14, np.ones(3000) / 3000, mode="same")
    pitch = np.radians(8 + 2.0 * (wind - 14))
    om = 1.27 + 0.01 * (wind - 14) + np.cumsum(rng.normal(size=T)) * 1e-4
    return t, wind, om, pitch


def test_pitch_free_set_and_the_online_switch():
    """Fitted on normal operation, the pitch terms stand in for the wind; a random binary
    pitch perturbation switches to the pitch-free set fitted on the same record, with
    hysteresis, and back when it stops. Online step and whole-record predict agree."""
    from towerwind.estimate.correction import PITCH_ACTIVITY_MIN_DEG, pitch_activity_deg

    dt = 0.01
    t, wind, om, pitch = _pitch_case()
    base = wind - 0.3 * np.gradient(wind, dt)  # a lagging estimate
    X = np.column_stack([base, om, pitch])
    dc = DynamicCorrection().fit(base, X, wind, dt)
    ref = pitch_activity_deg(pitch, dt)
    assert dc.pitch_activity_deg_ == pytest.approx(ref)
    assert dc.switch_threshold_deg() == pytest.approx(max(5 * ref, PITCH_ACTIVITY_MIN_DEG))
    # the pitch-free set: least squares without the pitch columns
    lags = dc.lags_
    Z = DynamicCorrection.increments(X, lags)
    keep = np.ones(Z.shape[1], bool)
    keep[2 * lags.size:] = False
    Zs = Z[:, keep]
    G = Zs.T @ Zs
    G += dc.ridge * np.trace(G) / G.shape[0] * np.eye(G.shape[0])  # the documented ridge
    c = np.linalg.solve(G, Zs.T @ (wind - base))
    np.testing.assert_allclose(dc.coef_without_pitch_[:2].ravel(), c, rtol=1e-6, atol=1e-9)
    assert np.all(dc.coef_without_pitch_[2] == 0.0)
    # a record: normal 0-200 s, +-0.5 deg random binary perturbation 200-400 s, normal again
    rng = np.random.default_rng(9)
    prbs = 0.5 * np.repeat(rng.choice([-1.0, 1.0], t.size // 20), 20)
    on = (t >= 200) & (t < 400)
    Xp = X.copy()
    Xp[on, 2] += np.radians(prbs[on])
    out = dc.predict(base, Xp)
    full = _twin(base, Xp, lags, dc.coef_)
    free = _twin(base, Xp, lags, dc.coef_without_pitch_)
    np.testing.assert_allclose(out[t < 200], full[t < 200], atol=1e-12)
    late = (t > 260) & (t < 400)  # the running activity (20 s) has risen past the threshold
    np.testing.assert_allclose(out[late], free[late], atol=1e-12)
    back = t > 480  # and has decayed below half of it
    np.testing.assert_allclose(out[back], full[back], atol=1e-12)
    dc.reset()
    online = np.array([dc.step(base[k], Xp[k]) for k in range(t.size)])
    np.testing.assert_allclose(online, out, atol=1e-12)
    # a record starting with a pitch dropout: the activity filter starts on the first
    # finite sample (no start-up transient, so no switch on normal operation)
    Xn = X.copy()
    Xn[:50, 2] = np.nan
    plain = DynamicCorrection.from_dict({**dc.to_dict(), "coef_without_pitch": None})
    np.testing.assert_allclose(dc.predict(base, Xn), plain.predict(base, Xn), atol=1e-12)
    # the pitch-free set survives the model file
    d = DynamicCorrection.from_dict(dc.to_dict())
    np.testing.assert_allclose(d.predict(base, Xp), out, atol=1e-12)
    bad = dc.to_dict()
    bad["coef_without_pitch"] = [[0.0]]
    with pytest.raises(InputDataError, match="coef_without_pitch"):
        DynamicCorrection.from_dict(bad)


def test_no_switch_without_a_pitch_input():
    base, X = _signals()
    dc = DynamicCorrection(inputs=("a", "b", "c")).fit(base, X, base + X[:, 0], 0.01)
    assert dc.coef_without_pitch_ is None and dc.switch_threshold_deg() is None
    np.testing.assert_allclose(dc.predict(base, X), _twin(base, X, dc.lags_, dc.coef_),
                               atol=1e-12)
