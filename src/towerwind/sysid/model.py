"""The identified discrete-time innovation model and its JSON form."""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

from towerwind._json import to_jsonable
from towerwind.exceptions import InputDataError, ModelError
from towerwind.sysid._kernels import predict_one_step, simulate_state_space
from towerwind.sysid.metrics import fit_percent
from towerwind.sysid.metrics import vaf as _vaf
from towerwind.sysid.modal import modes_of

__all__ = ["FORMAT_VERSION", "ContinuousModel", "StateSpaceModel"]

FORMAT_VERSION = 1
_KIND = "towerwind.sysid.StateSpaceModel"


def _mat(x: Any, name: str, shape: tuple[int | None, int | None]) -> np.ndarray:
    a = np.atleast_2d(np.asarray(x, dtype=float))
    for k, (got, want) in enumerate(zip(a.shape, shape, strict=True)):
        if want is not None and got != want:
            raise ModelError(f"{name} has shape {a.shape}, expected dimension {k} = {want}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{name} holds NaN/inf")
    return a


def _vec(x: Any, n: int, name: str, default: float) -> np.ndarray:
    if x is None:
        return np.full(n, default)
    v = np.atleast_1d(np.asarray(x, dtype=float)).ravel()
    if v.size != n:
        raise ModelError(f"{name} has {v.size} entries, expected {n}")
    return v


@dataclass(frozen=True)
class ContinuousModel:
    """Continuous-time equivalent ``x' = A x + B u``, ``y = C x + D u`` (zero-order hold).

    Attributes
    ----------
    A, B, C, D : ndarray
        In the same (scaled or physical) units as the discrete model it came from.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


@dataclass(frozen=True, eq=False)
class StateSpaceModel:
    """Discrete innovation model (thesis eqs 3.20-3.21) with its data normalisation.

    ``x[k+1] = A x[k] + B us[k] + K e[k]``, ``ys[k] = C x[k] + D us[k] + e[k]`` in the
    normalised signals ``us = (u - input_offset) / input_scale`` and
    ``ys = (y - output_offset) / output_scale``; ``E[e e^T] = innovation_cov``.
    ``A, B, C, D, K`` are therefore *scaled* unless both scales are 1; ``physical()``
    returns the same model in physical units (scales 1, offsets kept). The methods take
    and return physical signals (with offsets), whatever the scaling.

    Attributes
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (l, n), (l, m).
    K : ndarray of shape (n, l)
        Steady-state Kalman gain.
    dt : float (s)
        Sample time.
    innovation_cov : ndarray of shape (l, l)
        ``Re = E[e e^T]`` in normalised output units.
    process_cov : ndarray of shape (n, n)
        ``Q = K Re K^T``, the covariance of the state noise ``w = K e`` (thesis §4.1.1.2;
        the KF built on this model uses Q, R = Re and the cross covariance S = K Re).
    input_names, output_names : tuple of str
        Channel names (OpenFAST names for towers, e.g. ``RtAeroFxh``, ``TTDspFA``).
    input_units, output_units : tuple of str
        Physical units of the signals (``"N"``, ``"m"``...), SI.
    input_scale, output_scale : ndarray
        Normalisation divisors (physical units per normalised unit).
    input_offset, output_offset : ndarray
        Means removed before identification (physical units).
    meta : dict
        Identification settings, provenance, singular values, fit (JSON-compatible).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    K: np.ndarray
    dt: float
    innovation_cov: np.ndarray
    process_cov: np.ndarray
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    input_units: tuple[str, ...] = ()
    output_units: tuple[str, ...] = ()
    input_scale: np.ndarray | None = None
    output_scale: np.ndarray | None = None
    input_offset: np.ndarray | None = None
    output_offset: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        a = _mat(self.A, "A", (None, None))
        n = a.shape[0]
        if a.shape != (n, n):
            raise ModelError(f"A must be square, got {a.shape}")
        b = _mat(self.B, "B", (n, None))
        m = b.shape[1]
        c = _mat(self.C, "C", (None, n))
        l_out = c.shape[0]
        sets = {
            "A": a, "B": b, "C": c, "D": _mat(self.D, "D", (l_out, m)),
            "K": _mat(self.K, "K", (n, l_out)),
            "innovation_cov": _mat(self.innovation_cov, "innovation_cov", (l_out, l_out)),
            "process_cov": _mat(self.process_cov, "process_cov", (n, n)),
            "input_scale": _vec(self.input_scale, m, "input_scale", 1.0),
            "output_scale": _vec(self.output_scale, l_out, "output_scale", 1.0),
            "input_offset": _vec(self.input_offset, m, "input_offset", 0.0),
            "output_offset": _vec(self.output_offset, l_out, "output_offset", 0.0),
        }
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ModelError(f"dt must be > 0 s, got {self.dt}")
        if np.any(sets["input_scale"] <= 0) or np.any(sets["output_scale"] <= 0):
            raise ModelError("input_scale and output_scale must be > 0")
        names = {
            "input_names": self.input_names or tuple(f"u{i}" for i in range(m)),
            "output_names": self.output_names or tuple(f"y{i}" for i in range(l_out)),
            "input_units": self.input_units or ("",) * m,
            "output_units": self.output_units or ("",) * l_out,
        }
        for key, val in names.items():
            want = m if key.startswith("input") else l_out
            val = tuple(str(v) for v in val)
            if len(val) != want:
                raise ModelError(f"{key} has {len(val)} entries, expected {want}")
            sets[key] = val
        sets["dt"] = float(self.dt)
        for key, val in sets.items():
            object.__setattr__(self, key, val)

    # ------------------------------------------------------------------ sizes
    @property
    def order(self) -> int:
        """State dimension n."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C.shape[0]

    @property
    def is_scaled(self) -> bool:
        return bool(np.any(self.input_scale != 1.0) or np.any(self.output_scale != 1.0))

    def __repr__(self) -> str:
        md = ", ".join(f"{d['frequency_hz']:.4g} Hz/{d['damping_ratio']:.3g}"
                       for d in self.modes() if d["damping_ratio"] < 1)
        return (f"StateSpaceModel(order={self.order}, inputs={list(self.input_names)}, "
                f"outputs={list(self.output_names)}, dt={self.dt:g} s, modes=[{md}])")

    # ------------------------------------------------------------------ units
    def physical(self) -> StateSpaceModel:
        """The same model in physical units (``input_scale = output_scale = 1``).

        Returns
        -------
        StateSpaceModel
            ``B / su``, ``sy C``, ``sy D / su``, ``K / sy``, ``sy Re sy``; A, Q unchanged.
        """
        su, sy = self.input_scale, self.output_scale
        return replace(
            self,
            B=self.B / su[None, :], C=sy[:, None] * self.C,
            D=sy[:, None] * self.D / su[None, :], K=self.K / sy[None, :],
            innovation_cov=self.innovation_cov * np.outer(sy, sy),
            input_scale=np.ones_like(su), output_scale=np.ones_like(sy),
            meta=dict(self.meta),
        )

    def _inputs(self, u: np.ndarray, name: str = "u") -> np.ndarray:
        a = np.asarray(u, dtype=float)
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2 or a.shape[1] != self.n_inputs:
            raise InputDataError(f"{name} has shape {np.shape(u)}, expected (N, {self.n_inputs})"
                                 f" for inputs {list(self.input_names)}")
        if not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.isfinite(a).all(axis=1)))
            raise InputDataError(f"{name} holds NaN/inf (first at sample {k})")
        return (a - self.input_offset) / self.input_scale

    def _outputs(self, y: np.ndarray, n: int) -> np.ndarray:
        a = np.asarray(y, dtype=float)
        if a.ndim == 1:
            a = a[:, None]
        if a.shape != (n, self.n_outputs):
            raise InputDataError(f"y has shape {np.shape(y)}, expected ({n}, {self.n_outputs})"
                                 f" for outputs {list(self.output_names)}")
        if not np.all(np.isfinite(a)):
            raise InputDataError("y holds NaN/inf")
        return (a - self.output_offset) / self.output_scale

    def _physical_out(self, ys: np.ndarray, like: np.ndarray) -> np.ndarray:
        y = ys * self.output_scale + self.output_offset
        return y[:, 0] if (np.ndim(like) == 1 and self.n_outputs == 1) else y

    # ------------------------------------------------------------------ time domain
    def steady_state(self, u0: np.ndarray | float) -> np.ndarray:
        """State in equilibrium with a constant physical input ``u0`` (``(I - A) x = B us``)."""
        us = self._inputs(np.atleast_2d(np.asarray(u0, dtype=float).ravel()), "u0")[0]
        return np.linalg.solve(np.eye(self.order) - self.A, self.B @ us)

    def simulate(self, u: np.ndarray, x0: np.ndarray | str | None = None,
                 *, return_states: bool = False):
        """Simulated (free-run) output for a physical input sequence.

        Parameters
        ----------
        u : array_like of shape (N,) or (N, m)
            Inputs in physical units (e.g. N).
        x0 : ndarray of shape (n,), ``"steady"``, ``"zero"`` or None, optional
            Initial state (normalised state coordinates). Default ``"steady"``: in
            equilibrium with ``u[0]`` (no start-up transient).
        return_states : bool, optional
            Also return the states, shape (N + 1, n).

        Returns
        -------
        y : ndarray of shape (N,) or (N, l)
            Physical outputs (e.g. m), offsets included; 1-D for 1-D `u` and one output.
        """
        us = self._inputs(u)
        x_init = self._initial_state(x0, u)
        ys, x = simulate_state_space(self.A, self.B, self.C, self.D, us, x_init)
        y = self._physical_out(ys, u)
        return (y, x) if return_states else y

    def _initial_state(self, x0, u) -> np.ndarray:
        if x0 is None or (isinstance(x0, str) and x0 == "steady"):
            try:
                return self.steady_state(np.asarray(u, dtype=float).reshape(len(u), -1)[0])
            except np.linalg.LinAlgError:
                return np.zeros(self.order)
        if isinstance(x0, str):
            if x0 == "zero":
                return np.zeros(self.order)
            raise TypeError(f"x0 must be an array, 'steady', 'zero' or None, got {x0!r}")
        x = np.asarray(x0, dtype=float).ravel()
        if x.size != self.order:
            raise InputDataError(f"x0 has {x.size} entries, expected the order {self.order}")
        return x

    def estimate_initial_state(self, u: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Initial state that makes the simulated output closest to ``y`` (least squares).

        The simulated output is linear in the initial state, ``y = O x0 + y_0``, so
        ``x0 = lstsq(O, y - y_0)``.

        Parameters
        ----------
        u : array_like of shape (N,) or (N, m)
            Physical inputs.
        y : array_like of shape (N,) or (N, l)
            Physical outputs.

        Returns
        -------
        ndarray of shape (n,)
        """
        us = self._inputs(u)
        ys = self._outputs(y, us.shape[0])
        n, nt, l_out = self.order, us.shape[0], self.n_outputs
        y0, _ = simulate_state_space(self.A, self.B, self.C, self.D, us, np.zeros(n))
        obs = np.empty((nt, l_out, n))
        zero_b = np.zeros((n, 1))
        zero_d = np.zeros((l_out, 1))
        zero_u = np.zeros((nt, 1))
        for i in range(n):
            e = np.zeros(n)
            e[i] = 1.0
            obs[:, :, i] = simulate_state_space(self.A, zero_b, self.C, zero_d, zero_u, e)[0]
        if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(y0))):
            return np.zeros(n)  # unstable model: its free response overflows
        return sla.lstsq(obs.reshape(nt * l_out, n), (ys - y0).ravel(), cond=1e-12)[0]

    def predict(self, u: np.ndarray, y: np.ndarray, k: int = 1,
                x0: np.ndarray | None = None) -> np.ndarray:
        """k-step-ahead prediction with the steady Kalman predictor.

        ``yhat[t] = E[y[t] | y[:t-k+1], u[:t+1]]``: the innovation model runs as a
        one-step predictor up to ``t-k+1``, then without measurements for ``k-1`` steps.

        Parameters
        ----------
        u : array_like of shape (N,) or (N, m)
            Physical inputs.
        y : array_like of shape (N,) or (N, l)
            Physical outputs.
        k : int, optional
            Prediction horizon in samples (>= 1).
        x0 : ndarray of shape (n,), optional
            Initial predicted state; default steady state for ``u[0]``.

        Returns
        -------
        ndarray, shape of `y`
            Predicted physical outputs.
        """
        if int(k) != k or k < 1:
            raise InputDataError(f"k must be an integer >= 1, got {k}")
        k = int(k)
        us = self._inputs(u)
        ys = self._outputs(y, us.shape[0])
        x_init = self._initial_state(x0, u)
        yhat, xhat = predict_one_step(self.A, self.B, self.C, self.D, self.K, us, ys, x_init)
        if k > 1:
            xs = xhat[:-1].copy()          # xs[t] = x[t | t-1]
            for _ in range(k - 1):
                nxt = xs.copy()
                nxt[1:] = xs[:-1] @ self.A.T + us[:-1] @ self.B.T
                xs = nxt
            yhat = xs @ self.C.T + us @ self.D.T
        return self._physical_out(yhat, y)

    # ------------------------------------------------------------------ quality
    def vaf(self, u: np.ndarray, y: np.ndarray, *, x0: str | np.ndarray = "estimate",
            k: int | None = None) -> float | np.ndarray:
        """Variance accounted for (thesis eq 3.62, %) of the simulated (or predicted) output.

        Parameters
        ----------
        u, y : array_like
            Physical inputs and measured outputs (any record, e.g. a validation one).
        x0 : ``"estimate"``, ``"steady"``, ``"zero"`` or ndarray, optional
            Initial state of the simulation; ``"estimate"`` (default) fits it by least
            squares (:meth:`estimate_initial_state`), so a lightly damped free response
            from an unknown start does not count against the model.
        k : int, optional
            If given, score the k-step-ahead prediction instead of the simulation.

        Returns
        -------
        float or ndarray of shape (l,) (%)
        """
        if k is not None:
            return _vaf(np.asarray(y, dtype=float), _like(self.predict(u, y, k=k), y))
        x_init = self.estimate_initial_state(u, y) if (isinstance(x0, str)
                                                        and x0 == "estimate") else x0
        with np.errstate(all="ignore"):
            ysim = self.simulate(u, x_init)
        if not np.all(np.isfinite(ysim)):
            # an unstable model's simulation overflows: it accounts for no variance
            return 0.0 if np.ndim(y) == 1 else np.zeros(self.n_outputs)
        return _vaf(np.asarray(y, dtype=float), _like(ysim, y))

    def fit(self, u: np.ndarray, y: np.ndarray, *, x0: str | np.ndarray = "estimate"
            ) -> float | np.ndarray:
        """Normalised RMS fit (%) of the simulated output (see :func:`fit_percent`)."""
        x_init = self.estimate_initial_state(u, y) if (isinstance(x0, str)
                                                        and x0 == "estimate") else x0
        return fit_percent(np.asarray(y, dtype=float), _like(self.simulate(u, x_init), y))

    # ------------------------------------------------------------------ frequency domain
    def modes(self) -> list[dict]:
        """Modes sorted by frequency: ``frequency_hz`` (Hz), ``damping_ratio`` (-), ...

        See :func:`towerwind.sysid.modal.modes_of` for all keys.
        """
        return modes_of(self.A, self.B, self.C, self.dt)

    def poles(self) -> np.ndarray:
        """Discrete poles (eigenvalues of A)."""
        return np.linalg.eigvals(self.A)

    def is_stable(self) -> bool:
        return bool(np.all(np.abs(self.poles()) < 1.0))

    def dc_gain(self) -> np.ndarray:
        """Static gain in physical units, shape (l, m) (e.g. m/N).

        Raises
        ------
        ModelError
            If A has a pole at z = 1 (integrator).
        """
        ph = self.physical()
        try:
            g = ph.C @ np.linalg.solve(np.eye(self.order) - ph.A, ph.B) + ph.D
        except np.linalg.LinAlgError:
            raise ModelError("the model has a pole at z = 1: no finite DC gain") from None
        return g

    def frequency_response(self, f_hz: np.ndarray) -> np.ndarray:
        """Complex frequency response in physical units, shape (len(f_hz), l, m).

        Parameters
        ----------
        f_hz : array_like (Hz)
            Frequencies, evaluated at ``z = exp(2j pi f dt)``.
        """
        ph = self.physical()
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        eye = np.eye(self.order)
        out = np.empty((f.size, self.n_outputs, self.n_inputs), dtype=complex)
        for i, fi in enumerate(f):
            z = np.exp(2j * np.pi * fi * self.dt)
            out[i] = ph.C @ np.linalg.solve(z * eye - ph.A, ph.B) + ph.D
        return out

    def to_continuous(self) -> ContinuousModel:
        """Continuous-time equivalent by the inverse zero-order hold.

        ``expm([[Ac, Bc], [0, 0]] dt) = [[A, B], [0, I]]``, so the matrix logarithm of
        the augmented discrete matrix gives ``Ac, Bc`` in one step.

        Raises
        ------
        ModelError
            If A has a pole on the non-positive real axis (no real logarithm).
        """
        n, m = self.order, self.n_inputs
        lam = self.poles()
        if np.any((np.abs(lam.imag) < 1e-12) & (lam.real <= 0)):
            raise ModelError(f"A has poles on the negative real axis ({lam[lam.real <= 0]}): "
                             "no continuous-time equivalent")
        big = np.zeros((n + m, n + m))
        big[:n, :n] = self.A
        big[:n, n:] = self.B
        big[n:, n:] = np.eye(m)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lg = sla.logm(big)
        lg = np.real_if_close(lg, tol=1e6)
        if np.iscomplexobj(lg):
            raise ModelError("matrix logarithm of A is not real: no continuous equivalent")
        lg = lg / self.dt
        return ContinuousModel(lg[:n, :n], lg[:n, n:], self.C.copy(), self.D.copy())

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict:
        """JSON-compatible dict (see :meth:`to_json`)."""
        from towerwind import __version__

        def arr(x):
            return np.asarray(x, dtype=float).tolist()

        return {
            "kind": _KIND,
            "format_version": FORMAT_VERSION,
            "towerwind_version": __version__,
            "order": self.order,
            "dt": self.dt,
            "sample_rate_hz": 1.0 / self.dt,
            "inputs": [{"name": n, "units": u, "offset": float(o), "scale": float(s)}
                       for n, u, o, s in zip(self.input_names, self.input_units,
                                             self.input_offset, self.input_scale, strict=True)],
            "outputs": [{"name": n, "units": u, "offset": float(o), "scale": float(s)}
                        for n, u, o, s in zip(self.output_names, self.output_units,
                                              self.output_offset, self.output_scale,
                                              strict=True)],
            "normalisation": "us = (u - offset) / scale; ys = (y - offset) / scale; "
                             "A, B, C, D, K, innovation_cov act on us, ys",
            "A": arr(self.A), "B": arr(self.B), "C": arr(self.C), "D": arr(self.D),
            "K": arr(self.K),
            "innovation_cov": arr(self.innovation_cov),
            "process_cov": arr(self.process_cov),
            "modes": [{k: v for k, v in d.items() if k in ("frequency_hz", "damping_ratio",
                                                            "stable", "participation",
                                                            "structural")}
                      for d in self.modes()],
            "meta": to_jsonable(self.meta),
        }

    @classmethod
    def from_dict(cls, d: dict, *, source: str = "<dict>") -> StateSpaceModel:
        """Inverse of :meth:`to_dict`.

        Raises
        ------
        ModelError
            Wrong kind, newer ``format_version`` or missing fields.
        """
        if d.get("kind") != _KIND:
            raise ModelError(f"{source}: not a towerwind state-space model "
                             f"(kind={d.get('kind')!r})")
        ver = d.get("format_version")
        if not isinstance(ver, int) or ver > FORMAT_VERSION or ver < 1:
            raise ModelError(f"{source}: format_version {ver!r} not supported "
                             f"(this towerwind reads 1..{FORMAT_VERSION})")
        try:
            ins, outs = d["inputs"], d["outputs"]
            return cls(
                A=d["A"], B=d["B"], C=d["C"], D=d["D"], K=d["K"], dt=d["dt"],
                innovation_cov=d["innovation_cov"], process_cov=d["process_cov"],
                input_names=tuple(i["name"] for i in ins),
                output_names=tuple(o["name"] for o in outs),
                input_units=tuple(i["units"] for i in ins),
                output_units=tuple(o["units"] for o in outs),
                input_scale=[i["scale"] for i in ins], output_scale=[o["scale"] for o in outs],
                input_offset=[i["offset"] for i in ins],
                output_offset=[o["offset"] for o in outs],
                meta=d.get("meta", {}),
            )
        except KeyError as exc:
            raise ModelError(f"{source}: missing field {exc}") from None

    def to_json(self, path: str | Path) -> Path:
        """Write the model as readable, versioned JSON.

        Holds the matrices, noise covariances, offsets, scales, units, modes and ``meta``
        (settings and provenance). Format described in ``docs/sysid.md``.
        """
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n")
        return p

    @classmethod
    def from_json(cls, path: str | Path) -> StateSpaceModel:
        """Read a model written by :meth:`to_json`.

        Raises
        ------
        FileNotFoundError, ModelError
        """
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"model file not found: {p}")
        try:
            d = json.loads(p.read_text())
        except json.JSONDecodeError as exc:
            raise ModelError(f"{p}: not valid JSON ({exc})") from None
        return cls.from_dict(d, source=str(p))


def _like(y_model: np.ndarray, y: Any) -> np.ndarray:
    """`y_model` in the shape of the measured `y` (1-D output with a multi-input model)."""
    y_model = np.asarray(y_model)
    return y_model.reshape(np.shape(y)) if y_model.size == np.size(y) else y_model


