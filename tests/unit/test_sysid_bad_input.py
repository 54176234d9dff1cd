"""Identification on bad data: clear errors and warnings, never silent nonsense."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from towerwind.exceptions import InputDataError, ModelError
from towerwind.sysid import IdentificationWarning, identify_n4sid, identify_pbsid
from towerwind.sysid.synthetic import two_mode_tower_data

METHODS = [identify_n4sid, identify_pbsid]


@pytest.fixture(autouse=True)
def _one_blas_thread():
    # small dense problems: threaded BLAS only thrashes on the shared 2-core machines
    with threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def data():
    u, y, _ = two_mode_tower_data(6000, dt=0.05, seed=3)
    return u, y


@pytest.mark.parametrize("identify", METHODS)
def test_constant_input_is_not_persistently_exciting(identify, data):
    _, y = data
    with pytest.raises(InputDataError, match="not persistently exciting.*rank 0"):
        identify(np.full_like(y, 4e5), y, 0.05, horizon=10)


@pytest.mark.parametrize("identify", METHODS)
def test_sine_input_reports_measured_rank(identify, data):
    _, y = data
    t = np.arange(y.size) * 0.05
    u = 4e5 + 1e4 * np.sin(2 * np.pi * 0.4 * t)
    with pytest.raises(InputDataError, match=r"not persistently exciting of order 20: .*rank 2 "
                                             r"of 20"):
        identify(u, y, 0.05, horizon=10)


@pytest.mark.parametrize("identify", METHODS)
def test_nan_and_inf_are_named(identify, data):
    u, y = data
    y2 = y.copy()
    y2[100] = np.nan
    with pytest.raises(InputDataError, match="output y holds 1 NaN/inf.*sample 100"):
        identify(u, y2, 0.05)
    u2 = u.copy()
    u2[7] = np.inf
    with pytest.raises(InputDataError, match="input u holds 1 NaN/inf.*sample 7"):
        identify(u2, y, 0.05)


def test_mismatched_lengths(data):
    u, y = data
    with pytest.raises(InputDataError, match="has 5999 samples.*has 6000"):
        identify_n4sid(u[:-1], y, 0.05, input_names=["RtAeroFxh"], output_names=["TTDspFA"])


def test_constant_output_and_bad_dt(data):
    u, y = data
    with pytest.raises(InputDataError, match="constant"):
        identify_n4sid(u, np.ones_like(y), 0.05)
    with pytest.raises(InputDataError, match="dt must be"):
        identify_n4sid(u, y, -0.05)


@pytest.mark.parametrize("kw, match", [({"decimate": 0}, "decimate must be a positive"),
                                       ({"decimate": 1.5}, "decimate must be a positive"),
                                       ({"order": 0}, "order must be 'auto' or a positive"),
                                       ({"order": -2}, "order must be 'auto' or a positive")])
def test_nonpositive_order_or_decimation_is_refused(data, kw, match):
    u, y = data
    with pytest.raises(InputDataError, match=match):
        identify_n4sid(u, y, 0.05, **kw)


def test_order_above_what_the_data_support(data):
    u, y = data
    with pytest.raises(ModelError, match="order 25 is above what the data support"):
        identify_n4sid(u, y, 0.05, order=25, horizon=10)
    # noise-free data of order 4: the 12th singular value is numerically zero
    u0, y0, _ = two_mode_tower_data(4000, dt=0.05, seed=1, noise_fraction=0.0)
    with pytest.raises(ModelError, match="above what the data support: only"):
        identify_n4sid(u0, y0, 0.05, order=12, horizon=20, factorization="qr")


def test_order_in_the_noise_floor_warns(data):
    u, y = data
    with pytest.warns(IdentificationWarning, match="within .*of the noise floor"):
        identify_n4sid(u, y, 0.05, order=12, horizon=15)


def test_record_too_short_for_horizon(data):
    u, y = data
    with pytest.raises(InputDataError, match="record too short for horizon 400"):
        identify_n4sid(u[:2000], y[:2000], 0.05, horizon=400)


def test_short_horizon_warns(data):
    u, y = data
    with pytest.warns(IdentificationWarning, match="covers only"):
        identify_n4sid(u, y, 0.05, horizon=6, order=4)


def test_unstable_identified_model_warns_with_poles():
    rng = np.random.default_rng(0)
    n_t = 3000
    u = rng.standard_normal(n_t)
    y = np.zeros(n_t)
    for k in range(1, n_t):  # a slowly diverging oscillation, |z| = 1.001
        y[k] = u[k - 1]
    x = np.zeros(2)
    lam = 1.001 * np.exp(1j * 0.2)
    a = np.array([[lam.real, lam.imag], [-lam.imag, lam.real]])
    for k in range(n_t):
        y[k] = x[0]
        x = a @ x + np.array([0.0, 1.0]) * u[k]
    with pytest.warns(IdentificationWarning, match=r"unstable: poles .*\|z\|=1\.00"):
        m = identify_n4sid(u, y, 0.1, order=2, horizon=10)
    assert not m.is_stable()


def test_unknown_keyword_and_bad_options(data):
    u, y = data
    with pytest.raises(TypeError):
        identify_n4sid(u, y, 0.05, horizen=10)
    with pytest.raises(InputDataError, match="weighting"):
        identify_n4sid(u, y, 0.05, weighting="fancy")
    with pytest.raises(InputDataError, match="refine"):
        identify_pbsid(u, y, 0.05, refine="more")
    with pytest.raises(InputDataError, match="order must be"):
        identify_n4sid(u, y, 0.05, order="best")
    with pytest.raises(InputDataError, match="detrend"):
        identify_n4sid(u, y, 0.05, detrend="quadratic")


def test_clean_run_gives_no_warning(data):
    u, y = data
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        identify_pbsid(u, y, 0.05, feedthrough=False)
