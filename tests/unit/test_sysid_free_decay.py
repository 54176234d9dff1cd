"""fit_free_decay recovers an analytic damped oscillation."""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.sysid.modal import fit_free_decay


def test_analytic_decay():
    fn, zeta = 0.4007, 0.0132
    t = np.arange(0, 60, 0.01)
    w = 2 * np.pi * fn
    x = 0.1 + 0.3 * np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta**2) * t + 0.7)
    x += np.random.default_rng(0).normal(0, 1e-4, t.size)
    f, z = fit_free_decay(t + 5.0, x, 0.38)
    assert f == pytest.approx(fn, rel=1e-4)
    assert z == pytest.approx(zeta, rel=1e-2)
