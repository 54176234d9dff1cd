"""Calibrated dynamic correction of a wind estimate (a documented calibration step).

Why: the truth ``RtVAvgxh`` is an equal-weight average over the blade nodes of the
relative inflow, while thrust and torque weight the outer span and are nonlinear in
the wind; and a Kalman filter with a random-walk wind lags. A record with a known
rotor-averaged wind (a simulation, or a lidar) lets us fit, once, a short causal
linear filter that maps the estimator's own signals to that reference:

.. math::

    \\hat U^{c}_k = \\hat U_k + \\sum_i \\sum_j c_{ij} \\, (x_i[k] - x_i[k - L_j])

with x = (estimate U, rotor speed Omega, blade pitch beta) by default and lags
L_j = 0.02 ... 1.6 s. Only *increments* enter, so the correction has zero static
gain: the mean stays that of the physics-based estimator (its calibration is the
thrust/torque scale factors), which is what keeps it usable at other mean wind
speeds. The coefficients are a least-squares fit of ``truth - U`` on the increments
over the calibration record (small ridge for conditioning).

On normal closed-loop operation the pitch increments stand for the controller's
response to the wind. A record whose pitch moves far faster than the calibration
record's (a random-binary perturbation, as in identification runs) breaks that, so the
fit also keeps a pitch-free coefficient set. While the running high-frequency pitch
activity exceeds :meth:`DynamicCorrection.switch_threshold_deg`, that set is used (with
hysteresis); ``step`` and ``predict`` switch the same way.

The online form (:meth:`DynamicCorrection.step`) is one numba call on a ring buffer,
no allocation per sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from towerwind.estimate import _kernels as kn
from towerwind.exceptions import ConfigurationError, InputDataError

__all__ = ["DEFAULT_CORRECTION_INPUTS", "DEFAULT_CORRECTION_LAGS_S", "THRUST_CORRECTION_LAGS_S",
           "CalibrationRangeWarning",
           "DynamicCorrection", "pitch_activity_deg"]

#: Corner (Hz) of the pitch activity statistic: above the controller's pitch response to
#: turbulence (a few 0.01 deg rms on the shared records), where a random-binary pitch
#: perturbation puts most of its power (about 0.4 deg rms).
PITCH_ACTIVITY_HZ = 1.0
#: A record with this many times the calibration record's pitch activity (and at least
#: PITCH_ACTIVITY_MIN_DEG) gets a warning, and the correction's pitch terms are switched
#: off while it lasts (the pitch-free set fitted on the same record takes over).
PITCH_ACTIVITY_RATIO = 5.0
PITCH_ACTIVITY_MIN_DEG = 0.05
#: Time constant (s) of the running pitch activity that drives that switch online.
PITCH_SWITCH_TAU_S = 20.0


class CalibrationRangeWarning(UserWarning):
    """The record is outside what the calibration record covered."""


def _activity_filter(dt: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Causal 4th-order Butterworth high-pass at :data:`PITCH_ACTIVITY_HZ` (None if the
    sample rate cannot resolve it). Fourth order: the controller's pitch response (a few
    degrees at 0.1-0.3 Hz) must not leak into the statistic."""
    import scipy.signal

    if not (dt > 0) or PITCH_ACTIVITY_HZ >= 0.5 / dt:
        return None
    return scipy.signal.butter(kn.SWITCH_MAX_ORDER, PITCH_ACTIVITY_HZ, btype="high",
                               fs=1.0 / dt)


def pitch_activity_deg(pitch_rad: Any, dt: float) -> float:
    """RMS (deg) of the blade pitch above :data:`PITCH_ACTIVITY_HZ` (causal high-pass).

    The same filter as the online switch of :class:`DynamicCorrection` (started at rest
    on the first sample). Normal closed-loop operation gives a few hundredths of a
    degree; a ±0.5 deg random binary perturbation about 0.4 deg. NaN samples are ignored
    (NaN if too few remain).
    """
    import scipy.signal

    b = np.degrees(np.asarray(pitch_rad, float).ravel())
    b = b[np.isfinite(b)]
    f = _activity_filter(dt)
    if f is None or b.size < 64:
        return float("nan")
    num, den = f
    y, _ = scipy.signal.lfilter(num, den, b, zi=scipy.signal.lfilter_zi(num, den) * b[0])
    return float(np.std(y))

#: Signals of the default correction: the estimate itself ("wind", m/s), rotor speed
#: (rad/s) and blade pitch (rad).
DEFAULT_CORRECTION_INPUTS: tuple[str, ...] = ("wind", "RotSpeed", "BldPitch1")
#: Lags (s) of the increments x[k] - x[k - L].
#: At a sample time above 0.02 s the default lags shorter than one sample are left out.
DEFAULT_CORRECTION_LAGS_S: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6)
#: Lags (s) of the thrust correction of the fused estimator (its inputs are the measured
#: tower channels): dense below 0.4 s, where the deflection carries the 3P and blade
#: content, and 3.2 and 6.4 s, which reach below the tower mode. Chosen on the calibration
#: records alone (fit on the first half, scored on the second; docs/estimate.md).
#: Lags shorter than one sample are left out at coarser sample times.
THRUST_CORRECTION_LAGS_S: tuple[float, ...] = (0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2,
                                               0.3, 0.4, 0.6, 0.8, 1.2, 1.6, 3.2, 6.4)


class DynamicCorrection:
    """Mean-preserving causal correction fitted on a calibration record.

    Parameters
    ----------
    lags_s : sequence of float (s)
        Lags L_j of the increments (each at least one sample once fitted).
    inputs : sequence of str
        Names of the signals (columns of ``X``), documentation and checks only;
        ``"wind"`` is the estimate being corrected.
    ridge : float (-)
        Ridge factor relative to the mean diagonal of the normal matrix.

    Attributes
    ----------
    coef_ : ndarray of shape (n_inputs, n_lags)
        Coefficients (units of the wind per unit of each input).
    lags_ : ndarray of int
        Lags in samples.
    dt_ : float (s)
        Sample time the correction was fitted at.
    fit_rmse_ : dict
        ``before``/``after`` RMSE (m/s) on the calibration samples.
    """

    def __init__(self, lags_s: Any = DEFAULT_CORRECTION_LAGS_S,
                 inputs: Any = DEFAULT_CORRECTION_INPUTS, ridge: float = 1e-6,
                 **kwargs: Any) -> None:
        if kwargs:
            raise TypeError(f"DynamicCorrection() got unrecognized keyword argument(s): "
                            f"{', '.join(sorted(kwargs))}")
        self.lags_s = lags_s
        self.inputs = inputs
        self.ridge = ridge

    # ------------------------------------------------------------------ fitting
    def _lags(self, dt: float) -> np.ndarray:
        lags = np.asarray(self.lags_s, float).ravel()
        if lags.size == 0 or np.any(~np.isfinite(lags)) or np.any(lags <= 0):
            raise ConfigurationError(f"lags_s must be positive seconds, got {self.lags_s!r}")
        L = np.rint(lags / dt).astype(np.int64)
        if self.lags_s is DEFAULT_CORRECTION_LAGS_S or self.lags_s is THRUST_CORRECTION_LAGS_S:
            L = np.unique(L[L >= 1])
        if np.any(L < 1):
            raise ConfigurationError(f"lags_s {self.lags_s!r} has a lag shorter than one "
                                     f"sample (dt = {dt} s)")
        return L

    @staticmethod
    def increments(X: np.ndarray, lags: np.ndarray) -> np.ndarray:
        """Design matrix (T, m * n_lags) of r_k (x_i[k] - x_i[k - L_j]).

        The past before sample 0 is x_i[0], and r_k = min(1, (k + 1) / (L_max + 1)) fades
        the correction in while its history fills, as the online kernel does.
        """
        T, m = X.shape
        out = np.empty((T, m * lags.size))
        for i in range(m):
            x = X[:, i]
            for j, L in enumerate(np.minimum(lags, T)):
                past = np.empty(T)
                past[L:] = x[:T - L]
                past[:L] = x[0]
                out[:, i * lags.size + j] = x - past
        out *= np.minimum(1.0, np.arange(1, T + 1) / (int(lags.max()) + 1))[:, None]
        return out

    def _check_X(self, base: Any, X: Any) -> tuple[np.ndarray, np.ndarray]:
        b = np.asarray(base, float).ravel()
        Xa = np.asarray(X, float)
        if Xa.ndim == 1:
            Xa = Xa[:, None]
        names = tuple(self.inputs)
        if Xa.shape[0] != b.size:
            raise InputDataError(f"X has {Xa.shape[0]} samples, base {b.size}")
        if Xa.shape[1] != len(names):
            raise InputDataError(f"X has {Xa.shape[1]} column(s) but inputs={names!r} "
                                 f"names {len(names)}")
        return b, np.ascontiguousarray(Xa)

    def fit(self, base: Any, X: Any, truth: Any, dt: float, *,
            mask: Any = None) -> DynamicCorrection:
        """Least-squares fit of ``truth - base`` on the increments of ``X``.

        Parameters
        ----------
        base : array_like of shape (T,) (m/s)
            The estimate to correct, on the calibration record.
        X : array_like of shape (T, n_inputs) (SI: m/s, rad/s, rad)
            The input signals (whole record, so the lags have their history).
        truth : array_like of shape (T,) (m/s)
            Reference rotor-averaged wind (``RtVAvgxh`` or a lidar).
        dt : float (s)
            Sample time.
        mask : array_like of bool, optional
            Samples used in the fit (e.g. t >= 60 s); default all finite ones.

        Returns
        -------
        DynamicCorrection
            self, fitted.

        Raises
        ------
        InputDataError
            Mismatched lengths or fewer samples than coefficients.
        """
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"dt must be > 0 s, got {dt!r}")
        b, Xa = self._check_X(base, X)
        y = np.asarray(truth, float).ravel()
        if y.size != b.size:
            raise InputDataError(f"truth has {y.size} samples, base {b.size}")
        lags = self._lags(float(dt))
        if b.size <= int(lags.max()) * 10:
            raise InputDataError(f"{b.size} usable samples for lags up to {int(lags.max())} "
                                 "samples: use a longer calibration record")
        Z = self.increments(Xa, lags)
        ok = np.isfinite(b) & np.isfinite(y) & np.all(np.isfinite(Z), axis=1)
        if mask is not None:
            ok &= np.asarray(mask, bool).ravel()
        if ok.sum() <= Z.shape[1] * 10:
            raise InputDataError(f"{int(ok.sum())} usable samples to fit {Z.shape[1]} "
                                 "correction coefficients: use a longer calibration record")
        Zk = Z[ok]
        r = (y - b)[ok]
        G = Zk.T @ Zk
        lam = float(self.ridge) * np.trace(G) / G.shape[0]
        c = np.linalg.solve(G + lam * np.eye(G.shape[0]), Zk.T @ r)
        self.coef_ = c.reshape(Xa.shape[1], lags.size)
        self.lags_ = lags
        self.dt_ = float(dt)
        self.fit_rmse_ = {"before": float(np.sqrt(np.mean(r ** 2))),
                          "after": float(np.sqrt(np.mean((r - Zk @ c) ** 2)))}
        self.coef_without_pitch_ = None
        self.pitch_activity_deg_ = None
        names = tuple(self.inputs)
        if "BldPitch1" in names and len(names) > 1:
            # the same fit without the pitch terms, for records whose pitch moves in a way
            # the calibration record never showed (a perturbation): on normal operation
            # the pitch increments stand for the controller's response to the wind
            ip = names.index("BldPitch1")
            cols = np.ones(Z.shape[1], bool)
            cols[ip * lags.size:(ip + 1) * lags.size] = False
            Gs = G[np.ix_(cols, cols)]
            lam_s = float(self.ridge) * np.trace(Gs) / Gs.shape[0]
            cs = np.zeros(Z.shape[1])
            cs[cols] = np.linalg.solve(Gs + lam_s * np.eye(Gs.shape[0]), Zk[:, cols].T @ r)
            self.coef_without_pitch_ = cs.reshape(Xa.shape[1], lags.size)
            pit = Xa[:, ip]
            if mask is not None:
                pit = pit[np.asarray(mask, bool).ravel()]
            self.pitch_activity_deg_ = pitch_activity_deg(pit, float(dt))
        self._build()
        return self

    def switch_threshold_deg(self) -> float | None:
        """Pitch activity (deg rms above :data:`PITCH_ACTIVITY_HZ`) above which the pitch
        terms are switched off (None: no switch, e.g. no pitch input)."""
        ref = getattr(self, "pitch_activity_deg_", None)
        if ref is None or not np.isfinite(ref):
            return None
        return max(PITCH_ACTIVITY_RATIO * max(ref, 1e-3), PITCH_ACTIVITY_MIN_DEG)

    def _build(self) -> None:
        m, nt = self.coef_.shape
        self._const = np.concatenate([[m, nt], self.lags_.astype(float), self.coef_.ravel()])
        alt = getattr(self, "coef_without_pitch_", None)
        on = self.switch_threshold_deg()
        f = _activity_filter(self.dt_)
        if alt is not None and on is not None and f is not None:
            b, a = f
            on_rad = np.radians(on)
            off_rad = 0.5 * on_rad
            alpha = min(1.0, self.dt_ / PITCH_SWITCH_TAU_S)
            ip = tuple(self.inputs).index("BldPitch1")
            self._const = np.concatenate([self._const, np.asarray(alt, float).ravel(),
                                          [ip, b.size - 1], b, a[1:],
                                          [alpha, on_rad ** 2, off_rad ** 2]])
        self._nwork = kn.correction_sizes(m, int(self.lags_.max()))
        self._xbuf = np.zeros(m)
        self.reset()

    def _check_fitted(self) -> None:
        if not hasattr(self, "coef_"):
            raise ConfigurationError("DynamicCorrection is not fitted: call fit() or "
                                     "from_dict() first")

    # ------------------------------------------------------------------ use
    def predict(self, base: Any, X: Any) -> np.ndarray:
        """Corrected estimate over a record (m/s); same inputs as :meth:`fit`."""
        self._check_fitted()
        b, Xa = self._check_X(base, X)
        out = np.empty(b.size)
        w = np.zeros(self._nwork)
        kn.correction_run(self._const, w, np.ascontiguousarray(b), Xa, out)
        return out

    def reset(self) -> None:
        """Forget the history (the next sample fills it)."""
        self._work = np.zeros(self._nwork)

    def step(self, base: float, x: Any) -> float:
        """One sample: estimate (m/s) and the input values (SI) -> corrected estimate (m/s)."""
        xb = self._xbuf
        xb[:] = x
        return kn.correction_step(self._const, self._work, float(base), xb)

    # ------------------------------------------------------------------ storage
    def to_dict(self) -> dict:
        """JSON-able description (inputs, lags in samples, dt, coefficients)."""
        self._check_fitted()
        d = {"inputs": list(self.inputs), "lags_samples": self.lags_.tolist(),
             "dt": self.dt_, "coef": self.coef_.tolist(), "ridge": float(self.ridge),
             "fit_rmse": dict(self.fit_rmse_)}
        if getattr(self, "pitch_activity_deg_", None) is not None:
            d["pitch_activity_deg"] = float(self.pitch_activity_deg_)
        if getattr(self, "coef_without_pitch_", None) is not None:
            d["coef_without_pitch"] = np.asarray(self.coef_without_pitch_).tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> DynamicCorrection:
        """Rebuild a fitted correction from :meth:`to_dict` output."""
        try:
            lags = np.asarray(d["lags_samples"], dtype=np.int64)
            dt = float(d["dt"])
            coef = np.asarray(d["coef"], float)
            inputs = tuple(d["inputs"])
        except (KeyError, TypeError, ValueError) as exc:
            raise InputDataError(f"dynamic correction description: {exc!r}") from exc
        if coef.shape != (len(inputs), lags.size) or np.any(lags < 1):
            raise InputDataError(f"dynamic correction: coef shape {coef.shape} does not match "
                                 f"{len(inputs)} inputs x {lags.size} lags")
        self = cls(lags_s=tuple(lags * dt), inputs=inputs, ridge=float(d.get("ridge", 1e-6)))
        self.coef_ = coef
        self.lags_ = lags
        self.dt_ = dt
        self.fit_rmse_ = dict(d.get("fit_rmse", {}))
        pa = d.get("pitch_activity_deg")
        self.pitch_activity_deg_ = None if pa is None else float(pa)
        alt = d.get("coef_without_pitch")
        self.coef_without_pitch_ = None
        if alt is not None:
            alt = np.asarray(alt, float)
            if alt.shape != coef.shape:
                raise InputDataError(f"dynamic correction: coef_without_pitch shape "
                                     f"{alt.shape} does not match coef {coef.shape}")
            self.coef_without_pitch_ = alt
        self._build()
        return self

    def check_pitch_activity(self, pitch_rad: Any, dt: float, *, source: str = "record") -> None:
        """Warn when ``pitch_rad`` has far more fast pitch activity than the calibration.

        The pitch terms of the correction learn how the controller's pitch follows the
        wind on the calibration record; a pitch perturbation (random binary signal)
        breaks that relation (docs/estimate.md, "Limits").
        """
        on = self.switch_threshold_deg()
        if on is None:
            return
        ref = self.pitch_activity_deg_
        act = pitch_activity_deg(pitch_rad, dt)
        if np.isfinite(act) and act > on:
            import warnings

            what = ("its pitch terms are switched off while the activity lasts (the "
                    "pitch-free correction fitted on the same record takes over)"
                    if getattr(self, "coef_without_pitch_", None) is not None else
                    "compare with method 'fused-ekf'")
            warnings.warn(
                f"{source}: the blade pitch has {act:.3f} deg rms above "
                f"{PITCH_ACTIVITY_HZ:g} Hz, {act / max(ref, 1e-3):.0f}x the calibration "
                f"record's {ref:.3f} deg (a pitch perturbation?): the dynamic correction was "
                f"not fitted for it; {what}. Calibrating on a record with the same pitch "
                "activity is better.", CalibrationRangeWarning, stacklevel=3)

    def check_dt(self, dt: float, *, source: str = "record") -> None:
        """Raise :class:`ConfigurationError` if ``dt`` differs from the fitted sample time."""
        self._check_fitted()
        if abs(dt - self.dt_) > 1e-9 * max(1.0, self.dt_):
            raise ConfigurationError(f"{source}: sample time {dt} s but the dynamic "
                                     f"correction was fitted at {self.dt_} s")
