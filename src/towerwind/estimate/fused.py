"""Fused rotor + tower extended Kalman filter for the rotor-effective wind.

States s = [Omega, x_tower (n), U, b]:

* Omega (rad/s): rotor speed, J dOmega/dt = Q_a(U, Omega, beta) - N Q_g / eta;
* x_tower: the identified tower model (sysid), driven by the aerodynamic thrust
  F(U, Omega, beta) = 1/2 rho pi R^2 C_T(lambda, beta) U^2 from the BEM surface;
* U (m/s): rotor-effective *relative* wind (what the rotor sees, cf. AeroDyn's
  ``RtVAvgxh``), a random walk;
* b: a slow bias of the thrust model in the tower's scaled input units (absorbs the
  BEM-vs-reality thrust error at low frequency so it does not bias U).

Measurements: rotor speed and the tower outputs (deflection, acceleration, moment).
The rotor-speed equation (measured generator torque and rotor speed) pins U. The tower
states carry the identification's process noise, which explains the tower motion
without the wind, so on the shared OpenFAST records the tower rows get almost no weight
on U: the wind is the same, to 0.001 m/s, with the record's tower channel, an unrelated
one or none (``benchmarks/estimate_tower_contribution.py``, docs/estimate.md). What the
tower channel improves is the thrust output, through ``thrust_correction`` below.

Calibrated variant (the default best method, ``"fused"`` in the pipeline whenever the
calibration has a correction; ``"fused-ekf"`` is the filter without it): with a
:class:`~towerwind.estimate.correction.DynamicCorrection` fitted on a calibration record
(:meth:`FusedEstimator.calibrate` with ``dynamic=True``) the wind output is corrected by
a mean-preserving causal filter of the increments of (U, Omega, beta), and the thrust
output is the calibrated BEM thrust at the corrected wind, k_T F_BEM(U_c, Omega, beta).
When the calibration record has the aerodynamic thrust (``RtAeroFxh``), a second
correction of the same kind (``thrust_correction``) adds to that thrust a causal filter of
the increments of the *measured* tower channel(s), lags 0.01-6.4 s: near and below the
tower mode the tower sees the thrust better than the steady map at the estimated wind
does. It changes the thrust output of :meth:`FusedEstimator.run` only, not the wind.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import xarray as xr

from towerwind.estimate import _kernels as kn
from towerwind.estimate.correction import (
    THRUST_CORRECTION_LAGS_S,
    CalibrationRangeWarning,
    DynamicCorrection,
)
from towerwind.estimate.inverse_aero import AeroSurface
from towerwind.estimate.rotor import (
    OPERATING_MIN_RAD_S,
    _si_start,
    aero_block,
    fill_from_last,
    generator_torque_lss,
    hold_operating_inputs,
    steady_torque_wind,
)
from towerwind.estimate.tower import TowerModel, default_measurement_noise
from towerwind.exceptions import (
    ConfigurationError,
    InputDataError,
    NotOperatingError,
    PlausibilityWarning,
)

__all__ = ["FUSED_DEFAULTS", "FusedEstimator"]

#: operating steps over which :meth:`FusedEstimator.step` checks the units once (5 s at 100 Hz)
MONITOR_STEPS = 500

#: :meth:`FusedEstimator.step` watches for a pitch in radians in blocks of this many
#: operating seconds: long enough that a rotor held at rated speed and torque has
#: pitched beyond 1 deg
PITCH_MONITOR_S = 60.0
#: blocks watched at most, until one runs at rated speed and torque 90 % of the time
PITCH_MONITOR_BLOCKS = 10
#: a pitch that never exceeds this (deg) in such a block is warned as radians
PITCH_MONITOR_MAX_DEG = 0.5

_RPM = math.pi / 30.0
_DEG = math.pi / 180.0


def _modal_transform(A: np.ndarray, max_cond: float = 1e6) -> np.ndarray | None:
    """Real modal transformation x = T z of ``A`` (block diagonal T^-1 A T), or None.

    None when the eigenvector matrix is ill-conditioned (defective or nearly repeated
    poles), where the similarity would cost accuracy; the filter then stays in the
    model's own coordinates.
    """
    from towerwind.estimate.tower import _modal_blocks

    if A.shape[0] < 3:
        return None
    T, _, _ = _modal_blocks(A)
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > max_cond:
        return None
    return T


def _row_ranges(A: np.ndarray, A_orig: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest column range [lo, hi) per row holding every entry of ``A`` that matters.

    Entries below 1e-12 of the largest one (the off-block round-off of a modal
    transformation) are dropped.
    """
    n = A.shape[0]
    tol = 1e-12 * max(np.abs(A).max(), np.abs(A_orig).max(), 1e-300)
    lo = np.zeros(n, dtype=int)
    hi = np.full(n, n, dtype=int)
    for i in range(n):
        nz = np.nonzero(np.abs(A[i]) > tol)[0]
        if nz.size:
            lo[i], hi[i] = nz[0], nz[-1] + 1
        else:
            lo[i] = hi[i] = 0
    return lo, hi

#: Documented defaults (tuned on NREL 5MW s1403, see docs/estimate.md).
FUSED_DEFAULTS: dict[str, float] = {
    "wind_noise": 0.3,  # m/s/sqrt(s): random-walk intensity of U
    "bias_noise": 0.002,  # scaled thrust units/sqrt(s): random walk of the thrust bias b
    "rotor_speed_noise": 0.002,  # rad/s: rotor speed measurement sigma
    "rotor_process_noise": 1e-3,  # rad/s/sqrt(s): unmodelled rotor torque
    "process_noise_scale": 1.0,  # factor on the tower model's Q
}


def _fitted_correction(value: Any, name: str, dt: float) -> DynamicCorrection | None:
    """``value`` (a DynamicCorrection, its dict or None) as a fitted correction at ``dt``."""
    if value is None:
        return None
    corr = DynamicCorrection.from_dict(value) if isinstance(value, dict) else value
    if not isinstance(corr, DynamicCorrection):
        raise ConfigurationError(f"{name} must be a DynamicCorrection or its dict, "
                                 f"got {type(corr).__name__}")
    corr.check_dt(dt, source="tower model")
    return corr


def _hold_dropouts(Y: np.ndarray) -> np.ndarray:
    """Columns of ``Y`` with each NaN replaced by the last finite value before it (the
    first finite value before the first one; zero for a column without any)."""
    Y = np.array(Y, float).reshape(len(Y), -1)
    for j in range(Y.shape[1]):
        bad = ~np.isfinite(Y[:, j])
        if bad.all():
            Y[:, j] = 0.0
        elif bad.any():
            Y[:, j] = fill_from_last(Y[:, j], ~bad, bad)
    return Y


class FusedEstimator:
    """EKF on [rotor speed, tower states, wind, thrust bias] (rotor + tower fusion).

    Parameters
    ----------
    model : TowerModel, StateSpaceModel or path
        Identified tower model (input ``RtAeroFxh``).
    turbine : Turbine or str
        Drivetrain and rotor of the turbine.
    surface : AeroSurface, optional
        BEM C_T/C_Q surface (default: computed for the turbine).
    thrust_scale, torque_scale : float (-)
        Calibration factors on C_T and C_Q (:meth:`calibrate`).
    wind_noise, bias_noise, rotor_speed_noise, rotor_process_noise, process_noise_scale
        Filter tuning; defaults :data:`FUSED_DEFAULTS`.
    measurement_noise : float or sequence (SI), optional
        Tower sensor noise (default per channel).
    air_density : float (kg/m^3), optional
    correction : DynamicCorrection or dict, optional
        Fitted dynamic correction of the wind output (inputs: estimate, rotor speed,
        pitch), or its :meth:`DynamicCorrection.to_dict` form; set by
        :meth:`calibrate` with ``dynamic=True``.
    thrust_correction : DynamicCorrection or dict, optional
        Fitted correction of the thrust output (inputs: the tower model's output
        channels, SI); needs ``correction``. Set by :meth:`calibrate` with
        ``dynamic=True`` when the record has ``RtAeroFxh``.

    Attributes
    ----------
    inputs_held : bool
        After :meth:`step`: the pitch or generator torque was NaN and its last finite
        value was used.

    Notes
    -----
    The dynamic corrections are faded in linearly over their longest lag (by default
    1.6 s for the wind, 6.4 s for the thrust) after every start, restart (after a stop)
    or :meth:`reset`, while their history fills: their lead terms would otherwise amplify
    the filter's own first-second convergence (errors up to 5 m/s on s1401).
    """

    #: Run in the tower model's modal coordinates (off only to test the equivalence).
    _modal = True
    _last_inputs = None
    inputs_held = False

    def __init__(self, model: Any = None, turbine: Any = None, *,
                 surface: AeroSurface | None = None, thrust_scale: float = 1.0,
                 torque_scale: float = 1.0, wind_noise: float | None = None,
                 bias_noise: float | None = None, rotor_speed_noise: float | None = None,
                 rotor_process_noise: float | None = None,
                 process_noise_scale: float | None = None, measurement_noise: Any = None,
                 air_density: float | None = None, correction: Any = None,
                 thrust_correction: Any = None, **kwargs: Any) -> None:
        if kwargs:
            raise TypeError(f"FusedEstimator() got unrecognized keyword argument(s): "
                            f"{', '.join(sorted(kwargs))}")
        self.model = model
        self.turbine = turbine
        self.surface = surface
        self.thrust_scale = thrust_scale
        self.torque_scale = torque_scale
        self.wind_noise = wind_noise
        self.bias_noise = bias_noise
        self.rotor_speed_noise = rotor_speed_noise
        self.rotor_process_noise = rotor_process_noise
        self.process_noise_scale = process_noise_scale
        self.measurement_noise = measurement_noise
        self.air_density = air_density
        self.correction = correction
        self.thrust_correction = thrust_correction

    @classmethod
    def from_model(cls, path_or_model: Any, turbine: Any, *, calibrated: bool = True,
                   **kwargs: Any) -> FusedEstimator:
        """Create and :meth:`fit` from a tower model file/object and a turbine.

        With ``calibrated`` (default) the calibration stored in the model file
        (``towerwind identify`` on a record with a known rotor-averaged wind, or
        :func:`~towerwind.estimate.pipeline.store_calibration`) sets ``thrust_scale``,
        ``torque_scale`` and ``correction``, unless they are passed explicitly: the
        model file is then the whole tuned estimator.
        """
        tm = TowerModel.load(path_or_model)
        stored = tm.meta.get("calibration") if calibrated else None
        if isinstance(stored, dict) and stored:
            from towerwind.estimate.pipeline import model_calibration

            cal, _ = model_calibration(tm, turbine, from_source=False)
            kwargs.setdefault("thrust_scale", float(cal.get("thrust_scale", 1.0)))
            kwargs.setdefault("torque_scale", float(cal.get("torque_scale", 1.0)))
            kwargs.setdefault("correction", cal.get("dynamic_correction"))
            if kwargs.get("correction") is not None:
                kwargs.setdefault("thrust_correction", cal.get("thrust_correction"))
        elif calibrated and "thrust_scale" not in kwargs and "correction" not in kwargs:
            # the CLI says "calibration: none"; the online API should not be quieter
            warnings.warn(f"{tm.source or 'tower model'} carries no calibration: the fused "
                          "estimator runs on the steady BEM as it is (about 0.45 instead of "
                          "0.37 m/s RMSE on the OpenFAST 5 MW records); identify with "
                          "--turbine, or calibrate, to store one", UserWarning, stacklevel=2)
        return cls(tm, turbine, **kwargs).fit()

    def _p(self, name: str) -> float:
        v = getattr(self, name)
        return FUSED_DEFAULTS[name] if v is None else float(v)

    def calibrate(self, ds: xr.Dataset, *, wind_channel: str = "RtVAvgxh",
                  t_min: float = 60.0, dynamic: bool = False,
                  noise: dict[str, float] | None = None, seed: int = 1) -> FusedEstimator:
        """Calibrate on a training record with a known rotor-averaged wind.

        1. Thrust and torque scale factors of the BEM surface
           (:func:`~towerwind.estimate.inverse_aero.calibrate_scales`): least squares of
           ``RtAeroFxh`` and ``RtAeroMxh`` against the BEM loads at the record's
           reference wind (simulation or lidar), rotor speed and pitch; without those
           channels (field data), the thrust from the tower model's static gain and the
           torque from the drivetrain balance.
        2. With ``dynamic=True`` also the :class:`DynamicCorrection`: the calibrated
           filter is run over the record (tower channels with seeded sensor noise,
           default per channel: 1 mm, 0.08 m/s^2, 100 kN m) and the correction of its
           wind is fitted by least squares to ``wind_channel`` (t >= ``t_min``); when the
           record has ``RtAeroFxh``, the thrust correction is then fitted to it the same
           way, on the increments of the same noisy tower channels.

        Parameters
        ----------
        ds : xarray.Dataset
            Training record (``RtAeroFxh``, ``RtAeroMxh``, the wind reference, the
            tower channel(s), ``RotSpeed``, ``BldPitch1``, ``GenTq``).
        wind_channel : str
            Reference rotor-averaged wind (m/s).
        t_min : float (s)
            Start-up samples before it are not used.
        dynamic : bool
            Also fit the dynamic correction.
        noise : dict, optional
            Sensor noise sigma (SI) per tower channel added for step 2.
        seed : int
            Seed of that noise.

        Returns
        -------
        FusedEstimator
            self, refitted.
        """
        from towerwind.estimate.inverse_aero import calibrate_scales
        from towerwind.io import channel_si
        from towerwind.turbine import Turbine, load_turbine

        t = self.turbine if isinstance(self.turbine, Turbine) else load_turbine(self.turbine)
        surf = self.surface or AeroSurface.from_turbine(t)
        self.surface = surf
        sc = calibrate_scales(surf, ds, turbine=t, model=self.model, wind_channel=wind_channel,
                              t_min=t_min, air_density=self.air_density)
        self.thrust_scale = sc["thrust_scale"]
        self.torque_scale = sc["torque_scale"]
        self.calibration_sources_ = {k: v for k, v in sc.items() if not k.endswith("_scale")}
        self.correction = None
        self.thrust_correction = None
        self.fit()
        if dynamic:
            from towerwind.estimate.tuning import add_sensor_noise

            Y = add_sensor_noise(ds, list(self.model_.output_names), seed=seed, noise=noise)
            raw = self.run(ds, measurements=Y, prefix="_cal")["RtVAvgxh_cal_est"].values
            X = np.column_stack([raw, channel_si(ds, "RotSpeed"), channel_si(ds, "BldPitch1")])
            dt = float(np.median(np.diff(ds["time"].values)))
            self.correction = DynamicCorrection().fit(
                raw, X, channel_si(ds, wind_channel), dt, mask=ds["time"].values >= t_min)
            self.fit()
            need = 10 * max(THRUST_CORRECTION_LAGS_S) + 2 * dt
            span = float(ds["time"].values[-1] - ds["time"].values[0])
            if "RtAeroFxh" in ds and span < need:
                # the wind correction is fitted; only the thrust output goes without
                warnings.warn(f"calibration record spans {span:.0f} s: the thrust correction "
                              f"needs at least {need:.0f} s (lags up to "
                              f"{max(THRUST_CORRECTION_LAGS_S):g} s); it is left out",
                              CalibrationRangeWarning, stacklevel=2)
            elif "RtAeroFxh" in ds:
                base = self.run(ds, measurements=Y, prefix="_cal")["RtAeroFxh_cal_est"].values
                self.thrust_correction = DynamicCorrection(
                    lags_s=THRUST_CORRECTION_LAGS_S, inputs=tuple(self.model_.output_names)
                ).fit(base, _hold_dropouts(Y), channel_si(ds, "RtAeroFxh"), dt,
                      mask=ds["time"].values >= t_min)
                self.fit()
        return self

    def fit(self, ds: xr.Dataset | None = None) -> FusedEstimator:
        """Build the filter; with ``ds`` check the sample rate. Returns self."""
        from towerwind.turbine import Turbine, load_turbine

        if self.model is None or self.turbine is None:
            raise ConfigurationError("FusedEstimator needs a tower model and a turbine")
        m = TowerModel.load(self.model)
        t = self.turbine if isinstance(self.turbine, Turbine) else load_turbine(self.turbine)
        m.check_compatible(turbine=t, source=f"turbine {t.name!r}")
        self.model_ = m
        self.turbine_ = t
        self.surface_ = self.surface or AeroSurface.from_turbine(t)
        ab = aero_block(self.surface_, t, air_density=self.air_density,
                        thrust_scale=self.thrust_scale, torque_scale=self.torque_scale)
        n, p = m.n_states, m.n_outputs
        sig = self.measurement_noise
        if sig is None:
            sig = [default_measurement_noise(ch) for ch in m.output_names]
        sig = np.atleast_1d(np.asarray(sig, float))
        if sig.size == 1 and p > 1:
            sig = np.full(p, sig[0])
        if sig.size != p or np.any(sig <= 0):
            raise ConfigurationError(f"measurement_noise must be {p} positive value(s)")
        # diagonal (independent sensors): the kernel processes the rows one at a time
        Ry = np.diag((sig / m.output_scale) ** 2)
        Qx = self._p("process_noise_scale") * m.default_process_cov()
        dt = m.dt
        # The filter runs in the tower model's real modal coordinates (when they are
        # well conditioned): the Kalman filter is invariant to a state similarity, and a
        # block-diagonal A makes the covariance prediction O(n^2) instead of O(n^3).
        Tm = _modal_transform(m.A) if self._modal else None
        if Tm is None:
            Tm = np.eye(n)
        Ti = np.linalg.inv(Tm)
        A = Ti @ m.A @ Tm
        lo, hi = _row_ranges(A, m.A)
        for i in range(n):
            A[i, :lo[i]] = 0.0
            A[i, hi[i]:] = 0.0
        Bm = Ti @ m.B[:, 0]
        Cm = m.C @ Tm
        Qm = Ti @ Qx @ Ti.T
        self._Ti = Ti
        self._A = A
        self._B = Bm
        c = np.concatenate([[dt, n, p, self._p("rotor_process_noise") ** 2 * dt,
                             self._p("wind_noise") ** 2 * dt, self._p("bias_noise") ** 2 * dt,
                             self._p("rotor_speed_noise") ** 2, m.input_offset, m.input_scale],
                            A.ravel(), Bm, Cm.ravel(), m.D[:, 0], 0.5 * (Qm + Qm.T).ravel(),
                            Ry.ravel(), lo, hi, ab])
        nconst, nwork = kn.fused_sizes(n, p, ab.size)
        assert c.size == nconst
        self._const = c
        self._nwork = nwork
        self._ab = ab
        self._iy = nwork - p - 3  # online input slot (see kn.fused_sizes)
        self._scalar = p == 1
        # above this the rotor speed cannot be this turbine's (units or another machine):
        # the filter would run far off its surface and return a nonsense wind
        self._om_max_rpm = 3.0 * float(self.turbine_.controller.rated_rotor_speed_rpm)
        self._monitor_left = MONITOR_STEPS
        self._monitor_sums = [0.0, 0.0, 0.0]
        # [steps left in the block, steps at rated speed and torque, largest |pitch|
        # (deg), blocks left]
        self._pitch_watch = [max(1, round(PITCH_MONITOR_S / dt)), 0, 0.0,
                             PITCH_MONITOR_BLOCKS - 1]
        self._y0 = float(m.output_offset[0])
        self._yinv = 1.0 / float(m.output_scale[0])
        corr = _fitted_correction(self.correction, "correction", dt)
        if corr is not None and len(tuple(corr.inputs)) != 3:
            raise ConfigurationError(f"correction inputs {tuple(corr.inputs)!r}: the fused "
                                     "estimator supplies (wind, RotSpeed, BldPitch1)")
        self.correction_ = corr
        tc = _fitted_correction(self.thrust_correction, "thrust_correction", dt)
        if tc is not None:
            if corr is None:
                raise ConfigurationError("thrust_correction was fitted on the wind-corrected "
                                         "thrust: it needs the wind correction too")
            if tuple(tc.inputs) != tuple(m.output_names):
                raise ConfigurationError(f"thrust_correction inputs {tuple(tc.inputs)!r}: the "
                                         f"tower model measures {tuple(m.output_names)!r}")
        self.thrust_correction_ = tc
        # the online step runs filter + correction in one kernel call on joint buffers
        cc = corr._const if corr is not None else np.zeros(0)
        self._ncw = corr._nwork if corr is not None else 0
        self._oconst = np.concatenate([c, cc, [nwork, c.size, cc.size]])
        if ds is not None:
            self._check(ds)
        self.reset()
        return self

    def _check(self, ds: xr.Dataset) -> None:
        from towerwind.io import channel_si, require_channels

        require_channels(ds, ["RotSpeed"])
        if not np.any(channel_si(ds, "RotSpeed") > 1e-3):
            # a parked record often lacks the generator channels: say what it is
            raise NotOperatingError(f"{ds.attrs.get('source', 'record')}: RotSpeed <= 0 "
                                    "throughout: the turbine is not operating")
        require_channels(ds, [*self.model_.output_names, "BldPitch1", "GenTq"])
        dt = float(np.median(np.diff(ds["time"].values)))
        self.model_.check_compatible(dt=dt, turbine=ds.attrs.get("turbine"),
                                     source=str(ds.attrs.get("source", "record")))

    def steady_wind(self, rotor_speed: float, pitch: float,
                    generator_torque: float) -> float | None:
        """Wind (m/s) of the steady torque balance on the operating branch, or None.

        Q_a(U, Omega, beta) = N Q_g / eta with lambda above the stall-side limit
        (:meth:`AeroSurface.stall_tsr`); rotor speed in rad/s, pitch in rad, generator
        torque in N m on the high-speed shaft. None when there is no such wind (rotor
        not turning, no or negative generator torque).
        """
        return steady_torque_wind(self._ab, float(self.surface_.tsr[-1]), rotor_speed, pitch,
                                  generator_torque)

    def reset(self, rotor_speed: float | None = None, wind: float | None = None,
              pitch: float | None = None, *, rotor_speed_rpm: float | None = None,
              pitch_deg: float | None = None) -> None:
        """Restart at rotor speed (rad/s), wind (m/s) and pitch (rad, default 0), tower in
        equilibrium.

        ``rotor_speed_rpm`` and ``pitch_deg`` give the same in the units of :meth:`step`
        (one or the other form, not both).

        Without ``wind`` the filter starts at the turbine's rated wind and, in
        :meth:`step`, restarts at the first sample from the wind of its steady torque
        balance (:meth:`steady_wind`) when there is one; :meth:`run` does the same with
        the record's first sample.
        """
        rotor_speed, pitch = _si_start(rotor_speed, pitch, rotor_speed_rpm, pitch_deg)
        pitch = 0.0 if pitch is None else float(pitch)
        self._start_pending = wind is None
        self._last_inputs = None
        self.inputs_held = False
        t = self.turbine_
        m = self.model_
        om = t.controller.rated_rotor_speed_rpm * math.pi / 30 if rotor_speed is None \
            else float(rotor_speed)
        U = t.controller.rated_wind_speed if wind is None else float(wind)
        n = m.n_states
        N = n + 3
        F, _, _, _, _, _ = kn._aero(self._ab, U, om, pitch)
        Fs = (F - m.input_offset) / m.input_scale
        w = np.zeros(self._nwork + self._ncw)  # [filter | correction (zero = restarted)]
        w[0] = om
        w[1:1 + n] = np.linalg.solve(np.eye(n) - self._A, self._B * Fs)
        w[n + 1] = U
        P = np.zeros((N, N))
        P[0, 0] = 1e-4
        P[1:1 + n, 1:1 + n] = 1e-2 * (self._Ti @ self._Ti.T)  # 1e-2 I in the model's states
        P[n + 1, n + 1] = 4.0
        P[n + 2, n + 2] = 0.01
        w[N:N + N * N] = P.ravel()
        self._work = w

    def step(self, measurement: Any, rotor_speed_rpm: float, pitch_deg: float,
             generator_torque: float) -> float:
        """One sample -> wind (m/s).

        Parameters
        ----------
        measurement : float or sequence (SI)
            Tower output(s); NaN = dropout.
        rotor_speed_rpm : float (rpm)
        pitch_deg : float (deg)
        generator_torque : float (N m)
            Generator torque on the high-speed shaft.

        A NaN pitch or generator torque (a dropout of those sensors) is replaced by the
        last finite value, as :meth:`run` does, and :attr:`inputs_held` is True for
        that step; a NaN rotor speed is "not operating". The first
        :data:`MONITOR_STEPS` operating steps check the torque's units once, and the
        first stretch above rated the pitch's (both warned);
        another sample rate than the model's cannot be seen here (check a record with
        :func:`towerwind.estimate.pipeline.check_record_plausibility`).

        Raises
        ------
        NotOperatingError
            Rotor speed <= 0 or NaN (parked or idling).
        InputDataError
            Rotor speed above 3x rated, a measurement of the wrong size, or a NaN pitch
            or torque before any finite one.
        """
        if not rotor_speed_rpm * _RPM > OPERATING_MIN_RAD_S:
            # the next operating sample restarts the filter (see run); what a parked
            # turbine reports for pitch and torque is neither held nor checked
            self._start_pending = True
            self.inputs_held = False
            raise NotOperatingError(f"rotor_speed_rpm={rotor_speed_rpm!r}: the fused estimator "
                                    "needs an operating rotor (> 0.01 rpm)")
        if rotor_speed_rpm > self._om_max_rpm:
            raise InputDataError(
                f"rotor_speed_rpm={rotor_speed_rpm!r} is above 3x the rated "
                f"{self._om_max_rpm / 3:g} rpm of turbine {self.turbine_.name!r}: wrong units "
                "(rpm expected) or another turbine")
        held = False
        # NaN: hold the last finite value of that channel (each on its own, as run does)
        # rather than let the filter go NaN for good
        last = self._last_inputs or (None, None)
        if pitch_deg != pitch_deg or generator_torque != generator_torque:
            p_held = last[0] if pitch_deg != pitch_deg else pitch_deg
            q_held = last[1] if generator_torque != generator_torque else generator_torque
            if p_held is None or q_held is None:
                raise InputDataError(
                    f"pitch_deg={pitch_deg!r}, generator_torque={generator_torque!r}: NaN "
                    "before any finite value, nothing to hold")
            self._last_inputs = (p_held, q_held)
            pitch_deg, generator_torque = p_held, q_held
            held = True
        else:
            self._last_inputs = (pitch_deg, generator_torque)
        self.inputs_held = held
        if self._monitor_left or self._pitch_watch[0]:
            self._monitor(rotor_speed_rpm, pitch_deg, generator_torque)
        if self._start_pending:
            self._start(rotor_speed_rpm * _RPM, pitch_deg * _DEG, float(generator_torque))
        w = self._work
        if self._scalar and isinstance(measurement, (float, int)):
            w[self._iy] = (measurement - self._y0) * self._yinv  # fast path: no array
        else:
            m = self.model_
            y = np.atleast_1d(np.asarray(measurement, float))
            if y.shape != (m.n_outputs,):
                raise InputDataError(
                    f"measurement has shape {np.shape(measurement)}, the model's outputs "
                    f"{m.output_names} need {m.n_outputs} value(s) per step")
            w[self._iy:self._iy + m.n_outputs] = (y - m.output_offset) / m.output_scale
        return kn.fused_online_step(self._oconst, w, rotor_speed_rpm * _RPM,
                                    pitch_deg * _DEG, float(generator_torque))

    def _monitor(self, rpm: float, pitch_deg: float, torque: float) -> None:
        """Unit check over the first operating steps (:data:`MONITOR_STEPS`), warned once.

        A controller loop hands over bare numbers: a generator torque in kN m would run
        the filter on a wrong torque balance, silently (6.7 m/s RMSE on s1401). A pitch in
        radians (0-0.4) looks like a plausible pitch in degrees; it shows only above rated,
        where the pitch must move. The first block of :data:`PITCH_MONITOR_S` operating
        seconds (of at most :data:`PITCH_MONITOR_BLOCKS`) with the rotor at rated speed and
        torque in 90 % of its steps decides: a pitch that never exceeds
        :data:`PITCH_MONITOR_MAX_DEG` there is warned (as
        :func:`towerwind.estimate.pipeline.check_record_plausibility` does for records).
        On the shared OpenFAST records no 60-s window of genuine degrees would be warned.
        """
        if not (rpm > 0 and rpm == rpm):
            return
        pw = self._pitch_watch
        if pw[0]:
            c = self.turbine_.controller
            pw[0] -= 1
            if rpm > 0.97 * c.rated_rotor_speed_rpm and torque > 0.9 * c.rated_generator_torque:
                pw[1] += 1
            pw[2] = max(pw[2], abs(pitch_deg))
            if not pw[0]:
                n = max(1, round(PITCH_MONITOR_S / self.model_.dt))
                if pw[1] >= 0.9 * n:  # a block above rated decides, once
                    # 0.5 deg: the steady rotor needs 0.65 deg at rated wind (5 MW), so a
                    # genuine pitch held at rated torque and speed stays above it
                    if pw[2] < PITCH_MONITOR_MAX_DEG:
                        warnings.warn(
                            f"the rotor ran at rated speed and torque (above rated wind) for "
                            f"{100 * pw[1] / n:.0f} % of {PITCH_MONITOR_S:g} s but pitch_deg "
                            f"never exceeded {pw[2]:.2g}: degrees expected (radians given?)",
                            PlausibilityWarning, stacklevel=3)
                elif pw[3]:  # not above rated long enough to tell: watch the next block
                    pw[:] = [n, 0, 0.0, pw[3] - 1]
        if not self._monitor_left:
            return
        s = self._monitor_sums
        s[0] += rpm
        s[1] += torque
        s[2] += abs(pitch_deg)
        self._monitor_left -= 1
        if self._monitor_left:
            return
        n = float(MONITOR_STEPS)
        c = self.turbine_.controller
        rpm_m, tq_m, pit_m = s[0] / n, s[1] / n, s[2] / n
        if rpm_m > 0.5 * c.rated_rotor_speed_rpm and tq_m < 0.02 * c.rated_generator_torque:
            warnings.warn(
                f"generator_torque averaged {tq_m:.4g} over the first {MONITOR_STEPS} steps at "
                f"{rpm_m:.3g} rpm, under 2 % of the rated {c.rated_generator_torque:.4g} N m "
                "of an operating rotor: N m on the high-speed shaft expected (kN m given?)",
                PlausibilityWarning, stacklevel=3)
        elif tq_m > 3.0 * c.rated_generator_torque:
            warnings.warn(
                f"generator_torque averaged {tq_m:.4g} over the first {MONITOR_STEPS} steps, "
                f"above 3x the rated {c.rated_generator_torque:.4g} N m: N m on the high-speed "
                "shaft expected (a low-speed-shaft torque, or W?)", PlausibilityWarning,
                stacklevel=3)
        if pit_m > 95.0:
            warnings.warn(f"pitch_deg averaged {pit_m:.4g} over the first {MONITOR_STEPS} steps: "
                          "degrees expected", PlausibilityWarning, stacklevel=3)

    def _start(self, om: float, pit: float, qg: float) -> None:
        U0 = self.steady_wind(om, pit, qg)
        keep = self._last_inputs, self.inputs_held  # a restart keeps what a dropout holds
        self.reset(rotor_speed=om, wind=U0, pitch=pit)
        self._last_inputs, self.inputs_held = keep
        self._start_pending = False

    def run(self, ds: xr.Dataset, *, measurements: np.ndarray | None = None,
            rotor_speed: np.ndarray | None = None, prefix: str = "_fused") -> xr.Dataset:
        """Whole record; returns ``RtVAvgxh{prefix}_est`` (m/s), ``RtAeroFxh{prefix}_est`` (N).

        With a dynamic correction the wind is the corrected one and the thrust the
        calibrated BEM thrust at it (see the module docstring).
        """
        from towerwind.io import channel_si

        if not hasattr(self, "_const"):
            self.fit()
        self._check(ds)
        m = self.model_
        if measurements is None:
            Y = np.column_stack([channel_si(ds, ch) for ch in m.output_names])
        else:
            Y = np.asarray(measurements, float).reshape(ds.sizes["time"], -1)
        Ys = np.ascontiguousarray((Y - m.output_offset) / m.output_scale)
        om = channel_si(ds, "RotSpeed") if rotor_speed is None else np.asarray(rotor_speed, float)
        if not np.any(om > 1e-3):
            raise NotOperatingError(f"{ds.attrs.get('source', 'record')}: RotSpeed <= 0 "
                                    "throughout: the turbine is not operating")
        pit = channel_si(ds, "BldPitch1")
        qg = generator_torque_lss(ds)
        if om.size != Ys.shape[0]:
            raise InputDataError("measurement and record lengths differ")
        pit, qg = hold_operating_inputs(ds, pit, qg, om, "FusedEstimator.step")
        # start from the steady torque balance of the first sample (rated wind when it
        # has none), never from a truth channel
        if om[0] > 0:
            self._start(float(om[0]), float(pit[0]), float(qg[0]))
        else:
            self.reset(pitch=float(pit[0]))
        T = om.size
        U = np.empty(T)
        F = np.empty(T)
        fl = np.zeros(T, dtype=np.int64)
        om = np.ascontiguousarray(om)
        pit = np.ascontiguousarray(pit)
        qg = np.ascontiguousarray(qg)
        notop = ~(om > OPERATING_MIN_RAD_S)
        # after a stop (parked, idling) the filter restarts from the steady torque balance
        # of the first operating sample, as at the record's start: its state from before
        # the stop says nothing about the wind after it
        k = np.flatnonzero(~notop[1:] & notop[:-1]) + 1
        for a, b in zip(np.r_[0, k], np.r_[k, T], strict=True):
            if a > 0:
                self._start(float(om[a]), float(pit[a]), float(qg[a]))
            kn.fused_run(self._const, self._work, om[a:b], Ys[a:b], pit[a:b], qg[a:b],
                         U[a:b], F[a:b], fl[a:b])
        long_name = "fused rotor+tower wind"
        if self.correction_ is not None:
            self.correction_.check_pitch_activity(
                pit, float(np.median(np.diff(ds["time"].values))),
                source=str(ds.attrs.get("source", "record")))
            # no increments across a stop: NaN inputs are skipped by the correction, and
            # each operating stretch starts it afresh (faded in again), as step does
            U[notop] = np.nan
            X = np.column_stack([U, np.where(notop, np.nan, om), pit])
            Yh = _hold_dropouts(Y) if self.thrust_correction_ is not None else None
            for a, b in zip(np.r_[0, k], np.r_[k, T], strict=True):
                U[a:b] = self.correction_.predict(U[a:b], X[a:b])
            # thrust: calibrated BEM at the corrected wind
            Q = np.empty(T)
            kn.aero_loads_run(self._ab, np.ascontiguousarray(U), np.ascontiguousarray(om),
                              np.ascontiguousarray(pit), F, Q)
            long_name += ", dynamically corrected"
            if self.thrust_correction_ is not None:
                # the measured channels in SI; a dropout holds the last value (no increment)
                for a, b in zip(np.r_[0, k], np.r_[k, T], strict=True):
                    F[a:b] = self.thrust_correction_.predict(F[a:b], Yh[a:b])
        U[notop] = np.nan
        # the thrust is the BEM thrust at the estimated wind: nothing to say while stopped
        F[notop] = np.nan
        out = xr.Dataset(coords={"time": ds["time"].values})
        out[f"RtVAvgxh{prefix}_est"] = ("time", U, {"units": "m/s", "long_name": long_name})
        out[f"RtAeroFxh{prefix}_est"] = ("time", F, {"units": "N",
                                                     "long_name": "fused thrust"})
        out[f"dropout{prefix}"] = ("time", fl.astype(bool))
        out["not_operating"] = ("time", notop)
        return out
