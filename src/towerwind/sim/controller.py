"""Discrete turbine controller: variable-speed torque law and gain-scheduled PID pitch.

Two styles cover the built-in turbines, both built from :class:`towerwind.turbine.Controller`:

``"baseline"`` — the NREL 5 MW baseline controller (Jonkman et al. 2009, DISCON):
    first-order low-pass filter on the generator speed; torque regions 1 (zero below
    cut-in), 1.5 (linear to the region-2 start), 2 (``k n^2``), 2.5 (slip line to the rated
    speed of the torque law, 99 % of the pitch set point as in DISCON) and 3 (constant
    power or torque, also whenever the last pitch command is above ``region3_min_pitch``);
    PI pitch on the filtered speed error with the gain multiplied by the schedule factor at
    the *last command*, the integrator clamped so its term stays within the pitch limits,
    and the command rate-limited relative to the *measured* pitch.
``"ach"`` — OpenFAST's PitchCntrl_ACH (pitch.ipt, used by the WindPACT deck) with
    ServoDyn's simple variable-speed torque (VSContrl = 1): PID on the rotor-speed error
    ``kp + ki/s + kd s/(1 + tau s)`` with the gain scheduled on the *measured* pitch, the
    integrator fed back by ``anti_windup * (demand - saturated demand)`` (back calculation),
    the derivative filter integrated with one RK4 step per controller period as ACH does;
    the torque law (region 2 ``k n^2``, slip line, constant torque above rated speed) is
    evaluated every simulation step on the unfiltered generator speed.

``style="auto"`` picks ``"ach"`` when the turbine's pitch law has a derivative gain (only
pitch.ipt controllers have one) and ``"baseline"`` otherwise.

The controller acts every ``dt`` seconds of its own clock (the first action at the start
time); between actions its outputs are held. A pitch perturbation (e.g. a random binary
signal) is added to its pitch demand after the limits (not saturated again).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from towerwind.exceptions import ConfigurationError
from towerwind.sim._kernels import STYLE_ACH, STYLE_BASELINE, PackedController
from towerwind.turbine.model import Turbine

__all__ = [
    "ControllerSettings",
    "controller_settings",
    "pack_controller",
    "torque_law",
]

_RPM = math.pi / 30.0


@dataclass(frozen=True)
class ControllerSettings:
    """Resolved controller settings, SI units (rad, rad/s on the shaft named, N m, W).

    Build with :func:`controller_settings`. Speeds ``w_*`` are generator (HSS) speeds;
    the pitch gains act on the low-speed-shaft speed error (rad/s) and give pitch (rad).
    """

    style: str
    dt: float
    gearbox_ratio: float
    generator_efficiency: float
    w_cut_in: float
    w_region2: float
    w_transition: float
    w_synchronous: float
    w_rated_torque: float
    k_optimal: float
    slope15: float
    slope25: float
    rated_power_mech: float
    rated_torque: float
    max_torque: float
    max_torque_rate: float
    constant_power: bool
    region3_min_pitch: float
    w_reference_lss: float
    kp: float
    ki: float
    kd: float
    derivative_filter: float
    anti_windup: float
    gain_schedule_pitch: np.ndarray
    gain_schedule_factor: np.ndarray
    gain_schedule_factor_ki: np.ndarray
    rosco_integral: bool
    min_pitch: float
    max_pitch: float
    max_pitch_rate: float
    actuator_time_constant: float
    filter_corner: float

    def to_attrs(self) -> dict:
        """Flat dict of the scalar settings (for dataset attributes)."""
        out = {}
        for k, v in asdict(self).items():
            if isinstance(v, np.ndarray):
                continue
            out[f"controller_{k}"] = int(v) if isinstance(v, bool) else v
        return out


def controller_settings(turbine: Turbine, *, style: str = "auto", dt: float | None = None,
                        torque_rated_speed_fraction: float | None = None,
                        max_torque: float | None = None, max_torque_rate: float | None = None,
                        anti_windup: float = 0.3) -> ControllerSettings:
    """Resolve a turbine's controller description into simulator settings.

    Parameters
    ----------
    turbine : Turbine
    style : {"auto", "baseline", "ach"}
        See the module docstring.
    dt : float (s), optional
        Controller period; default ``turbine.controller.dt``.
    torque_rated_speed_fraction : float (-), optional
        Upper end of the torque law's slip line (region 2.5) as a fraction of the pitch set
        point; default 0.99 for ``"baseline"`` (DISCON's ``VS_RtGnSp``), 1.0 for ``"ach"``.
    max_torque : float (N m), optional
        Generator torque limit; default 1.1 x rated torque (DISCON's ``VS_MaxTq``) for
        ``"baseline"``, none for ``"ach"``.
    max_torque_rate : float (N m/s), optional
        Generator torque rate limit; default for ``"baseline"`` DISCON's ``VS_MaxRat``
        relative to its rated torque (15 kN m/s for 43.09 kN m, i.e. 0.348 rated torques per
        second), none (0) for ``"ach"``.
    anti_windup : float (-)
        ACH anti-windup gain (pitch.ipt ``CNST(3)``, degrees of excess demand per rpm of
        integrator input); unused by ``"baseline"``.

    Returns
    -------
    ControllerSettings

    Raises
    ------
    ConfigurationError
        Unknown style or non-positive numbers.
    """
    c = turbine.controller
    d = turbine.drivetrain
    if style == "auto":
        # a ROSCO controller (its own KI schedule) keeps ROSCO's PI form, with or without KD
        style = ("ach" if c.pitch_kd > 0.0 and c.gain_schedule_factor_ki is None
                 else "baseline")
    if style not in ("baseline", "ach"):
        raise ConfigurationError(f"controller style must be 'auto', 'baseline' or 'ach', "
                                 f"got {style!r}")
    dt = c.dt if dt is None else float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigurationError(f"controller dt must be > 0 s, got {dt!r}")
    frac = torque_rated_speed_fraction
    if frac is None:
        frac = 0.99 if style == "baseline" else 1.0
    if not (0.5 < frac <= 1.0):
        raise ConfigurationError(f"torque_rated_speed_fraction must be in (0.5, 1], got {frac!r}")
    G = d.gearbox_ratio
    w_ref_hss = c.rated_rotor_speed_rpm * _RPM * G
    w_rt = frac * w_ref_hss
    w_sync = w_rt / (1.0 + 0.01 * c.rated_slip_percent)
    k = c.region2_gain / _RPM**2
    p_mech = c.rated_power / d.generator_efficiency
    constant_power = c.torque_mode == "constant_power"
    t_rated_line = p_mech / w_rt if constant_power else c.rated_generator_torque
    slope25 = t_rated_line / (w_rt - w_sync) if w_rt > w_sync else np.inf
    if k > 0 and np.isfinite(slope25):
        disc = slope25 * (slope25 - 4.0 * k * w_sync)
        w_tr = (slope25 - math.sqrt(disc)) / (2.0 * k) if disc >= 0 else w_rt
    else:
        w_tr = w_sync
    w_ci = c.cut_in_generator_speed_rpm * _RPM
    w_r2 = c.region2_start_generator_speed_rpm * _RPM
    slope15 = k * w_r2**2 / (w_r2 - w_ci) if w_r2 > w_ci else 0.0
    if max_torque is None:
        max_torque = 1.1 * c.rated_generator_torque if style == "baseline" else np.inf
    if max_torque_rate is None:
        # smooths the torque jump of the region-3 switch on pitch (as in DISCON)
        max_torque_rate = (15000.0 / 43093.55) * c.rated_generator_torque \
            if style == "baseline" else 0.0
    rgn3 = np.radians(c.region3_min_pitch_deg)
    if style != "baseline" or c.region3_min_pitch_deg <= c.min_pitch_deg:
        rgn3 = np.inf
    return ControllerSettings(
        style=style,
        dt=dt,
        gearbox_ratio=G,
        generator_efficiency=d.generator_efficiency,
        w_cut_in=w_ci,
        w_region2=w_r2,
        w_transition=w_tr,
        w_synchronous=w_sync,
        w_rated_torque=w_rt,
        k_optimal=k,
        slope15=slope15,
        slope25=slope25,
        rated_power_mech=p_mech,
        rated_torque=c.rated_generator_torque,
        max_torque=float(max_torque),
        max_torque_rate=float(max_torque_rate),
        constant_power=constant_power,
        region3_min_pitch=float(rgn3),
        w_reference_lss=c.rated_rotor_speed_rpm * _RPM,
        kp=c.pitch_kp,
        ki=c.pitch_ki,
        kd=c.pitch_kd,
        derivative_filter=c.pitch_derivative_filter_s,
        anti_windup=float(anti_windup),
        gain_schedule_pitch=np.radians(c.gain_schedule_pitch_deg),
        gain_schedule_factor=np.asarray(c.gain_schedule_factor, float),
        gain_schedule_factor_ki=np.asarray(
            c.gain_schedule_factor if c.gain_schedule_factor_ki is None
            else c.gain_schedule_factor_ki, float),
        # an integral gain scheduled on its own is ROSCO's: integrate KI(beta) e
        rosco_integral=c.gain_schedule_factor_ki is not None,
        min_pitch=np.radians(c.min_pitch_deg),
        max_pitch=np.radians(c.max_pitch_deg),
        max_pitch_rate=np.radians(c.max_pitch_rate_deg_s),
        actuator_time_constant=c.pitch_actuator_time_constant,
        filter_corner=2.0 * np.pi * c.speed_filter_corner_hz,
    )


def _rk4_decay(z: float) -> float:
    """RK4 amplification factor of y' = lambda y for z = lambda h."""
    return 1.0 + z + z * z / 2.0 + z**3 / 6.0 + z**4 / 24.0


def effective_period(settings: ControllerSettings, dt_sim: float) -> float:
    """Spacing (s) of the controller actions on a simulation grid of step ``dt_sim``."""
    return max(1, math.ceil(settings.dt / dt_sim - 1e-9)) * dt_sim


def pack_controller(settings: ControllerSettings, dt_sim: float, *, enabled: bool = True,
                    fixed_pitch: float = 0.0, fixed_torque: float = 0.0) -> PackedController:
    """Numba-ready :class:`~towerwind.sim._kernels.PackedController` for a simulation step."""
    s = settings
    h = effective_period(s, dt_sim)
    if s.derivative_filter > 0:
        z = -h / s.derivative_filter
        decay = _rk4_decay(z) if s.style == "ach" else math.exp(z)
    else:
        decay = 0.0
    # ACH's integrator input is the speed error in rpm and the excess demand in deg
    aw = s.anti_windup * s.ki * (180.0 / 30.0)
    return PackedController(
        enabled=int(enabled),
        style=STYLE_ACH if s.style == "ach" else STYLE_BASELINE,
        dt=s.dt,
        gear=s.gearbox_ratio,
        gen_eff=s.generator_efficiency,
        w_cut_in=s.w_cut_in,
        w_rgn2=s.w_region2,
        w_trans=s.w_transition,
        w_sync=s.w_synchronous,
        w_rated_torque=s.w_rated_torque,
        k_opt=s.k_optimal,
        slope15=s.slope15,
        slope25=float(min(s.slope25, 1e300)),
        rated_power_mech=s.rated_power_mech,
        rated_torque=s.rated_torque,
        max_torque=float(min(s.max_torque, 1e300)),
        max_torque_rate=s.max_torque_rate,
        constant_power=int(s.constant_power),
        rgn3_min_pitch=float(min(s.region3_min_pitch, 1e300)),
        torque_every_step=int(s.style == "ach"),
        w_ref_lss=s.w_reference_lss,
        kp=s.kp,
        ki=s.ki,
        kd=s.kd,
        tau_d=s.derivative_filter,
        pd_decay=decay,
        aw_gain=aw,
        gs_pitch=np.ascontiguousarray(s.gain_schedule_pitch, dtype=np.float64),
        gs_factor=np.ascontiguousarray(s.gain_schedule_factor, dtype=np.float64),
        gs_factor_ki=np.ascontiguousarray(s.gain_schedule_factor_ki, dtype=np.float64),
        rosco_integral=int(s.rosco_integral),
        min_pitch=s.min_pitch,
        max_pitch=s.max_pitch,
        max_rate=s.max_pitch_rate,
        tau_act=s.actuator_time_constant,
        filter_w=s.filter_corner,
        fixed_pitch=float(fixed_pitch),
        fixed_torque=float(fixed_torque),
    )


def torque_law(settings: ControllerSettings, generator_speed, pitch_command=0.0) -> np.ndarray:
    """Generator torque of the variable-speed law (NumPy; the kernel's twin).

    Parameters
    ----------
    settings : ControllerSettings
    generator_speed : array_like (rad/s)
        HSS speed (filtered for ``"baseline"``).
    pitch_command : array_like (rad)
        Last pitch command (``"baseline"`` switches to region 3 above ``region3_min_pitch``).

    Returns
    -------
    ndarray (N m)
        HSS generator torque.
    """
    s = settings
    w = np.asarray(generator_speed, dtype=float)
    p = np.asarray(pitch_command, dtype=float)
    w, p = np.broadcast_arrays(w, p)
    r3 = w >= s.w_rated_torque
    if s.style == "baseline":
        r3 = r3 | (p >= s.region3_min_pitch)
    r3_val = s.rated_power_mech / np.maximum(w, 1e-6) if s.constant_power else \
        np.full(w.shape, s.rated_torque)
    cap = s.rated_power_mech / s.w_rated_torque if s.constant_power else s.rated_torque
    with np.errstate(invalid="ignore"):
        line = np.minimum(s.slope25 * (w - s.w_synchronous), cap)
    tq = np.select(
        [r3, w <= s.w_cut_in, w < s.w_region2, w < s.w_transition],
        [r3_val, 0.0, s.slope15 * (w - s.w_cut_in), s.k_optimal * w**2],
        default=line,
    )
    return np.clip(tq, 0.0, s.max_torque)
