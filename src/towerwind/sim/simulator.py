"""Time-domain aero-servo-elastic simulation of a turbine in a full wind field.

:func:`simulate` validates the configuration, builds the structural model
(:mod:`towerwind.sim.structure`), the controller (:mod:`towerwind.sim.controller`) and the
packed arrays, trims the turbine to its steady operating point in the mean wind, checks the
time step against the RK4 stability limit of the stiffest structural mode, and then runs the
numba kernel (:mod:`towerwind.sim._kernels`) chunk by chunk. The result is an
:class:`xarray.Dataset` with OpenFAST channel names and units.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from towerwind.aero import pack_rotor
from towerwind.exceptions import ConfigurationError, InputDataError
from towerwind.sim import _kernels as K
from towerwind.sim.controller import (
    ControllerSettings,
    controller_settings,
    effective_period,
    pack_controller,
)
from towerwind.sim.excitation import PitchPerturbation
from towerwind.sim.sensors import SensorConfig, apply_sensors
from towerwind.sim.structure import (
    GRAVITY,
    StructuralModel,
    _shaft_frame,
    _top_points,
    _trap,
    build_structure,
)
from towerwind.turbine import load_turbine
from towerwind.turbine.model import Turbine

__all__ = [
    "OperatingPoint",
    "SimulationOptions",
    "simulate",
    "stability_limit",
    "steady_wind_field",
    "trim",
]

_RPM = math.pi / 30.0


# --------------------------------------------------------------------------- options
@dataclass(frozen=True)
class SimulationOptions:
    """Model and integration options of :func:`simulate`.

    Parameters
    ----------
    dt : float (s)
        Fixed time step (also the output step).
    tower_fa_modes, tower_ss_modes : int
        Tower fore-aft (0-2) and side-side (0-2) bending modes.
    blade_flap : bool
        First flapwise mode of each blade.
    drivetrain : {"flexible", "rigid"}
        Torsionally flexible low-speed shaft or one rigid inertia.
    tower_shapes : {"auto", "polynomial", "fe"}
        Source of the tower assumed modes (:func:`towerwind.sim.structure.tower_mode_shapes`).
    aerodynamics : bool
        Blade-element aerodynamics (False: no aerodynamic loads, e.g. free decay).
    controller : bool
        Closed-loop control; False holds ``fixed_pitch_deg`` and ``fixed_generator_torque``.
    controller_style : {"auto", "baseline", "ach"}
        See :mod:`towerwind.sim.controller`.
    controller_dt : float (s), optional
        Controller period; default ``turbine.controller.dt``.
    parked : bool
        Rotor and generator held at rest (brake), pitch fixed, controller off.
    fixed_rotor_speed_rpm : float (rpm), optional
        Hold the rotor at this speed (generator DOF off).
    fixed_pitch_deg : float (deg), optional
        Pitch when the controller is off (default: trim pitch, or 90 deg when parked).
    fixed_generator_torque : float (N m), optional
        HSS generator torque when the controller is off (default: trim torque; 0 parked).
    tower_potential_flow : bool
        AeroDyn's baseline potential flow around the tower (``TwrPotent = 1``), needs
        ``tower_diameter``.
    tower_diameter : tuple of two sequences, optional
        ``(heights_m, diameters_m)`` of the tower (the turbine description has none).
    initial_azimuth_deg : float (deg)
        Blade-1 azimuth at the start.
    trim : bool
        Start from the steady operating point in the mean wind (else from rest at the
        ``initial_conditions``).
    trim_window_s : float (s)
        Length of the start of the field whose time-mean wind the trim uses.
    gravity : float (m/s^2)
    anemometer_position : tuple of 3 float (m)
        Nacelle anemometer relative to the tower top (x downwind, y left, z up); default the
        hub height on the tower axis.
    aero_coupling : {"extrapolated", "stages"}
        ``"extrapolated"``: one blade-element evaluation per step, the generalised loads
        extrapolated linearly from the last two steps over the RK4 stages (second order);
        ``"stages"``: re-evaluated at every RK4 stage (four times the cost).
    """

    dt: float = 0.01
    tower_fa_modes: int = 2
    tower_ss_modes: int = 1
    blade_flap: bool = True
    drivetrain: str = "flexible"
    tower_shapes: str = "auto"
    aerodynamics: bool = True
    controller: bool = True
    controller_style: str = "auto"
    controller_dt: float | None = None
    parked: bool = False
    fixed_rotor_speed_rpm: float | None = None
    fixed_pitch_deg: float | None = None
    fixed_generator_torque: float | None = None
    tower_potential_flow: bool = False
    tower_diameter: tuple | None = None
    initial_azimuth_deg: float = 0.0
    trim: bool = True
    trim_window_s: float = 30.0
    gravity: float = GRAVITY
    anemometer_position: tuple | None = None
    aero_coupling: str = "extrapolated"

    def __post_init__(self) -> None:
        if self.aero_coupling not in ("extrapolated", "stages"):
            raise ConfigurationError(f"aero_coupling must be 'extrapolated' or 'stages', got "
                                     f"{self.aero_coupling!r}")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ConfigurationError(f"dt must be > 0 s, got {self.dt!r}")
        if self.dt > 0.1:
            raise ConfigurationError(f"dt={self.dt:g} s is too coarse for blade-element "
                                     "aerodynamics of a rotating rotor; use dt <= 0.05 s")
        if self.tower_potential_flow and self.tower_diameter is None:
            raise ConfigurationError("tower_potential_flow=True needs tower_diameter="
                                     "(heights_m, diameters_m)")
        if self.fixed_rotor_speed_rpm is not None and not (
                np.isfinite(self.fixed_rotor_speed_rpm) and self.fixed_rotor_speed_rpm >= 0):
            raise ConfigurationError(f"fixed_rotor_speed_rpm must be >= 0, got "
                                     f"{self.fixed_rotor_speed_rpm!r}")
        if not (np.isfinite(self.trim_window_s) and self.trim_window_s > 0):
            raise ConfigurationError(f"trim_window_s must be > 0, got {self.trim_window_s!r}")

    def replace(self, **changes: Any) -> SimulationOptions:
        """Copy with ``changes`` (validated); unknown names raise TypeError."""
        bad = set(changes) - {f.name for f in dataclasses.fields(self)}
        if bad:
            raise TypeError(f"unrecognized simulation option(s): {sorted(bad)}")
        return dataclasses.replace(self, **changes)

    def to_attrs(self) -> dict:
        out = {}
        for k, v in dataclasses.asdict(self).items():
            if v is None:
                v = "none"
            elif isinstance(v, bool):
                v = int(v)
            elif isinstance(v, tuple):
                v = str(v)
            out[f"option_{k}"] = v
        return out


# --------------------------------------------------------------------------- wind
def steady_wind_field(turbine: Turbine, wind_speed: float, *, shear_exponent: float = 0.0,
                      margin: float = 1.3) -> xr.Dataset:
    """Steady wind (uniform or power-law sheared) as a periodic two-slice field.

    Parameters
    ----------
    turbine : Turbine
    wind_speed : float (m/s)
        Hub-height wind speed (>= 0).
    shear_exponent : float (-)
        Power-law exponent of ``U (z / hub_height)^alpha``.
    margin : float (-)
        Grid half-width as a multiple of the tip radius.

    Returns
    -------
    xarray.Dataset
        In the representation of :mod:`towerwind.wind` (``periodic = 1``).
    """
    u0 = float(wind_speed)
    if not np.isfinite(u0) or u0 < 0:
        raise ConfigurationError(f"wind_speed must be >= 0 m/s, got {wind_speed!r}")
    R = turbine.rotor.tip_radius
    zh = turbine.rotor.hub_height
    y = np.linspace(-margin * R, margin * R, 5)
    z = np.linspace(max(zh - margin * R, 1.0), zh + margin * R, 41)
    prof = u0 * (z / zh) ** float(shear_exponent)
    u = np.broadcast_to(prof[None, None, :], (2, y.size, z.size)).astype(np.float64)
    zeros = np.zeros_like(u)
    return xr.Dataset(
        {"u": (("time", "y", "z"), u.copy(), {"units": "m/s"}),
         "v": (("time", "y", "z"), zeros.copy(), {"units": "m/s"}),
         "w": (("time", "y", "z"), zeros.copy(), {"units": "m/s"})},
        coords={"time": ("time", np.array([0.0, 1.0]), {"units": "s"}),
                "y": ("y", y, {"units": "m"}), "z": ("z", z, {"units": "m"})},
        attrs={"hub_height": zh, "mean_wind_speed": u0, "turbulence_intensity": 0.0,
               "seed": -1, "shear_exponent": float(shear_exponent), "time_offset_s": 0.0,
               "periodic": 1, "components": "uvw",
               "source": f"steady wind {u0:g} m/s, shear exponent {shear_exponent:g}"},
    )


def _grid(values: np.ndarray, name: str, source: str) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        raise InputDataError(f"wind field {source!r}: {name} needs >= 2 points")
    d = np.diff(v)
    if not np.allclose(d, d[0], rtol=1e-4, atol=1e-6) or d[0] <= 0:
        raise InputDataError(f"wind field {source!r}: {name} must be uniform and increasing")
    return float(v[0]), float(d[0])


def _field_arrays(field: xr.Dataset, comps=("u", "v", "w")) -> list[np.ndarray]:
    out = []
    for c in comps:
        if c in field:
            a = field[c].transpose("time", "y", "z").values
        else:
            a = np.zeros(field["u"].shape, dtype=field["u"].dtype)
        out.append(np.ascontiguousarray(a, dtype=np.float64))
    return out


def _pack_wind(field: xr.Dataset, arrays, convection: float, hub_height: float,
               tower_table) -> K.PackedWind:
    src = str(field.attrs.get("source", "<field>"))
    t0f, dtf = _grid(field["time"].values, "time", src)
    y0, dy = _grid(field["y"].values, "y", src)
    z0, dz = _grid(field["z"].values, "z", src)
    offset = float(field.attrs.get("time_offset_s", 0.0))
    tz, tr = tower_table
    return K.PackedWind(
        u=arrays[0], v=arrays[1], w=arrays[2], t0=offset + t0f, dt=dtf, y0=y0, dy=dy, z0=z0,
        dz=dz, periodic=bool(int(field.attrs.get("periodic", 0))), convection=convection,
        hub_height=hub_height, tower_potential=int(tower_table[0].size > 1),
        tower_z=tz, tower_r=tr)


# --------------------------------------------------------------------------- packing
def _pack_structure(model: StructuralModel, turbine: Turbine, pr, locked: np.ndarray,
                    gravity: float, anemometer) -> K.PackedStructure:
    xs, ys, zs = _shaft_frame(turbine)
    n = model.n_dof
    pc = model.precone
    tilt = model.shaft_tilt
    radius = turbine.rotor.radius
    if model.flap_idx.size:
        flap_phi = np.interp(radius, model.flap_shape_r, model.flap_shape)
    else:
        flap_phi = np.zeros(radius.size)
    m_pts, pos = _top_points(turbine)
    z = model.tower_z
    mu = model.tower_mass_density
    m0_fa = np.zeros(n)
    m1_fa = np.zeros(n)
    m0_ss = np.zeros(n)
    m1_ss = np.zeros(n)
    for a, i in enumerate(model.fa_idx):
        m0_fa[i] = _trap(mu * model.tower_fa_shapes[0, a], z)
        m1_fa[i] = _trap(mu * z * model.tower_fa_shapes[0, a], z)
    for a, i in enumerate(model.ss_idx):
        m0_ss[i] = _trap(mu * model.tower_ss_shapes[0, a], z)
        m1_ss[i] = _trap(mu * z * model.tower_ss_shapes[0, a], z)
    s0, s1 = model.flap_s0, model.flap_s1
    return K.PackedStructure(
        M0=np.ascontiguousarray(model.M), C=np.ascontiguousarray(model.C),
        K=np.ascontiguousarray(model.K), Kcf=np.ascontiguousarray(np.diag(model.K_cf).copy()),
        Qg=np.ascontiguousarray(model.gravity_force * gravity / GRAVITY),
        fa_top=model.fa_top.copy(), fa_slope=model.fa_slope.copy(),
        ss_top=model.ss_top.copy(), ss_slope=model.ss_slope.copy(),
        flap_idx=model.flap_idx.astype(np.int64), locked=locked.astype(np.int64),
        rotor_idx=int(model.rotor_idx), gen_idx=int(model.generator_idx),
        gear=float(model.gearbox_ratio), j_rotor=float(model.rotor_inertia),
        j_gen_hss=float(turbine.drivetrain.generator_inertia),
        flap_phi=np.ascontiguousarray(flap_phi, dtype=np.float64),
        flap_s0=float(s0), flap_s1=float(s1),
        flap_g_cyc=float(gravity * s0 * math.sin(pc) * math.cos(tilt)),
        flap_cf=float(-math.sin(pc) * math.cos(pc) * s1),
        apex=model.apex.astype(np.float64), xs=xs, ys=ys, zs=zs,
        cos_pc=math.cos(pc), sin_pc=math.sin(pc),
        s_aero=np.ascontiguousarray(radius, dtype=np.float64),
        x_aero=np.ascontiguousarray(turbine.rotor.precurve, dtype=np.float64),
        tower_height=float(turbine.tower.height),
        tower_m0_fa=m0_fa, tower_m1_fa=m1_fa, tower_m0_ss=m0_ss, tower_m1_ss=m1_ss,
        top_m=float(m_pts.sum()), top_mx=float(m_pts @ pos[:, 0]),
        top_my=float(m_pts @ pos[:, 1]), top_mz=float(m_pts @ pos[:, 2]),
        top_mzz=float(m_pts @ pos[:, 2] ** 2), top_mxx=float(m_pts @ pos[:, 0] ** 2),
        rotor_mass=float(m_pts[2:].sum()), gravity=float(gravity),
        anemometer=np.asarray(anemometer, dtype=np.float64),
    )


# --------------------------------------------------------------------------- stability
def _rk4_gain(z: np.ndarray) -> np.ndarray:
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def stability_limit(model: StructuralModel, *, rotor_speed: float = 0.0,
                    locked: np.ndarray | None = None,
                    actuator_time_constant: float = 0.0) -> tuple[float, str, float]:
    """Largest stable RK4 step of the linear structure (and pitch actuator).

    Parameters
    ----------
    model : StructuralModel
    rotor_speed : float (rad/s)
        For the centrifugal stiffening of the flap.
    locked : ndarray of bool, optional
        Coordinates held fixed (default: the rotor azimuth, whose rigid-body mode is
        neutral).
    actuator_time_constant : float (s)
        First-order pitch actuator (0: none).

    Returns
    -------
    dt_max : float (s)
    mode : str
        Dominant coordinate of the limiting mode.
    frequency_hz : float (Hz)
        Its natural frequency.
    """
    n = model.n_dof
    keep = np.ones(n, dtype=bool)
    if locked is None:
        keep[model.rotor_idx] = False
    else:
        keep &= ~np.asarray(locked, dtype=bool)
    names = [nm for nm, k in zip(model.dof_names, keep, strict=True) if k]
    lam: list[complex] = []
    who: list[str] = []
    m = int(keep.sum())
    if m:
        M = model.M[np.ix_(keep, keep)]
        C = model.C[np.ix_(keep, keep)]
        Kk = (model.K + rotor_speed**2 * model.K_cf)[np.ix_(keep, keep)]
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ Kk, -Minv @ C]])
        ev, vec = np.linalg.eig(A)
        for i in range(ev.size):
            lam.append(ev[i])
            v = vec[m:, i]
            who.append(names[int(np.argmax(np.abs(v)))])
    if actuator_time_constant > 0:
        lam.append(-1.0 / actuator_time_constant)
        who.append("pitch actuator")
    if not lam:
        return np.inf, "", 0.0
    lam_a = np.asarray(lam)
    lo, hi = 0.0, 1.0
    if np.all(_rk4_gain(lam_a * hi) <= 1.0 + 1e-12):
        return np.inf, "", 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.all(_rk4_gain(lam_a * mid) <= 1.0 + 1e-12):
            lo = mid
        else:
            hi = mid
    i = int(np.argmax(_rk4_gain(lam_a * hi)))
    return lo, who[i], abs(lam_a[i]) / (2 * np.pi)


# --------------------------------------------------------------------------- trim
@dataclass(frozen=True)
class OperatingPoint:
    """Steady operating point found by :func:`trim`.

    Attributes
    ----------
    wind_speed : float (m/s)
    rotor_speed : float (rad/s)
    pitch : float (rad)
    generator_torque : float (N m, HSS)
    thrust : float (N)
    aero_torque : float (N m)
    q : ndarray
        Static generalised coordinates (tower, drivetrain twist, flap).
    region : str
        ``"below_rated"`` or ``"above_rated"``.
    """

    wind_speed: float
    rotor_speed: float
    pitch: float
    generator_torque: float
    thrust: float
    aero_torque: float
    q: np.ndarray
    region: str


def _brent(f, a: float, b: float, tol: float) -> float:
    import scipy.optimize

    return float(scipy.optimize.brentq(f, a, b, xtol=tol))


def trim(turbine: Turbine | str, wind: xr.Dataset | float, *,
         options: SimulationOptions | None = None,
         controller: ControllerSettings | None = None, **overrides) -> OperatingPoint:
    """Steady operating point of the turbine in the time-mean of a wind field.

    The rotor loads are averaged over azimuth for the structure at rest; below rated the
    pitch is at its minimum and the rotor speed balances aerodynamic and generator torque;
    above rated the speed is the set point and the pitch balances the torque. The static
    deflections then follow from the linear structure under those loads and gravity.

    Parameters
    ----------
    turbine : Turbine or str
    wind : xarray.Dataset or float
        Field (its start, ``options.trim_window_s``, is averaged) or a steady hub-height
        wind speed (m/s).
    options : SimulationOptions, optional
    controller : ControllerSettings, optional
    **overrides
        Fields of :class:`SimulationOptions`.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    ConfigurationError
        No equilibrium within the pitch and speed limits.
    """
    t = load_turbine(turbine)
    opts = (options or SimulationOptions()).replace(**overrides)
    field_ = steady_wind_field(t, float(wind)) if not isinstance(wind, xr.Dataset) else wind
    setup = _Setup(t, field_, opts, controller)
    return setup.trim()


class _Setup:
    """Everything a run needs, packed once (model, arrays, controller, wind)."""

    def __init__(self, turbine: Turbine, field_: xr.Dataset, opts: SimulationOptions,
                 ctrl: ControllerSettings | None):
        self.turbine = turbine
        self.field = field_
        self.opts = opts
        rigid_speed = opts.parked or opts.fixed_rotor_speed_rpm is not None
        self.model = build_structure(
            turbine, tower_fa_modes=opts.tower_fa_modes, tower_ss_modes=opts.tower_ss_modes,
            drivetrain="rigid" if rigid_speed else opts.drivetrain,
            blade_flap=opts.blade_flap and turbine.blade_structure is not None,
            tower_shapes=opts.tower_shapes)
        n = self.model.n_dof
        locked = np.zeros(n, dtype=bool)
        if rigid_speed:
            locked[self.model.rotor_idx] = True
        self.locked = locked
        self.ctrl = ctrl or controller_settings(turbine, style=opts.controller_style,
                                                dt=opts.controller_dt)
        self.pr = pack_rotor(turbine)
        if opts.tower_potential_flow:
            hz, dd = (np.asarray(v, dtype=float) for v in opts.tower_diameter)
            if hz.shape != dd.shape or hz.size < 2 or np.any(np.diff(hz) <= 0) or np.any(dd <= 0):
                raise ConfigurationError("tower_diameter must be (increasing heights, positive "
                                         "diameters) of equal length >= 2")
            tower_table = (np.ascontiguousarray(hz), np.ascontiguousarray(0.5 * dd))
        else:
            tower_table = (np.zeros(1), np.zeros(1))
        self.tower_table = tower_table
        anem = opts.anemometer_position
        if anem is None:
            anem = (0.0, 0.0, turbine.rotor.hub_height - turbine.tower.height)
        self.ps = K.PackedStructure(*_pack_structure(self.model, turbine, self.pr, locked,
                                                     opts.gravity, anem))
        u_conv = float(field_.attrs.get("mean_wind_speed", 0.0))
        if not u_conv > 0:
            u_conv = max(float(np.mean(field_["u"].values)), 1e-3)
        self.u_conv = u_conv
        self.pw = _pack_wind(field_, _field_arrays(field_), u_conv, turbine.rotor.hub_height,
                             tower_table)

    # ---- trim helpers
    def _trim_wind(self) -> K.PackedWind:
        f = self.field
        src = str(f.attrs.get("source", "<field>"))
        t = f["time"].values
        if int(f.attrs.get("periodic", 0)) and t.size <= 2:
            sel = f
        else:
            t0 = t[0]
            sel = f.isel(time=np.flatnonzero(t <= t0 + self.opts.trim_window_s))
            if sel.sizes["time"] < 1:
                raise InputDataError(f"wind field {src!r} is empty")
        arrs = [np.repeat(a.mean(axis=0, keepdims=True), 2, axis=0)
                for a in _field_arrays(sel)]
        pw = self.pw
        return pw._replace(u=np.ascontiguousarray(arrs[0]), v=np.ascontiguousarray(arrs[1]),
                           w=np.ascontiguousarray(arrs[2]), t0=0.0, dt=1.0, periodic=True)

    def _loads(self, pw, q, pitch, omega):
        n = self.model.n_dof
        Qa = np.zeros(n)
        res = np.zeros(12)
        K.averaged_loads(q, pitch, omega, self.ps, pw, self.pr, 4, 0.0, Qa, res)
        return Qa, res

    def trim(self) -> OperatingPoint:
        opts = self.opts
        m = self.model
        n = m.n_dof
        pc = pack_controller(self.ctrl, opts.dt)
        G = self.ctrl.gearbox_ratio
        pw = self._trim_wind()
        u_mean = float(self._hub_mean(pw))
        q = np.zeros(n)
        q[m.rotor_idx] = math.radians(opts.initial_azimuth_deg)
        s = self.ctrl
        if opts.parked:
            omega = 0.0
            pitch = math.radians(opts.fixed_pitch_deg if opts.fixed_pitch_deg is not None
                                 else 90.0)
            tq = 0.0
            region = "parked"
        elif opts.fixed_rotor_speed_rpm is not None or not opts.controller:
            omega = (opts.fixed_rotor_speed_rpm * _RPM if opts.fixed_rotor_speed_rpm is not None
                     else s.w_reference_lss)
            pitch = math.radians(opts.fixed_pitch_deg) if opts.fixed_pitch_deg is not None \
                else None
            if pitch is None:
                pitch = self._pitch_for_speed(pw, q, omega, pc) if opts.aerodynamics else \
                    s.min_pitch
            tq = (opts.fixed_generator_torque if opts.fixed_generator_torque is not None
                  else float(K.torque_law(pc, omega * G, pitch)))
            region = "fixed"
        elif not opts.aerodynamics:
            omega, pitch, tq, region = s.w_reference_lss, s.min_pitch, 0.0, "no_aero"
        else:
            omega, pitch, tq, region = self._solve_speed_pitch(pw, q, pc)
        Qa, res = (self._loads(pw, q, pitch, omega) if opts.aerodynamics
                   else (np.zeros(n), np.zeros(12)))
        q = self._static(q, Qa, omega, tq)
        if opts.aerodynamics and region in ("below_rated", "above_rated"):
            # once more with the statically deflected structure
            omega, pitch, tq, region = self._solve_speed_pitch(pw, q, pc)
            Qa, res = self._loads(pw, q, pitch, omega)
            q = self._static(q, Qa, omega, tq)
        return OperatingPoint(wind_speed=u_mean, rotor_speed=float(omega), pitch=float(pitch),
                              generator_torque=float(tq), thrust=float(res[0]),
                              aero_torque=float(res[1]), q=q, region=region)

    def _hub_mean(self, pw) -> float:
        u, _, _ = K.wind_at(pw, 0.0, 0.0, 0.0, self.turbine.rotor.hub_height)
        return u

    def _static(self, q0: np.ndarray, Qa: np.ndarray, omega: float, tq: float) -> np.ndarray:
        m = self.model
        ps = self.ps
        n = m.n_dof
        Kk = m.K + omega**2 * m.K_cf
        rhs = Qa + ps.Qg.copy()
        for ik in m.flap_idx:
            rhs[ik] += ps.flap_cf * omega**2
        gen = m.generator_idx if m.generator_idx >= 0 else m.rotor_idx
        rhs[gen] -= m.gearbox_ratio * tq
        free = np.ones(n, dtype=bool)
        free[m.rotor_idx] = False
        if m.generator_idx < 0:
            free[gen] = False
        q = q0.copy()
        idx = np.flatnonzero(free)
        if idx.size:
            rr = rhs[idx] - Kk[np.ix_(idx, ~free)] @ q[~free]
            q[idx] = np.linalg.solve(Kk[np.ix_(idx, idx)], rr)
        return q

    def _pitch_for_speed(self, pw, q, omega, pc) -> float:
        s = self.ctrl
        G = s.gearbox_ratio

        def f(p):
            _, res = self._loads(pw, q, p, omega)
            return res[1] - G * float(K.torque_law(pc, omega * G, p))

        lo, hi = s.min_pitch, math.radians(45.0)
        flo, fhi = f(lo), f(hi)
        if flo <= 0:
            return lo
        if fhi > 0:
            raise ConfigurationError(
                f"no pitch in [{math.degrees(lo):.1f}, 45] deg balances the rotor torque at "
                f"{omega / _RPM:.2f} rpm; lower the wind speed")
        return _brent(f, lo, hi, 1e-7)

    def _solve_speed_pitch(self, pw, q, pc):
        s = self.ctrl
        G = s.gearbox_ratio
        w_ref = s.w_reference_lss
        pmin = s.min_pitch

        def torque_balance(omega, pitch, pitch_cmd):
            _, res = self._loads(pw, q, pitch, omega)
            return res[1] - G * float(K.torque_law(pc, omega * G, pitch_cmd))

        f_ref = torque_balance(w_ref, pmin, pmin)
        if f_ref > 0:
            pitch = self._pitch_for_speed(pw, q, w_ref, pc)
            tq = float(K.torque_law(pc, w_ref * G, pitch))
            return w_ref, pitch, tq, "above_rated"
        w_lo = 0.2 * w_ref
        f_lo = torque_balance(w_lo, pmin, pmin)
        if f_lo < 0:
            raise ConfigurationError(
                "the rotor does not run at this wind speed (aerodynamic torque below the "
                "generator torque at 20 % of rated speed); increase the wind speed")
        omega = _brent(lambda w: torque_balance(w, pmin, pmin), w_lo, w_ref, 1e-9)
        tq = float(K.torque_law(pc, omega * G, pmin))
        return omega, pmin, tq, "below_rated"


# --------------------------------------------------------------------------- simulate
_CHANNEL_UNITS = {
    "Wind1VelX": "m/s", "Wind1VelY": "m/s", "Wind1VelZ": "m/s", "BldPitch1": "deg",
    "BlPitchC1": "deg", "Azimuth": "deg", "RotSpeed": "rpm", "GenSpeed": "rpm",
    "TTDspFA": "m", "TTDspSS": "m", "YawBrTAxp": "m/s^2", "YawBrTAyp": "m/s^2",
    "TwrBsMyt": "kN-m", "TwrBsMxt": "kN-m", "RotThrust": "kN", "RotTorq": "kN-m",
    "RotPwr": "kW", "OoPDefl1": "m", "RtVAvgxh": "m/s", "RtTSR": "-", "RtAeroCt": "-",
    "RtAeroCp": "-", "RtAeroCq": "-", "RtAeroFxh": "N", "RtAeroMxh": "N-m", "RtAeroMyh": "N-m",
    "GenPwr": "kW", "GenTq": "kN-m", "PitchPerturbation": "deg", "YawBrTVxp": "m/s",
    "NacWindVelX": "m/s", "RtVAvgxh_true": "m/s",
}
_SCALE = {
    "BldPitch1": 180 / math.pi, "BlPitchC1": 180 / math.pi, "Azimuth": 180 / math.pi,
    "RotSpeed": 1 / _RPM, "GenSpeed": 1 / _RPM, "TwrBsMyt": 1e-3, "TwrBsMxt": 1e-3,
    "RotThrust": 1e-3, "RotTorq": 1e-3, "GenTq": 1e-3, "GenPwr": 1e-3,
    "PitchPerturbation": 180 / math.pi,
}
_DESCRIPTION = {
    "YawBrTVxp": "tower-top fore-aft velocity (truth; OpenFAST has no such channel)",
    "NacWindVelX": "undisturbed u at the nacelle anemometer (moving with the tower top)",
    "RtVAvgxh_true": "area-weighted disk average of the undisturbed u at the rotor apex "
                     "plane (true rotor-effective wind speed)",
    "PitchPerturbation": "random binary pitch perturbation added to the demand",
    "RtAeroMyh": "aerodynamic tilt moment about the apex (hub y)",
}


def _prepare_field(turbine: Turbine, wind, duration: float, t_start: float) -> xr.Dataset:
    if isinstance(wind, xr.Dataset):
        return wind
    if wind is None:
        return steady_wind_field(turbine, 0.0)
    try:
        u = float(wind)
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"wind must be an xarray.Dataset field or a steady wind speed (m/s), got "
            f"{type(wind).__name__}") from None
    return steady_wind_field(turbine, u)


def _check_field(turbine: Turbine, field_: xr.Dataset, t0: float, t1: float,
                 opts: SimulationOptions) -> None:
    from towerwind.wind import check_field_covers_rotor

    for c in ("u",):
        if c not in field_:
            raise InputDataError(f"wind field {field_.attrs.get('source', '')!r} has no {c!r}")
    for c in ("u", "v", "w"):
        if c in field_ and not np.all(np.isfinite(field_[c].values)):
            raise InputDataError(f"wind field {field_.attrs.get('source', '')!r}: non-finite "
                                 f"values in {c!r}")
    if opts.aerodynamics:
        check_field_covers_rotor(field_, turbine.rotor.hub_height, turbine.rotor.tip_radius)
    if int(field_.attrs.get("periodic", 0)):
        return
    tf = field_["time"].values
    off = float(field_.attrs.get("time_offset_s", 0.0))
    U = float(field_.attrs.get("mean_wind_speed", 1.0)) or 1.0
    R = turbine.rotor.tip_radius
    xmin = -turbine.rotor.overhang - 0.2 * R - 2.0
    xmax = 2.0
    need0 = t0 - xmax / U
    need1 = t1 - xmin / U
    have0 = off + tf[0]
    have1 = off + tf[-1]
    if need0 < have0 - 1e-6 or need1 > have1 + 1e-6:
        raise ConfigurationError(
            f"wind field {field_.attrs.get('source', '')!r} reaches the rotor for simulation "
            f"times [{have0:.2f}, {have1:.2f}] s, but t = {t0:g}..{t1:g} s needs "
            f"[{need0:.2f}, {need1:.2f}] s; shorten the duration or use a longer field")


def simulate(turbine: Turbine | str, wind: xr.Dataset | float | None = None, *,
             duration: float = 600.0, options: SimulationOptions | None = None,
             pitch_perturbation: PitchPerturbation | None = None,
             sensors: SensorConfig | None = None,
             initial_conditions: Mapping[str, float] | None = None, t_start: float = 0.0,
             progress: Callable[[float, float], None] | None = None,
             chunk_duration: float = 10.0, **option_overrides) -> xr.Dataset:
    """Simulate the turbine in a wind field; OpenFAST-named channels.

    Parameters
    ----------
    turbine : Turbine or str
        Turbine or built-in name (e.g. ``"windpact-1.5mw"``).
    wind : xarray.Dataset or float or None
        Full field (:mod:`towerwind.wind`: ``generate_field``, ``read_bts``), a steady
        uniform hub-height wind speed (m/s), or None (still air).
    duration : float (s)
        Simulated time after ``t_start``.
    options : SimulationOptions, optional
        Model options; ``**option_overrides`` replace single fields.
    pitch_perturbation : PitchPerturbation, optional
        Random binary signal added to the collective pitch demand (identification).
    sensors : SensorConfig, optional
        Adds ``<channel>_meas`` with noise and bias; the truth channels stay.
    initial_conditions : mapping, optional
        Overrides of the initial state by OpenFAST name: ``TTDspFA``, ``TTDspSS`` (m, put in
        the first mode), ``OoPDefl`` (m, all blades), ``RotSpeed`` (rpm), ``BlPitch`` (deg),
        ``Azimuth`` (deg).
    t_start : float (s)
        Simulation time of the first sample (the field is sampled at absolute times).
    progress : callable, optional
        ``progress(t_done, t_total)`` after each chunk (seconds of simulated time).
    chunk_duration : float (s)
        Simulated time per kernel call (granularity of ``progress``).
    **option_overrides
        Fields of :class:`SimulationOptions` (unknown names raise TypeError).

    Returns
    -------
    xarray.Dataset
        Channels over ``time`` (s) with OpenFAST names and units (``RtAeroFxh`` N,
        ``TTDspFA`` m, ``GenPwr`` kW, ``BldPitch1`` deg ...), the true rotor-effective wind
        ``RtVAvgxh_true`` (m/s), the perturbation ``PitchPerturbation`` (deg) when used, and
        the settings in ``attrs``.

    Raises
    ------
    ConfigurationError
        Before the run: time step above the RK4 stability limit of the stiffest mode,
        wind field not covering the rotor or the simulated times, mean wind outside
        cut-in..cut-out while operating, inconsistent options.
    TypeError
        Unknown keyword arguments.

    Examples
    --------
    >>> ds = simulate("windpact-1.5mw", 14.0, duration=2.0, blade_flap=False)
    >>> round(float(ds.RotSpeed.mean()), 1), ds.RtAeroFxh.attrs["units"]
    (20.5, 'N')
    """
    wall0 = _time.perf_counter()
    cpu0 = _time.process_time()
    t = load_turbine(turbine)
    opts = (options or SimulationOptions()).replace(**option_overrides)
    duration = float(duration)
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigurationError(f"duration must be > 0 s, got {duration!r}")
    if not (np.isfinite(t_start) and t_start >= 0):
        raise ConfigurationError(f"t_start must be >= 0 s, got {t_start!r}")
    if not (np.isfinite(chunk_duration) and chunk_duration > 0):
        raise ConfigurationError(f"chunk_duration must be > 0 s, got {chunk_duration!r}")
    if pitch_perturbation is not None and not isinstance(pitch_perturbation, PitchPerturbation):
        raise ConfigurationError("pitch_perturbation must be a PitchPerturbation")
    field_ = _prepare_field(t, wind, duration, t_start)
    dt = opts.dt
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise ConfigurationError(f"duration={duration:g} s is shorter than dt={dt:g} s")
    t_end = t_start + n_steps * dt
    # outputs at t_start .. t_end inclusive, as OpenFAST writes them
    n_steps += 1
    _check_field(t, field_, t_start, t_end + dt, opts)
    operating = not opts.parked
    u_hub = float(field_.attrs.get("mean_wind_speed", np.nan))
    c = t.controller
    if operating and opts.aerodynamics and opts.controller and opts.fixed_rotor_speed_rpm is None:
        if not (c.cut_in_wind_speed <= u_hub <= c.cut_out_wind_speed):
            raise ConfigurationError(
                f"mean wind speed {u_hub:g} m/s is outside the operating range "
                f"{c.cut_in_wind_speed:g}..{c.cut_out_wind_speed:g} m/s of {t.name!r}; use a "
                "wind speed inside it, or parked=True")

    setup = _Setup(t, field_, opts, None)
    model = setup.model
    n = model.n_dof
    # stability of the explicit scheme, before any work
    op = setup.trim() if opts.trim else None
    omega0 = op.rotor_speed if op is not None else 0.0
    dt_max, mode, f_mode = stability_limit(model, rotor_speed=omega0,
                                           locked=setup.locked | _rotor_mask(model),
                                           actuator_time_constant=setup.ctrl.actuator_time_constant)
    if dt > dt_max:
        hint = " or drivetrain='rigid'" if mode in ("generator", "rotor") else ""
        raise ConfigurationError(
            f"dt={dt:g} s exceeds the RK4 stability limit {dt_max:.4g} s of the {mode!r} mode "
            f"({f_mode:.3g} Hz); use dt <= {0.9 * dt_max:.3g} s{hint}")

    # initial state
    x = np.zeros(2 * n + 1)
    if op is not None:
        x[:n] = op.q
        x[n + model.rotor_idx] = op.rotor_speed
        if model.generator_idx >= 0:
            x[n + model.generator_idx] = op.rotor_speed
        pitch0 = op.pitch
        tq0 = op.generator_torque
    else:
        x[model.rotor_idx] = math.radians(opts.initial_azimuth_deg)
        pitch0 = math.radians(opts.fixed_pitch_deg if opts.fixed_pitch_deg is not None else 0.0)
        tq0 = opts.fixed_generator_torque or 0.0
        if opts.fixed_rotor_speed_rpm is not None:
            x[n + model.rotor_idx] = opts.fixed_rotor_speed_rpm * _RPM
    x[2 * n] = pitch0
    _apply_initial(x, model, initial_conditions)
    pitch0 = x[2 * n]
    enabled = opts.controller and not opts.parked and opts.fixed_rotor_speed_rpm is None
    fixed_pitch = (math.radians(opts.fixed_pitch_deg) if opts.fixed_pitch_deg is not None
                   else pitch0)
    fixed_torque = opts.fixed_generator_torque if opts.fixed_generator_torque is not None else tq0
    if opts.parked:
        fixed_torque = 0.0
    pc = pack_controller(setup.ctrl, dt, enabled=enabled, fixed_pitch=fixed_pitch,
                         fixed_torque=fixed_torque)
    cs = _controller_state(setup.ctrl, pc, x, model, pitch0, tq0, t_start, dt)

    # perturbation
    times = t_start + dt * np.arange(n_steps)
    if pitch_perturbation is not None:
        prbs = np.radians(pitch_perturbation.signal(times))
    else:
        prbs = np.zeros(n_steps)

    out = np.zeros((n_steps, K.N_OUT))
    Qprev = np.full(n, np.nan)
    chunk = max(1, int(round(chunk_duration / dt)))
    n_bad = 0.0
    done = 0
    kernel_wall = 0.0
    kernel_cpu = 0.0
    while done < n_steps:
        m_steps = min(chunk, n_steps - done)
        w0 = _time.perf_counter()
        c0 = _time.process_time()
        chunk_prbs = np.ascontiguousarray(prbs[done:done + m_steps])
        if opts.aero_coupling == "stages" and opts.aerodynamics:
            n_bad += K.run_chunk_stages(x, cs, Qprev, t_start + done * dt, dt, m_steps,
                                        chunk_prbs, setup.ps, setup.pw, setup.pr, pc,
                                        out[done:done + m_steps], setup.ctrl.style == "ach")
        else:
            n_bad += K.run_chunk(x, cs, Qprev, t_start + done * dt, dt, m_steps, chunk_prbs,
                                 setup.ps, setup.pw, setup.pr, pc, out[done:done + m_steps],
                                 bool(opts.aerodynamics), setup.ctrl.style == "ach")
        kernel_wall += _time.perf_counter() - w0
        kernel_cpu += _time.process_time() - c0
        done += m_steps
        if not np.all(np.isfinite(x)):
            raise ConfigurationError(
                f"the simulation diverged at t = {t_start + done * dt:.2f} s (non-finite "
                "state); reduce dt or check the turbine description")
        if progress is not None:
            progress(done * dt, n_steps * dt)

    ds = _to_dataset(out, t, setup, opts, field_, op, pitch_perturbation is not None)
    ds.attrs.update({
        "turbine": t.name,
        # a deck's or YAML's name alone cannot be loaded again (identify, evaluate)
        "turbine_source": str(Path(t.source).resolve()) if t.source and Path(t.source).is_file()
        else "",
        "duration_s": (n_steps - 1) * dt,
        "t_start_s": float(t_start),
        "dt": dt,
        "wind_source": str(field_.attrs.get("source", "")),
        "wind_mean_speed": u_hub,
        "wind_turbulence_intensity": float(field_.attrs.get("turbulence_intensity", np.nan)),
        "wind_seed": int(field_.attrs.get("seed", -1)),
        "dof_names": ",".join(model.dof_names),
        "tower_shape_source": model.tower_shape_source,
        "bem_unconverged_element_solves": int(n_bad),
        "pitch_perturbation_amplitude_deg": (pitch_perturbation.amplitude_deg
                                             if pitch_perturbation else 0.0),
        "pitch_perturbation_clock_s": pitch_perturbation.clock_s if pitch_perturbation else 0.0,
        "pitch_perturbation_seed": (-1 if pitch_perturbation is None
                                    or pitch_perturbation.seed is None
                                    else int(pitch_perturbation.seed)),
        "stability_limit_dt_s": float(dt_max) if np.isfinite(dt_max) else -1.0,
        "kernel_wall_s": kernel_wall,
        "kernel_cpu_s": kernel_cpu,
        "wall_s": _time.perf_counter() - wall0,
        "cpu_s": _time.process_time() - cpu0,
    })
    if op is not None:
        ds.attrs.update({"trim_region": op.region, "trim_wind_speed": op.wind_speed,
                         "trim_rotor_speed_rpm": op.rotor_speed / _RPM,
                         "trim_pitch_deg": math.degrees(op.pitch),
                         "trim_thrust_N": op.thrust})
    ds.attrs.update(opts.to_attrs())
    ds.attrs.update(setup.ctrl.to_attrs())
    if sensors is not None:
        ds = apply_sensors(ds, sensors)
        ds.attrs["sensor_seed"] = -1 if sensors.seed is None else int(sensors.seed)
    return ds


def _rotor_mask(model: StructuralModel) -> np.ndarray:
    m = np.zeros(model.n_dof, dtype=bool)
    m[model.rotor_idx] = True
    return m


def _apply_initial(x: np.ndarray, model: StructuralModel, ic) -> None:
    if not ic:
        return
    n = model.n_dof
    known = {"TTDspFA", "TTDspSS", "OoPDefl", "RotSpeed", "BlPitch", "Azimuth"}
    bad = set(ic) - known
    if bad:
        raise TypeError(f"unrecognized initial condition(s) {sorted(bad)}; known: {sorted(known)}")
    for name, v in ic.items():
        v = float(v)
        if not np.isfinite(v):
            raise ConfigurationError(f"initial condition {name} must be finite, got {v!r}")
        if name == "TTDspFA":
            if model.fa_idx.size == 0:
                raise ConfigurationError("TTDspFA initial condition needs tower_fa_modes >= 1")
            for i in model.fa_idx:
                x[i] = 0.0
            x[model.fa_idx[0]] = v / model.fa_top[model.fa_idx[0]]
        elif name == "TTDspSS":
            if model.ss_idx.size == 0:
                raise ConfigurationError("TTDspSS initial condition needs tower_ss_modes >= 1")
            for i in model.ss_idx:
                x[i] = 0.0
            x[model.ss_idx[0]] = v / model.ss_top[model.ss_idx[0]]
        elif name == "OoPDefl":
            for i in model.flap_idx:
                x[i] = v
        elif name == "RotSpeed":
            x[n + model.rotor_idx] = v * _RPM
            if model.generator_idx >= 0:
                x[n + model.generator_idx] = v * _RPM
        elif name == "BlPitch":
            x[2 * n] = math.radians(v)
        elif name == "Azimuth":
            x[model.rotor_idx] = math.radians(v)


def _controller_state(s: ControllerSettings, pc: K.PackedController, x: np.ndarray,
                      model: StructuralModel, pitch0: float, tq0: float, t_start: float,
                      dt: float) -> np.ndarray:
    """Controller state consistent with a steady start at pitch0 and the initial speed."""
    n = model.n_dof
    cs = np.zeros(K.CS_SIZE)
    h = effective_period(s, dt)
    cs[K.CS_T_LAST] = t_start - h
    w_rot = x[n + model.rotor_idx]
    ig = model.generator_idx if model.generator_idx >= 0 else model.rotor_idx
    w_gen = x[n + ig] * s.gearbox_ratio
    cs[K.CS_OMEGA_F] = w_gen if s.style == "baseline" else w_rot
    cs[K.CS_CMD] = pitch0
    cs[K.CS_TORQUE] = tq0
    w_lss = w_gen / s.gearbox_ratio if s.style == "baseline" else w_rot
    err = w_lss - s.w_reference_lss
    if s.style == "baseline":
        gk = float(K.gain_schedule(pc, pitch0))
        if s.rosco_integral:
            cs[K.CS_INTEG] = min(max(pitch0 - gk * s.kp * err, s.min_pitch), s.max_pitch)
        elif s.ki > 0:
            integ = (pitch0 / gk - s.kp * err) / s.ki
            lo, hi = s.min_pitch / (gk * s.ki), s.max_pitch / (gk * s.ki)
            cs[K.CS_INTEG] = min(max(integ, lo), hi)
        cs[K.CS_PD] = err  # derivative filter at rest
    else:
        gs = float(K.gain_schedule(pc, pitch0))
        u1 = gs * err
        pd = s.kp * u1  # steady output of the PD filter
        if s.derivative_filter > 0:
            b = (s.kp - s.kd / s.derivative_filter) / s.derivative_filter
            cs[K.CS_PD] = s.derivative_filter * b * u1
        cs[K.CS_ERR] = u1
        phi_needed = pitch0
        if pitch0 <= s.min_pitch + 1e-12 and pc.aw_gain > 0:
            # saturated at fine pitch: the integrator settles where its two inputs balance
            phi_needed = s.min_pitch + s.ki * u1 / (pc.aw_gain * gs) if gs > 0 else s.min_pitch
            cs[K.CS_AWIND] = phi_needed - s.min_pitch
        cs[K.CS_INTEG] = phi_needed - pd
    return cs


def _to_dataset(out: np.ndarray, t: Turbine, setup: _Setup, opts: SimulationOptions,
                field_: xr.Dataset, op: OperatingPoint | None, with_prbs: bool) -> xr.Dataset:
    from towerwind.io import record_from_arrays

    cols = {name: out[:, i] for i, name in enumerate(K.OUT_NAMES)}
    time = cols.pop("Time")
    n_bad = cols.pop("BEMNotConverged")
    del n_bad
    if not with_prbs:
        cols.pop("PitchPerturbation")
    if not setup.model.flap_idx.size:
        cols.pop("OoPDefl1")
    rho = t.air_density
    A = t.rotor.swept_area
    R = t.rotor.tip_radius
    v = cols["RtVAvgxh"]
    omega = cols["RotSpeed"]
    with np.errstate(divide="ignore", invalid="ignore"):
        qdyn = 0.5 * rho * A * v**2
        safe = np.abs(v) > 1e-6
        cols["RtTSR"] = np.where(safe, omega * R / np.where(safe, v, 1.0), 0.0)
        cols["RtAeroCt"] = np.where(safe, cols["RtAeroFxh"] / np.where(safe, qdyn, 1.0), 0.0)
        cols["RtAeroCq"] = np.where(safe, cols["RtAeroMxh"] / np.where(safe, qdyn * R, 1.0), 0.0)
        cols["RtAeroCp"] = np.where(
            safe, cols["RtAeroMxh"] * omega / np.where(safe, qdyn * v, 1.0), 0.0)
    cols["RotPwr"] = cols["RotTorq"] * omega
    _SCALE_ALL = dict(_SCALE, RotPwr=1e-3)
    data = {k: (vv * _SCALE_ALL.get(k, 1.0)) for k, vv in cols.items()}
    truth = _true_rotor_wind(t, field_, time)
    if truth is not None:
        data["RtVAvgxh_true"] = truth
    units = {k: _CHANNEL_UNITS.get(k, "") for k in data}
    ds = record_from_arrays(time, data, units, source=f"towerwind.sim.simulate ({t.name})")
    for k, d in _DESCRIPTION.items():
        if k in ds:
            ds[k].attrs["description"] = d
    return ds


def _true_rotor_wind(t: Turbine, field_: xr.Dataset, time: np.ndarray) -> np.ndarray | None:
    """Area-weighted disk average of the undisturbed u at the apex plane, at ``time``.

    None when the field cannot give it (still air, or a grid not covering the rotor when
    the aerodynamics are off).
    """
    from towerwind.wind import rotor_effective_wind_speed

    if not float(field_.attrs.get("mean_wind_speed", 0.0)) > 0:
        return None
    xs, _, _ = _shaft_frame(t)
    x_apex = -t.rotor.overhang * xs[0]
    try:
        da = rotor_effective_wind_speed(field_, t.rotor.hub_height, t.rotor.tip_radius,
                                        t.rotor.hub_radius, "area", x=x_apex, time=time,
                                        outside="clamp")
    except (ConfigurationError, InputDataError):
        return None
    v = np.asarray(da.values, dtype=float)
    return v if np.all(np.isfinite(v)) else None
