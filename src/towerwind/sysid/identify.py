"""Subspace identification of the innovation model: N4SID and predictor-based PBSID-opt.

See ``docs/sysid.md`` for the algorithm (thesis eqs 3.20-3.57), the order and horizon
rules and the closed-loop discussion.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg as sla

from towerwind.exceptions import InputDataError, ModelError
from towerwind.sysid import _core
from towerwind.sysid.modal import modes_of
from towerwind.sysid.model import StateSpaceModel
from towerwind.sysid.preprocess import as_signal_matrix, decimate_signals, remove_trend
from towerwind.sysid.refine import (
    innovation_covariance,
    modal_form,
    refine_bd,
    refine_output_error,
)

__all__ = [
    "IdentificationWarning",
    "identify_n4sid",
    "identify_pbsid",
    "order_from_singular_values",
]

#: largest horizon chosen automatically (rows of the data matrix grow as 2 h (m + l))
MAX_AUTO_HORIZON = 150
#: the automatic horizon spans this fraction of the slowest mode's period
HORIZON_PERIOD_FRACTION = 1.0
#: a horizon shorter than this fraction of the slowest period draws a warning
MIN_HORIZON_PERIOD_FRACTION = 0.5
#: singular values this many times above the noise floor count as signal
FLOOR_FACTOR = 10.0


class IdentificationWarning(UserWarning):
    """Identification succeeded but the result needs a look (unstable, short horizon...)."""


# --------------------------------------------------------------------------- order
def order_from_singular_values(singular_values: np.ndarray, *, n_max: int = 12,
                               even: bool = True, floor_factor: float = FLOOR_FACTOR) -> dict:
    """Order candidates from the singular values of the (weighted) projection.

    The noise floor is the median of the lower half of the singular values (the
    directions no model order uses); a singular value counts as signal when it exceeds
    `floor_factor` times the floor. Among the signal orders (even ones only if `even`,
    since a lightly damped mode is a complex pole pair), ``n_gap`` is the one after
    which ``log(s_n / s_{n+1})`` is largest, and ``n_floor`` the largest one.

    Parameters
    ----------
    singular_values : ndarray, sorted descending
    n_max : int, optional
        Largest order considered.
    even : bool, optional
        Restrict to even orders.
    floor_factor : float, optional

    Returns
    -------
    dict
        ``n_gap``, ``n_floor``, ``floor`` and ``candidates`` (orders from n_gap to
        n_floor, the range the held-out validation chooses from).

    Examples
    --------
    >>> s = np.array([1.0, 0.36, 0.13, 0.12, 1e-4, 1e-4, 9e-5, 8e-5, 8e-5, 7e-5])
    >>> order_from_singular_values(s)["n_gap"]
    4
    """
    s = np.asarray(singular_values, dtype=float)
    s = np.where(s > 0, s, np.finfo(float).tiny)
    top = min(n_max, s.size - 1)
    floor = float(np.median(s[s.size // 2:])) if s.size >= 2 else 0.0
    step = 2 if even else 1
    orders = [n for n in range(step, top + 1, step)]
    signal = [n for n in orders if s[n - 1] > floor_factor * floor]
    if not signal:
        return {"n_gap": orders[0] if orders else 1, "n_floor": orders[0] if orders else 1,
                "floor": floor, "candidates": orders[:1], "no_signal": True}
    gaps = {n: math.log(s[n - 1] / s[n]) for n in signal}
    n_gap = max(gaps, key=gaps.get)
    n_floor = max(signal)
    return {"n_gap": n_gap, "n_floor": n_floor, "floor": floor,
            "candidates": [n for n in signal if n >= n_gap], "no_signal": False}


# --------------------------------------------------------------------------- helpers
def _names(given: Sequence[str] | None, k: int, prefix: str) -> tuple[str, ...]:
    if given is None:
        return tuple(f"{prefix}{i}" for i in range(k))
    names = (given,) if isinstance(given, str) else tuple(given)
    if len(names) != k:
        raise InputDataError(f"{len(names)} {prefix}-names for {k} signals: {names}")
    return names


#: A projection whose second singular value is below this fraction of the first has lost
#: its signal to round-off (see :func:`_identify`). On the OpenFAST records the ratio is
#: 0.009-0.03; on noise-free simulator records the Gram route gives 3e-6 (QR: 1e-3).
GRAM_LOST_RANK = 1e-4
#: ... or when its singular values level off (the noise floor of
#: :func:`order_from_singular_values`) below this fraction of the largest. OpenFAST records
#: (int16-quantised; 7 cases x TTDspFA / YawBrTAxp / TwrBsMyt, decimate 1-10): 2e-6 and
#: above; noise-free NREL 5 MW / WindPACT simulator records at decimate 1-2: 1e-16 to 6e-7
#: (docs/sysid.md, "Noise-free records").
NOISE_FREE_SV_FLOOR = 1e-6
#: Relative noise floor (-) of the refit of noise-free data: the Gram matrix of the
#: block-Hankel data gets what white noise of this rms (relative to each signal's) would add
#: in expectation (:func:`towerwind.sysid._core.data_factor`). 5e-4 is far below any sensor
#: (1 mm on a 0.07-m deflection is 1.5e-2) and close to the OpenFAST int16 quantisation.
NOISE_FREE_FLOOR = 5e-4


def _rcond(factorization: str) -> float:
    return _core.RCOND_GRAM if factorization == "gram" else _core.RCOND_QR


def _max_horizon(n_samples: int, q: int, future_extra: int = 0) -> int:
    # j >= 2 r keeps the regressions overdetermined by a margin: N - 2h + 1 >= 4 h q
    return max(0, (n_samples + 1 - future_extra * (1 + 2 * q)) // (2 + 4 * q))


def _check_excitation(fmat: np.ndarray, lay: _core.Layout, name: str, rcond: float) -> int:
    rows = lay.rows(range(lay.p + lay.f), "u")
    s = np.linalg.svd(fmat[rows], compute_uv=False)
    rank = int(np.sum(s > max(rcond * 10, 1e-9) * s[0])) if s[0] > 0 else 0
    if rank < rows.size:
        raise InputDataError(
            f"input {name} is not persistently exciting of order {lay.p + lay.f}: its "
            f"block-Hankel matrix has rank {rank} of {rows.size} (constant, a few sines or "
            f"too short); excite more frequencies or shorten the horizon")
    return rank


class _Fit:
    """Projection of one data set for one method and horizon (order still open)."""

    def __init__(self, z: np.ndarray, m: int, method: str, p: int, f: int, weighting: str,
                 factorization: str, input_label: str, feedthrough: bool = True,
                 noise_floor: float = 0.0) -> None:
        self.m, self.l = m, z.shape[1] - m
        self.method, self.weighting = method, weighting
        self.lay = _core.Layout(m, self.l, p, f, feedthrough)
        self.rcond = _rcond(factorization)
        self.noise_floor = float(noise_floor)
        self.F = _core.data_factor(z, p + f, factorization=factorization,
                                   noise_floor=noise_floor)
        self.rank_u = _check_excitation(self.F, self.lay, input_label, self.rcond)
        if method == "n4sid":
            self.proj = _core.n4sid_projection(self.F, self.lay, weighting, self.rcond)
        else:
            self.proj = _core.pbsid_projection(self.F, self.lay, weighting, self.rcond)

    @property
    def singular_values(self) -> np.ndarray:
        return self.proj.singular_values

    def realize(self, n: int) -> dict:
        if self.method == "n4sid":
            out = _core.n4sid_realize(self.F, self.lay, self.proj, n, self.rcond)
            out["K"], out["Re"], out["kalman"] = _kalman_from_residuals(
                out["A"], out["C"], out["Q"], out["R"], out["S"])
        else:
            out = _core.pbsid_realize(self.F, self.lay, self.proj, n, self.rcond)
            out["Re"], out["kalman"] = out["R"], "regression"
        return out


def _kalman_from_residuals(a, c, q, r, s) -> tuple[np.ndarray, np.ndarray, str]:
    """Steady Kalman gain from the residual covariances of eq 3.41 (DARE, else S R^-1)."""
    n = a.shape[0]
    q = 0.5 * (q + q.T)
    r = 0.5 * (r + r.T)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p = sla.solve_discrete_are(a.T, c.T, q, r, s=s)
        re = c @ p @ c.T + r
        k = np.linalg.solve(re.T, (a @ p @ c.T + s).T).T
        if np.all(np.isfinite(k)) and np.all(np.abs(np.linalg.eigvals(a - k @ c)) < 1.0):
            return k, re, "riccati"
    except (np.linalg.LinAlgError, ValueError):
        pass
    k = np.linalg.solve(r.T, s.T).T if n else np.zeros((0, r.shape[0]))
    return k, r, "residual-regression"


def _slowest_oscillation(a, b, c, dt) -> float | None:
    """Lowest-frequency lightly damped mode that matters (>= 10 % of the resonant response).

    Weak or heavily damped low-frequency poles (drift, wind-driven quasi-static response)
    must not set the horizon.
    """
    md = [d for d in modes_of(a, b, c, dt) if d["damping_ratio"] < 0.3
          and d["frequency_hz"] > 0 and abs(d["pole"][1]) > 1e-9
          and d["participation"] >= 0.1]
    return min(d["frequency_hz"] for d in md) if md else None


def _warn_short_horizon(f_slow: float | None, p: int, dt: float, limit: int | None) -> None:
    """Warn (once) when the horizon covers less than half the slowest mode's period.

    `f_slow` is the final model's slowest lightly damped mode that matters (at least 10 %
    of the resonant response, :func:`_slowest_oscillation`), i.e. one of the modes the
    model reports; `limit` is the largest horizon the automatic choice could take.
    """
    if f_slow is None or p * dt >= MIN_HORIZON_PERIOD_FRACTION / f_slow:
        return
    need = math.ceil(MIN_HORIZON_PERIOD_FRACTION / (f_slow * dt))
    why = ""
    if limit is not None and limit < need:
        cap = ("the largest automatic horizon" if limit >= MAX_AUTO_HORIZON
               else "the most the record length supports")
        why = f", {cap}"
    warnings.warn(
        f"horizon {p} ({p * dt:.3g} s{why}) covers only {100 * p * dt * f_slow:.0f} % of the "
        f"period {1 / f_slow:.3g} s of the model's slowest lightly damped mode "
        f"({f_slow:.3g} Hz); its damping may be biased: use horizon >= {need} or decimate",
        IdentificationWarning, stacklevel=4)


def _noise_free(sv: np.ndarray, sv_floor: float) -> str:
    """Why the projection's singular values look like noise-free outputs ("" if not)."""
    if sv.size < 2 or not sv[0] > 0:
        return ""
    if np.sum(sv > GRAM_LOST_RANK * sv[0]) < 2:
        return f"one singular value above {GRAM_LOST_RANK:g} of the largest"
    if sv_floor < NOISE_FREE_SV_FLOOR * sv[0]:
        return (f"the singular values level off at {sv_floor / sv[0]:.1g} of the largest, "
                f"below {NOISE_FREE_SV_FLOOR:g}")
    return ""


def _heldout_vaf(res: dict, z_train: np.ndarray, z_val: np.ndarray, m: int, dt: float,
                 refine: str, feedthrough: bool) -> float:
    b, d = res["B"], res["D"]
    if refine != "none" and np.all(np.abs(np.linalg.eigvals(res["A"])) < 1.0):
        b, d, _ = refine_bd(res["A"], res["C"], z_train[:, :m], z_train[:, m:], feedthrough)
    model = StateSpaceModel(A=res["A"], B=b, C=res["C"], D=d,
                            K=np.zeros((res["A"].shape[0], z_val.shape[1] - m)), dt=dt,
                            innovation_cov=np.eye(z_val.shape[1] - m),
                            process_cov=np.zeros_like(res["A"]))
    if not model.is_stable():
        return -1.0
    v = model.vaf(z_val[:, :m], z_val[:, m:])
    return float(np.mean(v))


# --------------------------------------------------------------------------- driver
def _identify(method: str, u, y, dt, *, order, horizon, future_horizon, weighting,
              factorization, refine, feedthrough, detrend, decimate, scale, n_max,
              even_orders, input_names, output_names, input_units, output_units,
              meta) -> StateSpaceModel:
    t_start = time.perf_counter()
    if refine not in ("none", "bd", "oe"):
        raise InputDataError(f"refine must be 'none', 'bd' or 'oe', got {refine!r}")
    if factorization not in ("gram", "qr"):
        raise InputDataError(f"factorization must be 'gram' or 'qr', got {factorization!r}")
    ua = as_signal_matrix(u, "input u")
    ya = as_signal_matrix(y, "output y")
    m, l_out = ua.shape[1], ya.shape[1]
    in_names = _names(input_names, m, "u")
    out_names = _names(output_names, l_out, "y")
    if ua.shape[0] != ya.shape[0]:
        raise InputDataError(f"input {list(in_names)} has {ua.shape[0]} samples, output "
                             f"{list(out_names)} has {ya.shape[0]}: lengths must match")
    if not (np.isfinite(dt) and dt > 0):
        raise InputDataError(f"dt must be a positive sample time in s, got {dt}")
    if order != "auto" and (isinstance(order, bool) or not isinstance(order, int | np.integer)
                            or order < 1):
        raise InputDataError(f"order must be 'auto' or a positive integer, got {order!r}")
    n_raw = ua.shape[0]
    ud, u_off, u_slope = remove_trend(ua, detrend)
    yd, y_off, y_slope = remove_trend(ya, detrend)
    ud = decimate_signals(ud, decimate)
    yd = decimate_signals(yd, decimate)
    dt_id = float(dt) * int(decimate)
    if scale:
        su, sy = ud.std(axis=0), yd.std(axis=0)
    else:
        su, sy = np.ones(m), np.ones(l_out)
    if np.any(yd.std(axis=0) == 0):
        raise InputDataError(f"output {list(out_names)} is constant: nothing to identify")
    if np.any(ud.std(axis=0) == 0):
        bad = [in_names[i] for i in np.flatnonzero(ud.std(axis=0) == 0)]
        raise InputDataError(f"input {bad} is constant: it is not persistently exciting "
                             f"(block-Hankel rank 0)")
    z = np.hstack([ud / su, yd / sy])
    nd = z.shape[0]
    q = m + l_out
    label = ", ".join(in_names)
    horizon_info: dict[str, Any] = {}

    # ---- horizon
    fut_extra = 0
    if horizon is None:
        h0 = max(10, n_max // l_out + 2)
        hmax = min(MAX_AUTO_HORIZON, _max_horizon(nd, q))
        if hmax < h0:
            raise InputDataError(f"record too short: {nd} samples after decimation support a "
                                 f"horizon of at most {hmax}, the minimum is {h0}")
        first = _Fit(z, m, "n4sid", h0, h0, "n4sid", factorization, label, feedthrough)
        n0 = order if isinstance(order, int) else order_from_singular_values(
            first.singular_values, n_max=min(n_max, h0 * l_out - 1), even=even_orders)["n_gap"]
        n0 = min(n0, h0 * l_out - 1)
        r0 = first.realize(n0)
        f_slow = _slowest_oscillation(r0["A"], r0["B"], r0["C"], dt_id)
        # No warning here: the first pass's short horizon biases its modes (at 100 Hz it
        # put a 0.32-Hz tower mode at 0.12-0.25 Hz), so whether the horizon is long enough
        # is judged once, on the final model's modes (_warn_short_horizon).
        p = h0 if f_slow is None else int(min(max(
            math.ceil(HORIZON_PERIOD_FRACTION / (f_slow * dt_id)), h0), hmax))
        horizon_info = {"rule": f"{HORIZON_PERIOD_FRACTION} x period of the slowest mode "
                                f"of a first pass with horizon {h0}",
                        "first_pass_horizon": h0, "first_pass_slowest_hz": f_slow,
                        "limit": hmax}
    else:
        if int(horizon) != horizon or horizon < 1:
            raise InputDataError(f"horizon must be a positive integer, got {horizon}")
        p = int(horizon)
        horizon_info = {"rule": "given"}
    f = p if future_horizon is None else int(future_horizon)
    if f < 2 or (method == "pbsid" and f > p):
        raise InputDataError(f"future horizon must be in [2, past horizon {p}], got {f}")
    hmax = _max_horizon(nd, q, fut_extra)
    if max(p, f) > hmax:
        raise InputDataError(f"record too short for horizon {max(p, f)}: {nd} samples after "
                             f"decimation support at most {hmax} (need N >= (2 + 4 q) h)")

    n_cap = min(f * l_out - 1, p * q if method == "pbsid" else f * l_out - 1)

    def select(fit: _Fit) -> tuple[int, dict[str, Any]]:
        sv = fit.singular_values
        sel = order_from_singular_values(sv, n_max=min(n_max, n_cap), even=even_orders)
        order_info: dict[str, Any] = {k: v for k, v in sel.items()}
        if isinstance(order, str):
            if order != "auto":
                raise InputDataError(f"order must be 'auto' or an integer, got {order!r}")
            if sel["no_signal"]:
                warnings.warn(f"no singular value stands {FLOOR_FACTOR:g}x above the noise "
                              f"floor {sel['floor']:.3g}; order {sel['n_gap']} is a guess",
                              IdentificationWarning, stacklevel=4)
            cands = sel["candidates"]
            if len(cands) > 1:
                n_order, scores = _choose_by_heldout(z, m, method, p, f, weighting,
                                                     factorization, label, cands, dt_id,
                                                     refine, feedthrough, fit.noise_floor)
                order_info["heldout_vaf_percent"] = scores
                order_info["rule"] = ("even order between the largest singular-value gap "
                                      "and the noise floor with the best simulated VAF on "
                                      "the last 25 % of the record (identified on the first "
                                      "75 %)")
            else:
                n_order = cands[0]
                order_info["rule"] = "largest singular-value gap above the noise floor"
        else:
            if int(order) != order or order < 1:
                raise InputDataError(f"order must be 'auto' or a positive integer, got "
                                     f"{order}")
            n_order = int(order)
            if n_order > n_cap:
                raise ModelError(f"order {n_order} is above what the data support: horizon "
                                 f"{f} x {l_out} outputs allows at most {n_cap}; raise the "
                                 "horizon")
            if sv[n_order - 1] <= 10 * fit.rcond * sv[0]:
                rank = int(np.sum(sv > 10 * fit.rcond * sv[0]))
                raise ModelError(f"order {n_order} is above what the data support: only "
                                 f"{rank} singular values are numerically non-zero")
            if sv[n_order - 1] <= FLOOR_FACTOR * sel["floor"]:
                warnings.warn(f"order {n_order}: singular value {sv[n_order - 1]:.3g} is "
                              f"within {FLOOR_FACTOR:g}x of the noise floor "
                              f"{sel['floor']:.3g}; the data support order {sel['n_floor']} "
                              "at most", IdentificationWarning, stacklevel=4)
            order_info["rule"] = "given"
        return n_order, order_info

    fit = _Fit(z, m, method, p, f, weighting, factorization, label, feedthrough)
    sv = fit.singular_values
    why = _noise_free(sv, order_from_singular_values(
        sv, n_max=min(n_max, n_cap), even=even_orders)["floor"])
    if not why:
        with warnings.catch_warnings(record=True) as first_warnings:
            warnings.simplefilter("always")
            n_order, order_info = select(fit)
            res = fit.realize(n_order)
        if isinstance(order, str) and np.any(np.abs(np.linalg.eigvals(res["A"])) >= 1.0):
            why = "the fit without a floor is unstable"
        else:
            for w in first_warnings:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if why:
        # With noise-free outputs (a simulation without sensor noise) the past outputs are
        # an almost exact function of the past inputs; the regularised regressions of a
        # long horizon drop those directions and the projection collapses (observed on
        # NREL 5 MW simulator records: FA mode at 0.15 Hz, unstable models, a 25-Hz
        # "mode", a BLAS-thread-dependent order; switching to QR fixed some records, not
        # all). A noise floor far below any sensor's restores a well-posed projection.
        warnings.warn(f"the outputs look noise-free ({why}), e.g. a simulation without "
                      f"sensor noise: identifying with a noise floor of "
                      f"{NOISE_FREE_FLOOR:g} of each signal's rms",
                      IdentificationWarning, stacklevel=3)
        fit = _Fit(z, m, method, p, f, weighting, factorization, label, feedthrough,
                   NOISE_FREE_FLOOR)
        sv = fit.singular_values
        n_order, order_info = select(fit)
        res = fit.realize(n_order)
    noise_floor = fit.noise_floor
    a, b, c, d = res["A"], res["B"], res["C"], res["D"]
    k_gain, re = res["K"], 0.5 * (res["Re"] + res["Re"].T)

    poles = np.linalg.eigvals(a)
    if np.any(np.abs(poles) >= 1.0):
        bad = poles[np.abs(poles) >= 1.0]
        warnings.warn("identified model is unstable: poles " + ", ".join(
            f"{z_:.5f} (|z|={abs(z_):.5f})" for z_ in bad), IdentificationWarning, stacklevel=3)
    us_all, ys_all = z[:, :m], z[:, m:]
    refine_info: dict[str, Any] = {"kind": refine}
    if refine != "none":
        if np.any(np.abs(poles) >= 1.0):
            refine_info["skipped"] = "unstable model"
        elif refine == "oe" and (m != 1 or l_out != 1):
            raise InputDataError(f"refine='oe' is implemented for one input and one output, "
                                 f"got {m} and {l_out}")
        elif refine == "bd":
            b, d, _ = refine_bd(a, c, us_all, ys_all, feedthrough)
        else:
            _, _, _, _, k_modal = modal_form(a, b, c, k_gain)
            a, b, c, d, info_oe = refine_output_error(a, b, c, d, us_all, ys_all,
                                                      feedthrough=feedthrough)
            refine_info.update(info_oe)
            k_gain = k_modal
        if "skipped" not in refine_info:
            if np.all(np.abs(np.linalg.eigvals(a - k_gain @ c)) < 1.0):
                re = innovation_covariance(a, b, c, d, k_gain, us_all, ys_all)
            else:
                refine_info["kalman_gain"] = "predictor unstable after refinement: K = 0"
                k_gain = np.zeros_like(k_gain)
                re = innovation_covariance(a, b, c, d, k_gain, us_all, ys_all)
    f_slow = _slowest_oscillation(a, b, c, dt_id)
    horizon_info["slowest_mode_hz"] = f_slow
    _warn_short_horizon(f_slow, p, dt_id, horizon_info.get("limit"))
    if method == "pbsid":
        rho = float(np.max(np.abs(np.linalg.eigvals(a - k_gain @ c)))) if n_order else 0.0
        horizon_info["predictor_spectral_radius"] = rho
        horizon_info["predictor_memory_left"] = rho ** p
        if rho ** p > 0.5:
            warnings.warn(f"past horizon {p} is short for the predictor: |eig(A - K C)|^p = "
                          f"{rho ** p:.2g} > 0.5, the closed-loop correction is incomplete",
                          IdentificationWarning, stacklevel=3)

    settings = {
        "method": method, "weighting": weighting, "factorization": factorization,
        "noise_floor": noise_floor,
        "feedthrough": bool(feedthrough),
        "order": n_order, "order_requested": order, "horizon": p, "future_horizon": f,
        "detrend": detrend, "decimate": int(decimate), "scale": bool(scale),
        "n_max": n_max, "even_orders": even_orders, "kalman_gain": res["kalman"],
        "refine": refine_info,
    }
    info = {
        "settings": settings,
        "order_selection": order_info,
        "horizon_selection": horizon_info,
        "singular_values": sv.tolist(),
        "samples": n_raw,
        "samples_identified": nd,
        "sample_rate_hz": 1.0 / dt_id,
        "input_slope_per_sample": u_slope.tolist(),
        "output_slope_per_sample": y_slope.tolist(),
        "residual_covariances": {"Q": res["Q"].tolist(), "S": res["S"].tolist(),
                                 "R": res["R"].tolist(),
                                 "note": "thesis eq 3.41: Q = E[rho_w rho_w^T], "
                                         "S = E[rho_w rho_v^T], R = E[rho_v rho_v^T], "
                                         "normalised units"},
        "seconds": time.perf_counter() - t_start,
    }
    if meta:
        info.update(meta)
    return StateSpaceModel(
        A=a, B=b, C=c, D=d, K=k_gain, dt=dt_id, innovation_cov=re,
        process_cov=k_gain @ re @ k_gain.T,
        input_names=in_names, output_names=out_names,
        input_units=tuple(input_units) if input_units else ("",) * m,
        output_units=tuple(output_units) if output_units else ("",) * l_out,
        input_scale=su, output_scale=sy, input_offset=u_off, output_offset=y_off,
        meta=info,
    )


def _choose_by_heldout(z, m, method, p, f, weighting, factorization, label, cands, dt,
                       refine, feedthrough, noise_floor=0.0):
    k = int(0.75 * z.shape[0])
    train, val = z[:k], z[k:]
    fit = _Fit(train, m, method, p, f, weighting, factorization, label, feedthrough,
               noise_floor)
    scores = {}
    for n in cands:
        scores[n] = _heldout_vaf(fit.realize(n), train, val, m, dt, refine, feedthrough)
    best = max(scores.values())
    # the smallest order within half a percent of the best: extra states must earn their keep
    n_best = min(n for n, v in scores.items() if v >= best - 0.5)
    return n_best, {str(n): v for n, v in scores.items()}


_DOC_COMMON = """
    Parameters
    ----------
    u : array_like of shape (N,) or (N, m)
        Input (e.g. aerodynamic thrust, N).
    y : array_like of shape (N,) or (N, l)
        Output (e.g. tower-top fore-aft deflection, m).
    dt : float (s)
        Sample time of `u` and `y` (before decimation).
    order : int or "auto", optional
        State dimension. ``"auto"``: the candidates of
        :func:`order_from_singular_values` (largest gap above the noise floor, even
        orders); if there are several, the one with the best simulated VAF on the last
        25 % of the record, identified on the first 75 %.
    horizon : int, optional
        Past (and future) block rows. Default: one period of the slowest lightly damped
        mode of a first pass (at least half a period is needed for ``Gamma`` to separate
        its two states; a full one also gives the PBSID predictor time to forget),
        between ``max(10, n_max/l + 2)`` and 150.
    future_horizon : int, optional
        PBSID only: future block rows (default = `horizon`), at most `horizon`.
    weighting : {"n4sid", "moesp", "cva"}, optional
        SVD weighting (N4SID only; for PBSID ``"cva"`` whitens by the prediction errors).
    factorization : {"gram", "qr"}, optional
        ``"gram"`` (default): Gram matrix by a lag-product kernel, linear in N with
        memory independent of N; ``"qr"``: R factor of the chunked QR of the data
        matrix (twice the accuracy in digits, ~10x slower).
    refine : {"bd", "oe", "none"}, optional
        After the subspace step: ``"bd"`` (default) re-fits ``B, D`` to the simulation
        error with ``A, C`` (hence the modes) kept, one linear least-squares solve;
        ``"oe"`` fits all parameters to the simulation error in real modal form
        (SISO, nonlinear least squares started from the subspace model; modes move);
        ``"none"`` keeps the eq 3.57 estimates. ``innovation_cov`` is recomputed from
        the one-step prediction errors of the final model.
    feedthrough : bool, optional
        Estimate ``D`` (default). ``False`` fixes ``D = 0`` (strictly proper plant, e.g.
        force to displacement) and, in PBSID, leaves the current input out of the
        regressions: needed for consistency when the input reacts to the output within
        the same sample (aerodynamic damping: thrust depends on the current tower
        velocity).
    detrend : {"mean", "linear", "none"}, optional
    decimate : int, optional
        Anti-aliased decimation factor applied before identification; the model's
        ``dt`` is ``decimate * dt``.
    scale : bool, optional
        Divide inputs and outputs by their standard deviations (thrust in N and
        deflection in m differ by 1e6); stored in ``input_scale``/``output_scale``.
    n_max : int, optional
        Largest order considered by ``order="auto"``.
    even_orders : bool, optional
        Restrict ``"auto"`` to even orders (oscillatory modes are pole pairs).
    input_names, output_names, input_units, output_units : sequence of str, optional
        Stored in the model (channel names, physical units).
    meta : dict, optional
        Extra provenance merged into ``model.meta``.

    Returns
    -------
    StateSpaceModel
        Scaled matrices; ``model.meta`` holds settings, singular values, order and
        horizon selection, residual covariances and timing.

    Raises
    ------
    InputDataError
        NaN/inf, mismatched lengths, constant or not persistently exciting input,
        record too short for the horizon.
    ModelError
        Requested order above what the data support.

    Warns
    -----
    IdentificationWarning
        Unstable identified model (poles listed), horizon short for the slowest mode,
        order within the noise floor.
"""


def identify_n4sid(u: np.ndarray, y: np.ndarray, dt: float, *, order: int | str = "auto",
                   horizon: int | None = None, weighting: str = "n4sid",
                   factorization: str = "gram", refine: str = "bd",
                   feedthrough: bool = True, detrend: str = "mean", decimate: int = 1,
                   scale: bool = True, n_max: int = 12, even_orders: bool = True,
                   input_names: Sequence[str] | None = None,
                   output_names: Sequence[str] | None = None,
                   input_units: Sequence[str] | None = None,
                   output_units: Sequence[str] | None = None,
                   meta: dict | None = None) -> StateSpaceModel:
    """Combined deterministic-stochastic N4SID (thesis §3.3.3, eqs 3.35-3.57).

    Oblique projection ``O = Y_f /_{U_f} W_p`` of the block-Hankel data, SVD, states
    ``X_i = Gamma^+ O_i`` and ``X_{i+1}``, then ``[A B; C D]`` by least squares (eq 3.57)
    and the Kalman gain from the residual covariances (Riccati). Open-loop method:
    under feedback (thrust depends on tower velocity) it is biased, see
    :func:`identify_pbsid`.
    """
    if weighting not in ("n4sid", "moesp", "cva"):
        raise InputDataError(f"weighting must be 'n4sid', 'moesp' or 'cva', got {weighting!r}")
    return _identify("n4sid", u, y, dt, order=order, horizon=horizon, future_horizon=None,
                     weighting=weighting, factorization=factorization, refine=refine,
                     feedthrough=feedthrough, detrend=detrend,
                     decimate=decimate, scale=scale, n_max=n_max, even_orders=even_orders,
                     input_names=input_names, output_names=output_names,
                     input_units=input_units, output_units=output_units, meta=meta)


def identify_pbsid(u: np.ndarray, y: np.ndarray, dt: float, *, order: int | str = "auto",
                   horizon: int | None = None, future_horizon: int | None = None,
                   weighting: str = "none", factorization: str = "gram",
                   refine: str = "bd", feedthrough: bool = True, detrend: str = "mean",
                   decimate: int = 1, scale: bool = True,
                   n_max: int = 12, even_orders: bool = True,
                   input_names: Sequence[str] | None = None,
                   output_names: Sequence[str] | None = None,
                   input_units: Sequence[str] | None = None,
                   output_units: Sequence[str] | None = None,
                   meta: dict | None = None) -> StateSpaceModel:
    """Predictor-based subspace identification (PBSID-opt), consistent in closed loop.

    Works on the predictor form ``x[k+1] = (A - K C) x[k] + (B - K D) u[k] + K y[k]``:
    each future output ``y[k+t]`` is regressed on past inputs AND outputs plus the
    intermediate data (row-wise, "optimised" PBSID), which gives ``Gamma_f K_p Z_p``
    without assuming future inputs uncorrelated with past noise. SVD gives the states;
    ``C, D`` and then ``A, B, K`` follow by least squares. Needs a past horizon long
    enough for ``(A - K C)^p`` to vanish (checked, warned).
    """
    if weighting not in ("none", "cva"):
        raise InputDataError(f"PBSID weighting must be 'none' or 'cva', got {weighting!r}")
    return _identify("pbsid", u, y, dt, order=order, horizon=horizon,
                     future_horizon=future_horizon, weighting=weighting,
                     factorization=factorization, refine=refine, feedthrough=feedthrough,
                     detrend=detrend, decimate=decimate,
                     scale=scale, n_max=n_max, even_orders=even_orders,
                     input_names=input_names, output_names=output_names,
                     input_units=input_units, output_units=output_units, meta=meta)


identify_n4sid.__doc__ += _DOC_COMMON
identify_pbsid.__doc__ += _DOC_COMMON.replace(
    "weighting : {\"n4sid\", \"moesp\", \"cva\"}", "weighting : {\"none\", \"cva\"}")
