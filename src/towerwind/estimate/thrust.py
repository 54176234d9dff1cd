"""Rotor thrust from tower measurements: the thesis's KF + RLS and an augmented KF.

``method="rls"`` is the thesis estimator exactly (Saberi Nasrabad 2016, eqs 4.45-4.56):
a Kalman filter on the identified tower model that runs *without* the input and
yields the innovation z_k (4.45-4.51), the input-sensitivity recursion M_k and
Lambda_k (4.52-4.53, the "residual sequence"), and recursive least squares with
fading factor gamma for the unknown thrust (4.54-4.56).

``method="augmented"`` is the joint input-state Kalman filter of Lourens et al.
(2012) / Branlard et al. (2020): the thrust is a state with random-walk (or
integrated random-walk) dynamics next to the tower states.

Both run online (:meth:`ThrustEstimator.step`, one numba call) and over whole
records (:meth:`ThrustEstimator.run`, the loop inside numba).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg
import xarray as xr

from towerwind.estimate import _kernels as kn
from towerwind.estimate.tower import (
    MEASUREMENT_CHANNELS,
    TowerModel,
    default_measurement_noise,
    reduce_tower_model,
)
from towerwind.exceptions import ConfigurationError, InputDataError, ModelError

__all__ = ["DEFAULTS", "Estimate", "ThrustEstimator", "UnobservableMeanWarning"]

#: Documented defaults (chosen by :func:`towerwind.estimate.tune_thrust_estimator` on
#: the NREL 5MW PRBS record s1403 with a deflection model, see docs/estimate.md).
DEFAULTS: dict[str, float] = {
    "forgetting_factor": 0.99,  # gamma of eqs 4.54-4.55 at dt = 0.01 s
    "process_noise_scale": 1.0,  # multiplies Q of the identification
    "thrust_noise": 1.0e5,  # N/sqrt(s): random-walk intensity of the augmented KF
}


class UnobservableMeanWarning(UserWarning):
    """The tower measurement has no static response: the mean thrust is not observable."""


class Estimate(NamedTuple):
    """One online estimate.

    Attributes
    ----------
    thrust : float (N)
        Rotor thrust estimate.
    wind : float (m/s)
        Rotor-effective wind (NaN without an inverse or rotor speed).
    flag : int
        0 ok; 1 not operating (rotor speed <= 0); 2 inverse outside its table;
        3 missing input; 4 measurement dropout bridged by prediction.
    """

    thrust: float
    wind: float
    flag: int


def _check_kwargs(kwargs: dict, where: str) -> None:
    if kwargs:
        raise TypeError(f"{where} got unrecognized keyword argument(s): "
                        f"{', '.join(sorted(kwargs))}")


class ThrustEstimator:
    """Online estimator of the rotor thrust from tower fore-aft measurements.

    Parameters
    ----------
    model : TowerModel, StateSpaceModel or path
        Identified tower model (input ``RtAeroFxh``, outputs the measured channels).
    method : {"rls", "augmented"}
        Thesis KF + RLS (eqs 4.45-4.56), or the augmented KF.
    forgetting_factor : float (-), optional
        Fading factor gamma (0 < gamma <= 1) of the RLS; default ``DEFAULTS``.
    measurement_noise : float or sequence of float (SI), optional
        Sensor noise standard deviation per output (R = sigma^2); default
        :func:`~towerwind.estimate.tower.default_measurement_noise`.
    process_noise_scale : float (-), optional
        Factor on the process noise covariance Q of the identification.
    thrust_noise : float (N/sqrt(s)), optional
        Augmented KF: intensity of the thrust random walk (std of the increment
        over 1 s). For ``thrust_model="integrated_random_walk"`` it is the
        intensity of the thrust *rate* (N/s/sqrt(s)).
    thrust_model : {"random_walk", "integrated_random_walk"}
        Augmented KF thrust dynamics.
    initial_thrust : float (N), optional
        Start value; default the model's input offset.
    inverse : InverseAero, optional
        Thrust -> wind map used by :meth:`step` / :meth:`run` when rotor speed and
        pitch are given.
    turbine : str, optional
        Turbine name the record belongs to (checked against the model).
    allow_unobservable_mean : bool
        Accept a measurement without static response (accelerometer alone): the
        estimate then holds ``initial_thrust`` as its mean (warned).
    air_density : float (kg/m^3), optional
        Density used by the inverse (default: the inverse's reference density).
    reduce_model : {"auto", True, False} or dict
        ``method="rls"`` only: run the filter on
        :func:`~towerwind.estimate.tower.reduce_tower_model` of the model (modal
        truncation to the lightly-damped tower modes, static gain kept; see
        docs/estimate.md). ``"auto"`` (default): reduce when the model has an
        oscillatory mode in the band and more states than it keeps, else use it as
        is; ``True``: reduce or raise; ``False``: the identified model unchanged (the
        thesis as printed); a dict: ``True`` with these keyword arguments of
        ``reduce_tower_model``. Ignored by ``method="augmented"``.

    Attributes
    ----------
    model_ : TowerModel
        The model in use (after :meth:`fit`; the reduced one for ``rls``).
    full_model_ : TowerModel
        The model as given.
    n_dropouts_ : int
        Measurement samples bridged by prediction since the last reset.

    Examples
    --------
    >>> import numpy as np
    >>> from towerwind.estimate import ThrustEstimator, TowerModel
    >>> m = TowerModel(A=[[0.9]], B=[[0.1]], C=[[1.0]], D=[[0.0]], dt=0.01,
    ...                output_names=("TTDspFA",))
    >>> est = ThrustEstimator(m, forgetting_factor=0.99).fit()
    >>> for _ in range(2000):
    ...     e = est.step(1.0)        # static gain 1: y = 1 m  <=>  F = 1 N
    >>> round(e.thrust, 3)
    1.0
    """

    def __init__(self, model: Any = None, *, method: str = "rls",
                 forgetting_factor: float | None = None,
                 measurement_noise: Any = None, process_noise_scale: float | None = None,
                 thrust_noise: float | None = None, thrust_model: str = "random_walk",
                 initial_thrust: float | None = None, inverse: Any = None,
                 turbine: str | None = None, allow_unobservable_mean: bool = False,
                 air_density: float | None = None, reduce_model: Any = "auto",
                 **kwargs: Any) -> None:
        _check_kwargs(kwargs, "ThrustEstimator()")
        self.reduce_model = reduce_model
        self.model = model
        self.method = method
        self.forgetting_factor = forgetting_factor
        self.measurement_noise = measurement_noise
        self.process_noise_scale = process_noise_scale
        self.thrust_noise = thrust_noise
        self.thrust_model = thrust_model
        self.initial_thrust = initial_thrust
        self.inverse = inverse
        self.turbine = turbine
        self.allow_unobservable_mean = allow_unobservable_mean
        self.air_density = air_density

    # ------------------------------------------------------------ building
    @classmethod
    def from_model(cls, path_or_model: Any, method: str = "rls", *,
                   use_calibration: bool = True, **kwargs: Any) -> ThrustEstimator:
        """Create and :meth:`fit` an estimator from a model file or object.

        Parameters
        ----------
        path_or_model : str, Path, TowerModel or StateSpaceModel
            JSON model file (``StateSpaceModel.to_json``) or a model object.
        method : {"rls", "augmented"}
        use_calibration : bool
            Apply the calibration stored in the model file (``towerwind identify``
            stores one), as :meth:`FusedEstimator.from_model` does: the settings tuned
            for `method` (``<method>_settings``) for every constructor argument not
            given, and the thrust scale k_T on an ``inverse`` whose own scale is 1.
        **kwargs
            Constructor arguments.

        Returns
        -------
        ThrustEstimator
            Ready for :meth:`step`.
        """
        tm = TowerModel.load(path_or_model)
        stored = tm.meta.get("calibration") if isinstance(tm.meta, dict) else None
        if use_calibration and isinstance(stored, dict):
            for k, v in (stored.get(f"{method}_settings") or {}).items():
                kwargs.setdefault(k, v)
            inv = kwargs.get("inverse")
            k_t = stored.get("thrust_scale")
            if tm.turbine:
                # through the checks FusedEstimator.from_model makes (owner, polars, BEM
                # signature), which warn when the scales were made for another description
                from towerwind.estimate.pipeline import model_calibration
                from towerwind.exceptions import TurbineError

                try:
                    cal, _ = model_calibration(tm, tm.turbine, from_source=False)
                except (TurbineError, OSError):
                    cal = None  # the model names a turbine this machine cannot load
                if cal is not None:
                    k_t = cal.get("thrust_scale", k_t)
            if inv is not None and k_t and float(getattr(inv, "thrust_scale", 1.0)) == 1.0:
                kwargs["inverse"] = inv.with_thrust_scale(float(k_t))
        return cls(tm, method=method, **kwargs).fit()

    def _check_inverse_rotor(self, m: TowerModel) -> None:
        """Refuse an inverse whose rotor is not the model's turbine's (by tip radius).

        Another turbine's C_T surface gives a wind off by a factor, silently (the WindPACT
        surface with a 5 MW model: 29.5 m/s for 13.8 m/s). Compared by geometry, not by
        name: a deck of the same turbine has another name. Skipped when the model's
        turbine cannot be loaded.
        """
        r_inv = getattr(self.inverse, "tip_radius", None)
        if not m.turbine or r_inv is None:
            return
        from towerwind.exceptions import TurbineError
        from towerwind.turbine import load_turbine

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r_model = float(load_turbine(m.turbine).rotor.tip_radius)
        except (TurbineError, ConfigurationError, OSError, ValueError):
            return
        if abs(float(r_inv) - r_model) > 0.01 * r_model:
            raise ModelError(
                f"the inverse aerodynamics is for a rotor of {float(r_inv):.4g} m tip radius "
                f"({getattr(self.inverse, 'turbine', '?')!r}), the tower model for turbine "
                f"{m.turbine!r} with {r_model:.4g} m: build the inverse from the model's "
                "turbine")

    def _param(self, name: str) -> float:
        v = getattr(self, name)
        return DEFAULTS[name] if v is None else float(v)

    def fit(self, ds: xr.Dataset | None = None) -> ThrustEstimator:
        """Validate the settings and build the filter (the model is already identified).

        Parameters
        ----------
        ds : xarray.Dataset, optional
            A record; when given, its sample rate is checked against the model and
            the filter is started at its first measurement.

        Returns
        -------
        self
        """
        if self.model is None:
            raise ModelError("ThrustEstimator: no tower model given")
        m = TowerModel.load(self.model)
        if self.method not in ("rls", "augmented"):
            raise ConfigurationError(f"method must be 'rls' or 'augmented', got {self.method!r}")
        self.full_model_ = m
        if self.method == "rls":
            m = self._reduced(m)
        if self.thrust_model not in ("random_walk", "integrated_random_walk"):
            raise ConfigurationError("thrust_model must be 'random_walk' or "
                                     f"'integrated_random_walk', got {self.thrust_model!r}")
        gam = self._param("forgetting_factor")
        if not (0.0 < gam <= 1.0):
            raise ConfigurationError(f"forgetting_factor must be in (0, 1], got {gam!r}")
        for ch in m.output_names:
            if ch not in MEASUREMENT_CHANNELS:
                warnings.warn(f"tower model output {ch!r} is not one of "
                              f"{sorted(MEASUREMENT_CHANNELS)}", stacklevel=2)
        self.turbine_check_ = None
        if self.turbine is not None:
            m.check_compatible(turbine=self.turbine, source="estimator turbine")
        obs = m.mean_observable()
        if not np.any(obs):
            msg = (f"mean thrust is not observable from {list(m.output_names)}: the model has "
                   "no static response (an accelerometer sees only the fluctuations). Fuse "
                   "with a tower-base moment or a rotor-based estimate (FusedEstimator; CLI: "
                   "--method fused), or pass allow_unobservable_mean=True to hold "
                   "initial_thrust as the mean.")
            if not self.allow_unobservable_mean:
                raise ModelError(msg)
            warnings.warn(msg, UnobservableMeanWarning, stacklevel=2)
        p = m.n_outputs
        sig = self.measurement_noise
        if sig is None:
            sig = [default_measurement_noise(ch) for ch in m.output_names]
        sig = np.atleast_1d(np.asarray(sig, dtype=np.float64))
        if sig.size == 1 and p > 1:
            sig = np.full(p, sig[0])
        if sig.size != p or np.any(~np.isfinite(sig)) or np.any(sig <= 0):
            raise ConfigurationError(f"measurement_noise must be {p} positive value(s) (SI), "
                                     f"got {sig.tolist()}")
        R = np.diag((sig / m.output_scale) ** 2)
        qs = self._param("process_noise_scale")
        if not (qs >= 0 and math.isfinite(qs)):
            raise ConfigurationError(f"process_noise_scale must be >= 0, got {qs!r}")
        Q = qs * m.default_process_cov()
        self.model_ = m
        self.R_ = R
        self.Q_ = Q
        self.forgetting_factor_ = gam
        F0 = m.input_offset if self.initial_thrust is None else float(self.initial_thrust)
        self.initial_thrust_ = F0
        if self.method == "rls":
            self._build_rls()
        else:
            self._build_akf()
        self._inv = None
        self.rho_ = None
        if self.inverse is not None:
            self._check_inverse_rotor(m)
            self._inv = self.inverse.pack()
            rho = self.air_density if self.air_density is not None else self.inverse.air_density
            self.rho_ = float(rho)
        self._ybuf = np.zeros(p)
        self._out = np.zeros(3)
        # plain floats for the scalar fast path of step()
        self._scalar = p == 1
        self._y0 = float(m.output_offset[0])
        self._yinv = 1.0 / float(m.output_scale[0])
        self._u0 = m.input_offset
        self._usc = m.input_scale
        self.reset()
        if ds is not None:
            self._check_record(ds)
        return self

    def _reduced(self, m: TowerModel) -> TowerModel:
        opt = self.reduce_model
        if opt is False or opt is None:
            return m
        if isinstance(opt, dict):
            return reduce_tower_model(m, **opt)
        if opt is True:
            return reduce_tower_model(m)
        if opt != "auto":
            raise ConfigurationError(f"reduce_model must be 'auto', True, False or a dict, "
                                     f"got {opt!r}")
        try:
            r = reduce_tower_model(m)
        except ModelError:
            return m  # no oscillatory mode in the band: nothing to reduce to
        return r if r.n_states < m.n_states else m

    def _build_rls(self) -> None:
        m = self.model_
        n, p = m.n_states, m.n_outputs
        nconst, nwork = kn.rls_sizes(n, p)
        c = np.concatenate([[n, p, self.forgetting_factor_], m.A.ravel(), m.B[:, 0],
                            m.C.ravel(), m.D[:, 0], self.Q_.ravel(), self.R_.ravel()])
        assert c.size == nconst
        self._const = c
        self._nwork = nwork
        self._stepfn = kn.rls_step
        self._stepwind = kn.rls_step_wind
        self._runfn = kn.rls_run

    def _build_akf(self) -> None:
        m = self.model_
        n, p = m.n_states, m.n_outputs
        irw = self.thrust_model == "integrated_random_walk"
        na = 2 if irw else 1
        N = n + na
        A = np.zeros((N, N))
        A[:n, :n] = m.A
        A[:n, n] = m.B[:, 0]
        A[n, n] = 1.0
        if irw:
            A[n, n + 1] = m.dt
            A[n + 1, n + 1] = 1.0
        C = np.zeros((p, N))
        C[:, :n] = m.C
        C[:, n] = m.D[:, 0]
        qF = self._param("thrust_noise") / m.input_scale
        Qa = np.zeros((N, N))
        Qa[:n, :n] = self.Q_
        if irw:
            dt = m.dt
            Qa[n:, n:] = qF**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        else:
            Qa[n, n] = qF**2 * m.dt
        self._Aa, self._Ca, self._Qa = A, C, Qa
        nconst, nwork = kn.akf_sizes(N, p)
        c = np.concatenate([[N, p, n], A.ravel(), C.ravel(), Qa.ravel(), self.R_.ravel()])
        assert c.size == nconst
        self._const = c
        self._nwork = nwork
        self._stepfn = kn.akf_step
        self._stepwind = kn.akf_step_wind
        self._runfn = kn.akf_run

    def _initial_covariance(self) -> np.ndarray:
        m = self.model_
        n = m.n_states
        try:
            P = scipy.linalg.solve_discrete_are(m.A.T, m.C.T, self.Q_ + 1e-12 * np.eye(n),
                                                self.R_)
        except (np.linalg.LinAlgError, ValueError):
            P = scipy.linalg.solve_discrete_lyapunov(m.A, self.Q_ + 1e-12 * np.eye(n))
        return 0.5 * (P + P.T)

    def reset(self, initial_thrust: float | None = None) -> None:
        """Restart the filter: states at the steady response to the initial thrust.

        Parameters
        ----------
        initial_thrust : float (N), optional
            Overrides the start value for this run.
        """
        if not hasattr(self, "model_"):
            raise ModelError("ThrustEstimator: call fit() (or use from_model) first")
        m = self.model_
        n = m.n_states
        F0 = self.initial_thrust_ if initial_thrust is None else float(initial_thrust)
        Fs = (F0 - m.input_offset) / m.input_scale
        w = np.zeros(self._nwork)
        P0 = self._initial_covariance()
        if self.method == "rls":
            # The no-input filter starts from rest: the thesis's k = n origin, F = 0 before.
            w[0] = Fs
            w[1] = 1e2  # P_RLS(0): vague prior on the scaled thrust
            w[2 + n:2 + n + n * n] = P0.ravel()
        else:
            N = self._Aa.shape[0]
            xs = np.linalg.solve(np.eye(n) - m.A, m.B[:, 0] * Fs)
            w[:n] = xs
            w[n] = Fs
            Pa = np.zeros((N, N))
            Pa[:n, :n] = P0
            Pa[n, n] = 1.0
            if N > n + 1:
                Pa[n + 1, n + 1] = 1.0
            w[N:N + N * N] = Pa.ravel()
        self._work = w
        self._ndrop0 = 0

    @property
    def n_dropouts_(self) -> int:
        """Measurement samples bridged by prediction since the last reset."""
        if self.method == "rls":
            n = self.model_.n_states
            return int(self._work[2 + n + n * n + n])
        N = self._Aa.shape[0]
        return int(self._work[N + N * N])

    # --------------------------------------------------------------- online
    def step(self, measurement: Any, rotor_speed_rpm: float | None = None,
             pitch_deg: float | None = None) -> Estimate:
        """Advance one sample.

        Parameters
        ----------
        measurement : float or sequence of float (SI)
            The tower output(s) of the model, in SI (m, m/s^2, N m); NaN = dropout.
        rotor_speed_rpm : float (rpm), optional
            Rotor speed, for the wind estimate.
        pitch_deg : float (deg), optional
            Collective blade pitch, for the wind estimate.

        Returns
        -------
        Estimate
            Thrust (N), wind (m/s, NaN without inverse/rotor speed) and flag.
        """
        yb = self._ybuf
        if self._scalar:
            v = (measurement - self._y0) * self._yinv
            yb[0] = v
            ok = v == v
        else:
            m = self.model_
            yb[:] = (np.asarray(measurement, dtype=np.float64) - m.output_offset) / m.output_scale
            ok = bool(np.all(np.isfinite(yb)))
        if rotor_speed_rpm is not None and self._inv is not None:
            out = self._out
            self._stepwind(self._const, self._work, yb, self._inv,
                           rotor_speed_rpm * 0.10471975511965977,
                           math.nan if pitch_deg is None else pitch_deg * 0.017453292519943295,
                           self.rho_, self._u0, self._usc, out)
            flag = int(out[2])
            return Estimate(out[0], out[1], 4 if (flag == 0 and not ok) else flag)
        F = self._u0 + self._usc * self._stepfn(self._const, self._work, yb)
        if rotor_speed_rpm is not None and not rotor_speed_rpm > 0:
            # the tower still gives the thrust; the flag says the rotor is stopped, as
            # it does with an inverse
            return Estimate(F, math.nan, 1)
        if self._inv is not None:
            # an inverse is attached, so a wind is expected: without the rotor speed it is
            # a missing input, not "ok" (the thrust is still the tower's)
            return Estimate(F, math.nan, 3)
        return Estimate(F, math.nan, 0 if ok else 4)

    # --------------------------------------------------------------- record
    def _check_record(self, ds: xr.Dataset) -> float:
        from towerwind.io import require_channels

        m = self.model_
        require_channels(ds, list(m.output_names))
        t = np.asarray(ds["time"].values, dtype=np.float64)
        if t.size < 2:
            raise InputDataError(f"{ds.attrs.get('source', '<dataset>')}: fewer than 2 samples")
        dt = float(np.median(np.diff(t)))
        m.check_compatible(dt=dt, turbine=ds.attrs.get("turbine"),
                           source=str(ds.attrs.get("source", "record")))
        return dt

    def measurements(self, ds: xr.Dataset) -> np.ndarray:
        """The model's output channels of a record in SI, shape (T, p)."""
        from towerwind.io import channel_si

        return np.column_stack([channel_si(ds, ch) for ch in self.model_.output_names])

    def run(self, ds: xr.Dataset, *, reset: bool = True, measurements: np.ndarray | None = None,
            prefix: str = "") -> xr.Dataset:
        """Estimate over a whole record (loop inside numba).

        Parameters
        ----------
        ds : xarray.Dataset
            Record with the model's output channels (and ``RotSpeed``, ``BldPitch1``
            for the wind when an inverse is attached).
        reset : bool
            Restart the filter first.
        measurements : ndarray of shape (T, p) (SI), optional
            Use these instead of the record's channels (e.g. with sensor noise added).
        prefix : str
            Inserted in the output names (``RtAeroFxh{prefix}_est``).

        Returns
        -------
        xarray.Dataset
            ``RtAeroFxh_est`` (N), ``dropout`` (bool) and, with an inverse,
            ``RtVAvgxh_est`` (m/s) and ``inverse_flag``.
        """
        self._check_record(ds)
        Y = self.measurements(ds) if measurements is None else np.asarray(measurements, float)
        Y = np.ascontiguousarray(Y.reshape(Y.shape[0], -1))
        m = self.model_
        if reset:
            self.reset()
        Ys = np.ascontiguousarray((Y - m.output_offset) / m.output_scale)
        T = Ys.shape[0]
        Fs = np.empty(T)
        flags = np.zeros(T, dtype=np.int64)
        self._runfn(self._const, self._work, Ys, Fs, flags)
        F = m.unscale_input(Fs)
        out = xr.Dataset(coords={"time": ds["time"].values})
        out["time"].attrs["units"] = "s"
        out[f"RtAeroFxh{prefix}_est"] = ("time", F, {"units": "N", "method": self.method,
                                                    "long_name": "rotor thrust estimate"})
        out[f"dropout{prefix}"] = ("time", flags.astype(bool),
                                   {"long_name": "measurement missing, bridged by prediction"})
        if self.inverse is not None and "RotSpeed" in ds and "BldPitch1" in ds:
            U, fl = self.inverse.wind_speed(F, ds, air_density=self.air_density)
            out[f"RtVAvgxh{prefix}_est"] = ("time", U, {"units": "m/s",
                                                       "long_name": "rotor-effective wind"})
            out[f"inverse_flag{prefix}"] = ("time", fl, {"flag_meanings": "0 ok, 1 not "
                                                         "operating, 2 clipped, 3 missing"})
        out.attrs["source"] = str(ds.attrs.get("source", ""))
        return out

    def __repr__(self) -> str:
        return (f"ThrustEstimator(method={self.method!r}, "
                f"forgetting_factor={self.forgetting_factor!r})")


def _as_path(p: Any) -> Path | None:
    return Path(p) if isinstance(p, str | Path) else None
