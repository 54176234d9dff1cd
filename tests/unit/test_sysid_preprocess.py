"""Preprocessing and order selection helpers of towerwind.sysid."""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.exceptions import InputDataError
from towerwind.sysid import (
    decimate_signals,
    order_from_singular_values,
    remove_trend,
    resample_to,
    split_train_validation,
)


def test_remove_trend_kinds():
    t = np.arange(100.0)
    x = np.column_stack([3.0 + 0.5 * t, np.sin(t)])
    d, off, slope = remove_trend(x, "linear")
    np.testing.assert_allclose(d[:, 0], 0.0, atol=1e-10)
    np.testing.assert_allclose(slope[0], 0.5)
    np.testing.assert_allclose(off, x.mean(axis=0))
    d, off, _ = remove_trend(x, "mean")
    np.testing.assert_allclose(d.mean(axis=0), 0.0, atol=1e-12)
    d, off, _ = remove_trend(x, "none")
    np.testing.assert_array_equal(d, x)
    np.testing.assert_array_equal(off, 0.0)


def test_decimation_is_anti_aliased():
    dt = 0.01
    t = np.arange(20000) * dt
    low = np.sin(2 * np.pi * 0.4 * t)          # kept
    high = np.sin(2 * np.pi * 13.0 * t)        # above the new Nyquist (10 Hz): removed
    x = np.column_stack([low + high + 5.0])
    y = decimate_signals(x, 5)
    ref = low[::5] + 5.0
    inner = slice(50, -50)
    assert np.max(np.abs(y[inner, 0] - ref[inner])) < 0.01
    # plain subsampling would alias 13 Hz to 7 Hz with full amplitude
    assert np.max(np.abs(x[::5, 0][inner] - ref[inner])) > 0.5


def test_resample_to_model_dt():
    x = np.arange(100.0)
    assert resample_to(x, 0.01, 0.02).shape == (50,)
    with pytest.raises(InputDataError, match="not an integer multiple"):
        resample_to(x, 0.01, 0.015)


def test_split_train_validation():
    u = np.arange(100)
    (ut, yt), (uv, yv) = split_train_validation(u, u * 2, 0.8)
    assert ut.size == 80 and uv.size == 20 and yv[0] == 160
    with pytest.raises(InputDataError):
        split_train_validation(u, u, 1.5)


def test_order_rule_gap_floor_and_even():
    s = np.array([1.0, 0.9, 0.02, 0.015, 1e-4, 1e-4, 9e-5, 8e-5, 8e-5, 7e-5, 7e-5, 6e-5])
    r = order_from_singular_values(s)
    assert r["n_gap"] == 4 and r["n_floor"] == 4 and r["candidates"] == [4]
    # a weaker second mode well above the floor: the gap rule picks 2, candidates reach 4
    s2 = s.copy()
    s2[2:4] = [3e-3, 2.5e-3]
    r2 = order_from_singular_values(s2)
    assert r2["n_gap"] == 2 and r2["candidates"] == [2, 4]
    # odd orders allowed
    s3 = np.array([1.0, 0.5, 0.3, 1e-4, 1e-4, 1e-4, 1e-4, 1e-4])
    assert order_from_singular_values(s3, even=False)["n_gap"] == 3
    assert order_from_singular_values(np.full(10, 1e-3))["no_signal"]
