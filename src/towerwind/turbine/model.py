"""Frozen, validated descriptions of a wind turbine.

All quantities are SI. Angles are in degrees in these public descriptions (as in
OpenFAST files); code that needs radians converts once with the ``*_rad`` helpers.
Validation happens at construction; every message names the source file (when
known), the field and the offending value.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from towerwind.exceptions import TurbineError

__all__ = [
    "Airfoil",
    "UA_CONSTANT_KEYS",
    "BladeStructure",
    "Controller",
    "Drivetrain",
    "Nacelle",
    "Rotor",
    "Tower",
    "Turbine",
]


def _where(source: str, name: str) -> str:
    return f"{source}: {name}" if source else name


def _arr(value: Any, name: str, source: str, *, ndim: int = 1) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TurbineError(f"{_where(source, name)} must be numeric, got {value!r}") from exc
    if a.ndim != ndim:
        raise TurbineError(f"{_where(source, name)} must be {ndim}-D, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a.ravel()))[0])
        raise TurbineError(f"{_where(source, name)} has a non-finite value at index {bad}")
    a = a.copy()
    a.setflags(write=False)
    return a


def _positive(value: float, name: str, source: str, *, allow_zero: bool = False) -> float:
    v = float(value)
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        cmp = ">= 0" if allow_zero else "> 0"
        raise TurbineError(f"{_where(source, name)} must be {cmp}, got {value!r}")
    return v


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


class _Frozen:
    """Mixin: ``to_dict`` for YAML round trips and ``replace`` for edited copies."""

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in fields(self):  # type: ignore[arg-type]
            if f.name == "source":
                continue
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, _Frozen):
                v = v.to_dict()
            elif isinstance(v, tuple) and v and isinstance(v[0], _Frozen):
                v = [x.to_dict() for x in v]
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    def replace(self, **changes: Any):
        """Return a copy with ``changes`` applied (validated again)."""
        return replace(self, **changes)  # type: ignore[type-var]


#: Keys of ``Airfoil.unsteady`` (AeroDyn airfoil-file names in brackets):
#: ``alpha0_deg`` [alpha0] zero-lift angle (deg), ``c_nalpha`` [C_nalpha] slope of the
#: normal-force curve (1/rad), ``cd0`` [Cd0] drag at zero lift (-), ``eta_e`` [eta_e]
#: recovery factor (-; AeroDyn sets it to 1 with FLookup), ``cutout_deg`` [UACutout]
#: angle beyond which AeroDyn uses the static polar (deg).
UA_CONSTANT_KEYS = ("alpha0_deg", "c_nalpha", "cd0", "eta_e", "cutout_deg")


def _check_ua_constants(constants: Any, where: str) -> dict[str, float]:
    """Validated UA constants (see :data:`UA_CONSTANT_KEYS`); defaults eta_e 1, cutout 45."""
    if not isinstance(constants, dict):
        raise TurbineError(f"{where} must be a mapping of {list(UA_CONSTANT_KEYS)}")
    unknown = sorted(set(constants) - set(UA_CONSTANT_KEYS))
    if unknown:
        raise TurbineError(f"{where}: unknown key(s) {unknown}; known: {list(UA_CONSTANT_KEYS)}")
    out = {"eta_e": 1.0, "cutout_deg": 45.0}
    for k in UA_CONSTANT_KEYS:
        if k in constants:
            out[k] = constants[k]
        elif k not in out:
            raise TurbineError(f"{where}: missing {k!r}")
    for k, v in out.items():
        try:
            out[k] = float(v)
        except (TypeError, ValueError):
            raise TurbineError(f"{where}.{k} must be a number, got {v!r}") from None
        if not np.isfinite(out[k]):
            raise TurbineError(f"{where}.{k} must be finite, got {v!r}")
    if out["c_nalpha"] <= 0.0:
        raise TurbineError(f"{where}.c_nalpha must be > 0 (1/rad), got {out['c_nalpha']:g}")
    if not 0.0 < out["cutout_deg"] <= 180.0:
        raise TurbineError(f"{where}.cutout_deg must be in (0, 180] deg, got "
                           f"{out['cutout_deg']:g}")
    return {k: out[k] for k in UA_CONSTANT_KEYS}


#: Above this a polar's Reynolds number is taken for one given in millions twice over
#: (towerwind 0.1.0 exported AeroDyn decks' Re = 0.75 million as 7.5e11).
_REYNOLDS_IMPLAUSIBLE = 1e9


def _check_reynolds(re_: float, where: str) -> None:
    if not np.isfinite(re_) or re_ <= 0:
        raise TurbineError(f"{where} must be a positive number (e.g. 750000.0), got {re_:g}")


def _warn_reynolds_scaled(airfoils: Any, src: str) -> None:
    """One warning per rotor for Reynolds numbers scaled by 1e6 twice. Only a warning:
    the value is a label, no result depends on it."""
    bad = [af for af in airfoils if af.reynolds is not None
           and af.reynolds > _REYNOLDS_IMPLAUSIBLE]
    if not bad:
        return
    import warnings

    from towerwind.exceptions import PlausibilityWarning

    warnings.warn(f"{_where(src, 'airfoils')}: reynolds of {', '.join(af.name for af in bad)} "
                  f"(e.g. {bad[0].reynolds:.3g}) look 10^6 too large, as in files exported by "
                  f"towerwind 0.1.0; a label only, results are unaffected (write e.g. "
                  f"{bad[0].reynolds / 1e6:.6g})", PlausibilityWarning, stacklevel=5)


@dataclass(frozen=True, eq=False)
class Airfoil(_Frozen):
    """Static airfoil polar.

    Parameters
    ----------
    name : str
        Label (e.g. ``"s818_2703"``).
    alpha_deg : array_like (deg)
        Angle of attack, strictly increasing, covering [-180, 180].
    cl, cd : array_like (-)
        Lift and drag coefficients at ``alpha_deg``.
    cm : array_like (-), optional
        Pitching-moment coefficient.
    reynolds : float, optional
        Reynolds number of the table (label only).
    thickness : float, optional
        Relative thickness t/c (label only).
    unsteady : dict, optional
        Constants of AeroDyn's Beddoes-Leishman unsteady airfoil model
        (:data:`UA_CONSTANT_KEYS`). With them, and the turbine's aero option
        ``unsteady_steady_state`` on, the BEM uses the polar that model settles to in
        steady flow (:func:`towerwind.aero.polars.ua_steady_polar`).
    """

    name: str
    alpha_deg: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray | None = None
    reynolds: float | None = None
    thickness: float | None = None
    unsteady: dict[str, float] | None = None
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or f"airfoil {self.name!r}"
        a = _arr(self.alpha_deg, "alpha_deg", src)
        n = a.size
        if n < 2:
            raise TurbineError(f"{_where(src, 'alpha_deg')} needs at least 2 values, got {n}")
        d = np.diff(a)
        if np.any(d <= 0):
            i = int(np.flatnonzero(d <= 0)[0])
            raise TurbineError(
                f"{_where(src, 'alpha_deg')} must be strictly increasing: "
                f"alpha[{i}]={a[i]:g} deg, alpha[{i + 1}]={a[i + 1]:g} deg"
            )
        if a[0] > -180.0 + 1e-6 or a[-1] < 180.0 - 1e-6:
            raise TurbineError(
                f"{_where(src, 'alpha_deg')} must cover -180..180 deg, "
                f"got {a[0]:g}..{a[-1]:g} deg"
            )
        _set(self, "alpha_deg", a)
        for nm in ("cl", "cd"):
            v = _arr(getattr(self, nm), nm, src)
            if v.size != n:
                raise TurbineError(f"{_where(src, nm)} has {v.size} values, alpha_deg has {n}")
            _set(self, nm, v)
        if np.any(self.cd < 0):
            i = int(np.flatnonzero(self.cd < 0)[0])
            raise TurbineError(
                f"{_where(src, 'cd')} must be >= 0, got {self.cd[i]:g} at alpha={a[i]:g} deg"
            )
        if self.cm is not None:
            cm = _arr(self.cm, "cm", src)
            if cm.size != n:
                raise TurbineError(f"{_where(src, 'cm')} has {cm.size} values, alpha_deg has {n}")
            _set(self, "cm", cm)
        if self.unsteady is not None:
            _set(self, "unsteady", _check_ua_constants(self.unsteady, _where(src, "unsteady")))
        if self.reynolds is not None:
            _check_reynolds(float(self.reynolds), _where(src, "reynolds"))


def _interp_linear_ends(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """np.interp, extended linearly beyond the ends (hub and tip past element centres)."""
    out = np.interp(x, xp, fp)
    if xp.size < 2:
        return out
    lo, hi = x < xp[0], x > xp[-1]
    out[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
    out[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return out


@dataclass(frozen=True, eq=False)
class Rotor(_Frozen):
    """Aerodynamic rotor: blade elements and their airfoils.

    Parameters
    ----------
    n_blades : int
        Number of blades B.
    hub_radius, tip_radius : float (m)
        Radii of blade root and tip measured from the rotor centre.
    radius : array_like (m)
        Element (station) centre radius from the rotor centre, increasing, inside
        [hub_radius, tip_radius].
    chord : array_like (m)
        Chord per element, > 0.
    twist_deg : array_like (deg)
        Aerodynamic twist per element (positive towards feather).
    airfoil_id : array_like of int
        Index (0-based) into ``airfoils`` per element.
    airfoils : tuple of Airfoil
    element_length : array_like (m), optional
        Radial length dr of each element (for sum quadrature); when omitted it is
        derived from the midpoints between stations, closed at hub and tip.
    precone_deg, shaft_tilt_deg : float (deg)
        Precone (positive downwind) and shaft tilt (positive nose up).
    precurve : array_like (m), optional
        Out-of-plane offset of each station's aerodynamic centre from the (coned) pitch
        axis, positive downwind (AeroDyn's ``BlCrvAC``; prebent blades of upwind rotors
        are negative). The BEM takes each element at its local cone, precone plus the
        slope of the precurve, and at its radius projected on the rotor plane. Zero
        (a straight blade) when omitted.
    precurve_angle_deg : array_like (deg), optional
        Local out-of-plane angle of each station from the precurve, positive downwind
        (AeroDyn's ``BlCrvAng``, which orients AeroDyn's elements); default the slope of
        ``precurve``; ignored (set to None) without a precurve. Decks whose ``BlCrvAC``
        only places the aerodynamic centre (the NREL 5MW, the WindPACT) give zero here.
        ``replace(precurve=...)`` keeps these angles: give both when editing a prebend.
    overhang : float (m)
        Distance of the rotor apex upwind of the tower axis (positive upwind).
    hub_height : float (m)
        Height of the rotor centre above ground.
    """

    n_blades: int
    hub_radius: float
    tip_radius: float
    radius: np.ndarray
    chord: np.ndarray
    twist_deg: np.ndarray
    airfoil_id: np.ndarray
    airfoils: tuple[Airfoil, ...]
    element_length: np.ndarray | None = None
    precone_deg: float = 0.0
    shaft_tilt_deg: float = 0.0
    overhang: float = 0.0
    hub_height: float = 80.0
    precurve: np.ndarray | None = None
    precurve_angle_deg: np.ndarray | None = None
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "rotor"
        if int(self.n_blades) != self.n_blades or self.n_blades < 1:
            raise TurbineError(f"{_where(src, 'n_blades')} must be a positive integer, "
                               f"got {self.n_blades!r}")
        _set(self, "n_blades", int(self.n_blades))
        _warn_reynolds_scaled(self.airfoils, src)
        rh = _positive(self.hub_radius, "hub_radius", src, allow_zero=True)
        rt = _positive(self.tip_radius, "tip_radius", src)
        if rt <= rh:
            raise TurbineError(f"{_where(src, 'tip_radius')}={rt:g} m must exceed "
                               f"hub_radius={rh:g} m")
        _set(self, "hub_radius", rh)
        _set(self, "tip_radius", rt)
        r = _arr(self.radius, "radius", src)
        n = r.size
        if n < 1:
            raise TurbineError(f"{_where(src, 'radius')} needs at least one station")
        out = (r < rh - 1e-9) | (r > rt + 1e-9)
        if np.any(out):
            i = int(np.flatnonzero(out)[0])
            raise TurbineError(
                f"{_where(src, 'radius')}[{i}]={r[i]:g} m is outside "
                f"[hub_radius={rh:g}, tip_radius={rt:g}] m"
            )
        if np.any(np.diff(r) <= 0):
            i = int(np.flatnonzero(np.diff(r) <= 0)[0])
            raise TurbineError(f"{_where(src, 'radius')} must increase: "
                               f"r[{i}]={r[i]:g}, r[{i + 1}]={r[i + 1]:g} m")
        _set(self, "radius", r)
        for nm in ("chord", "twist_deg"):
            v = _arr(getattr(self, nm), nm, src)
            if v.size != n:
                raise TurbineError(f"{_where(src, nm)} has {v.size} values, radius has {n}")
            _set(self, nm, v)
        if np.any(self.chord <= 0):
            i = int(np.flatnonzero(self.chord <= 0)[0])
            raise TurbineError(f"{_where(src, 'chord')}[{i}]={self.chord[i]:g} m must be > 0 "
                               f"(station r={r[i]:g} m)")
        airfoils = tuple(self.airfoils)
        if not airfoils or not all(isinstance(a, Airfoil) for a in airfoils):
            raise TurbineError(f"{_where(src, 'airfoils')} must be a non-empty list of Airfoil")
        _set(self, "airfoils", airfoils)
        ids = np.asarray(self.airfoil_id)
        if ids.shape != (n,) or not np.all(np.equal(np.mod(ids, 1), 0)):
            raise TurbineError(f"{_where(src, 'airfoil_id')} must be {n} integers, got {ids!r}")
        ids = ids.astype(np.int64)
        bad = (ids < 0) | (ids >= len(airfoils))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise TurbineError(f"{_where(src, 'airfoil_id')}[{i}]={ids[i]} is not an index "
                               f"into {len(airfoils)} airfoils (0-based)")
        ids.setflags(write=False)
        _set(self, "airfoil_id", ids)
        if self.element_length is None:
            edges = np.concatenate([[rh], 0.5 * (r[1:] + r[:-1]), [rt]])
            dr = np.diff(edges)
            dr.setflags(write=False)
        else:
            dr = _arr(self.element_length, "element_length", src)
            if dr.size != n:
                raise TurbineError(f"{_where(src, 'element_length')} has {dr.size} values, "
                                   f"radius has {n}")
            if np.any(dr <= 0):
                i = int(np.flatnonzero(dr <= 0)[0])
                raise TurbineError(f"{_where(src, 'element_length')}[{i}]={dr[i]:g} m must be > 0")
        _set(self, "element_length", dr)
        # a straight blade stays straight when replace() gives it other stations
        if self.precurve is None or not np.any(np.asarray(self.precurve, float)):
            pcv = np.zeros(n)
        else:
            pcv = _arr(self.precurve, "precurve", src)
            if pcv.size != n:
                raise TurbineError(f"{_where(src, 'precurve')} has {pcv.size} values, "
                                   f"radius has {n} (give precurve with new stations)")
            if np.any(np.abs(pcv) > 0.5 * rt):
                i = int(np.flatnonzero(np.abs(pcv) > 0.5 * rt)[0])
                raise TurbineError(f"{_where(src, 'precurve')}[{i}]={pcv[i]:g} m is more than "
                                   f"half the tip radius ({rt:g} m): not an offset in metres")
        pcv.setflags(write=False)
        _set(self, "precurve", pcv)
        # a straight blade (no precurve) has no cant either: replace(precurve=None) on a
        # deck's prebent rotor straightens it, angles included
        ang = self.precurve_angle_deg if np.any(pcv) else None
        if ang is not None:
            ang = _arr(ang, "precurve_angle_deg", src)
            if ang.size != n and not np.any(ang):
                ang = np.zeros(n)  # as for precurve: replace() with other stations
            if ang.size != n:
                raise TurbineError(f"{_where(src, 'precurve_angle_deg')} has {ang.size} "
                                   f"values, radius has {n} (give it with new stations)")
            if np.any(np.abs(ang) >= 60.0):
                i = int(np.flatnonzero(np.abs(ang) >= 60.0)[0])
                raise TurbineError(f"{_where(src, 'precurve_angle_deg')}[{i}]={ang[i]:g} deg: "
                                   "an out-of-plane angle under 60 deg expected (degrees?)")
            ang.setflags(write=False)
        _set(self, "precurve_angle_deg", ang)
        for nm in ("precone_deg", "shaft_tilt_deg", "overhang"):
            v = float(getattr(self, nm))
            if not np.isfinite(v):
                raise TurbineError(f"{_where(src, nm)} must be finite, got {v!r}")
            _set(self, nm, v)
        _set(self, "hub_height", _positive(self.hub_height, "hub_height", src))

    @property
    def diameter(self) -> float:
        """Rotor diameter 2R (m)."""
        return 2.0 * self.tip_radius

    @property
    def swept_area(self) -> float:
        """Swept area pi R^2 (m^2), the reference area of C_T, C_P."""
        return float(np.pi * self.tip_radius**2)

    def local_cone_rad(self) -> np.ndarray:
        """Cone angle of each element (rad, positive downwind): precone plus
        ``precurve_angle_deg``, or the slope of the precurve along the pitch axis."""
        pc = np.radians(self.precone_deg)
        if self.precurve_angle_deg is not None:
            return pc + np.radians(self.precurve_angle_deg)
        if self.radius.size < 2 or not np.any(self.precurve):
            return np.full(self.radius.size, pc)
        return pc + np.arctan(np.gradient(self.precurve, self.radius))

    def projected_radius(self, r: Any = None) -> np.ndarray:
        """Distance from the shaft axis (m) of the stations (or of radii ``r`` along the
        pitch axis, precurve interpolated): r cos(precone) - precurve sin(precone)."""
        pc = np.radians(self.precone_deg)
        if r is None:
            return self.radius * np.cos(pc) - self.precurve * np.sin(pc)
        rr = np.asarray(r, float)
        x = _interp_linear_ends(np.atleast_1d(rr), self.radius, self.precurve).reshape(rr.shape)
        return rr * np.cos(pc) - x * np.sin(pc)

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d["airfoil_id"] = [int(i) for i in self.airfoil_id]
        if not np.any(self.precurve):
            d.pop("precurve", None)  # straight blades keep the files as they were
        if self.precurve_angle_deg is None:
            d.pop("precurve_angle_deg", None)
        return d


@dataclass(frozen=True, eq=False)
class BladeStructure(_Frozen):
    """Distributed blade structure for the first flapwise mode.

    ``span_fraction`` runs 0 (root) to 1 (tip) over the flexible length
    ``tip_radius - hub_radius``. ``mass_density`` in kg/m, stiffnesses in N m^2,
    damping ratios as fractions of critical (not percent).
    """

    span_fraction: np.ndarray
    mass_density: np.ndarray
    flap_stiffness: np.ndarray
    edge_stiffness: np.ndarray
    flap_damping_ratio: float = 0.03
    edge_damping_ratio: float = 0.03
    integration_elements: int | None = None
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "blade_structure"
        if self.integration_elements is not None:
            n = int(self.integration_elements)
            if n < 1 or n != self.integration_elements:
                raise TurbineError(f"{_where(src, 'integration_elements')} must be a positive "
                                   f"integer, got {self.integration_elements!r}")
            _set(self, "integration_elements", n)
        x = _arr(self.span_fraction, "span_fraction", src)
        if x[0] != 0.0 or x[-1] != 1.0 or np.any(np.diff(x) <= 0):
            raise TurbineError(f"{_where(src, 'span_fraction')} must increase from 0 to 1")
        _set(self, "span_fraction", x)
        for nm in ("mass_density", "flap_stiffness", "edge_stiffness"):
            v = _arr(getattr(self, nm), nm, src)
            if v.size != x.size or np.any(v <= 0):
                raise TurbineError(f"{_where(src, nm)} must be {x.size} positive values")
            _set(self, nm, v)
        for nm in ("flap_damping_ratio", "edge_damping_ratio"):
            v = _positive(getattr(self, nm), nm, src, allow_zero=True)
            if v >= 1:
                raise TurbineError(f"{_where(src, nm)} is a fraction of critical (< 1), got {v:g}")
            _set(self, nm, v)

    def quadrature(self, length: float) -> tuple[np.ndarray, np.ndarray]:
        """Span positions (m from root) and weights (m) that integrate along the blade.

        With ``integration_elements`` = n this is ElastoDyn's rule (n equal elements,
        properties interpolated at their midpoints), so masses match OpenFAST's;
        otherwise the trapezoid rule on the input stations.
        """
        if self.integration_elements:
            n = self.integration_elements
            x = (np.arange(n) + 0.5) / n
            return x * length, np.full(n, length / n)
        x = self.span_fraction * length
        w = np.zeros_like(x)
        d = np.diff(x)
        w[:-1] += d / 2
        w[1:] += d / 2
        return x, w

    def mass_density_at(self, s: np.ndarray, length: float) -> np.ndarray:
        """Mass density (kg/m) at span positions ``s`` (m from the root)."""
        return np.interp(np.asarray(s) / length, self.span_fraction, self.mass_density)

    def mass(self, length: float) -> float:
        """Blade mass (kg) for flexible length ``length`` (m)."""
        s, w = self.quadrature(length)
        return float(np.sum(self.mass_density_at(s, length) * w))

    def inertia_about_axis(self, length: float, root_radius: float) -> float:
        """Second mass moment (kg m^2) about the rotor axis, root at ``root_radius`` (m)."""
        s, w = self.quadrature(length)
        return float(np.sum(self.mass_density_at(s, length) * (s + root_radius) ** 2 * w))


@dataclass(frozen=True, eq=False)
class Drivetrain(_Frozen):
    """Drivetrain.

    Parameters
    ----------
    gearbox_ratio : float (-)
        Generator speed / rotor speed.
    rotor_inertia : float (kg m^2)
        Rotor (hub + blades) inertia about the shaft axis.
    generator_inertia : float (kg m^2)
        Generator inertia about the high-speed shaft.
    generator_efficiency, gearbox_efficiency : float (-)
        Fractions in (0, 1].
    torsional_stiffness : float (N m/rad), torsional_damping : float (N m s/rad)
        Low-speed-shaft equivalent spring and damper (0 disables flexibility).
    """

    gearbox_ratio: float
    rotor_inertia: float
    generator_inertia: float
    generator_efficiency: float = 1.0
    gearbox_efficiency: float = 1.0
    torsional_stiffness: float = 0.0
    torsional_damping: float = 0.0
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "drivetrain"
        for nm in ("gearbox_ratio", "rotor_inertia", "generator_inertia"):
            _set(self, nm, _positive(getattr(self, nm), nm, src))
        for nm in ("generator_efficiency", "gearbox_efficiency"):
            v = _positive(getattr(self, nm), nm, src)
            if v > 1:
                raise TurbineError(f"{_where(src, nm)} is a fraction in (0, 1], got {v:g} "
                                   "(percent given?)")
            _set(self, nm, v)
        for nm in ("torsional_stiffness", "torsional_damping"):
            _set(self, nm, _positive(getattr(self, nm), nm, src, allow_zero=True))

    @property
    def total_inertia_lss(self) -> float:
        """Rotor + generator inertia referred to the low-speed shaft (kg m^2)."""
        return self.rotor_inertia + self.generator_inertia * self.gearbox_ratio**2


@dataclass(frozen=True, eq=False)
class Tower(_Frozen):
    """Tower with distributed properties (ElastoDyn convention).

    Parameters
    ----------
    height : float (m)
        Height of the tower top (yaw bearing) above ground.
    base_height : float (m)
        Height of the tower base (flexible length = height - base_height).
    station_fraction : array_like (-)
        Station positions as fraction of the flexible length, 0 (base) .. 1 (top).
    mass_density : array_like (kg/m)
    fa_stiffness, ss_stiffness : array_like (N m^2)
        Fore-aft and side-side bending stiffness EI.
    fa_damping_ratio, ss_damping_ratio : tuple of float (-)
        Structural damping ratio (fraction of critical) of modes 1 and 2, as
        ElastoDyn applies them (to the tower without top mass).
    fa_mode_shapes, ss_mode_shapes : array_like, optional
        ElastoDyn polynomial coefficients (x^2..x^6) of modes 1, 2, shape (2, 5).
    """

    height: float
    station_fraction: np.ndarray
    mass_density: np.ndarray
    fa_stiffness: np.ndarray
    ss_stiffness: np.ndarray
    base_height: float = 0.0
    fa_damping_ratio: tuple[float, float] = (0.01, 0.01)
    ss_damping_ratio: tuple[float, float] = (0.01, 0.01)
    fa_mode_shapes: np.ndarray | None = None
    ss_mode_shapes: np.ndarray | None = None
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "tower"
        _set(self, "height", _positive(self.height, "height", src))
        _set(self, "base_height", _positive(self.base_height, "base_height", src, allow_zero=True))
        if self.base_height >= self.height:
            raise TurbineError(f"{_where(src, 'base_height')}={self.base_height:g} m must be "
                               f"below height={self.height:g} m")
        x = _arr(self.station_fraction, "station_fraction", src)
        if x.size < 2 or x[0] != 0.0 or x[-1] != 1.0 or np.any(np.diff(x) <= 0):
            raise TurbineError(f"{_where(src, 'station_fraction')} must increase from 0 to 1, "
                               f"got {x.tolist()}")
        _set(self, "station_fraction", x)
        for nm in ("mass_density", "fa_stiffness", "ss_stiffness"):
            v = _arr(getattr(self, nm), nm, src)
            if v.size != x.size:
                raise TurbineError(f"{_where(src, nm)} has {v.size} values, "
                                   f"station_fraction has {x.size}")
            if np.any(v <= 0):
                i = int(np.flatnonzero(v <= 0)[0])
                raise TurbineError(f"{_where(src, nm)}[{i}]={v[i]:g} must be > 0")
            _set(self, nm, v)
        for nm in ("fa_damping_ratio", "ss_damping_ratio"):
            v = tuple(float(z) for z in getattr(self, nm))
            if len(v) != 2 or any((not np.isfinite(z)) or z < 0 or z >= 1 for z in v):
                raise TurbineError(f"{_where(src, nm)} must be two fractions of critical in "
                                   f"[0, 1), got {v}")
            _set(self, nm, v)
        for nm in ("fa_mode_shapes", "ss_mode_shapes"):
            v = getattr(self, nm)
            if v is not None:
                v = _arr(v, nm, src, ndim=2)
                if v.shape != (2, 5):
                    raise TurbineError(f"{_where(src, nm)} must have shape (2, 5), got {v.shape}")
                _set(self, nm, v)

    @property
    def flexible_length(self) -> float:
        """Flexible tower length (m)."""
        return self.height - self.base_height

    @property
    def mass(self) -> float:
        """Tower mass (kg), trapezoidal integral of the mass density."""
        z = self.station_fraction * self.flexible_length
        return float(np.trapezoid(self.mass_density, z))


@dataclass(frozen=True, eq=False)
class Nacelle(_Frozen):
    """Tower-top masses.

    Parameters
    ----------
    nacelle_mass, hub_mass : float (kg)
    hub_inertia : float (kg m^2)
        Hub inertia about the shaft.
    nacelle_yaw_inertia : float (kg m^2)
    nacelle_cm : tuple (m)
        Nacelle centre of mass (downwind x, up z) from the tower top.
    tower_to_shaft : float (m)
        Vertical distance from the tower top to the shaft.
    yaw_bearing_mass : float (kg)
    """

    nacelle_mass: float
    hub_mass: float
    hub_inertia: float = 0.0
    nacelle_yaw_inertia: float = 0.0
    nacelle_cm: tuple[float, float] = (0.0, 0.0)
    tower_to_shaft: float = 0.0
    yaw_bearing_mass: float = 0.0
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "nacelle"
        for nm in ("nacelle_mass", "hub_mass"):
            _set(self, nm, _positive(getattr(self, nm), nm, src))
        for nm in ("hub_inertia", "nacelle_yaw_inertia", "yaw_bearing_mass"):
            _set(self, nm, _positive(getattr(self, nm), nm, src, allow_zero=True))
        cm = tuple(float(v) for v in self.nacelle_cm)
        if len(cm) != 2:
            raise TurbineError(f"{_where(src, 'nacelle_cm')} must be (x, z), got {cm}")
        _set(self, "nacelle_cm", cm)
        _set(self, "tower_to_shaft", float(self.tower_to_shaft))


@dataclass(frozen=True, eq=False)
class Controller(_Frozen):
    """Baseline controller settings (NREL-baseline style torque law + PI pitch).

    Speeds on the generator (HSS) side are in rpm, as in ServoDyn/DISCON inputs.

    Parameters
    ----------
    rated_power : float (W)
        Rated electrical power.
    rated_rotor_speed_rpm : float (rpm)
        Rated rotor (LSS) speed, the pitch controller's set point.
    rated_generator_torque : float (N m)
        Rated (region-3) generator torque, HSS.
    region2_gain : float (N m/rpm^2)
        Region-2 optimal torque gain k in Q_g = k * n_g^2 (HSS rpm), ServoDyn VS_Rgn2K.
    cut_in_generator_speed_rpm : float (rpm)
        Region-1/1.5 boundary (HSS); torque is zero below.
    region2_start_generator_speed_rpm : float (rpm)
        Region-1.5/2 boundary (HSS).
    rated_slip_percent : float (%)
        Region-2.5 slip (VS_SlPc).
    torque_mode : {"constant_power", "constant_torque"}
        Region-3 generator torque law.
    region3_min_pitch_deg : float (deg)
        Pitch above which the torque law is forced to region 3 (DISCON VS_Rgn3MP).
    pitch_kp : float (s), pitch_ki : float (-), pitch_kd : float (s^2)
        PID gains on the LSS speed error (rad/s) giving pitch (rad), before the
        gain schedule. Positive gains pitch to feather when overspeeding.
    pitch_derivative_filter_s : float (s)
        Time constant of the derivative term's first-order filter.
    gain_schedule_pitch_deg, gain_schedule_factor : array_like
        Gain-schedule table: the PID gains are multiplied by the factor
        interpolated at the current pitch (deg), held constant outside.
        The NREL baseline's G = 1/(1 + beta/KK) and the WindPACT power law are
        both stored as such tables.
    gain_schedule_factor_ki : array_like, optional
        A factor of its own for the integral gain, on the same pitch table (ROSCO
        schedules KP and KI separately); default None: ``gain_schedule_factor``.
    min_pitch_deg, max_pitch_deg : float (deg)
    max_pitch_rate_deg_s : float (deg/s)
    pitch_actuator_time_constant : float (s)
    speed_filter_corner_hz : float (Hz)
        Generator-speed low-pass filter corner.
    dt : float (s)
        Controller sample time.
    cut_in_wind_speed, rated_wind_speed, cut_out_wind_speed : float (m/s)
    """

    rated_power: float
    rated_rotor_speed_rpm: float
    rated_generator_torque: float
    region2_gain: float
    cut_in_generator_speed_rpm: float = 0.0
    region2_start_generator_speed_rpm: float = 0.0
    rated_slip_percent: float = 10.0
    torque_mode: str = "constant_power"
    region3_min_pitch_deg: float = 0.0
    pitch_kp: float = 0.01
    pitch_ki: float = 0.005
    pitch_kd: float = 0.0
    pitch_derivative_filter_s: float = 0.0
    gain_schedule_pitch_deg: np.ndarray = field(default_factory=lambda: np.array([0.0, 90.0]))
    gain_schedule_factor: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0]))
    gain_schedule_factor_ki: np.ndarray | None = None
    min_pitch_deg: float = 0.0
    max_pitch_deg: float = 90.0
    max_pitch_rate_deg_s: float = 8.0
    pitch_actuator_time_constant: float = 0.1
    speed_filter_corner_hz: float = 0.25
    dt: float = 0.01
    cut_in_wind_speed: float = 3.0
    rated_wind_speed: float = 11.5
    cut_out_wind_speed: float = 25.0
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or "controller"
        for nm in ("rated_power", "rated_rotor_speed_rpm", "rated_generator_torque",
                   "region2_gain", "max_pitch_rate_deg_s", "dt",
                   "cut_in_wind_speed", "rated_wind_speed", "cut_out_wind_speed",
                   "speed_filter_corner_hz"):
            _set(self, nm, _positive(getattr(self, nm), nm, src))
        for nm in ("cut_in_generator_speed_rpm", "region2_start_generator_speed_rpm",
                   "rated_slip_percent", "pitch_kp", "pitch_ki", "pitch_kd",
                   "pitch_derivative_filter_s", "pitch_actuator_time_constant"):
            _set(self, nm, _positive(getattr(self, nm), nm, src, allow_zero=True))
        _set(self, "region3_min_pitch_deg", float(self.region3_min_pitch_deg))
        gp = _arr(self.gain_schedule_pitch_deg, "gain_schedule_pitch_deg", src)
        gf = _arr(self.gain_schedule_factor, "gain_schedule_factor", src)
        if gp.size != gf.size or gp.size < 1 or np.any(np.diff(gp) <= 0) or np.any(gf <= 0):
            raise TurbineError(f"{_where(src, 'gain_schedule_pitch_deg/factor')} must be equal-"
                               "length tables with increasing pitch and positive factors")
        _set(self, "gain_schedule_pitch_deg", gp)
        _set(self, "gain_schedule_factor", gf)
        if self.gain_schedule_factor_ki is not None:
            gi = _arr(self.gain_schedule_factor_ki, "gain_schedule_factor_ki", src)
            if gi.size != gp.size or np.any(gi <= 0):
                raise TurbineError(f"{_where(src, 'gain_schedule_factor_ki')} must have one "
                                   "positive factor per gain_schedule_pitch_deg entry")
            _set(self, "gain_schedule_factor_ki", gi)
        if self.torque_mode not in ("constant_power", "constant_torque"):
            raise TurbineError(f"{_where(src, 'torque_mode')} must be 'constant_power' or "
                               f"'constant_torque', got {self.torque_mode!r}")
        if self.max_pitch_deg <= self.min_pitch_deg:
            raise TurbineError(f"{_where(src, 'max_pitch_deg')}={self.max_pitch_deg:g} must "
                               f"exceed min_pitch_deg={self.min_pitch_deg:g}")
        if not (self.cut_in_wind_speed < self.rated_wind_speed < self.cut_out_wind_speed):
            raise TurbineError(
                f"{_where(src, 'cut_in/rated/cut_out_wind_speed')} must increase, got "
                f"{self.cut_in_wind_speed:g}/{self.rated_wind_speed:g}/"
                f"{self.cut_out_wind_speed:g} m/s"
            )


@dataclass(frozen=True, eq=False)
class Turbine(_Frozen):
    """A complete turbine description.

    Build one with :func:`towerwind.turbine.load_turbine` from a built-in name, a
    YAML file or an OpenFAST deck.
    """

    name: str
    rotor: Rotor
    drivetrain: Drivetrain
    tower: Tower
    nacelle: Nacelle
    controller: Controller
    blade_structure: BladeStructure | None = None
    air_density: float = 1.225
    description: str = ""
    aero_options: dict[str, Any] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        src = self.source or f"turbine {self.name!r}"
        _set(self, "air_density", _positive(self.air_density, "air_density", src))
        if self.air_density > 2.0:
            raise TurbineError(f"{_where(src, 'air_density')}={self.air_density:g} kg/m^3 is not "
                               "air (expected ~1.0-1.4)")
        _set(self, "aero_options", dict(self.aero_options))

    def fingerprint(self) -> dict[str, float]:
        """Physical identity: blades, tip radius, hub height, rated power and speed.

        See :mod:`towerwind.turbine.identity`; two turbines agreeing within 2 % are
        the same turbine whatever their names.
        """
        from towerwind.turbine.identity import turbine_fingerprint

        return turbine_fingerprint(self)

    @property
    def rotor_mass(self) -> float:
        """Hub + blade mass (kg), blades from the blade structure when known."""
        m = self.nacelle.hub_mass
        if self.blade_structure is not None:
            L = self.rotor.tip_radius - self.rotor.hub_radius
            m += self.rotor.n_blades * self.blade_structure.mass(L)
        return m

    @property
    def tower_top_mass(self) -> float:
        """Nacelle + yaw bearing + rotor mass (kg)."""
        return self.nacelle.nacelle_mass + self.nacelle.yaw_bearing_mass + self.rotor_mass
