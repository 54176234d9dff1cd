"""ROSCO DISCON.IN entries as a towerwind Controller (towerwind.turbine.rosco).

The numbers are those of the NREL 2.8-127 DISCON.IN shipped with ROSCO 2.10 (facts, not
code): generator-side speeds in rad/s, angles in rad, ROSCO's negative PI gains.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerwind.exceptions import TurbineError
from towerwind.turbine.rosco import (
    controller_from_discon,
    discon_of,
    is_rosco_discon,
    read_discon,
)

DISCON = """! Controller parameter input file
---------------------- CONTROLLER FLAGS -------------------------------------------------
1                   ! IPC_ControlMode - Turn Individual Pitch Control (IPC) for fatigue
3                   ! VS_ControlMode  - Generator torque control mode in below rated
0                   ! VS_ConstPower   - Do constant power torque control
1                   ! PS_Mode         - Pitch saturation mode
2.07080             ! F_LPFCornerFreq - Corner frequency (-3dB point) [rad/s]
0.076   0.105   0.127      ! PC_GS_angles   - Gain-schedule table: pitch angles [rad].
-2.324e-02 -2.087e-02 -1.888e-02   ! PC_GS_KP  - kp gains [s].
-8.020e-04 -7.307e-04 -6.710e-04   ! PC_GS_KI  - ki gains [-].
1.57000             ! PC_MaxPit   - Maximum physical pitch limit, [rad].
-0.17453            ! PC_MinPit   - Minimum physical pitch limit, [rad].
0.17450             ! PC_MaxRat   - Maximum pitch rate [rad/s]
122.90967           ! PC_RefSpd   - Desired (reference) HSS speed for pitch controller, [rad/s].
0.00000             ! PC_FinePit  - Record 5: Below-rated pitch angle set-point, [rad]
0.01745             ! PC_Switch   - Angle above lowest minimum pitch angle for switch, [rad]
37.63564            ! VS_MinOMSpd - Minimum generator speed [rad/s]
1.78667e+00         ! VS_Rgn2K    - Generator torque constant in Region 2 (HSS side), [Nm/(rad/s)^2]
2.80000e+06         ! VS_RtPwr    - Wind turbine rated power [W]
24248.50000         ! VS_RtTq     - Rated torque, [Nm].
8.20700             ! VS_TSRopt   - Power-maximizing region 2 tip-speed-ratio [rad].
3.0000 11.4000 25.0000  ! PS_WindSpeeds - Wind speeds of the minimum pitch angles [m/s]
"NREL-2p8-127_Cp_Ct_Cq.txt"      ! PerfFileName - File containing rotor performance tables
"""


@pytest.fixture
def discon(tmp_path):
    p = tmp_path / "DISCON.IN"
    p.write_text(DISCON)
    return p


def test_read_discon_numbers_arrays_and_strings(discon):
    v = read_discon(discon)
    assert v["VS_RtPwr"] == 2.8e6
    np.testing.assert_allclose(v["PC_GS_angles"], [0.076, 0.105, 0.127])
    assert v["PerfFileName"] == "NREL-2p8-127_Cp_Ct_Cq.txt"
    assert is_rosco_discon(v)
    assert not is_rosco_discon({k: x for k, x in v.items() if k != "PC_RefSpd"})


def test_controller_from_discon_converts_rosco_units(discon):
    c, notes = controller_from_discon(read_discon(discon), gearbox_ratio=97.0,
                                      tip_radius=63.4568, dt=0.005, source=str(discon))
    # 122.90967 rad/s on the generator = 1173.7 rpm; over a 97:1 gearbox 12.1 rpm
    assert c.rated_rotor_speed_rpm == pytest.approx(122.90967 * 30 / math.pi / 97.0)
    assert c.rated_power == 2.8e6 and c.rated_generator_torque == 24248.5
    # N m/(rad/s)^2 -> N m/rpm^2
    assert c.region2_gain == pytest.approx(1.78667 * (math.pi / 30) ** 2)
    # ROSCO's negative gains on the HSS speed error -> positive gains on the LSS overspeed
    assert c.pitch_kp == pytest.approx(0.02324 * 97.0)
    assert c.pitch_ki == pytest.approx(8.02e-4 * 97.0)
    np.testing.assert_allclose(c.gain_schedule_pitch_deg, np.degrees([0.076, 0.105, 0.127]))
    np.testing.assert_allclose(c.gain_schedule_factor, [1.0, 2.087 / 2.324, 1.888 / 2.324])
    assert c.min_pitch_deg == 0.0 and c.max_pitch_deg == pytest.approx(89.954, abs=1e-3)
    assert c.max_pitch_rate_deg_s == pytest.approx(9.998, abs=1e-3)
    assert c.speed_filter_corner_hz == pytest.approx(2.0708 / (2 * math.pi))
    assert c.torque_mode == "constant_torque"
    # rated wind where the rated rotor speed meets the optimal TSR
    assert c.rated_wind_speed == pytest.approx(12.1 * math.pi / 30 * 63.4568 / 8.207, rel=1e-3)
    assert any("TSR tracking" in n for n in notes) and any("peak shaving" in n for n in notes)
    assert discon_of(type("T", (), {"controller": c})()) == discon


def test_controller_from_discon_refuses_what_it_cannot_map(discon):
    v = read_discon(discon)
    with pytest.raises(TurbineError, match="missing VS_RtTq"):
        controller_from_discon({k: x for k, x in v.items() if k != "VS_RtTq"},
                               gearbox_ratio=97.0, tip_radius=63.0, dt=0.01)
    v["PC_GS_KP"] = np.array([0.0, -0.01, -0.01])
    with pytest.raises(TurbineError, match="starts at zero"):
        controller_from_discon(v, gearbox_ratio=97.0, tip_radius=63.0, dt=0.01)


def test_a_gain_schedule_that_crosses_zero_is_held_where_it_does(discon):
    # the rosco wheel's IEA-15 MW v2.2 file: KP from -1.22 to +0.04
    v = read_discon(discon)
    v["PC_GS_KP"] = np.array([-0.02, -0.01, 0.001])
    c, notes = controller_from_discon(v, gearbox_ratio=97.0, tip_radius=63.0, dt=0.01)
    np.testing.assert_allclose(c.gain_schedule_factor, [1.0, 0.5, 0.5])
    assert any("PC_GS_KP changes sign above" in n for n in notes)
    # KI is scheduled on its own, over the whole table (it had taken KP's factor)
    np.testing.assert_allclose(c.gain_schedule_factor_ki, v["PC_GS_KI"] / v["PC_GS_KI"][0])


@pytest.mark.parametrize("entries,const_power,tsr", [
    ({"VS_ControlMode": 2.0, "VS_ConstPower": 0.0}, False, True),   # >= 2.9: WSE TSR tracking
    ({"VS_ControlMode": 1.0, "VS_ConstPower": 1.0}, True, False),   # >= 2.9: K omega^2
    ({"VS_ControlMode": 1.0}, True, False),                         # < 2.9: constant power
    ({"VS_ControlMode": 2.0}, False, True),                         # < 2.9: TSR, const torque
    ({"VS_ControlMode": 0.0}, False, False),                        # < 2.9: constant torque
])
def test_rosco_torque_modes_of_both_file_versions(discon, entries, const_power, tsr):
    v = {k: x for k, x in read_discon(discon).items()
         if k not in ("VS_ControlMode", "VS_ConstPower")}
    v.update(entries)
    c, notes = controller_from_discon(v, gearbox_ratio=97.0, tip_radius=63.0, dt=0.01)
    assert c.torque_mode == ("constant_power" if const_power else "constant_torque")
    assert any("TSR tracking" in n for n in notes) == tsr
