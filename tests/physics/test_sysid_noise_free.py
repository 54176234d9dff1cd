"""Identification of noise-free simulated records (no sensor noise added).

Reference: OpenFAST's parked first fore-aft tower mode of the NREL 5 MW, 0.3244 Hz
(shared/data/openfast/README.md). The thrust-input model shows the structural mode
(the aerodynamic damping force is inside RtAeroFxh), so it must land near it. With
noise-free outputs the Gram route of the PBSID used to collapse to a rank-1 projection
(first fore-aft mode found at 0.15 Hz, order depending on the BLAS thread count, unstable
models at the CLI's decimate=2); such records are now refitted with a noise floor.
"""

from __future__ import annotations

import warnings

import pytest
from threadpoolctl import threadpool_limits

from towerwind.sim import PitchPerturbation, simulate
from towerwind.sysid import IdentificationWarning, identify_tower
from towerwind.turbine import load_turbine
from towerwind.wind import generate_field

OPENFAST_FA1_HZ = 0.3244


@pytest.fixture(scope="module")
def record():
    t = load_turbine("nrel-5mw")
    field = generate_field(mean_wind_speed=14.0, hub_height=t.rotor.hub_height,
                           grid_width=140.0, duration=320.0, dt=0.05, ny=9,
                           turbulence_intensity=0.12, seed=14)
    return simulate(t, field, duration=300.0,
                    pitch_perturbation=PitchPerturbation(0.5, 0.2, seed=3))


def _fa1(model):
    return max(model.modes(), key=lambda d: d["participation"])


@pytest.mark.parametrize(("threads", "decimate"), [(1, 1), (2, 1), (1, 2), (2, 2)])
def test_noise_free_record_finds_the_fore_aft_mode(record, threads, decimate):
    # decimate=2 is the CLI's default: before the noise floor it gave an unstable model
    # (pole 1.009) on this record, and `towerwind identify` refused it
    with threadpool_limits(threads), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = identify_tower(record, output="TTDspFA", decimate=decimate, turbine="nrel-5mw")
    assert m.is_stable()
    assert _fa1(m)["frequency_hz"] == pytest.approx(OPENFAST_FA1_HZ, rel=0.05)
    assert 0.005 < _fa1(m)["damping_ratio"] < 0.1
    assert m.meta["settings"]["noise_floor"] > 0
    assert any(issubclass(w.category, IdentificationWarning) and "noise-free" in str(w.message)
               for w in caught)


def test_gram_route_kept_on_noisy_data(record):
    # 1 mm of sensor noise (the estimation protocol) is enough for the Gram route
    import numpy as np

    noisy = record.copy()
    rng = np.random.default_rng(0)
    noisy["TTDspFA"] = noisy["TTDspFA"] + rng.normal(0.0, 1e-3, noisy.sizes["time"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        m = identify_tower(noisy, output="TTDspFA", decimate=1, turbine="nrel-5mw")
    assert m.meta["settings"]["factorization"] == "gram"
    assert m.meta["settings"]["noise_floor"] == 0
    assert _fa1(m)["frequency_hz"] == pytest.approx(OPENFAST_FA1_HZ, rel=0.05)
