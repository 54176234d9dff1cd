"""The identified tower model as the estimators use it.

:class:`TowerModel` is a thin, validated view of a ``towerwind.sysid.StateSpaceModel``
(or of plain matrices): the thrust input ``RtAeroFxh`` (N) and one or more tower
outputs (``TTDspFA`` m, ``YawBrTAxp`` m/s^2, ``TwrBsMyt`` N m) in *scaled* coordinates

.. math::

    u_s = (F - u_0)/u_\\sigma, \\qquad y_s = (y - y_0)/y_\\sigma,

    x_{k+1} = A x_k + B u_{s,k} + w_k, \\qquad y_{s,k} = C x_k + D u_{s,k} + v_k

(thesis eqs 4.1-4.2 with H = C; D is zero for a deflection output). Offsets and
scales come from the identification; they are applied on the way in and out so
an estimate is always in physical units.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from towerwind.exceptions import ModelError

__all__ = [
    "MEASUREMENT_CHANNELS",
    "TowerModel",
    "default_measurement_noise",
    "identify_modal_tower",
    "reduce_tower_model",
    "tower_modes",
]

#: Tower measurements the estimators know, with their SI units.
MEASUREMENT_CHANNELS: dict[str, str] = {
    "TTDspFA": "m",
    "YawBrTAxp": "m/s^2",
    "TwrBsMyt": "N m",
}

# Realistic sensor noise (1 sigma, SI). Deflection: GNSS/optical tower-top sensing at
# ~1 mm; accelerometer: MEMS nacelle sensor 0.08 m/s^2 (the figures);
# base moment: strain-gauge bridge, ~0.25 % of the 5 MW mean moment.
_DEFAULT_NOISE = {"TTDspFA": 1e-3, "YawBrTAxp": 0.08, "TwrBsMyt": 1.0e5}


def default_measurement_noise(channel: str) -> float:
    """Default sensor noise standard deviation (SI) of a tower channel.

    Parameters
    ----------
    channel : str
        ``"TTDspFA"`` (1e-3 m), ``"YawBrTAxp"`` (0.08 m/s^2) or ``"TwrBsMyt"`` (1e5 N m).

    Returns
    -------
    float
        Standard deviation in the channel's SI unit.
    """
    if channel not in _DEFAULT_NOISE:
        raise ModelError(f"no default measurement noise for channel {channel!r}; "
                         f"known: {sorted(_DEFAULT_NOISE)} (pass measurement_noise=)")
    return _DEFAULT_NOISE[channel]


def _mat(v: Any, name: str, shape: tuple[int, ...], where: str) -> np.ndarray:
    try:
        a = np.array(v, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{where}: {name} must be numeric") from exc
    if a.size == int(np.prod(shape)) and a.shape != shape:
        a = a.reshape(shape)
    if a.shape != shape:
        raise ModelError(f"{where}: {name} has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{where}: {name} has non-finite entries")
    return a


def _vec(v: Any, n: int, default: float) -> np.ndarray:
    if v is None:
        return np.full(n, default)
    a = np.atleast_1d(np.asarray(v, dtype=np.float64)).ravel()
    if a.size == 1 and n > 1:
        a = np.full(n, a[0])
    return a


@dataclass(frozen=True, eq=False)
class TowerModel:
    """Identified tower model in scaled coordinates (thrust in, tower outputs out).

    Parameters
    ----------
    A : ndarray of shape (n, n)
    B : ndarray of shape (n, 1)
    C : ndarray of shape (p, n)
    D : ndarray of shape (p, 1)
        Matrices acting on the scaled signals.
    dt : float (s)
        Sample time.
    output_names : tuple of str
        Tower channels, e.g. ``("TTDspFA",)``.
    input_scale, input_offset : float (N)
        u_sigma and u_0 of the thrust.
    output_scale, output_offset : ndarray of shape (p,) (SI)
        y_sigma and y_0 of each output.
    process_cov : ndarray of shape (n, n), optional
        Q (scaled); default K Re K^T when a Kalman gain is known (thesis §4.1.1.2).
    innovation_cov : ndarray of shape (p, p), optional
        Re of the identification (scaled).
    K : ndarray of shape (n, p), optional
        Innovation-form Kalman gain.
    turbine : str, optional
        Turbine the model was identified on.
    input_name : str
        ``"RtAeroFxh"``.
    meta : dict
        Provenance.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    output_names: tuple[str, ...]
    input_scale: float = 1.0
    input_offset: float = 0.0
    output_scale: np.ndarray = field(default_factory=lambda: np.ones(1))
    output_offset: np.ndarray = field(default_factory=lambda: np.zeros(1))
    process_cov: np.ndarray | None = None
    innovation_cov: np.ndarray | None = None
    K: np.ndarray | None = None
    turbine: str | None = None
    input_name: str = "RtAeroFxh"
    meta: dict = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        where = self.source or "tower model"
        A = np.array(self.A, dtype=np.float64)
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] < 1:
            raise ModelError(f"{where}: A must be square, got shape {A.shape}")
        n = A.shape[0]
        names = tuple(str(s) for s in (self.output_names if not isinstance(self.output_names, str)
                                       else (self.output_names,)))
        p = len(names)
        object.__setattr__(self, "output_names", names)
        object.__setattr__(self, "A", _mat(A, "A", (n, n), where))
        object.__setattr__(self, "B", _mat(self.B, "B", (n, 1), where))
        object.__setattr__(self, "C", _mat(self.C, "C", (p, n), where))
        object.__setattr__(self, "D", _mat(np.zeros((p, 1)) if self.D is None else self.D,
                                           "D", (p, 1), where))
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ModelError(f"{where}: dt must be > 0 s, got {self.dt!r}")
        object.__setattr__(self, "dt", float(self.dt))
        if not (np.isfinite(self.input_scale) and self.input_scale > 0):
            raise ModelError(f"{where}: input_scale must be > 0 N, got {self.input_scale!r}")
        object.__setattr__(self, "input_scale", float(self.input_scale))
        object.__setattr__(self, "input_offset", float(self.input_offset))
        ys = _vec(self.output_scale, p, 1.0)
        y0 = _vec(self.output_offset, p, 0.0)
        if ys.size != p or y0.size != p or np.any(ys <= 0):
            raise ModelError(f"{where}: output_scale/offset must be {p} values (scale > 0), "
                             f"got {ys.tolist()} / {y0.tolist()}")
        object.__setattr__(self, "output_scale", ys)
        object.__setattr__(self, "output_offset", y0)
        if self.K is not None:
            object.__setattr__(self, "K", _mat(self.K, "K", (n, p), where))
        if self.innovation_cov is not None:
            object.__setattr__(self, "innovation_cov",
                               _mat(self.innovation_cov, "innovation_cov", (p, p), where))
        if self.process_cov is not None:
            object.__setattr__(self, "process_cov",
                               _mat(self.process_cov, "process_cov", (n, n), where))
        rho = float(np.max(np.abs(np.linalg.eigvals(self.A))))
        if rho >= 1.0:
            raise ModelError(f"{where}: the tower model is unstable (spectral radius of A "
                             f"{rho:.6f} >= 1)")
        object.__setattr__(self, "meta", dict(self.meta))

    # ------------------------------------------------------------------ sizes
    @property
    def n_states(self) -> int:
        """Model order n."""
        return self.A.shape[0]

    @property
    def n_outputs(self) -> int:
        """Number of tower outputs p."""
        return self.C.shape[0]

    # ----------------------------------------------------------- conversions
    def scale_input(self, thrust: np.ndarray) -> np.ndarray:
        """Thrust (N) to the model's scaled input."""
        return (np.asarray(thrust, dtype=np.float64) - self.input_offset) / self.input_scale

    def unscale_input(self, us: np.ndarray) -> np.ndarray:
        """Scaled input back to thrust (N)."""
        return np.asarray(us, dtype=np.float64) * self.input_scale + self.input_offset

    def scale_output(self, y: np.ndarray) -> np.ndarray:
        """Tower outputs (SI), shape (T, p) or (p,), to scaled outputs."""
        return (np.asarray(y, dtype=np.float64) - self.output_offset) / self.output_scale

    def static_gain(self) -> np.ndarray:
        """DC gain from scaled thrust to each scaled output, shape (p,)."""
        n = self.n_states
        G = self.C @ np.linalg.solve(np.eye(n) - self.A, self.B) + self.D
        return G[:, 0]

    def peak_gain(self) -> np.ndarray:
        """Largest gain magnitude over frequency (0 .. Nyquist) per output, shape (p,)."""
        w = np.linspace(0.0, np.pi, 2048)
        n = self.n_states
        g = np.zeros((self.n_outputs, w.size))
        for i, wi in enumerate(w):
            z = np.exp(1j * wi)
            g[:, i] = np.abs((self.C @ np.linalg.solve(z * np.eye(n) - self.A, self.B)
                              + self.D)[:, 0])
        return g.max(axis=1)

    def mean_observable(self) -> np.ndarray:
        """Per output: is the mean thrust observable (static gain not negligible)?

        An accelerometer has no static response to a constant thrust, so the DC gain
        is ~0 against the resonance peak: the mean thrust cannot be estimated from it.
        An output named as an acceleration channel (unit m/s^2 in
        :data:`MEASUREMENT_CHANNELS`, i.e. ``YawBrTAxp``) is never mean-observable,
        whatever static gain the identification left in the model (a fitted DC gain of
        an accelerometer model is an artefact of the finite record, not physics).
        """
        accel = np.array([MEASUREMENT_CHANNELS.get(ch) == "m/s^2" for ch in self.output_names])
        return (np.abs(self.static_gain()) > 1e-3 * self.peak_gain()) & ~accel

    def default_process_cov(self) -> np.ndarray:
        """Q (scaled): the model's ``process_cov``, else K Re K^T, else a small B B^T."""
        if self.process_cov is not None:
            return self.process_cov
        if self.K is not None and self.innovation_cov is not None:
            return self.K @ self.innovation_cov @ self.K.T
        return 1e-4 * (self.B @ self.B.T) + 1e-12 * np.eye(self.n_states)

    def check_compatible(self, *, dt: float | None = None, turbine: Any = None,
                         source: str = "record") -> None:
        """Refuse a record of another sample rate or turbine (ModelError naming both).

        ``turbine`` is a :class:`~towerwind.turbine.Turbine` or a turbine name. The
        model's turbine fingerprint (``meta["provenance"]["turbine_fingerprint"]``,
        written by ``identify_tower``) is compared with the turbine's: rotor radius,
        hub height, rated power and speed within 2 %, same blade count, whatever the
        two are called (see :func:`towerwind.turbine.identity.same_turbine`). Models
        without a fingerprint compare names; a built-in name and a deck or YAML with
        that built-in's fingerprint are the same turbine.
        """
        where = self.source or "tower model"
        if dt is not None and abs(dt - self.dt) > 1e-6 * self.dt:
            k = self.dt / dt
            hint = (f"; or keep one sample in {round(k)} of the record "
                    f"(towerwind.pipeline.record_at_dt(ds, {self.dt:g}), as `towerwind "
                    "estimate` does)" if k > 1.5 and abs(k - round(k)) < 1e-6 * k else "")
            raise ModelError(f"{where} was identified at dt={self.dt:g} s but {source} has "
                             f"dt={dt:g} s; identify a model at the record's sample rate"
                             + hint)
        prov = self.meta.get("provenance") if isinstance(self.meta, dict) else None
        fp = prov.get("turbine_fingerprint") if isinstance(prov, dict) else None
        if fp is None and isinstance(self.meta, dict):
            fp = self.meta.get("turbine_fingerprint")
        fp = fp if isinstance(fp, dict) and fp else None
        if turbine is None or (self.turbine is None and fp is None):
            return
        if isinstance(turbine, str) and not _norm(turbine):
            return
        from towerwind.turbine.identity import same_turbine

        same, reason = same_turbine(self.turbine, turbine, fingerprint_a=fp)
        if same:
            return
        other = getattr(turbine, "name", turbine)
        why = f": {reason}" if reason else ""
        raise ModelError(f"{where} belongs to turbine {self.turbine!r}, not "
                         f"{str(other)!r} ({source}){why}")

    # -------------------------------------------------------------- builders
    @classmethod
    def from_statespace(cls, model: Any, *, source: str = "") -> TowerModel:
        """Build from a ``towerwind.sysid.StateSpaceModel`` (or any object with A..D, dt).

        Scaled matrices are used as stored together with the model's input/output
        scales and offsets (attributes ``input_scale``, ``input_offset``/``input_mean``,
        ``output_scale``, ``output_offset``/``output_mean``, or the same keys in
        ``meta``).
        """
        if isinstance(model, TowerModel):
            return model
        meta = dict(getattr(model, "meta", {}) or {})

        def get(*names, default=None):
            for nm in names:
                v = getattr(model, nm, None)
                if v is not None:
                    return v
                if nm in meta and meta[nm] is not None:
                    return meta[nm]
            return default

        inputs = get("input_names", default=["RtAeroFxh"])
        inputs = [inputs] if isinstance(inputs, str) else list(inputs)
        if len(inputs) != 1:
            raise ModelError(f"{source or 'tower model'}: the estimators need a single thrust "
                             f"input, the model has inputs {inputs}")
        if inputs[0] != "RtAeroFxh":
            warnings.warn(f"tower model input is {inputs[0]!r}, treated as the rotor thrust",
                          stacklevel=2)
        outputs = get("output_names", default=["TTDspFA"])
        outputs = [outputs] if isinstance(outputs, str) else list(outputs)
        in_scale = np.atleast_1d(np.asarray(get("input_scale", default=1.0), float))
        in_off = np.atleast_1d(np.asarray(get("input_offset", "input_mean", "u_offset",
                                              default=0.0), float))
        out_scale = get("output_scale", default=None)
        out_off = get("output_offset", "output_mean", "y_offset", default=None)
        units = get("input_units", default=None)
        u_units = units[0] if isinstance(units, list | tuple) and units else units
        if u_units in ("kN",):
            # a model identified with thrust in kN: fold the unit into the scale
            in_scale = in_scale * 1e3
            in_off = in_off * 1e3
        turbine = get("turbine", "turbine_name", default=None)
        if turbine is None and isinstance(meta.get("provenance"), dict):
            turbine = meta["provenance"].get("turbine")
        return cls(A=np.asarray(model.A), B=np.asarray(model.B), C=np.asarray(model.C),
                   D=None if getattr(model, "D", None) is None else np.asarray(model.D),
                   dt=float(model.dt), output_names=tuple(outputs),
                   input_scale=float(in_scale[0]), input_offset=float(in_off[0]),
                   output_scale=out_scale, output_offset=out_off,
                   process_cov=get("process_cov"), innovation_cov=get("innovation_cov"),
                   K=get("K"), turbine=turbine, meta=meta, source=source)

    @classmethod
    def load(cls, path_or_model: Any) -> TowerModel:
        """Open a model: a TowerModel, a StateSpaceModel, or a JSON file written by sysid.

        JSON only (never pickle): opening a model file cannot execute code.
        """
        if isinstance(path_or_model, TowerModel):
            return path_or_model
        if isinstance(path_or_model, str | Path):
            path = Path(path_or_model)
            if not path.is_file():
                raise ModelError(f"tower model file {str(path)!r} not found")
            try:
                from towerwind.sysid import StateSpaceModel  # type: ignore[attr-defined]
            except ImportError:
                StateSpaceModel = None
            if StateSpaceModel is not None:
                try:
                    m = StateSpaceModel.from_json(path)
                except Exception as exc:  # fall back to the plain JSON reader
                    m = None
                    err = exc
                if m is not None:
                    return cls.from_statespace(m, source=str(path))
            try:
                data = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise ModelError(f"{path}: not a JSON tower model ({exc})") from exc
            try:
                return cls.from_dict(data, source=str(path))
            except KeyError as exc:
                msg = f"{path}: tower model lacks field {exc}"
                if StateSpaceModel is not None:
                    msg += f" (sysid reader: {err})"
                raise ModelError(msg) from None
        return cls.from_statespace(path_or_model)

    @classmethod
    def from_dict(cls, d: dict, *, source: str = "") -> TowerModel:
        """Build from the plain JSON layout (keys as the constructor's arguments)."""

        class _O:
            pass

        o = _O()
        meta = dict(d.get("meta", {}))
        for k, v in d.items():
            setattr(o, k, v)
        o.meta = meta
        for k in ("A", "B", "C", "dt"):
            if k not in d:
                raise KeyError(k)
        return cls.from_statespace(o, source=source)

    def to_dict(self) -> dict:
        """Plain JSON-able description (the layout :meth:`from_dict` reads)."""
        def lst(a):
            return None if a is None else np.asarray(a).tolist()

        return {"A": lst(self.A), "B": lst(self.B), "C": lst(self.C), "D": lst(self.D),
                "dt": self.dt, "input_names": [self.input_name],
                "output_names": list(self.output_names), "input_scale": self.input_scale,
                "input_offset": self.input_offset, "output_scale": lst(self.output_scale),
                "output_offset": lst(self.output_offset), "process_cov": lst(self.process_cov),
                "innovation_cov": lst(self.innovation_cov), "K": lst(self.K),
                "turbine": self.turbine, "meta": self.meta}

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1))
        return path


def _norm(name: str) -> str:
    from towerwind.turbine.identity import turbine_name_key

    return turbine_name_key(name)


def _modal_matrices(f_hz: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    import scipy.linalg

    w = 2.0 * np.pi * f_hz
    Ac = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
    Bc = np.array([[0.0], [w * w]])
    Ad = scipy.linalg.expm(Ac * dt)
    Bd = np.linalg.solve(Ac, (Ad - np.eye(2)) @ Bc)
    return Ad, Bd


def identify_modal_tower(ds: Any, *, output: str = "TTDspFA", input: str = "RtAeroFxh",
                         t_min: float = 60.0, frequency_hz: float | None = None,
                         damping_ratio: float | None = None, turbine: str | None = None
                         ) -> TowerModel:
    """A 2-state (first fore-aft mode) thrust -> deflection model fitted on one record.

    y - y0 = g * q, with q'' + 2 zeta w q' + w^2 q = w^2 (F - F0), i.e. static gain g
    (m/N), natural frequency w = 2 pi f and damping ratio zeta (aero-elastic, in
    operation). f and zeta are fitted by output-error least squares on the record
    (Nelder-Mead, starting at the output's spectral peak in 0.1-1 Hz and 5 %), g
    in closed form; pass ``frequency_hz``/``damping_ratio`` to fix them (e.g. from an
    operating pluck test). The low-order alternative to the subspace model for the
    thesis KF + RLS, whose constant-thrust assumption is sensitive to the extra
    (spurious) slow modes a high-order identified model can carry.

    Parameters
    ----------
    ds : xarray.Dataset
        Identification record with ``input`` (N) and ``output`` (m).
    output, input : str
        Channel names (only a deflection output is supported).
    t_min : float (s)
        Start-up samples discarded.
    frequency_hz : float (Hz), optional
    damping_ratio : float (-), optional
    turbine : str, optional
        Stored in the model (checked by the estimators).

    Returns
    -------
    TowerModel
        Unscaled (input_scale 1 N, output_scale 1 m) with offsets F0, y0 = record
        means; ``meta`` has ``frequency_hz``, ``damping_ratio``, ``gain_m_per_N``,
        ``vaf_percent`` and ``source``; ``process_cov`` diag(0, 1e-9) (a small modal
        process noise; the KF + RLS results hardly depend on it).

    Raises
    ------
    InputDataError
        Missing channel, or an output other than a deflection.
    """
    import scipy.optimize
    import scipy.signal

    from towerwind.exceptions import InputDataError
    from towerwind.io import channel_si, require_channels

    src = str(ds.attrs.get("source", "<dataset>"))
    if output != "TTDspFA":
        raise InputDataError(f"identify_modal_tower: output {output!r} not supported "
                             "(deflection TTDspFA only)")
    require_channels(ds, [input, output], source=src)
    t = ds["time"].values
    dt = float(np.median(np.diff(t)))
    keep = t >= t_min
    F = channel_si(ds, input)[keep]
    y = channel_si(ds, output)[keep]
    if F.size < 1000 or not (np.all(np.isfinite(F)) and np.all(np.isfinite(y))):
        raise InputDataError(f"{src}: need >= 1000 finite samples of {input}/{output} "
                             f"after t = {t_min} s")
    F0, y0 = float(F.mean()), float(y.mean())
    dF, dy = F - F0, y - y0

    def response(f_hz, zeta):
        Ad, Bd = _modal_matrices(f_hz, zeta, dt)
        # q_k = [1 0] x_k with x_{k+1} = Ad x_k + Bd u_k  ->  transfer function
        num, den = scipy.signal.ss2tf(Ad, Bd, np.array([[1.0, 0.0]]), np.zeros((1, 1)))
        return scipy.signal.lfilter(num[0], den, dF)

    def cost(p):
        f_hz, zeta = p
        if not (0.01 < f_hz < 5.0 and 0.001 < zeta < 0.9):
            return np.inf
        r = response(f_hz, zeta)
        g = np.dot(r, dy) / np.dot(r, r)
        return float(np.mean((dy - g * r) ** 2))

    if frequency_hz is None or damping_ratio is None:
        fr, P = scipy.signal.welch(dy, fs=1.0 / dt, nperseg=min(dy.size, int(100 / dt)))
        band = (fr >= 0.1) & (fr <= 1.0)
        f0 = float(fr[band][np.argmax(P[band])]) if frequency_hz is None else frequency_hz
        z0 = 0.05 if damping_ratio is None else damping_ratio
        if frequency_hz is None and damping_ratio is None:
            res = scipy.optimize.minimize(cost, [f0, z0], method="Nelder-Mead",
                                          options={"xatol": 1e-5, "fatol": 1e-14})
            f_hz, zeta = (float(v) for v in res.x)
        elif frequency_hz is None:
            res = scipy.optimize.minimize_scalar(lambda f: cost([f, z0]),
                                                 bounds=(0.5 * f0, 1.5 * f0), method="bounded")
            f_hz, zeta = float(res.x), float(z0)
        else:
            res = scipy.optimize.minimize_scalar(lambda z: cost([f0, z]), bounds=(0.002, 0.5),
                                                 method="bounded")
            f_hz, zeta = float(f0), float(res.x)
    else:
        f_hz, zeta = float(frequency_hz), float(damping_ratio)
    r = response(f_hz, zeta)
    g = float(np.dot(r, dy) / np.dot(r, r))
    vaf = float(100.0 * (1.0 - np.var(dy - g * r) / np.var(dy)))
    Ad, Bd = _modal_matrices(f_hz, zeta, dt)
    return TowerModel(A=Ad, B=Bd, C=np.array([[g, 0.0]]), D=np.zeros((1, 1)), dt=dt,
                      output_names=(output,), input_scale=1.0, input_offset=F0,
                      output_scale=np.ones(1), output_offset=np.array([y0]),
                      process_cov=np.diag([0.0, 1e-9]), turbine=turbine,
                      meta={"kind": "modal-2-state", "frequency_hz": f_hz,
                            "damping_ratio": zeta, "gain_m_per_N": g, "vaf_percent": vaf,
                            "source": src, "t_min": t_min})


# ---------------------------------------------------------------------------
# Model reduction for the thesis KF + RLS
# ---------------------------------------------------------------------------


def _modal_blocks(A: np.ndarray) -> tuple[np.ndarray, list[tuple[int, ...]], list[complex]]:
    """Real modal transformation T (x = T z) and the state indices of each mode.

    A complex pair lambda = a + j w (eigenvector v) becomes the real block
    [[a, -w], [w, a]] on z = (Re q, Im q) with x = 2 Re(v q) = T z, T = [2 Re v, -2 Im v];
    a real pole keeps its (real) eigenvector.
    """
    lam, V = np.linalg.eig(A)
    n = A.shape[0]
    T = np.zeros((n, n))
    groups: list[tuple[int, ...]] = []
    poles: list[complex] = []
    used = np.zeros(n, dtype=bool)
    tol = 1e-10
    col = 0
    for i in np.argsort(-np.abs(lam.imag) - 1e-3 * lam.real):
        if used[i]:
            continue
        li = lam[i]
        if abs(li.imag) > tol * max(1.0, abs(li)):
            if li.imag < 0:  # take the member with Im > 0; its conjugate follows
                j = int(np.argmin(np.abs(lam - np.conj(li)) + used * 1e9))
                i, j = j, i
                li = lam[i]
            else:
                j = int(np.argmin(np.abs(lam - np.conj(li)) + used * 1e9 + (np.arange(n) == i)
                                  * 1e9))
            used[i] = used[j] = True
            v = V[:, i]
            T[:, col] = 2.0 * v.real
            T[:, col + 1] = -2.0 * v.imag
            groups.append((col, col + 1))
            poles.append(complex(li))
            col += 2
        else:
            used[i] = True
            T[:, col] = V[:, i].real
            groups.append((col,))
            poles.append(complex(li.real, 0.0))
            col += 1
    return T, groups, poles


def _pole_freq_damping(z: complex, dt: float) -> tuple[float, float]:
    """Natural frequency (Hz) and damping ratio of a discrete pole (z = exp(s dt))."""
    if abs(z.imag) == 0.0 and z.real <= 0.0:
        # negative real axis: an oscillation at the Nyquist frequency (or a pole at 0)
        s = np.log(complex(max(abs(z), 1e-300), 0.0)) / dt + 1j * np.pi / dt
    else:
        s = np.log(z) / dt
    wn = abs(s)
    return float(wn / (2 * np.pi)), float(-s.real / wn) if wn > 0 else 1.0


def tower_modes(model: Any) -> list[dict]:
    """The modes of a tower model with their thrust participation.

    Parameters
    ----------
    model : TowerModel, StateSpaceModel or path

    Returns
    -------
    list of dict
        Per real pole / complex pair, sorted by frequency: ``pole`` (discrete, Im >= 0),
        ``frequency_hz``, ``damping_ratio``, ``oscillatory`` (complex pair),
        ``dc_gain`` (contribution to the static gain thrust -> output, scaled units,
        shape (p,)), ``peak_gain`` (the mode's own gain magnitude at its resonance,
        ``max(|dc|, |G_i(e^{j w_d dt})|)``, largest output).
    """
    m = TowerModel.load(model)
    T, groups, poles = _modal_blocks(m.A)
    Ti = np.linalg.inv(T)
    Bz, Cz = Ti @ m.B, m.C @ T
    out = []
    for g, z in zip(groups, poles, strict=True):
        idx = list(g)
        Ab = np.real(_block(z))
        Bb, Cb = Bz[idx], Cz[:, idx]
        k = len(idx)
        dc = (Cb @ np.linalg.solve(np.eye(k) - Ab, Bb))[:, 0]
        w = abs(np.angle(z))
        zz = np.exp(1j * w)
        pk = np.abs((Cb @ np.linalg.solve(zz * np.eye(k) - Ab, Bb))[:, 0])
        f, zeta = _pole_freq_damping(z, m.dt)
        out.append({"pole": z, "frequency_hz": f, "damping_ratio": zeta,
                    "oscillatory": len(idx) == 2, "dc_gain": dc,
                    "peak_gain": float(max(np.max(np.abs(dc)), np.max(pk))),
                    "_states": tuple(idx)})
    order = np.argsort([d["frequency_hz"] for d in out], kind="stable")
    return [out[i] for i in order]


def _block(z: complex) -> np.ndarray:
    if z.imag == 0.0:
        return np.array([[z.real]])
    return np.array([[z.real, -z.imag], [z.imag, z.real]])


def reduce_tower_model(model: Any, *, f_min_hz: float = 0.05, f_max_frac: float = 0.8,
                       max_damping: float = 0.5, keep_dominant: bool = True,
                       static_gain: str = "scale_b") -> TowerModel:
    """Modal truncation of an identified tower model to its lightly-damped tower modes.

    Subspace models identified on measured (or realistic simulated) data carry modes
    that are not tower dynamics: very slow real poles (drift of the record, 0.003-0.02
    Hz), poles at or near the Nyquist frequency (noise, the sample-and-hold) and heavily
    damped oscillatory modes. The thesis KF + RLS (constant thrust over the fading
    window, no input in the filter) attributes their free response to the thrust and
    fails (170-590 % thrust error). This keeps only the complex pole pairs with

        ``f_min_hz <= f <= f_max_frac * f_Nyquist`` and ``zeta < max_damping``

    (f, zeta of the continuous pole s = ln(z)/dt; a negative real pole counts as a
    Nyquist oscillation), plus, with ``keep_dominant``, the oscillatory mode in that
    band with the largest thrust participation (``peak_gain`` of :func:`tower_modes`,
    the first fore-aft mode) whatever its damping. The kept modes are cut out of the
    real modal form (x = T z, blocks [[a, -w], [w, a]] with the exact poles a +- jw, so
    frequencies and damping ratios are unchanged).

    Static gain: the full model's DC gain G = C (I - A)^-1 B + D is preserved.
    ``static_gain="scale_b"`` (default) scales the kept B by the least-squares factor
    s matching the kept modes' DC gain to G - D and puts any remainder (several
    outputs only) into D; a single deflection output keeps D = 0 (the thesis's
    assumption). ``"feedthrough"`` keeps B and sets D_r = G - C_r (I - A_r)^-1 B_r
    (the dropped modes' static contribution as a residual feed-through).

    Noise: Q_r is the kept block of the full process covariance in modal coordinates,
    T^-1 Q T^-T (``default_process_cov()`` of the full model), the projection of the
    process noise on the kept modes; the innovation-form Kalman gain K and the
    innovation covariance are recomputed for the reduced model from the stationary
    Riccati equation with Q_r and the full model's innovation covariance (or Q_r's
    trace-scaled 1e-6 if none) as measurement noise.

    Parameters
    ----------
    model : TowerModel, StateSpaceModel or path
        Identified model (scaled coordinates and offsets kept as they are).
    f_min_hz : float (Hz)
        Slowest mode kept.
    f_max_frac : float (-)
        Fastest mode kept, as a fraction of the Nyquist frequency 1/(2 dt).
    max_damping : float (-)
        Modes with damping ratio >= this are dropped (except the dominant one).
    keep_dominant : bool
        Always keep the dominant oscillatory mode of the band.
    static_gain : {"scale_b", "feedthrough"}
        How the DC gain is preserved (see above).

    Returns
    -------
    TowerModel
        Reduced model; ``meta["reduction"]`` lists the kept and dropped modes
        (frequency Hz, damping), the gain factor ``b_scale`` and the settings.

    Raises
    ------
    ModelError
        No oscillatory mode in the band (nothing to keep), or an unknown
        ``static_gain``.
    """
    m = TowerModel.load(model)
    where = m.source or "tower model"
    if static_gain not in ("scale_b", "feedthrough"):
        raise ModelError(f"static_gain must be 'scale_b' or 'feedthrough', got {static_gain!r}")
    fny = 0.5 / m.dt
    T, groups, poles = _modal_blocks(m.A)
    Ti = np.linalg.inv(T)
    modes = tower_modes(m)
    in_band = [d for d in modes if d["oscillatory"]
               and f_min_hz <= d["frequency_hz"] <= f_max_frac * fny]
    keep = [d for d in in_band if d["damping_ratio"] < max_damping]
    if keep_dominant and in_band:
        dom = max(in_band, key=lambda d: d["peak_gain"])
        if all(d is not dom for d in keep):
            keep.append(dom)
    else:
        dom = max(keep, key=lambda d: d["peak_gain"]) if keep else None
    if not keep:
        raise ModelError(f"{where}: no oscillatory mode with {f_min_hz:g} Hz <= f <= "
                         f"{f_max_frac * fny:g} Hz to keep; modes (Hz, zeta): "
                         + ", ".join(f"({d['frequency_hz']:.4g}, {d['damping_ratio']:.3g})"
                                     for d in modes))
    keep.sort(key=lambda d: d["frequency_hz"])
    idx = [i for d in keep for i in d["_states"]]
    k = len(idx)
    Ar = np.zeros((k, k))
    o = 0
    for d in keep:
        nb = len(d["_states"])
        Ar[o:o + nb, o:o + nb] = _block(d["pole"])
        o += nb
    Br = (Ti @ m.B)[idx]
    Cr = (m.C @ T)[:, idx]
    G = m.static_gain()
    Gm = (Cr @ np.linalg.solve(np.eye(k) - Ar, Br))[:, 0]
    b_scale = 1.0
    if static_gain == "scale_b":
        target = G - m.D[:, 0]
        den = float(Gm @ Gm)
        if den > 0 and np.any(target != 0):
            b_scale = float(Gm @ target) / den
            if b_scale <= 0:
                warnings.warn(f"{where}: the kept modes' static gain has the opposite sign "
                              f"of the full model's (B scale {b_scale:.3g}); the dropped modes "
                              "carry the DC response", stacklevel=2)
        Br = b_scale * Br
        Dr = (G - b_scale * Gm)[:, None]
        if m.n_outputs == 1:
            Dr = m.D.copy()  # exact already: s Gm + D = G
    else:
        Dr = (G - Gm)[:, None]
    # balance each block so that its B entries have the same size (pure state scaling,
    # poles untouched, keeps the Riccati well conditioned)
    S = np.ones(k)
    o = 0
    for d in keep:
        nb = len(d["_states"])
        nrm = float(np.linalg.norm(Br[o:o + nb]))
        if nrm > 0:
            S[o:o + nb] = nrm
        o += nb
    Tz = T[:, idx] * S  # x ~ T z, z = S z'
    Br = Br / S[:, None]
    Cr = Cr * S
    Ar = Ar / S[:, None] * S[None, :]
    Q = m.default_process_cov()
    Tzi = (Ti[idx] / S[:, None])
    Qr = Tzi @ Q @ Tzi.T
    Qr = 0.5 * (Qr + Qr.T)
    Re = m.innovation_cov
    if Re is None:
        Re = 1e-6 * max(float(np.trace(Qr)), 1e-12) * np.eye(m.n_outputs)
    K = innov = None
    try:
        import scipy.linalg

        P = scipy.linalg.solve_discrete_are(Ar.T, Cr.T, Qr + 1e-14 * np.eye(k), Re)
        innov = Cr @ P @ Cr.T + Re
        K = Ar @ P @ Cr.T @ np.linalg.inv(innov)
    except (np.linalg.LinAlgError, ValueError):
        K = innov = None
    fmt = [{"frequency_hz": d["frequency_hz"], "damping_ratio": d["damping_ratio"],
            "peak_gain": d["peak_gain"]} for d in modes]
    kept_f = {d["frequency_hz"] for d in keep}
    meta = dict(m.meta)
    meta["reduction"] = {
        "method": "modal truncation", "n_full": m.n_states, "n_reduced": k,
        "kept": [f for f in fmt if f["frequency_hz"] in kept_f],
        "dropped": [f for f in fmt if f["frequency_hz"] not in kept_f],
        "dominant_hz": None if dom is None else dom["frequency_hz"],
        "f_min_hz": f_min_hz, "f_max_hz": f_max_frac * fny, "max_damping": max_damping,
        "static_gain": static_gain, "b_scale": b_scale,
        "dc_gain_full": G.tolist(),
    }
    meta["reduction_transform"] = Tz.tolist()
    return TowerModel(A=Ar, B=Br, C=Cr, D=Dr, dt=m.dt, output_names=m.output_names,
                      input_scale=m.input_scale, input_offset=m.input_offset,
                      output_scale=m.output_scale, output_offset=m.output_offset,
                      process_cov=Qr, innovation_cov=None if K is None else innov,
                      K=K, turbine=m.turbine, input_name=m.input_name, meta=meta,
                      source=(m.source + " (reduced)") if m.source else "")
