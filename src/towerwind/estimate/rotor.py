"""Rotor-based wind estimation: the ROSCO-style extended Kalman filter (WE_Mode = 2).

Own implementation from the published equations (ROSCO documentation; Brandetti et
al.): states rotor speed Omega, turbulent wind v_t and mean wind v_m, wind v = v_t + v_m,

.. math::

    J \\dot\\Omega = Q_a(v, \\Omega, \\beta) - N Q_g / \\eta, \\qquad
    \\dot v_t = -\\frac{\\pi v_m}{2 L} v_t + w_t, \\qquad \\dot v_m = w_m,

with Q_a = 1/2 rho pi R^3 C_Q(lambda, beta) v^2 from the BEM surface, the rotor speed as
the only measurement, and ROSCO's published constants L = 6 R, TI = 0.18,
R_m = 0.02 (rad/s)^2, Q_11 = 1e-5, Q_22 = pi v_m^3 TI^2 / L, Q_33 = 4/600.
Discretised with explicit Euler at the record's sample time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from towerwind.estimate import _kernels as kn
from towerwind.estimate.inverse_aero import AeroSurface
from towerwind.exceptions import ConfigurationError, InputDataError, NotOperatingError

__all__ = ["ROSCO_CONSTANTS", "RotorEKF", "aero_block", "generator_torque_lss"]

#: ROSCO's published wind-speed-estimator constants (WE_Mode = 2).
ROSCO_CONSTANTS: dict[str, float] = {"L_over_R": 6.0, "TI": 0.18, "R_m": 0.02, "Q11": 1e-5,
                                     "Q33": 4.0 / 600.0}


def aero_block(surface: AeroSurface, turbine: Any, *, air_density: float | None = None,
               thrust_scale: float = 1.0, torque_scale: float = 1.0) -> np.ndarray:
    """Pack radius, density, inertia, gearbox, the C_T/C_Q tables and the stall-side
    tip-speed ratio per pitch (:meth:`AeroSurface.stall_tsr`) for the kernels.

    Parameters
    ----------
    surface : AeroSurface
    turbine : Turbine
        For the drivetrain inertia (J = J_rotor + N^2 J_gen), gearbox ratio, efficiency.
    air_density : float (kg/m^3), optional
    thrust_scale, torque_scale : float (-)
        Calibration factors on C_T and C_Q.
    """
    dtr = turbine.drivetrain
    N = dtr.gearbox_ratio
    J = dtr.rotor_inertia + N**2 * dtr.generator_inertia
    rho = turbine.air_density if air_density is None else float(air_density)
    ct, cq = surface.regular_tables()
    # stall-side limit of the operating branch, on a regular pitch grid (rad)
    dpb = 0.5
    bet = np.arange(surface.pitch_deg[0], surface.pitch_deg[-1] + 1e-9, dpb)
    stall = np.concatenate([[bet.size, math.radians(bet[0]), math.radians(dpb)],
                            surface.stall_tsr(bet)])
    return np.concatenate([[surface.tip_radius, rho, J, N, dtr.gearbox_efficiency,
                            thrust_scale, torque_scale], ct, cq, stall])


def fill_from_last(v: np.ndarray, sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """A copy of ``v`` whose ``targets`` hold the value of the last ``sources`` sample before
    them (the first source for targets before it); ``sources`` must not be empty."""
    idx = np.where(sources, np.arange(v.size), -1)
    np.maximum.accumulate(idx, out=idx)
    idx[idx < 0] = int(np.argmax(sources))
    out = np.array(v, dtype=float)
    out[targets] = out[idx[targets]]
    return out


def hold_operating_inputs(ds: xr.Dataset, pitch: np.ndarray, torque: np.ndarray,
                          rotor_speed: np.ndarray, like: str | None = None
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Pitch and generator torque with NaN dropouts held at the last finite value.

    A filter fed one NaN keeps a NaN state for good: a 10-sample gap in GenTq made every
    later output of a whole-record run NaN. Held (as ``like``, when given, holds them
    online) and warned with the counts (samples of a stopped rotor are not counted).

    Raises
    ------
    InputDataError
        A channel without a single finite sample.
    """
    import warnings

    src = ds.attrs.get("source", "record")
    turning = np.asarray(rotor_speed, float) > 1e-3
    out, notes = [], []
    for name, v in (("BldPitch1", pitch), ("GenTq", torque)):
        v = np.asarray(v, float)
        bad = ~np.isfinite(v)
        if bad.any():
            # held from the last finite sample of a turning rotor, as step holds it: what
            # a stopped turbine reports (feathered pitch, no torque) is never carried over
            src_ok = ~bad & turning
            if not src_ok.any():
                raise InputDataError(f"{src}: {name} has no finite sample while the rotor "
                                     "turns")
            fill = bad & turning
            if fill.any():
                notes.append(f"{name} {int(fill.sum())}")
            v = fill_from_last(v, src_ok, fill)
        out.append(v)
    if notes:
        as_ = f" (as {like} does)" if like else ""
        warnings.warn(f"{src}: NaN samples in {', '.join(notes)}: held at the last finite "
                      f"value{as_}", UserWarning, stacklevel=3)
    return out[0], out[1]


def steady_torque_wind(ab: np.ndarray, tsr_max: float, rotor_speed: float, pitch: float,
                       generator_torque: float) -> float | None:
    """Wind (m/s) of the steady torque balance on the operating branch, or None.

    Q_a(U, Omega, beta) = N Q_g / eta with lambda between the stall-side limit
    (:meth:`AeroSurface.stall_tsr`) and ``tsr_max`` (the surface's end), on the aero
    block ``ab`` of :func:`aero_block`. Rotor speed in rad/s, pitch in rad, generator
    torque in N m on the high-speed shaft. None when there is no such wind (rotor not
    turning, no or negative generator torque).
    """
    om = float(rotor_speed)
    if not (om > 1e-3 and math.isfinite(generator_torque) and generator_torque > 0
            and math.isfinite(pitch)):
        return None
    lam_lo = kn.stall_tsr(ab, float(pitch))
    lam = np.linspace(lam_lo, float(tsr_max), 600)
    U = np.ascontiguousarray(om * ab[0] / lam)
    F = np.empty(lam.size)
    Q = np.empty(lam.size)
    kn.aero_loads_run(ab, U, np.full(lam.size, om), np.full(lam.size, float(pitch)), F, Q)
    need = ab[3] * generator_torque / ab[4]
    # Q falls with lambda on this branch (the wind falls): the first sign change
    below = np.nonzero(Q <= need)[0]
    if below.size == 0 or below[0] == 0:
        return None
    i = below[0]
    w = (Q[i - 1] - need) / (Q[i - 1] - Q[i])
    return float(U[i - 1] + w * (U[i] - U[i - 1]))


#: Rotor speed (rad/s, 0.0095 rpm) at and below which the rotor counts as stopped, in
#: ``run`` and ``step`` alike
OPERATING_MIN_RAD_S = 1e-3


def _si_start(rotor_speed: float | None, pitch: float | None, rotor_speed_rpm: float | None,
              pitch_deg: float | None) -> tuple[float | None, float | None]:
    """A restart's rotor speed (rad/s) and pitch (rad) from either unit form."""
    if rotor_speed_rpm is not None:
        if rotor_speed is not None:
            raise ConfigurationError("give rotor_speed (rad/s) or rotor_speed_rpm, not both")
        rotor_speed = float(rotor_speed_rpm) * math.pi / 30
    if pitch_deg is not None:
        if pitch is not None:
            raise ConfigurationError("give pitch (rad) or pitch_deg, not both")
        pitch = math.radians(float(pitch_deg))
    return rotor_speed, pitch


def generator_torque_lss(ds: xr.Dataset) -> np.ndarray:
    """Generator torque channel ``GenTq`` (HSS) in N m (the kernels apply the gearbox)."""
    from towerwind.io import channel_si

    return channel_si(ds, "GenTq")


class RotorEKF:
    """ROSCO-style EKF wind-speed estimator on the rotor-speed equation.

    Parameters
    ----------
    turbine : Turbine or str
    surface : AeroSurface, optional
        C_Q surface (default: the BEM surface of the turbine).
    torque_scale : float (-)
        Calibration factor on C_Q (1 = uncalibrated BEM).
    air_density : float (kg/m^3), optional
    L_over_R, TI, R_m, Q11, Q33 : float, optional
        ROSCO constants (defaults :data:`ROSCO_CONSTANTS`).
    initial_wind : float (m/s), optional
        Start of v_m. By default the filter starts from the wind of the first sample's
        steady torque balance on the operating branch (:func:`steady_torque_wind`, as
        :class:`~towerwind.estimate.FusedEstimator` does), the rated wind when there is
        none. Started at the rated wind far above rated (high pitch), the filter can
        settle on a spurious low-wind solution: 2.5-3 m/s for 25 m/s on the BAR_10 rotor.
    """

    def __init__(self, turbine: Any = None, *, surface: AeroSurface | None = None,
                 torque_scale: float = 1.0, air_density: float | None = None,
                 L_over_R: float | None = None, TI: float | None = None, R_m: float | None = None,
                 Q11: float | None = None, Q33: float | None = None,
                 initial_wind: float | None = None, **kwargs: Any) -> None:
        if kwargs:
            raise TypeError(f"RotorEKF() got unrecognized keyword argument(s): "
                            f"{', '.join(sorted(kwargs))}")
        self.turbine = turbine
        self.surface = surface
        self.torque_scale = torque_scale
        self.air_density = air_density
        self.L_over_R = L_over_R
        self.TI = TI
        self.R_m = R_m
        self.Q11 = Q11
        self.Q33 = Q33
        self.initial_wind = initial_wind

    def _c(self, name: str) -> float:
        v = getattr(self, name)
        return ROSCO_CONSTANTS[name] if v is None else float(v)

    def fit(self, ds: xr.Dataset | None = None, *, dt: float | None = None) -> RotorEKF:
        """Build the filter for a sample time (from ``ds`` or ``dt``); returns self."""
        from towerwind.turbine import Turbine, load_turbine

        t = self.turbine if isinstance(self.turbine, Turbine) else load_turbine(self.turbine)
        self.turbine_ = t
        self.surface_ = self.surface or AeroSurface.from_turbine(t)
        if ds is not None:
            dt = float(np.median(np.diff(ds["time"].values)))
        if dt is None or not dt > 0:
            raise ConfigurationError("RotorEKF.fit needs a record or dt > 0 s")
        self.dt_ = float(dt)
        ab = aero_block(self.surface_, t, air_density=self.air_density,
                        torque_scale=self.torque_scale)
        R = self.surface_.tip_radius
        self._const = np.concatenate([[dt, self._c("L_over_R") * R, self._c("TI"),
                                       self._c("R_m"), self._c("Q11"), self._c("Q33")], ab])
        self._ab = ab
        self.reset()
        return self

    def steady_wind(self, rotor_speed: float, pitch: float,
                    generator_torque: float) -> float | None:
        """Wind (m/s) of the steady torque balance (:func:`steady_torque_wind`), or None;
        rotor speed in rad/s, pitch in rad, generator torque in N m (HSS)."""
        return steady_torque_wind(self._ab, float(self.surface_.tsr[-1]), rotor_speed, pitch,
                                  generator_torque)

    def reset(self, rotor_speed: float | None = None, wind: float | None = None, *,
              rotor_speed_rpm: float | None = None) -> None:
        """Restart at a rotor speed (rad/s, default rated; or ``rotor_speed_rpm``, the unit
        of :meth:`step`) and mean wind (m/s).

        Without ``wind`` :meth:`step` restarts at its next sample: at ``initial_wind``
        when one is set, else from that sample's steady torque balance
        (:meth:`steady_wind`), as :meth:`run` does at each first operating sample.
        """
        rotor_speed, _ = _si_start(rotor_speed, None, rotor_speed_rpm, None)
        self._start_pending = wind is None
        t = self.turbine_
        om = t.controller.rated_rotor_speed_rpm * math.pi / 30 if rotor_speed is None \
            else rotor_speed
        v = wind if wind is not None else (
            self.initial_wind if self.initial_wind is not None
            else t.controller.rated_wind_speed)
        w = np.zeros(13)
        w[0] = om
        w[2] = v
        w[3:12] = np.diag([0.01, 1.0, 1.0]).ravel()
        self._work = w

    def step(self, rotor_speed_rpm: float, pitch_deg: float, generator_torque: float) -> float:
        """One sample: rotor speed (rpm), pitch (deg), generator torque (N m, HSS) -> wind (m/s)."""
        if not rotor_speed_rpm * math.pi / 30 > OPERATING_MIN_RAD_S:
            # the next operating sample restarts the filter, as run does after a stop
            self._start_pending = True
            raise NotOperatingError(f"rotor_speed_rpm={rotor_speed_rpm!r}: the rotor EKF needs "
                                    "an operating rotor (> 0.01 rpm)")
        # a NaN pitch or torque is held at the channel's last finite value, as run does:
        # one NaN would leave the filter's state NaN for good
        last = getattr(self, "_last_inputs", (None, None))
        p = pitch_deg if pitch_deg == pitch_deg else last[0]
        q = generator_torque if generator_torque == generator_torque else last[1]
        if p is None or q is None:
            raise InputDataError(f"pitch_deg={pitch_deg!r}, generator_torque="
                                 f"{generator_torque!r}: NaN before any finite value")
        self._last_inputs = (p, q)
        om = rotor_speed_rpm * math.pi / 30
        if self._start_pending:
            start = self.initial_wind if self.initial_wind is not None else self.steady_wind(
                om, math.radians(p), float(q))
            self.reset(rotor_speed=om, wind=start)
            self._start_pending = False
        return kn.rotor_ekf_step(self._const, self._work, om, math.radians(p), float(q))

    def run(self, ds: xr.Dataset, *, rotor_speed: np.ndarray | None = None,
            prefix: str = "_rotor") -> xr.Dataset:
        """Whole record (needs ``RotSpeed``, ``BldPitch1``, ``GenTq``).

        Returns
        -------
        xarray.Dataset
            ``RtVAvgxh{prefix}_est`` (m/s) and ``not_operating`` (bool).
        """
        from towerwind.io import channel_si, require_channels

        require_channels(ds, ["RotSpeed", "BldPitch1", "GenTq"])
        if not hasattr(self, "_const"):
            self.fit(ds)
        om = channel_si(ds, "RotSpeed") if rotor_speed is None else np.asarray(rotor_speed, float)
        if not np.any(om > OPERATING_MIN_RAD_S):
            raise NotOperatingError(f"{ds.attrs.get('source', 'record')}: RotSpeed <= 0 "
                                    "throughout: the turbine is not operating")
        pit = channel_si(ds, "BldPitch1")
        qg = generator_torque_lss(ds)
        if om.size != pit.size:
            raise InputDataError("rotor_speed length differs from the record")
        pit, qg = hold_operating_inputs(ds, pit, qg, om)
        U = np.empty(om.size)
        omh = np.empty(om.size)
        om = np.ascontiguousarray(om)
        pit = np.ascontiguousarray(pit)
        qg = np.ascontiguousarray(qg)
        notop = ~(om > OPERATING_MIN_RAD_S)
        # the filter (re)starts at the first operating sample and after every stop, from
        # that sample's steady torque balance: the state from before a stop says nothing
        # about the wind after it (the stopped samples themselves are not estimated)
        starts = np.flatnonzero(~notop & np.r_[True, notop[:-1]])
        ends = np.r_[starts[1:], om.size]
        U[:] = np.nan
        omh[:] = np.nan
        for a, b in zip(starts, ends, strict=True):
            start = None if self.initial_wind is not None else self.steady_wind(
                float(om[a]), float(pit[a]), float(qg[a]))
            self.reset(rotor_speed=float(om[a]), wind=start)
            self._start_pending = False
            kn.rotor_ekf_run(self._const, self._work, om[a:b], pit[a:b], qg[a:b], U[a:b],
                             omh[a:b])
        U[notop] = np.nan
        out = xr.Dataset(coords={"time": ds["time"].values})
        out[f"RtVAvgxh{prefix}_est"] = ("time", U, {"units": "m/s",
                                                    "long_name": "ROSCO-style EKF wind"})
        out["not_operating"] = ("time", notop)
        return out
