"""The fused estimator below rated wind (region 2, pitch at fine): the operating branch.

At a given rotor speed and pitch the aerodynamic torque and thrust take the same values
again deep in stall at a much higher wind. An estimator started at the rated wind on a
record at 8 m/s used to be carried there by its first innovations (the wind estimate
settled at 35 m/s for a true 8 m/s). References: the simulator's own rotor-averaged wind
(the wind that produced the record) and the BEM steady torque balance.
"""

from __future__ import annotations

import numpy as np
import pytest

from towerwind.estimate import AeroSurface
from towerwind.estimate._kernels import STALL_MARGIN
from towerwind.estimate.fused import FusedEstimator
from towerwind.estimate.pipeline import estimate_record, score
from towerwind.io import channel_si, read_record
from towerwind.sim import simulate
from towerwind.sysid import identify_tower
from towerwind.turbine import load_turbine
from towerwind.wind import generate_field

pytestmark = pytest.mark.openfast


def _field(t, U, seed):
    return generate_field(mean_wind_speed=U, hub_height=t.rotor.hub_height,
                          grid_width=140.0, duration=320.0, dt=0.05, ny=9,
                          turbulence_intensity=0.12, seed=seed)


@pytest.fixture(scope="module")
def setup(openfast_dir):
    t = load_turbine("nrel-5mw")
    surf = AeroSurface.from_turbine(t)
    ds = simulate(t, _field(t, 8.0, 8), duration=300.0)
    # the tower model is identified on a different record, as the docs say: OpenFAST's
    # pitch-perturbed record above rated
    case = "NREL5MW_U14_PRBS_s1403"
    ident = read_record(openfast_dir / case / f"{case}.outb")
    model = identify_tower(ident, output="TTDspFA", decimate=1, turbine="nrel-5mw")
    return t, surf, ds, model


def test_stall_tsr_is_the_torque_maximum():
    surf = AeroSurface.from_turbine("nrel-5mw")
    lam = np.linspace(surf.tsr[0], surf.tsr[-1], 4001)
    for b in (0.0, 6.0, 15.0, 25.0):
        cq = surf.torque_coefficient(lam, np.full_like(lam, b))
        assert surf.stall_tsr(b) == pytest.approx(lam[np.argmax(cq)], abs=0.01)
    # pitching to feather moves the torque peak to lower tip-speed ratios
    assert surf.stall_tsr(0.0) > surf.stall_tsr(10.0) > surf.stall_tsr(20.0)


@pytest.mark.parametrize("U", [7.0, 9.0, 14.0, 20.0])
def test_steady_wind_inverts_the_bem_torque_balance(setup, U):
    t, surf, ds, model = setup
    fe = FusedEstimator(model, t, surface=surf).fit()
    om = 9.5 * np.pi / 30 if U < 11 else 12.1 * np.pi / 30
    pitch_deg = 0.0 if U < 11 else 2.0 * (U - 11.0)
    Qa = float(surf.torque(U, om, pitch_deg, air_density=t.air_density))
    dtr = t.drivetrain
    qgen = Qa * dtr.gearbox_efficiency / dtr.gearbox_ratio  # steady: N Q_g / eta = Q_a
    assert fe.steady_wind(om, np.radians(pitch_deg), qgen) == pytest.approx(U, rel=2e-3)
    assert fe.steady_wind(om, np.radians(pitch_deg), 0.0) is None


def test_fused_stays_on_the_operating_branch_below_rated(setup):
    t, surf, ds, model = setup
    est = estimate_record(ds, turbine=t, model=model, methods=("fused",), surface=surf,
                          seed=0)
    res = score(est, ds, t_min=60.0)
    sc = res["fused"]
    assert abs(sc["wind_bias_mps"]) < 0.3, sc
    assert sc["wind_rmse_mps"] < 0.4, sc
    assert sc["wind_rmse_mps"] < 0.6 * res["hub_anemometer"]["wind_rmse_mps"]
    # the online step after a plain reset() (rated-wind start) finds the branch too
    fe = FusedEstimator(model, t, surface=surf).fit()
    fe.reset()
    y = ds["TTDspFA"].values
    rpm = ds["RotSpeed"].values
    pit = ds["BldPitch1"].values
    qg = channel_si(ds, "GenTq")
    U = np.array([fe.step(float(y[k]), float(rpm[k]), float(pit[k]), float(qg[k]))
                  for k in range(3000)])
    truth = ds["RtVAvgxh"].values[:3000]
    assert np.max(np.abs(U[500:] - truth[500:])) < 1.5


def test_wind_is_clamped_to_the_operating_branch(setup):
    # a wildly wrong start (40 m/s at 9.5 rpm, pitch 0: lambda = 1.6, deep stall) is
    # pulled back to lambda >= STALL_MARGIN * stall_tsr on the first step
    t, surf, ds, model = setup
    fe = FusedEstimator(model, t, surface=surf).fit()
    om = 9.5 * np.pi / 30
    fe.reset(rotor_speed=om, wind=40.0, pitch=0.0)
    fe.step(0.2, 9.5, 0.0, 2.0e4)
    U = fe._work[fe.model_.n_states + 1]
    lam = om * t.rotor.tip_radius / U
    assert lam >= STALL_MARGIN * surf.stall_tsr(0.0) * (1 - 1e-3)
    assert U < 40.0

