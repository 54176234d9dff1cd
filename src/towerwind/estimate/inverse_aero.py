"""Rotor-effective wind speed from thrust: inverse aerodynamics (thesis §4.2).

With the tip-speed ratio lambda = R Omega / U, the thrust F = 1/2 rho pi R^2 C_T U^2
becomes (thesis eq 4.57, with the printed Omega corrected to Omega^2)

.. math:: \\frac{2 F}{\\rho \\pi R^4 \\Omega^2} = \\frac{C_T(\\lambda, \\beta)}{\\lambda^2},

so the density and rotor speed enter through the normalisation only, and lambda
follows from (C_T/lambda^2, beta); U = R Omega / lambda.

Two inverses of the *same* BEM surface:

* :class:`TableInverse` (exact baseline and default): C_T/lambda^2 on a fine grid,
  inverted on the operating branch by interpolation, tabulated on (beta, log c);
  :class:`ExactInverse` does the bracketed root find per sample (reference).
* :class:`NeuralInverse` (the thesis's method): an MLP from [log c, beta] to lambda,
  trained on the surface (scikit-learn), stored without pickle (NPZ + JSON).

Branch: for each pitch, C_T/lambda^2 rises with lambda up to a maximum at
lambda*(beta) at low tip-speed ratios (deep stall) and falls beyond it; below
lambda* there is a second solution. The estimators use the operating branch
lambda >= lambda*(beta). Where the function is not monotonic above lambda*
(a local rise, e.g. where C_T turns negative at high pitch and lambda) the
running minimum is used, i.e. the *smallest* lambda on the branch with that
value. :meth:`TableInverse.nonmonotonic_regions` reports both kinds of region.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import scipy.interpolate
import scipy.optimize
import xarray as xr

from towerwind.estimate import _kernels as kn
from towerwind.exceptions import (
    ConfigurationError,
    InputDataError,
    ModelError,
    PlausibilityWarning,
)

__all__ = [
    "AeroSurface",
    "ExactInverse",
    "InverseAero",
    "NeuralInverse",
    "TableInverse",
    "calibrate_scales",
    "calibrate_thrust_scale",
    "load_inverse",
]

_FORMAT = "towerwind.estimate.NeuralInverse/1"


class AeroSurface:
    """C_T and C_Q on a (tip-speed ratio x pitch) grid, with smooth interpolants.

    Parameters
    ----------
    tsr : array_like of shape (nl,) (-)
        Increasing tip-speed ratios.
    pitch_deg : array_like of shape (nb,) (deg)
        Increasing pitch angles.
    CT, CQ : array_like of shape (nl, nb) (-)
        Thrust and torque coefficients (C_Q = C_P / lambda).
    tip_radius : float (m)
    air_density : float (kg/m^3)
        Reference density of the turbine (the surface itself is density-free).
    turbine : str, optional
    """

    def __init__(self, tsr: Any, pitch_deg: Any, CT: Any, CQ: Any, *, tip_radius: float,
                 air_density: float = 1.225, turbine: str | None = None) -> None:
        self.tsr = np.asarray(tsr, dtype=np.float64)
        self.pitch_deg = np.asarray(pitch_deg, dtype=np.float64)
        self.CT = np.asarray(CT, dtype=np.float64)
        self.CQ = np.asarray(CQ, dtype=np.float64)
        shape = (self.tsr.size, self.pitch_deg.size)
        if self.CT.shape != shape or self.CQ.shape != shape:
            raise ModelError(f"AeroSurface: CT {self.CT.shape} / CQ {self.CQ.shape} must have "
                             f"shape (tsr, pitch) = {shape}")
        if np.any(np.diff(self.tsr) <= 0) or np.any(np.diff(self.pitch_deg) <= 0):
            raise ModelError("AeroSurface: tsr and pitch_deg must increase")
        if not (np.all(np.isfinite(self.CT)) and np.all(np.isfinite(self.CQ))):
            raise ModelError("AeroSurface: CT/CQ contain non-finite values")
        self.tip_radius = float(tip_radius)
        self.air_density = float(air_density)
        self.turbine = turbine
        k = 3 if min(shape) > 3 else 1
        self._ct = scipy.interpolate.RectBivariateSpline(self.tsr, self.pitch_deg, self.CT,
                                                        kx=k, ky=k)
        self._cq = scipy.interpolate.RectBivariateSpline(self.tsr, self.pitch_deg, self.CQ,
                                                        kx=k, ky=k)

    @classmethod
    def from_turbine(cls, turbine: Any, *, tsr: Any = None, pitch_deg: Any = None,
                     air_density: float | None = None) -> AeroSurface:
        """Compute the BEM surface with :mod:`towerwind.aero`.

        Parameters
        ----------
        turbine : Turbine or str
        tsr : array_like (-), optional
            Default 1.5 .. 16 in 59 steps.
        pitch_deg : array_like (deg), optional
            Default -3 .. 35 deg in 1-deg steps.
        air_density : float (kg/m^3), optional
        """
        from towerwind import aero
        from towerwind.turbine import Turbine, load_turbine

        t = turbine if isinstance(turbine, Turbine) else load_turbine(turbine)
        lam = np.linspace(1.5, 16.0, 59) if tsr is None else np.asarray(tsr, float)
        bet = np.arange(-3.0, 35.01, 1.0) if pitch_deg is None else np.asarray(pitch_deg, float)
        if hasattr(aero, "coefficient_surface"):
            ds = aero.coefficient_surface(t, lam, bet, air_density=air_density)
            return cls.from_dataset(ds, tip_radius=t.rotor.tip_radius,
                                    air_density=t.air_density, turbine=t.name)
        ct = np.asarray(aero.thrust_coefficient(t, lam[:, None], bet[None, :]).values)
        cq = np.asarray(aero.torque_coefficient(t, lam[:, None], bet[None, :]).values)
        return cls(lam, bet, ct, cq, tip_radius=t.rotor.tip_radius, air_density=t.air_density,
                   turbine=t.name)

    @classmethod
    def from_dataset(cls, ds: xr.Dataset, *, tip_radius: float, air_density: float = 1.225,
                     turbine: str | None = None) -> AeroSurface:
        """From a ``coefficient_surface`` dataset (``CT``, ``CQ`` or ``CP`` on tsr x pitch)."""
        lam = np.asarray(ds["tsr"].values, float)
        bet = np.asarray(ds["pitch"].values, float)
        ct = ds["CT"].transpose("tsr", "pitch").values
        if "CQ" in ds:
            cq = ds["CQ"].transpose("tsr", "pitch").values
        elif "CP" in ds:
            cq = ds["CP"].transpose("tsr", "pitch").values / np.maximum(lam[:, None], 1e-9)
        else:
            raise InputDataError("surface dataset needs CQ or CP")
        return cls(lam, bet, ct, cq, tip_radius=tip_radius, air_density=air_density,
                   turbine=turbine or ds.attrs.get("turbine"))

    def thrust_coefficient(self, tsr: Any, pitch_deg: Any) -> np.ndarray:
        """C_T at arbitrary (lambda, beta) points (smooth spline, clamped to the grid)."""
        lam, bet = np.broadcast_arrays(np.asarray(tsr, float), np.asarray(pitch_deg, float))
        lam = np.clip(lam, self.tsr[0], self.tsr[-1])
        bet = np.clip(bet, self.pitch_deg[0], self.pitch_deg[-1])
        return self._ct.ev(lam, bet)

    def torque_coefficient(self, tsr: Any, pitch_deg: Any) -> np.ndarray:
        """C_Q at arbitrary (lambda, beta) points."""
        lam, bet = np.broadcast_arrays(np.asarray(tsr, float), np.asarray(pitch_deg, float))
        lam = np.clip(lam, self.tsr[0], self.tsr[-1])
        bet = np.clip(bet, self.pitch_deg[0], self.pitch_deg[-1])
        return self._cq.ev(lam, bet)

    def thrust(self, wind_speed: Any, rotor_speed: Any, pitch_deg: Any, *,
               air_density: float | None = None) -> np.ndarray:
        """Steady thrust (N) at wind (m/s), rotor speed (rad/s), pitch (deg)."""
        U = np.maximum(np.asarray(wind_speed, float), 1e-3)
        lam = np.asarray(rotor_speed, float) * self.tip_radius / U
        rho = self.air_density if air_density is None else air_density
        return 0.5 * rho * math.pi * self.tip_radius**2 * U**2 * self.thrust_coefficient(
            lam, pitch_deg)

    def torque(self, wind_speed: Any, rotor_speed: Any, pitch_deg: Any, *,
               air_density: float | None = None) -> np.ndarray:
        """Steady aerodynamic torque (N m)."""
        U = np.maximum(np.asarray(wind_speed, float), 1e-3)
        lam = np.asarray(rotor_speed, float) * self.tip_radius / U
        rho = self.air_density if air_density is None else air_density
        return 0.5 * rho * math.pi * self.tip_radius**3 * U**2 * self.torque_coefficient(
            lam, pitch_deg)

    def stall_tsr(self, pitch_deg: Any, *, dtsr: float = 0.005) -> np.ndarray:
        """Tip-speed ratio of the torque maximum, argmax_lambda C_Q(lambda, beta) (-).

        At a given rotor speed and pitch the aerodynamic torque reaches the same value
        twice as the wind rises: on the operating branch (lambda above this value, the
        torque grows with the wind) and again deep in stall (below it). A rotor-based
        estimator must stay on the operating branch.
        """
        lam = np.arange(self.tsr[0], self.tsr[-1] + 1e-9, dtsr)
        bet = np.atleast_1d(np.asarray(pitch_deg, float))
        cq = self._cq(lam, np.clip(bet, self.pitch_deg[0], self.pitch_deg[-1]))  # (lam, bet)
        return lam[np.argmax(cq, axis=0)].reshape(np.shape(pitch_deg))

    def regular_tables(self, *, dtsr: float = 0.02, dpitch_deg: float = 0.25
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Packed C_T and C_Q tables on a fine regular (pitch rad, lambda) grid (kernels)."""
        lam = np.arange(self.tsr[0], self.tsr[-1] + 1e-9, dtsr)
        bet = np.arange(self.pitch_deg[0], self.pitch_deg[-1] + 1e-9, dpitch_deg)
        ct = self._ct(lam, bet).T  # (pitch, lambda)
        cq = self._cq(lam, bet).T
        out = []
        for v in (ct, cq):
            out.append(np.concatenate([[math.radians(bet[0]), math.radians(dpitch_deg),
                                        bet.size, lam[0], dtsr, lam.size], v.ravel()]))
        return out[0], out[1]


def _pitch_rad(ds: xr.Dataset, pitch_channel: str) -> np.ndarray:
    from towerwind.io import channel_si

    return channel_si(ds, pitch_channel)


class InverseAero:
    """Common interface of the thrust -> wind inverses.

    Attributes
    ----------
    tip_radius : float (m)
    air_density : float (kg/m^3)
        Reference density (used when none is given).
    thrust_scale : float (-)
        Calibration factor k_T: the inverse uses C_T,cal = k_T C_T (1 = uncalibrated).
    """

    tip_radius: float
    air_density: float
    thrust_scale: float = 1.0
    turbine: str | None = None

    def _payload(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _kind(self) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def pack(self) -> np.ndarray:
        """Flat float64 buffer for the numba kernels (see ``_kernels.invert_one``)."""
        return np.concatenate([[self._kind(), self.tip_radius, self.thrust_scale],
                               self._payload()])

    def with_thrust_scale(self, k: float) -> InverseAero:
        """A copy using C_T,cal = k C_T (see :func:`calibrate_thrust_scale`)."""
        if not (np.isfinite(k) and k > 0):
            raise ConfigurationError(f"thrust_scale must be > 0, got {k!r}")
        import copy

        new = copy.copy(self)
        new.thrust_scale = float(k)
        return new

    def wind_speed_arrays(self, thrust: Any, rotor_speed: Any, pitch: Any, *,
                          air_density: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Wind (m/s) and flags from thrust (N), rotor speed (rad/s), pitch (rad).

        Flags: 0 ok, 1 not operating (rotor speed <= 0: no wind, NaN), 2 outside
        the table (clipped), 3 missing input.
        """
        F, om, pit = np.broadcast_arrays(np.asarray(thrust, float), np.asarray(rotor_speed, float),
                                         np.asarray(pitch, float))
        rho = self.air_density if air_density is None else air_density
        rho = np.broadcast_to(np.asarray(rho, float), F.shape)
        shape = F.shape
        F, om, pit, rho = (np.ascontiguousarray(a.ravel()) for a in (F, om, pit, rho))
        U = np.empty(F.size)
        fl = np.empty(F.size, dtype=np.int64)
        kn.invert_run(self.pack(), F, om, pit, rho, U, fl)
        return U.reshape(shape), fl.reshape(shape)

    def wind_speed(self, thrust: Any, ds: xr.Dataset, *, air_density: Any = None,
                   rotor_speed_channel: str = "RotSpeed", pitch_channel: str = "BldPitch1"
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Wind (m/s) and flags for a thrust series on a record (rotor speed, pitch from it)."""
        from towerwind.io import channel_si

        om = channel_si(ds, rotor_speed_channel)
        return self.wind_speed_arrays(thrust, om, _pitch_rad(ds, pitch_channel),
                                      air_density=air_density)

    def tip_speed_ratio(self, thrust_ratio: Any, pitch_deg: Any) -> np.ndarray:
        """lambda on the operating branch for c = C_T/lambda^2 (-) and pitch (deg)."""
        c = np.asarray(thrust_ratio, float)
        R = self.tip_radius
        # choose Omega = 1 rad/s, rho = 2/(pi R^4) so that c = F
        U, _ = self.wind_speed_arrays(c * self.thrust_scale, 1.0, np.radians(pitch_deg),
                                      air_density=2.0 / (math.pi * R**4))
        return R / U


class TableInverse(InverseAero):
    """Exact inverse of C_T/lambda^2 by a precomputed 2-D lookup table (default).

    Parameters
    ----------
    surface : AeroSurface
    dtsr : float (-)
        lambda resolution of the fine grid used to invert.
    dpitch_deg : float (deg)
        Pitch resolution of the table.
    n_log_c : int
        Number of log(C_T/lambda^2) nodes.
    thrust_scale : float (-)
        Calibration k_T.
    """

    def __init__(self, surface: AeroSurface, *, dtsr: float = 0.005, dpitch_deg: float = 0.25,
                 n_log_c: int = 600, thrust_scale: float = 1.0) -> None:
        self.surface = surface
        self.tip_radius = surface.tip_radius
        self.air_density = surface.air_density
        self.turbine = surface.turbine
        self.thrust_scale = float(thrust_scale)
        lam = np.arange(surface.tsr[0], surface.tsr[-1] + 1e-12, dtsr)
        bet = np.arange(surface.pitch_deg[0], surface.pitch_deg[-1] + 1e-12, dpitch_deg)
        g = surface._ct(lam, bet) / lam[:, None] ** 2  # (lam, bet)
        self._lam, self._bet, self._g = lam, bet, g
        istar = np.argmax(g, axis=0)
        self.branch_tsr_ = lam[istar]  # lambda*(beta)
        gmin_pos = 1e-6
        branches = []
        lo, hi = np.inf, -np.inf
        for j in range(bet.size):
            gj = g[istar[j]:, j]
            lj = lam[istar[j]:]
            env = np.minimum.accumulate(gj)  # monotone envelope of the operating branch
            ok = env > gmin_pos
            # strictly decreasing for interpolation: drop flat stretches
            keep = ok & np.concatenate([[True], np.diff(env) < 0])
            branches.append((lj[keep], env[keep]))
            if keep.any():
                lo = min(lo, env[keep].min())
                hi = max(hi, env[keep].max())
        if not np.isfinite(lo):
            raise ModelError("TableInverse: C_T/lambda^2 has no positive operating branch")
        lc = np.linspace(math.log(lo), math.log(hi), n_log_c)
        tab = np.empty((bet.size, lc.size))
        for j, (lj, ej) in enumerate(branches):
            if lj.size < 2:
                tab[j] = lj[0] if lj.size else lam[-1]
                continue
            # env decreases with lambda: interpolate lambda against log(env) increasing
            tab[j] = np.interp(lc, np.log(ej[::-1]), lj[::-1])
        self._logc = lc
        self._tab = tab
        self._payload_buf = np.concatenate([[math.radians(bet[0]), math.radians(dpitch_deg),
                                             bet.size, lc[0], lc[1] - lc[0], lc.size],
                                            tab.ravel()])

    def _kind(self) -> int:
        return 0

    def _payload(self) -> np.ndarray:
        return self._payload_buf

    def nonmonotonic_regions(self) -> list[dict[str, float]]:
        """Where C_T/lambda^2 has no unique inverse in lambda.

        Returns
        -------
        list of dict
            ``{"kind", "pitch_deg", "tsr_min", "tsr_max"}``; kind ``"below_extremum"``
            is the low-lambda side of the maximum lambda*(beta) (rejected branch),
            ``"local_rise"`` a stretch above lambda* where the function rises again
            (the running minimum is used there).
        """
        out = []
        lam, g = self._lam, self._g
        for j, b in enumerate(self._bet):
            ls = self.branch_tsr_[j]
            if ls > lam[0] + 1e-9:
                out.append({"kind": "below_extremum", "pitch_deg": float(b),
                            "tsr_min": float(lam[0]), "tsr_max": float(ls)})
            i0 = int(np.searchsorted(lam, ls))
            d = np.diff(g[i0:, j])
            rise = d > 0
            if rise.any():
                idx = np.flatnonzero(rise)
                # group consecutive indices
                starts = [idx[0]]
                ends = []
                for a, bb in zip(idx[:-1], idx[1:], strict=False):
                    if bb != a + 1:
                        ends.append(a)
                        starts.append(bb)
                ends.append(idx[-1])
                for s, e in zip(starts, ends, strict=True):
                    out.append({"kind": "local_rise", "pitch_deg": float(b),
                                "tsr_min": float(lam[i0 + s]), "tsr_max": float(lam[i0 + e + 1])})
        return out


class ExactInverse(InverseAero):
    """Reference inverse: bracketed root find (Brent) on the spline per sample (slow).

    Parameters
    ----------
    surface : AeroSurface
    thrust_scale : float (-)
    """

    def __init__(self, surface: AeroSurface, *, thrust_scale: float = 1.0) -> None:
        self.surface = surface
        self.tip_radius = surface.tip_radius
        self.air_density = surface.air_density
        self.turbine = surface.turbine
        self.thrust_scale = float(thrust_scale)
        lam = np.arange(surface.tsr[0], surface.tsr[-1] + 1e-12, 0.005)
        bet = surface.pitch_deg
        g = surface._ct(lam, bet) / lam[:, None] ** 2
        self._bet = bet
        self._lstar = lam[np.argmax(g, axis=0)]

    def pack(self) -> np.ndarray:  # pragma: no cover - not kernel-backed
        raise ModelError("ExactInverse has no kernel form; use TableInverse for estimators")

    def wind_speed_arrays(self, thrust, rotor_speed, pitch, *, air_density=None):
        F, om, pit = np.broadcast_arrays(np.asarray(thrust, float), np.asarray(rotor_speed, float),
                                         np.asarray(pitch, float))
        rho = self.air_density if air_density is None else air_density
        rho = np.broadcast_to(np.asarray(rho, float), F.shape)
        s = self.surface
        R = self.tip_radius
        U = np.full(F.shape, np.nan)
        fl = np.zeros(F.shape, dtype=np.int64)
        lmax = s.tsr[-1]
        for idx in np.ndindex(F.shape):
            o, f, b = om[idx], F[idx], math.degrees(pit[idx])
            if not o > 1e-3:
                fl[idx] = 1
                continue
            if not (np.isfinite(f) and np.isfinite(b)):
                fl[idx] = 3
                continue
            c = 2 * f / (self.thrust_scale * rho[idx] * math.pi * R**4 * o * o)
            ls = float(np.interp(b, self._bet, self._lstar))

            def h(lam, b=b, c=c):
                return float(s._ct.ev(lam, b)) / lam**2 - c

            ha, hb = h(ls), h(lmax)
            if ha * hb > 0:
                fl[idx] = 2
                lam = ls if abs(ha) < abs(hb) else lmax
            else:
                lam = scipy.optimize.brentq(h, ls, lmax, xtol=1e-10)
            U[idx] = R * o / lam
        return U, fl


class NeuralInverse(InverseAero):
    """The thesis's inverse: an MLP from [log(C_T/lambda^2), beta] to lambda (eq 4.57).

    Parameters
    ----------
    hidden_layer_sizes : tuple of int
        Five hidden layers as in the thesis by default.
    activation : {"tanh", "relu"}
    max_iter : int
    random_state : int
        Seed of the initial weights and the train/validation split.
    validation_fraction : float
        Held-out share of the training samples.
    thrust_scale : float (-)
        Calibration k_T.
    tol : float
        Optimiser tolerance (scikit-learn ``tol``).

    Attributes
    ----------
    validation_rmse_tsr_ : float (-)
        RMS lambda error on the held-out samples.
    validation_rmse_wind_rel_ : float (-)
        RMS relative wind error (|dU/U| = |dlambda/lambda|) on the held-out samples.
    """

    def __init__(self, hidden_layer_sizes: tuple[int, ...] = (24, 24, 24, 24, 24), *,
                 activation: str = "tanh", max_iter: int = 400, random_state: int = 0,
                 validation_fraction: float = 0.2, thrust_scale: float = 1.0,
                 tol: float = 1e-7) -> None:
        self.tol = tol
        self.hidden_layer_sizes = tuple(int(h) for h in hidden_layer_sizes)
        self.activation = activation
        self.max_iter = max_iter
        self.random_state = random_state
        self.validation_fraction = validation_fraction
        self.thrust_scale = float(thrust_scale)

    def fit(self, surface: AeroSurface, *, tsr_range: tuple[float, float] | None = None,
            n_samples: int = 40000) -> NeuralInverse:
        """Train on the operating branch of the surface.

        Parameters
        ----------
        surface : AeroSurface
        tsr_range : (float, float), optional
            lambda range of the samples (default the surface's).
        n_samples : int
            Number of (lambda, beta) samples drawn uniformly on the branch.

        Returns
        -------
        self
        """
        from sklearn.neural_network import MLPRegressor

        if self.activation not in ("tanh", "relu"):
            raise ConfigurationError(f"activation must be 'tanh' or 'relu', got "
                                     f"{self.activation!r}")
        rng = np.random.default_rng(self.random_state)
        tab = TableInverse(surface, dtsr=0.01, dpitch_deg=0.5)
        lo, hi = tsr_range or (surface.tsr[0], surface.tsr[-1])
        bet = rng.uniform(surface.pitch_deg[0], surface.pitch_deg[-1], n_samples)
        lstar = np.interp(bet, tab._bet, tab.branch_tsr_)
        lam = rng.uniform(np.maximum(lstar, lo), hi)
        g = surface.thrust_coefficient(lam, bet) / lam**2
        ok = g > 1e-6
        X = np.column_stack([np.log(g[ok]), np.radians(bet[ok])])
        y = lam[ok]
        nval = int(round(self.validation_fraction * y.size))
        perm = rng.permutation(y.size)
        iv, it = perm[:nval], perm[nval:]
        xm, xs = X[it].mean(axis=0), X[it].std(axis=0)
        ym, ys = y[it].mean(), y[it].std()
        net = MLPRegressor(hidden_layer_sizes=self.hidden_layer_sizes,
                           activation=self.activation, max_iter=self.max_iter,
                           random_state=self.random_state, tol=self.tol, n_iter_no_change=30,
                           learning_rate_init=2e-3, batch_size=256)
        net.fit((X[it] - xm) / xs, (y[it] - ym) / ys)
        self.coefs_ = [np.asarray(c, float) for c in net.coefs_]
        self.intercepts_ = [np.asarray(c, float) for c in net.intercepts_]
        self.x_mean_, self.x_std_, self.y_mean_, self.y_std_ = xm, xs, float(ym), float(ys)
        self.tip_radius = surface.tip_radius
        self.air_density = surface.air_density
        self.turbine = surface.turbine
        self.n_train_ = int(it.size)
        pv = self.predict_tsr(X[iv])
        self.validation_rmse_tsr_ = float(np.sqrt(np.mean((pv - y[iv]) ** 2)))
        self.validation_rmse_wind_rel_ = float(np.sqrt(np.mean(((pv - y[iv]) / pv) ** 2)))
        self.validation_max_abs_tsr_ = float(np.max(np.abs(pv - y[iv])))
        return self

    def predict_tsr(self, X: np.ndarray) -> np.ndarray:
        """lambda for inputs X (n, 2) = [log c, pitch rad] (NumPy forward pass)."""
        h = (np.asarray(X, float) - self.x_mean_) / self.x_std_
        for i, (W, b) in enumerate(zip(self.coefs_, self.intercepts_, strict=True)):
            h = h @ W + b
            if i < len(self.coefs_) - 1:
                h = np.tanh(h) if self.activation == "tanh" else np.maximum(h, 0.0)
        return h[:, 0] * self.y_std_ + self.y_mean_

    def _kind(self) -> int:
        return 1

    def _payload(self) -> np.ndarray:
        if not hasattr(self, "coefs_"):
            raise ModelError("NeuralInverse: call fit() or load() first")
        L = len(self.coefs_)
        shapes = np.array([c.shape for c in self.coefs_], dtype=float).ravel()
        if max(c.shape[1] for c in self.coefs_) > 64:
            raise ModelError("NeuralInverse: layers wider than 64 are not supported by the kernel")
        return np.concatenate([[L, 0 if self.activation == "tanh" else 1,
                                self.x_mean_[0], self.x_mean_[1], self.x_std_[0], self.x_std_[1],
                                self.y_mean_, self.y_std_], shapes,
                               np.concatenate([c.ravel() for c in self.coefs_]),
                               np.concatenate([b.ravel() for b in self.intercepts_])])

    # -------------------------------------------------------------- storage
    def save(self, path: str | Path) -> Path:
        """Write weights and scalers to ``path`` (.npz) plus ``path`` .json metadata.

        No pickle: the NPZ holds plain float arrays and is read with
        ``allow_pickle=False``, so loading a network file never executes code.
        """
        if not hasattr(self, "coefs_"):
            raise ModelError("NeuralInverse: nothing to save, call fit() first")
        path = Path(path).with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"W{i}": c for i, c in enumerate(self.coefs_)}
        arrays.update({f"b{i}": b for i, b in enumerate(self.intercepts_)})
        arrays.update(x_mean=self.x_mean_, x_std=self.x_std_,
                      y=np.array([self.y_mean_, self.y_std_]))
        np.savez(path, **arrays)
        meta = {"format": _FORMAT, "n_layers": len(self.coefs_), "activation": self.activation,
                "hidden_layer_sizes": list(self.hidden_layer_sizes),
                "inputs": ["log(2F/(rho pi R^4 Omega^2))", "pitch (rad)"], "output": "tsr",
                "tip_radius": self.tip_radius, "air_density": self.air_density,
                "turbine": self.turbine, "thrust_scale": self.thrust_scale,
                "validation_rmse_tsr": getattr(self, "validation_rmse_tsr_", None),
                "validation_rmse_wind_rel": getattr(self, "validation_rmse_wind_rel_", None)}
        path.with_suffix(".json").write_text(json.dumps(meta, indent=1))
        return path

    @classmethod
    def load(cls, path: str | Path) -> NeuralInverse:
        """Read a network written by :meth:`save` (NPZ without pickle + JSON)."""
        path = Path(path).with_suffix(".npz")
        jpath = path.with_suffix(".json")
        if not path.is_file() or not jpath.is_file():
            raise ModelError(f"neural inverse {str(path)!r} (+ .json) not found")
        meta = json.loads(jpath.read_text())
        if meta.get("format") != _FORMAT:
            raise ModelError(f"{jpath}: format {meta.get('format')!r}, expected {_FORMAT!r}")
        with np.load(path, allow_pickle=False) as z:
            L = int(meta["n_layers"])
            net = cls(tuple(meta["hidden_layer_sizes"]), activation=meta["activation"],
                      thrust_scale=float(meta.get("thrust_scale", 1.0)))
            net.coefs_ = [np.asarray(z[f"W{i}"], float) for i in range(L)]
            net.intercepts_ = [np.asarray(z[f"b{i}"], float) for i in range(L)]
            net.x_mean_ = np.asarray(z["x_mean"], float)
            net.x_std_ = np.asarray(z["x_std"], float)
            net.y_mean_, net.y_std_ = (float(v) for v in z["y"])
        net.tip_radius = float(meta["tip_radius"])
        net.air_density = float(meta["air_density"])
        net.turbine = meta.get("turbine")
        if meta.get("validation_rmse_tsr") is not None:
            net.validation_rmse_tsr_ = float(meta["validation_rmse_tsr"])
        return net


def load_inverse(path: str | Path) -> NeuralInverse:
    """Open a saved inverse (currently only :class:`NeuralInverse` files)."""
    return NeuralInverse.load(path)


def calibrate_thrust_scale(surface: AeroSurface, ds: xr.Dataset, *,
                           wind_channel: str = "RtVAvgxh", thrust_channel: str = "RtAeroFxh",
                           t_min: float = 60.0, air_density: float | None = None) -> float:
    """Fit the factor k_T with RtAeroFxh ~ k_T * F_BEM(U_ref, Omega, beta) on a record.

    The steady BEM surface over-predicts the AeroDyn thrust by a few percent (dynamic
    inflow, unsteady aero, tip/hub losses, the node-average reference wind); a
    record with a known rotor-averaged wind (simulation, or a lidar) gives the
    least-squares factor. Estimators then invert C_T,cal = k_T C_T.

    Parameters
    ----------
    surface : AeroSurface
    ds : xarray.Dataset
        Training record with the wind reference, thrust, ``RotSpeed``, ``BldPitch1``.
    wind_channel, thrust_channel : str
    t_min : float (s)
        Start-up samples discarded.
    air_density : float (kg/m^3), optional

    Returns
    -------
    float (-)
        k_T.
    """
    from towerwind.io import channel_si, require_channels

    require_channels(ds, [wind_channel, thrust_channel, "RotSpeed", "BldPitch1"])
    t = ds["time"].values
    m = t >= t_min
    U = channel_si(ds, wind_channel)[m]
    F = channel_si(ds, thrust_channel)[m]
    om = channel_si(ds, "RotSpeed")[m]
    b = np.degrees(channel_si(ds, "BldPitch1")[m])
    ok = np.isfinite(U) & np.isfinite(F) & (om > 1e-3) & np.isfinite(b)
    if ok.sum() < 10:
        raise InputDataError(f"{ds.attrs.get('source', '<dataset>')}: fewer than 10 operating "
                             "samples to calibrate the thrust")
    Fb = surface.thrust(U[ok], om[ok], b[ok], air_density=air_density)
    return float(np.dot(Fb, F[ok]) / np.dot(Fb, Fb))


#: Zero-phase low-pass corners (Hz) of the load-free calibration (offline, so both the
#: measured and the BEM series are filtered alike): the tower's static thrust only holds
#: well below its first mode, the drivetrain torque balance needs a smoothed derivative.
CALIBRATION_LOWPASS_HZ: dict[str, float] = {"thrust": 0.05, "torque": 0.5}


def _lowpass(x: np.ndarray, fc: float, dt: float) -> np.ndarray:
    import scipy.signal

    if fc >= 0.45 / dt:
        # the record holds nothing above its Nyquist frequency: nothing to remove
        return np.asarray(x, float)
    sos = scipy.signal.butter(2, fc, fs=1.0 / dt, output="sos")
    return scipy.signal.sosfiltfilt(sos, x)


def calibrate_scales(surface: AeroSurface, ds: xr.Dataset, *, turbine: Any,
                     model: Any = None, wind_channel: str = "RtVAvgxh", t_min: float = 60.0,
                     air_density: float | None = None) -> dict[str, Any]:
    """BEM thrust and torque scale factors k_T, k_Q from a record with a known wind.

    The reference wind (``wind_channel``: ``RtVAvgxh`` in a simulation, a lidar's
    rotor-effective wind in the field) is required. The loads come from the record
    when it has them, otherwise from the turbine's own sensors, so that a field record
    with a lidar is enough:

    * thrust: ``RtAeroFxh`` when present (:func:`calibrate_thrust_scale`); else the
      tower model's static thrust, F = u_0 + u_sigma y_s / G with G the model's static
      gain and y_s the scaled tower measurement, both it and the BEM thrust low-passed
      at 0.05 Hz (below the tower mode) — needs a tower ``model`` whose output (a
      deflection or a moment: the mean thrust is not observable from an acceleration)
      is in the record;
    * torque: ``RtAeroMxh`` when present; else the drivetrain balance
      Q_a = J dOmega/dt + N Q_g / eta from ``RotSpeed`` and ``GenTq``, both it and the
      BEM torque low-passed at 0.5 Hz.

    Parameters
    ----------
    surface : AeroSurface
    ds : xarray.Dataset
        Calibration record: ``RotSpeed``, ``BldPitch1``, the wind reference, and the
        loads or the sensors above.
    turbine : Turbine or str or None
        Drivetrain (inertia, gearbox ratio, efficiency) for the torque balance (only
        needed without ``RtAeroMxh``).
    model : TowerModel, StateSpaceModel or path, optional
        Identified tower model, for the thrust when ``RtAeroFxh`` is missing.
    wind_channel : str
        Reference rotor-averaged wind (m/s).
    t_min : float (s)
        Start-up samples discarded.
    air_density : float (kg/m^3), optional

    Returns
    -------
    dict
        ``thrust_scale``, ``torque_scale`` (-), ``thrust_scale_source``,
        ``torque_scale_source`` (which channels gave them) and ``wind_reference``.

    Raises
    ------
    InputDataError
        Missing wind reference, or neither ``RtAeroFxh`` nor a usable tower model and
        channel for the thrust, or neither ``RtAeroMxh`` nor ``GenTq`` for the torque.
    """
    from towerwind.io import channel_si, require_channels
    from towerwind.turbine import Turbine, load_turbine

    src = ds.attrs.get("source", "<dataset>")
    require_channels(ds, [wind_channel, "RotSpeed", "BldPitch1"])
    t = ds["time"].values
    dt = float(np.median(np.diff(t)))
    m = t >= t_min
    U = channel_si(ds, wind_channel)
    om = channel_si(ds, "RotSpeed")
    b = np.degrees(channel_si(ds, "BldPitch1"))
    ok = m & np.isfinite(U) & (om > 1e-3) & np.isfinite(b)
    if ok.sum() < 10:
        raise InputDataError(f"{src}: fewer than 10 operating samples to calibrate on")
    out: dict[str, Any] = {"wind_reference": wind_channel}
    if "RtAeroFxh" in ds:
        out["thrust_scale"] = calibrate_thrust_scale(surface, ds, wind_channel=wind_channel,
                                                     t_min=t_min, air_density=air_density)
        out["thrust_scale_source"] = "RtAeroFxh"
    else:
        from towerwind.estimate.tower import TowerModel

        tm = TowerModel.load(model) if model is not None else None
        usable = (tm is not None and tm.n_outputs == 1 and tm.output_names[0] in ds
                  and bool(np.all(tm.mean_observable())))
        if not usable:
            raise InputDataError(
                f"{src}: no RtAeroFxh to calibrate the thrust scale on; give a tower model "
                "whose output (a deflection TTDspFA or a moment TwrBsMyt, not an "
                "acceleration) is in the record, so that the thrust comes from its static gain")
        G = float(np.ravel(tm.static_gain())[0])
        if not np.isfinite(G) or abs(G) < 1e-12:
            raise InputDataError(f"{src}: the tower model's static gain is {G}: no thrust "
                                 "from the tower")
        y = channel_si(ds, tm.output_names[0])
        if not np.all(np.isfinite(y)):
            raise InputDataError(f"{src}: {tm.output_names[0]} has NaN samples: the "
                                 "load-free calibration needs a gap-free record")
        fc = CALIBRATION_LOWPASS_HZ["thrust"]
        ys = (_lowpass(y, fc, dt) - tm.output_offset[0]) / tm.output_scale[0]
        F = tm.input_offset + tm.input_scale * ys / G
        Fb = np.full(t.size, np.nan)
        Fb[ok] = surface.thrust(U[ok], om[ok], b[ok], air_density=air_density)
        Fb = _lowpass(np.where(ok, Fb, np.nanmean(Fb)), fc, dt)
        out["thrust_scale"] = float(np.dot(Fb[ok], F[ok]) / np.dot(Fb[ok], Fb[ok]))
        out["thrust_scale_source"] = f"{tm.output_names[0]} through the tower model's static gain"
    Qb = np.full(t.size, np.nan)
    Qb[ok] = surface.torque(U[ok], om[ok], b[ok], air_density=air_density)
    if "RtAeroMxh" in ds:
        Q = channel_si(ds, "RtAeroMxh")
        good = ok & np.isfinite(Q)
        out["torque_scale"] = float(np.dot(Qb[good], Q[good]) / np.dot(Qb[good], Qb[good]))
        out["torque_scale_source"] = "RtAeroMxh"
    else:
        if "GenTq" not in ds or turbine is None:
            raise InputDataError(f"{src}: no RtAeroMxh to calibrate the torque scale on, and "
                                 "no GenTq (or no turbine) for the drivetrain balance")
        trb = turbine if isinstance(turbine, Turbine) else load_turbine(turbine)
        dtr = trb.drivetrain
        N = dtr.gearbox_ratio
        J = dtr.rotor_inertia + N ** 2 * dtr.generator_inertia
        fc = CALIBRATION_LOWPASS_HZ["torque"]
        Q = _lowpass(J * np.gradient(om, dt) + N * channel_si(ds, "GenTq")
                     / dtr.gearbox_efficiency, fc, dt)
        Qb = _lowpass(np.where(ok, Qb, np.nanmean(Qb)), fc, dt)
        out["torque_scale"] = float(np.dot(Qb[ok], Q[ok]) / np.dot(Qb[ok], Qb[ok]))
        out["torque_scale_source"] = "drivetrain balance J dOmega/dt + N GenTq / eta"
    for k in ("thrust_scale", "torque_scale"):
        if not (np.isfinite(out[k]) and 0.3 < out[k] < 3.0):
            raise InputDataError(f"{src}: calibrated {k} = {out[k]:.3g} is implausible (BEM "
                                 "vs the record by more than a factor 3): check the wind "
                                 "reference, its units and its time alignment")
        if not 0.75 < out[k] < 1.33:
            # on the shared OpenFAST records the steady BEM is within 10 % of AeroDyn
            warnings.warn(f"{src}: calibrated {k} = {out[k]:.3g} is far from 1: check the "
                          "units of BldPitch1 (deg), RotSpeed (rpm) and the wind reference",
                          PlausibilityWarning, stacklevel=2)
    return out
