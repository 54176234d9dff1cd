"""A ROSCO ``DISCON.IN`` as a towerwind :class:`~towerwind.turbine.model.Controller`.

Most current OpenFAST models run ROSCO through ServoDyn's Bladed-style DLL interface
(``VSContrl = PCMode = 5``), with its settings in the ``DLL_InFile``. Those settings are
readable text (``value(s)  ! Name - description`` lines), so a deck with ROSCO needs no
controller given by hand.

What carries over exactly: the rated power, rated generator torque and speed, the
region-2 gain, the fine/maximum pitch, the pitch-rate limit, the speed-filter corner and
the pitch gains at the first scheduled angle. What is approximated, because towerwind's
controller is the NREL-baseline kind: ROSCO's gain schedule becomes one factor table
(from ``PC_GS_KP``; ``PC_GS_KI`` is scaled with it), TSR tracking below rated becomes the
K omega^2 law with ``VS_Rgn2K``, and peak shaving, set-point smoothing, the minimum-speed
PI and the other ROSCO modes are not modelled. The estimators only use the rated values;
the simulator's closed loop is then near ROSCO's, not equal to it.

Units: DISCON.IN is SI with generator-side speeds in rad/s and angles in rad; the
:class:`Controller` takes generator rpm, rotor rpm and degrees.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from towerwind.exceptions import TurbineError
from towerwind.turbine.model import Controller

__all__ = ["controller_from_discon", "discon_of", "is_rosco_discon", "read_discon"]

#: end of the ``Controller.source`` of a controller read from a DISCON.IN
_SOURCE_SUFFIX = ": controller (ROSCO)"

#: entries without which a DISCON.IN cannot give a controller
_REQUIRED = ("VS_RtPwr", "VS_RtTq", "VS_Rgn2K", "PC_RefSpd", "PC_GS_angles", "PC_GS_KP",
             "PC_GS_KI", "PC_MaxPit", "PC_MaxRat")
_LINE = re.compile(r"^\s*([^!\s][^!]*?)\s*!\s*([A-Za-z_][A-Za-z0-9_]*)")


def read_discon(path: str | Path) -> dict[str, Any]:
    """The ``value(s)  ! Name`` entries of a ROSCO DISCON.IN.

    Parameters
    ----------
    path : path to the DISCON.IN

    Returns
    -------
    dict
        Name to a float, a 1-D float array (several numbers on the line) or a string
        (quotes removed), in the file's units.

    Raises
    ------
    TurbineError
        The file is missing or unreadable.
    """
    p = Path(path)
    try:
        text = p.read_text(errors="replace")
    except OSError as exc:
        raise TurbineError(f"ROSCO DISCON.IN {p}: cannot be read ({exc})") from exc
    out: dict[str, Any] = {}
    for line in text.splitlines():
        m = _LINE.match(line)
        if m is None:
            continue
        raw, key = m.group(1).split(), m.group(2)
        try:
            vals = [float(x) for x in raw]
        except ValueError:
            out[key] = " ".join(raw).strip("\"'")
            continue
        out[key] = vals[0] if len(vals) == 1 else np.asarray(vals)
    return out


def is_rosco_discon(values: dict[str, Any]) -> bool:
    """Whether parsed entries are a ROSCO DISCON.IN with what a controller needs."""
    return all(k in values for k in _REQUIRED)


def _array(values: dict[str, Any], key: str) -> np.ndarray:
    return np.atleast_1d(np.asarray(values[key], float))


def controller_from_discon(values: dict[str, Any], *, gearbox_ratio: float,
                           tip_radius: float, dt: float, source: str = ""
                           ) -> tuple[Controller, list[str]]:
    """A :class:`Controller` from ROSCO DISCON.IN entries (:func:`read_discon`).

    Parameters
    ----------
    values : dict
        The DISCON.IN entries.
    gearbox_ratio : float (-)
        ElastoDyn ``GBRatio``: ROSCO's speeds are on the generator side.
    tip_radius : float (m)
        For the rated wind speed, Omega_rated R / lambda_opt (``VS_TSRopt``).
    dt : float (s)
        Controller time step (ServoDyn ``DLL_DT``, or the simulation's).
    source : str
        Where the entries came from, for messages.

    Returns
    -------
    Controller, list of str
        The controller and what of ROSCO it does not model (for a warning).

    Raises
    ------
    TurbineError
        A required entry is missing or a value is not physical.
    """
    src = source or "DISCON.IN"
    missing = [k for k in _REQUIRED if k not in values]
    if missing:
        raise TurbineError(f"{src}: not a usable ROSCO DISCON.IN, missing {', '.join(missing)}")
    n = float(gearbox_ratio)
    rpm = 30.0 / math.pi
    gen_ref_rpm = float(values["PC_RefSpd"]) * rpm
    rated_rotor_rpm = gen_ref_rpm / n
    angles = _array(values, "PC_GS_angles")
    kp = _array(values, "PC_GS_KP")
    ki = _array(values, "PC_GS_KI")
    if not (angles.size == kp.size == ki.size) or np.any(np.diff(angles) <= 0):
        raise TurbineError(f"{src}: PC_GS_angles / PC_GS_KP / PC_GS_KI must be equal-length "
                           "tables with increasing angles")
    if kp[0] == 0.0:
        raise TurbineError(f"{src}: PC_GS_KP starts at zero; cannot form a schedule")
    if ki[0] == 0.0:
        raise TurbineError(f"{src}: PC_GS_KI starts at zero; cannot form a schedule")
    notes: list[str] = []
    # KP and KI are scheduled apart, as ROSCO does: some tunings take KP through zero at
    # high pitch (the rosco wheel's IEA-15 MW and BAR_10 files) while KI keeps 25-30 % of
    # its first value; one factor from KP for both had left the loop nearly open there
    f_kp = _held_at_sign_change(kp, angles, "PC_GS_KP", notes)
    f_ki = _held_at_sign_change(ki, angles, "PC_GS_KI", notes)
    kd = _array(values, "PC_GS_KD") if "PC_GS_KD" in values else np.zeros(1)
    tf = _array(values, "PC_GS_TF") if "PC_GS_TF" in values else np.zeros(1)
    # ROSCO: pitch = PI(reference - generator speed) with negative gains, on the HSS
    # speed; towerwind: positive gains on the LSS overspeed. Both turn overspeed into
    # feathering; one LSS rad/s is N HSS rad/s.
    pitch_kp = -float(kp[0]) * n
    pitch_ki = -float(ki[0]) * n
    pitch_kd = -float(kd[0]) * n  # same sign convention as KP
    if pitch_kd < 0.0:
        notes.append("PC_GS_KD has the opposite sign of a damping term; set to zero")
        pitch_kd = 0.0
    fine = float(values.get("PC_FinePit", values.get("PC_MinPit", 0.0)))
    mode = float(values.get("VS_ControlMode", 0.0))
    if "VS_ConstPower" in values:
        # ROSCO >= 2.9: 1 K omega^2, 2-4 TSR tracking (WSE, power-, torque-based); the
        # region-3 law is its own switch
        const_power = float(values["VS_ConstPower"]) > 0
        tsr_tracking = mode in (2.0, 3.0, 4.0)
    else:
        # before 2.9 one switch said both: 0 constant torque, 1 constant power,
        # 2 TSR tracking with constant torque, 3 TSR tracking with constant power
        const_power = mode in (1.0, 3.0)
        tsr_tracking = mode in (2.0, 3.0)
    tsr = float(values.get("VS_TSRopt", 0.0))
    omega_r = rated_rotor_rpm / rpm
    cut_in, cut_out = 3.0, 25.0
    if "PS_WindSpeeds" in values:
        ws = _array(values, "PS_WindSpeeds")
        cut_in, cut_out = float(ws.min()), float(ws.max())
    rated_wind = omega_r * tip_radius / tsr if tsr > 0 else 0.5 * (cut_in + cut_out)
    rated_wind = min(max(rated_wind, cut_in + 0.5), cut_out - 0.5)
    min_gen_rpm = float(values.get("VS_MinOMSpd", 0.0)) * rpm
    lpf = float(values.get("F_LPFCornerFreq", 0.0)) / (2.0 * math.pi)
    pa_tau = 0.0
    if float(values.get("PA_Mode", 0.0)) > 0 and float(values.get("PA_CornerFreq", 0.0)) > 0:
        pa_tau = 1.0 / float(values["PA_CornerFreq"])
    if tsr_tracking:
        notes.append("TSR tracking below rated replaced by the K omega^2 law (VS_Rgn2K)")
    for key, what in (("PS_Mode", "peak shaving"), ("SS_Mode", "set-point smoothing"),
                      ("Fl_Mode", "floating feedback"), ("IPC_ControlMode", "IPC"),
                      ("TD_Mode", "tower damper"), ("SU_Mode", "start-up"),
                      ("SD_Mode", "shutdown")):
        if float(values.get(key, 0.0) or 0.0) > 0:
            notes.append(f"{what} ({key}) not modelled")
    ctrl = Controller(
        rated_power=float(values["VS_RtPwr"]),
        rated_rotor_speed_rpm=rated_rotor_rpm,
        rated_generator_torque=float(values["VS_RtTq"]),
        region2_gain=float(values["VS_Rgn2K"]) / rpm**2,
        cut_in_generator_speed_rpm=0.9 * min_gen_rpm,
        region2_start_generator_speed_rpm=min_gen_rpm,
        torque_mode="constant_power" if const_power else "constant_torque",
        region3_min_pitch_deg=math.degrees(fine + float(values.get("PC_Switch", 0.0))),
        pitch_kp=pitch_kp,
        pitch_ki=pitch_ki,
        pitch_kd=pitch_kd,
        pitch_derivative_filter_s=max(float(tf[0]), 0.0),
        gain_schedule_pitch_deg=np.degrees(angles),
        gain_schedule_factor=f_kp,
        gain_schedule_factor_ki=f_ki,
        min_pitch_deg=math.degrees(fine),
        max_pitch_deg=math.degrees(float(values["PC_MaxPit"])),
        max_pitch_rate_deg_s=math.degrees(float(values["PC_MaxRat"])),
        pitch_actuator_time_constant=pa_tau,
        speed_filter_corner_hz=lpf if lpf > 0 else 0.25,
        dt=float(dt),
        cut_in_wind_speed=cut_in,
        rated_wind_speed=rated_wind,
        cut_out_wind_speed=cut_out,
        source=f"{src}{_SOURCE_SUFFIX}",
    )
    return ctrl, notes


def _held_at_sign_change(gain: np.ndarray, angles: np.ndarray, name: str,
                         notes: list[str]) -> np.ndarray:
    """gain / gain[0] over the pitch table, held where the gain leaves the first one's sign
    (a factor must stay positive)."""
    f = gain / gain[0]
    bad = ~(f > 0)
    if bad.any():
        k = max(1, int(np.flatnonzero(bad)[0]))
        notes.append(f"{name} changes sign above {np.degrees(angles[k - 1]):.1f} deg; its "
                     f"schedule is held there at {f[k - 1]:.3g} of its first value")
        f = f.copy()
        f[k:] = f[k - 1]
    return f


def discon_of(turbine: Any) -> Path | None:
    """The DISCON.IN a turbine's controller was read from (None if not from one)."""
    src = str(getattr(getattr(turbine, "controller", None), "source", "") or "")
    if not src.endswith(_SOURCE_SUFFIX):
        return None
    p = Path(src[: -len(_SOURCE_SUFFIX)])
    return p if p.is_file() else None
