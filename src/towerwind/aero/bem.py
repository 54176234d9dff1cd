"""Steady blade-element momentum (BEM) loads of a rotor (thesis chapter 2).

Two layers:

* :func:`pack_rotor` / :func:`solve_bem` - SI arrays in, arrays out (radians,
  rad/s), for hot paths; the per-element numba entry point for time-domain
  simulators is :func:`towerwind.aero._kernels.element_loads`.
* :func:`rotor_loads`, :func:`element_loads`, :func:`thrust_coefficient`,
  :func:`power_coefficient`, :func:`torque_coefficient` - validated, degrees and
  rpm at the edge, xarray results.

Model: Prandtl tip and hub loss (eqs 2.25-2.27), Buhl's high-induction curve
(eq 2.30), tangential induction (eq 2.37), optional drag in the induction
equations (eqs 2.36-2.37 with or without the C_d terms), per-element loads
(eqs 2.18-2.23) summed as ``sum_j f_j dr_j`` over the elements, solved per
element as a bracketed 1-D root find in the inflow angle (Ning 2014). See
``docs/aero.md``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import xarray as xr

from towerwind.aero import _kernels as K
from towerwind.aero._validation import as_float_array, check_pitch_range, optional_density
from towerwind.exceptions import ConfigurationError, ConvergenceError, InputDataError
from towerwind.turbine import Turbine, load_turbine

__all__ = [
    "AERO_OPTION_KEYS",
    "POLAR_OPTION_KEYS",
    "BemSolution",
    "PackedRotor",
    "aero_flags",
    "effective_airfoils",
    "polar_description",
    "element_loads",
    "pack_rotor",
    "power_coefficient",
    "quadrature_weights",
    "rotor_loads",
    "solve_bem",
    "thrust_coefficient",
    "torque_coefficient",
]

#: ``turbine.aero_options`` keys, in the order of the kernel's ``flags`` array.
AERO_OPTION_KEYS = (
    "tip_loss",
    "hub_loss",
    "tangential_induction",
    "drag_in_axial_induction",
    "drag_in_tangential_induction",
)

#: Aero options that act on the airfoil tables rather than on the kernel (missing -> on):
#: ``unsteady_steady_state``: airfoils carrying unsteady-model constants
#: (``Airfoil.unsteady``) use the polar AeroDyn's Beddoes-Leishman UA settles to in
#: steady flow (:func:`towerwind.aero.polars.ua_steady_polar`).
POLAR_OPTION_KEYS = ("unsteady_steady_state",)

#: Below this many operating points the serial kernel is used (thread start-up
#: costs more than it saves).
_PARALLEL_MIN_POINTS = 64


class PackedRotor(NamedTuple):
    """A rotor as plain arrays and scalars that numba functions accept.

    Pass it whole to :func:`towerwind.aero._kernels.element_loads_packed` (also
    from inside your own ``@njit`` functions), or, from Python, unpacked
    (``*packed``) as the leading arguments of
    :func:`towerwind.aero._kernels.element_loads` (numba cannot star-unpack a
    NamedTuple inside a jitted function: pass the fields or use the packed form).
    All arrays are writeable, C-contiguous float64/int64.

    Attributes
    ----------
    r : ndarray (m), shape (n,)
        Element centre distance from the shaft axis, ``radius * cos(precone) -
        precurve * sin(precone)`` (:meth:`~towerwind.turbine.Rotor.projected_radius`).
    dr : ndarray (m), shape (n,)
        Integration weight along the blade: ``rotor.element_length`` by default (see
        :func:`quadrature_weights`), lengthened by the precurve's slope.
    chord : ndarray (m), shape (n,)
    twist : ndarray (rad), shape (n,)
        Positive towards feather.
    airfoil_id : ndarray of int64, shape (n,)
        Row of the polar tables per element.
    alpha_tab : ndarray (rad), shape (n_airfoils, n_max)
        Angle of attack of each polar, increasing over ``n_alpha[row]`` columns
        (padded with the last value).
    cl_tab, cd_tab : ndarray (-), shape (n_airfoils, n_max)
    n_alpha : ndarray of int64, shape (n_airfoils,)
    n_blades : int
    hub_radius, tip_radius : float (m)
        Projected on the rotor plane.
    cos_cone : ndarray (-), shape (n,)
        Cosine of each element's cone: precone plus the precurve's local slope
        (:meth:`~towerwind.turbine.Rotor.local_cone_rad`).
    rho : float (kg/m^3)
        Air density.
    flags : ndarray of int64, shape (6,)
        1/0 for :data:`AERO_OPTION_KEYS`, then 1 if the hub-loss exponent is
        taken over the local radius (see :func:`pack_rotor`).
    """

    r: np.ndarray
    dr: np.ndarray
    chord: np.ndarray
    twist: np.ndarray
    airfoil_id: np.ndarray
    alpha_tab: np.ndarray
    cl_tab: np.ndarray
    cd_tab: np.ndarray
    n_alpha: np.ndarray
    n_blades: int
    hub_radius: float
    tip_radius: float
    cos_cone: np.ndarray
    rho: float
    flags: np.ndarray


class BemSolution(NamedTuple):
    """Result of :func:`solve_bem` (arrays of the broadcast input shape ``S``).

    ``thrust`` (N) and ``torque`` (N m) of the whole rotor, ``converged`` (bool,
    all elements). The element arrays (shape ``S + (n_elements,)``) are None
    unless requested: ``fn``, ``ft`` (N/m, one blade, axial and driving
    direction), ``a``, ``ap`` (-), ``phi``, ``alpha`` (rad),
    ``element_converged`` (bool).
    """

    thrust: np.ndarray
    torque: np.ndarray
    converged: np.ndarray
    fn: np.ndarray | None = None
    ft: np.ndarray | None = None
    a: np.ndarray | None = None
    ap: np.ndarray | None = None
    phi: np.ndarray | None = None
    alpha: np.ndarray | None = None
    element_converged: np.ndarray | None = None


def _turbine(turbine: Any) -> Turbine:
    if isinstance(turbine, Turbine):
        return turbine
    if isinstance(turbine, str) or hasattr(turbine, "__fspath__"):
        return load_turbine(turbine)
    raise InputDataError(f"turbine must be a Turbine, a built-in name or a path, got {turbine!r}")


def aero_flags(turbine: Turbine) -> np.ndarray:
    """The kernel's option flags from ``turbine.aero_options`` (missing key -> on).

    Returns
    -------
    ndarray of int64, shape (5,)
        1/0 in the order of :data:`AERO_OPTION_KEYS`.

    Raises
    ------
    ConfigurationError
        An unknown key (typo) or a value that is not a bool.
    """
    opts = dict(turbine.aero_options)
    known = AERO_OPTION_KEYS + POLAR_OPTION_KEYS
    unknown = sorted(set(opts) - set(known))
    if unknown:
        raise ConfigurationError(
            f"turbine {turbine.name!r}: unknown aero_options key(s) {unknown}; "
            f"known: {list(known)}"
        )
    for key in POLAR_OPTION_KEYS:
        if key in opts and not isinstance(opts[key], bool | np.bool_):
            raise ConfigurationError(
                f"turbine {turbine.name!r}: aero_options[{key!r}] must be true/false, "
                f"got {opts[key]!r}"
            )
    out = np.ones(len(AERO_OPTION_KEYS), dtype=np.int64)
    for i, key in enumerate(AERO_OPTION_KEYS):
        v = opts.get(key, True)
        if not isinstance(v, bool | np.bool_):
            raise ConfigurationError(
                f"turbine {turbine.name!r}: aero_options[{key!r}] must be true/false, got {v!r}"
            )
        out[i] = int(bool(v))
    return out


def effective_airfoils(turbine: Turbine) -> tuple:
    """The polars the BEM uses: the static tables, or for airfoils with unsteady-model
    constants and ``aero_options["unsteady_steady_state"]`` on (the default), the
    steady state of AeroDyn's Beddoes-Leishman UA (:func:`~towerwind.aero.polars.ua_steady_polar`).
    """
    from towerwind.aero.polars import ua_steady_polar

    aero_flags(turbine)  # validates the options
    if not _ua_polars_on(turbine):
        return tuple(turbine.rotor.airfoils)
    return tuple(ua_steady_polar(af) for af in turbine.rotor.airfoils)


def _ua_polars_on(turbine: Turbine) -> bool:
    return bool(turbine.aero_options.get("unsteady_steady_state", True))


def quadrature_weights(turbine: Turbine, quadrature: str = "elements") -> np.ndarray:
    """Radial integration weights (m) per element: ``integral f dr ~ sum_j w_j f_j``.

    Parameters
    ----------
    turbine : Turbine
    quadrature : {"elements", "trapezoid"}
        ``"elements"``: ``w = rotor.element_length`` (each element carries its
        centre load over its length; the thesis's 15-element blade, and exactly
        the trapezoidal rule for node-based OpenFAST rotors whose element
        lengths come from the midpoints, closed at hub and tip).
        ``"trapezoid"``: trapezoidal rule over the stations closed with zero
        load at ``hub_radius`` and ``tip_radius`` (CCBlade's convention).

    Returns
    -------
    ndarray (m), shape (n_elements,)

    Raises
    ------
    ConfigurationError
        Unknown ``quadrature``.
    """
    rot = turbine.rotor
    if quadrature == "elements":
        return np.asarray(rot.element_length, dtype=np.float64).copy()
    if quadrature == "trapezoid":
        x = np.concatenate([[rot.hub_radius], rot.radius, [rot.tip_radius]])
        return 0.5 * (x[2:] - x[:-2])
    raise ConfigurationError(f"quadrature must be 'elements' or 'trapezoid', got {quadrature!r}")


def pack_rotor(turbine: Turbine | str, *, air_density: float | None = None,
               quadrature: str = "elements",
               hub_loss_denominator: str = "hub_radius") -> PackedRotor:
    """Pack a turbine's rotor into numba-ready arrays (SI, radians).

    Parameters
    ----------
    turbine : Turbine or str
        Turbine, built-in name or file path (see :func:`towerwind.turbine.load_turbine`).
    air_density : float (kg/m^3), optional
        Overrides ``turbine.air_density``.
    quadrature : {"elements", "trapezoid"}, optional
        Radial integration rule stored in ``dr`` (see :func:`quadrature_weights`).
    hub_loss_denominator : {"hub_radius", "local_radius"}, optional
        Hub-loss exponent ``B (r - R_hub) / (2 X sin phi)`` with X = R_hub (Ning
        2014, AeroDyn, CCBlade; default) or X = r (the thesis's eq 2.27, whose
        hub loss reaches far out along the blade).

    Raises
    ------
    ConfigurationError
        Bad ``quadrature``, ``hub_loss_denominator`` or ``turbine.aero_options``.

    Returns
    -------
    PackedRotor

    Examples
    --------
    >>> from towerwind.aero import pack_rotor
    >>> p = pack_rotor("windpact-1.5mw")
    >>> p.r.size, p.n_blades, round(p.tip_radius, 3)
    (15, 3, 35.0)
    """
    t = _turbine(turbine)
    rho = optional_density(air_density, t.air_density)
    rot = t.rotor
    cone = rot.local_cone_rad()
    # a curved element is longer than its step along the pitch axis
    arc = np.sqrt(1.0 + np.tan(cone - np.radians(rot.precone_deg)) ** 2)
    airfoils = effective_airfoils(t)
    n_max = max(af.alpha_deg.size for af in airfoils)
    n_af = len(airfoils)
    alpha_tab = np.empty((n_af, n_max))
    cl_tab = np.empty((n_af, n_max))
    cd_tab = np.empty((n_af, n_max))
    n_alpha = np.empty(n_af, dtype=np.int64)
    for i, af in enumerate(airfoils):
        n = af.alpha_deg.size
        n_alpha[i] = n
        alpha_tab[i, :n] = np.radians(af.alpha_deg)
        alpha_tab[i, n:] = alpha_tab[i, n - 1]
        cl_tab[i, :n] = af.cl
        cl_tab[i, n:] = af.cl[-1]
        cd_tab[i, :n] = af.cd
        cd_tab[i, n:] = af.cd[-1]
    # Fresh writeable C arrays: read-only arrays would be a different numba type
    # (a second compilation, and a type mismatch in callers' own kernels).
    def f64(x):
        return np.array(x, dtype=np.float64, order="C", copy=True)

    return PackedRotor(
        r=f64(rot.projected_radius()),
        dr=f64(quadrature_weights(t, quadrature) * arc),
        chord=f64(rot.chord),
        twist=f64(np.radians(rot.twist_deg)),
        airfoil_id=np.array(rot.airfoil_id, dtype=np.int64, order="C", copy=True),
        alpha_tab=alpha_tab,
        cl_tab=cl_tab,
        cd_tab=cd_tab,
        n_alpha=n_alpha,
        n_blades=int(rot.n_blades),
        hub_radius=float(rot.projected_radius([rot.hub_radius])[0]),
        tip_radius=float(rot.projected_radius([rot.tip_radius])[0]),
        cos_cone=f64(np.cos(cone)),
        rho=rho,
        flags=_flags_with_hub_form(aero_flags(t), hub_loss_denominator),
    )


def _flags_with_hub_form(flags: np.ndarray, hub_loss_denominator: str) -> np.ndarray:
    if hub_loss_denominator not in ("hub_radius", "local_radius"):
        raise ConfigurationError("hub_loss_denominator must be 'hub_radius' or 'local_radius', "
                                 f"got {hub_loss_denominator!r}")
    return np.append(flags, np.int64(hub_loss_denominator == "local_radius"))


def solve_bem(packed: PackedRotor, axial_wind_speed: Any, rotor_speed: Any, pitch: Any, *,
              store_elements: bool = False, parallel: bool | None = None) -> BemSolution:
    """Steady BEM rotor loads on plain arrays (SI, radians; no unit conversion).

    Uniform inflow ``axial_wind_speed`` along the shaft, blade element ``j``
    sees ``vx = axial_wind_speed`` and ``vt = rotor_speed * r_j``.

    Parameters
    ----------
    packed : PackedRotor
        From :func:`pack_rotor` (air density included).
    axial_wind_speed : array_like (m/s)
        Wind speed component along the shaft (downwind positive).
    rotor_speed : array_like (rad/s)
    pitch : array_like (rad)
        Collective blade pitch, positive towards feather.
    store_elements : bool, optional
        Also return the per-element solution.
    parallel : bool, optional
        Force the threaded (True) or serial (False) kernel; default: threaded
        from 64 points on.

    Returns
    -------
    BemSolution
        Arrays of the broadcast shape of the three inputs.

    Notes
    -----
    No validation beyond broadcasting: the public :func:`rotor_loads` checks
    its inputs.
    """
    vx, om, pt = np.broadcast_arrays(np.asarray(axial_wind_speed, dtype=np.float64),
                                     np.asarray(rotor_speed, dtype=np.float64),
                                     np.asarray(pitch, dtype=np.float64))
    shape = vx.shape
    vx = np.ascontiguousarray(vx.ravel())
    om = np.ascontiguousarray(om.ravel())
    pt = np.ascontiguousarray(pt.ravel())
    n = vx.size
    ne = packed.r.size
    rho = np.full(n, packed.rho)
    thrust = np.empty(n)
    torque = np.empty(n)
    conv = np.empty(n, dtype=np.bool_)
    el = K.empty_element_outputs(n, ne, store_elements)
    use_par = (n >= _PARALLEL_MIN_POINTS) if parallel is None else bool(parallel)
    kern = K.rotor_loads_kernel_parallel if use_par else K.rotor_loads_kernel
    kern(packed.r, packed.dr, packed.chord, packed.twist, packed.airfoil_id,
         packed.alpha_tab, packed.cl_tab, packed.cd_tab, packed.n_alpha, packed.n_blades,
         packed.hub_radius, packed.tip_radius, packed.cos_cone, packed.flags,
         vx, om, pt, rho, thrust, torque, conv, *el, store_elements)
    if not store_elements:
        return BemSolution(thrust.reshape(shape), torque.reshape(shape), conv.reshape(shape))
    es = (*shape, ne)
    return BemSolution(thrust.reshape(shape), torque.reshape(shape), conv.reshape(shape),
                       *(x.reshape(es) for x in el))


# ----------------------------------------------------------------------------- xarray layer


def _broadcast_named(values: dict[str, Any], units: dict[str, str],
                     minima: dict[str, tuple[float | None, bool]]):
    """Validate and broadcast named inputs; returns (arrays, dims, coords).

    DataArray inputs are broadcast by dimension name (their coordinates kept);
    otherwise NumPy broadcasting, dims ``point`` (1-D) or ``point_0..`` (n-D).
    """
    if any(isinstance(v, xr.DataArray) for v in values.values()):
        das = {}
        for k, v in values.items():
            if isinstance(v, xr.DataArray):
                da = v
            else:
                a = np.asarray(v)
                if a.ndim != 0:
                    raise InputDataError(
                        f"{k} is a {a.ndim}-D array while another input is an xarray.DataArray; "
                        "pass all array inputs as DataArrays (or none)"
                    )
                da = xr.DataArray(a)
            mn, strict = minima[k]
            as_float_array(da.values, k, minimum=mn, strictly=strict, unit=units[k])
            das[k] = da
        bc = xr.broadcast(*das.values())
        dims = bc[0].dims
        coords = {c: v for da in bc for c, v in da.coords.items()}
        arrays = {k: np.asarray(da.transpose(*dims).values, dtype=np.float64)
                  for k, da in zip(das, bc, strict=True)}
        return arrays, dims, coords
    arrays = {}
    for k, v in values.items():
        mn, strict = minima[k]
        arrays[k] = as_float_array(v, k, minimum=mn, strictly=strict, unit=units[k])
    try:
        bcast = np.broadcast_arrays(*arrays.values())
    except ValueError as exc:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in arrays.items())
        raise InputDataError(f"inputs do not broadcast: {shapes}") from exc
    arrays = {k: np.asarray(a, dtype=np.float64) for k, a in zip(arrays, bcast, strict=True)}
    nd = bcast[0].ndim
    dims = () if nd == 0 else (("point",) if nd == 1 else tuple(f"point_{i}" for i in range(nd)))
    return arrays, dims, {}


def _settings_attrs(t: Turbine, packed: PackedRotor, include_shaft_tilt: bool) -> dict[str, Any]:
    # netCDF attributes cannot be bool: store 0/1.
    attrs: dict[str, Any] = {
        "turbine": t.name,
        "air_density": packed.rho,
        "tip_radius": t.rotor.tip_radius,
        "reference_area": t.rotor.swept_area,
        "n_elements": int(packed.r.size),
        "precone_deg": t.rotor.precone_deg,
        "include_shaft_tilt": int(include_shaft_tilt),
        "shaft_tilt_deg": t.rotor.shaft_tilt_deg,
        "method": "steady BEM; Ning (2014) residual in phi, bracketed Brent; Buhl high-induction",
    }
    for key, f in zip(AERO_OPTION_KEYS, packed.flags[:len(AERO_OPTION_KEYS)], strict=True):
        attrs[key] = int(f)
    attrs["hub_loss_denominator"] = "local_radius" if packed.flags[5] else "hub_radius"
    attrs["polars"] = polar_description(t)
    return attrs


def polar_description(turbine: Turbine) -> str:
    """Which polars the BEM uses for ``turbine``: ``"static tables"``, or
    ``"static tables; UA steady state for <airfoils>"`` (docs/aero.md, "Airfoil polars").
    Stored with calibrations, whose BEM scales hold only for the polars they were made with.
    """
    ua = [af.name for af in turbine.rotor.airfoils if af.unsteady is not None]
    if ua and _ua_polars_on(turbine):
        return "static tables; UA steady state for " + ", ".join(ua)
    return "static tables"


def rotor_loads(turbine: Turbine | str, wind_speed: Any, rotor_speed_rpm: Any, pitch_deg: Any,
                *, air_density: float | None = None, include_shaft_tilt: bool = False,
                quadrature: str = "elements", per_element: bool = False) -> xr.Dataset:
    """Steady BEM thrust, torque, power and coefficients of a rotor.

    Parameters
    ----------
    turbine : Turbine or str
        Turbine, built-in name (``"windpact-1.5mw"``, ``"nrel-5mw"``) or file.
    wind_speed : array_like or xarray.DataArray (m/s)
        Uniform free-stream wind speed, > 0.
    rotor_speed_rpm : array_like or xarray.DataArray (rpm)
        Rotor (low-speed shaft) speed, >= 0 (0: parked).
    pitch_deg : array_like or xarray.DataArray (deg)
        Collective pitch, positive towards feather.
    air_density : float (kg/m^3), optional
        Overrides ``turbine.air_density``.
    include_shaft_tilt : bool, optional
        If True the wind is horizontal and only its component normal to the
        tilted rotor, ``wind_speed * cos(shaft_tilt)``, drives the BEM (the
        in-plane component and skewed-wake effects are neglected). Default
        False: the wind blows along the shaft. Coefficients are always
        normalised with ``wind_speed``.
    quadrature : {"elements", "trapezoid"}, optional
        Radial integration of the element loads: ``sum_j f_j dr_j`` over the
        element lengths (default) or CCBlade's trapezoidal rule closed with zero
        load at hub and tip (see :func:`quadrature_weights`).
    per_element : bool, optional
        Also return the element solution on an extra ``element`` dimension.

    Returns
    -------
    xarray.Dataset
        On the broadcast shape of the inputs: NumPy broadcasting gives no
        dimension for scalars, ``point`` for 1-D and ``point_0, point_1, ...``
        for n-D inputs; DataArray inputs keep their dimensions and coordinates.
        Variables: ``thrust`` (N), ``torque`` (N m), ``power`` (W, torque times
        rotor speed), ``CT``, ``CP``, ``CQ`` (-, reference area pi R^2 with R the
        tip radius, ``CQ = Q / (0.5 rho pi R^3 U^2)``), ``tsr`` (-, Omega R / U),
        ``converged`` (bool: every element converged), and the inputs
        ``wind_speed`` (m/s), ``rotor_speed`` (rpm), ``pitch`` (deg). With
        ``per_element``: ``fn``, ``ft`` (N/m, one blade, along the shaft and in
        the direction of rotation), ``a``, ``ap`` (-), ``phi``, ``alpha`` (deg),
        ``element_converged`` (bool) and coordinate ``radius`` (m, along the blade).

    Raises
    ------
    InputDataError
        Non-finite or negative inputs, or a pitch outside +-95 deg
        (:data:`~towerwind.aero._validation.PITCH_LIMIT_DEG`; the message names the
        argument).
    ConfigurationError
        Invalid ``turbine.aero_options``.

    Notes
    -----
    A converged point is not necessarily a physical one (e.g. a rotor speed far
    beyond its design): see :func:`towerwind.aero.operating_point_warnings`.

    Examples
    --------
    >>> from towerwind.aero import rotor_loads
    >>> ds = rotor_loads("windpact-1.5mw", 18.0, 20.46, 10.0)
    >>> bool(ds.converged), round(float(ds.CT), 2)
    (True, 0.34)
    """
    t = _turbine(turbine)
    packed = pack_rotor(t, air_density=air_density, quadrature=quadrature)
    arrays, dims, coords = _broadcast_named(
        {"wind_speed": wind_speed, "rotor_speed_rpm": rotor_speed_rpm, "pitch_deg": pitch_deg},
        {"wind_speed": "m/s", "rotor_speed_rpm": "rpm", "pitch_deg": "deg"},
        {"wind_speed": (0.0, True), "rotor_speed_rpm": (0.0, False), "pitch_deg": (None, False)},
    )
    check_pitch_range(arrays["pitch_deg"])
    u = arrays["wind_speed"]
    omega = arrays["rotor_speed_rpm"] * (np.pi / 30.0)
    pitch = np.radians(arrays["pitch_deg"])
    vx = u * np.cos(np.radians(t.rotor.shaft_tilt_deg)) if include_shaft_tilt else u
    sol = solve_bem(packed, vx, omega, pitch, store_elements=per_element)
    ds = _loads_dataset(t, packed, sol, u, omega, arrays["rotor_speed_rpm"],
                        arrays["pitch_deg"], dims, coords, include_shaft_tilt)
    ds.attrs["quadrature"] = quadrature
    return ds


def _loads_dataset(t, packed, sol, u, omega, rpm, pitch_deg, dims, coords,
                   include_shaft_tilt) -> xr.Dataset:
    R = t.rotor.tip_radius
    area = np.pi * R * R
    qa = 0.5 * packed.rho * area * u * u
    power = sol.torque * omega
    data = {
        "thrust": (sol.thrust, "N", "aerodynamic rotor thrust along the shaft"),
        "torque": (sol.torque, "N m", "aerodynamic rotor torque"),
        "power": (power, "W", "aerodynamic rotor power"),
        "CT": (sol.thrust / qa, "-", "thrust coefficient T / (0.5 rho pi R^2 U^2)"),
        "CP": (power / (qa * u), "-", "power coefficient P / (0.5 rho pi R^2 U^3)"),
        "CQ": (sol.torque / (qa * R), "-", "torque coefficient Q / (0.5 rho pi R^3 U^2)"),
        "tsr": (omega * R / u, "-", "tip-speed ratio Omega R / U"),
        "converged": (sol.converged, "", "all blade elements converged"),
        "wind_speed": (u, "m/s", "free-stream wind speed"),
        "rotor_speed": (rpm, "rpm", "rotor speed"),
        "pitch": (pitch_deg, "deg", "collective blade pitch"),
    }
    # (dims, values, attrs) tuples build Variables directly: no alignment pass,
    # ~5x cheaper than DataArrays for a single operating point.
    ds = xr.Dataset(
        {k: (dims, np.asarray(v), {"units": un, "long_name": ln})
         for k, (v, un, ln) in data.items()},
        coords=coords or None,
        attrs=_settings_attrs(t, packed, include_shaft_tilt),
    )
    if sol.fn is not None:
        edims = (*dims, "element")
        el = {
            "fn": (sol.fn, "N/m", "axial force per unit blade length, one blade"),
            "ft": (sol.ft, "N/m", "driving (tangential) force per unit blade length, one blade"),
            "a": (sol.a, "-", "axial induction factor"),
            "ap": (sol.ap, "-", "tangential induction factor"),
            "phi": (np.degrees(sol.phi), "deg", "inflow angle"),
            "alpha": (np.degrees(sol.alpha), "deg", "angle of attack"),
            "element_converged": (sol.element_converged, "", "element converged"),
        }
        ds = ds.assign({k: (edims, v, {"units": un, "long_name": ln})
                        for k, (v, un, ln) in el.items()})
        ds = ds.assign_coords(radius=("element", np.asarray(t.rotor.radius),
                                      {"units": "m", "long_name": "element radius along blade"}))
    return ds


def element_loads(turbine: Turbine | str, vx: Any, vt: Any, pitch_deg: Any, *,
                  air_density: float | None = None) -> xr.Dataset:
    """Loads on the elements of one blade for given relative inflow velocities.

    The Python face of the simulator kernel
    :func:`towerwind.aero._kernels.element_loads` (same conventions).

    Parameters
    ----------
    turbine : Turbine or str
    vx : array_like (m/s)
        Inflow normal to the rotor plane relative to the moving element,
        downwind positive; any sign.
    vt : array_like (m/s)
        In-plane inflow relative to the element, positive opposite to the blade
        motion (``Omega r`` plus in-plane wind); any sign.
    pitch_deg : array_like (deg)
    air_density : float (kg/m^3), optional

    The three inputs broadcast against shape ``(..., n_elements)``: a scalar
    applies to every element, an array whose last axis has n_elements entries
    gives per-element values (e.g. ``vt = omega * radius``).

    Returns
    -------
    xarray.Dataset
        Dims ``point_0.. , element`` (just ``element`` for scalar inputs):
        ``fn``, ``ft`` (N/m), ``a``, ``ap`` (-), ``phi``, ``alpha`` (deg),
        ``converged`` (bool); coordinate ``radius`` (m, along the blade).

    Raises
    ------
    InputDataError
        Non-finite inputs, a pitch outside +-95 deg, or inputs that do not broadcast
        to (..., n_elements).
    """
    t = _turbine(turbine)
    packed = pack_rotor(t, air_density=air_density)
    ne = packed.r.size
    vals = {"vx": as_float_array(vx, "vx", unit="m/s"), "vt": as_float_array(vt, "vt", unit="m/s"),
            "pitch_deg": check_pitch_range(as_float_array(pitch_deg, "pitch_deg", unit="deg"))}
    try:
        shape = np.broadcast_shapes(*(a.shape for a in vals.values()), (ne,))
    except ValueError as exc:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in vals.items())
        raise InputDataError(f"vx, vt, pitch_deg must broadcast to (..., {ne}) (one value per "
                             f"element or a scalar); got {shapes}") from exc
    if shape[-1] != ne:
        raise InputDataError(f"the last axis of vx/vt/pitch_deg must have {ne} entries "
                             f"(elements), got shape {shape}")
    b = {k: np.ascontiguousarray(np.broadcast_to(a, shape).ravel()) for k, a in vals.items()}
    idx = np.ascontiguousarray(np.broadcast_to(np.arange(ne, dtype=np.int64), shape).ravel())
    n = idx.size
    out = [np.empty(n) for _ in range(6)] + [np.empty(n, dtype=np.bool_)]
    K.element_loads_many(*packed, b["vx"], b["vt"], np.radians(b["pitch_deg"]), idx, *out)
    fn, ft, a, ap, phi, alpha, conv = (x.reshape(shape) for x in out)
    dims = (*(f"point_{i}" for i in range(len(shape) - 1)), "element")
    spec = {"fn": (fn, "N/m"), "ft": (ft, "N/m"), "a": (a, "-"), "ap": (ap, "-"),
            "phi": (np.degrees(phi), "deg"), "alpha": (np.degrees(alpha), "deg"),
            "converged": (conv, "")}
    ds = xr.Dataset({k: (dims, v, {"units": u}) for k, (v, u) in spec.items()},
                    attrs=_settings_attrs(t, packed, False))
    return ds.assign_coords(radius=("element", np.asarray(t.rotor.radius), {"units": "m"}))


def _coefficient(turbine, tsr, pitch_deg, air_density, wind_speed, quadrature,
                 name) -> xr.DataArray:
    t = _turbine(turbine)
    u = _default_wind_speed(t, wind_speed)
    tsr_a = tsr if isinstance(tsr, xr.DataArray) else as_float_array(tsr, "tsr", minimum=0.0)
    if isinstance(tsr_a, xr.DataArray):
        as_float_array(tsr_a.values, "tsr", minimum=0.0)
    rpm = tsr_a * (u / t.rotor.tip_radius) * (30.0 / np.pi)
    ds = rotor_loads(t, u, rpm, pitch_deg, air_density=air_density, quadrature=quadrature)
    if not bool(np.all(ds.converged.values)):
        bad = int(np.count_nonzero(~ds.converged.values))
        raise ConvergenceError(f"{name}: BEM did not converge at {bad} of "
                               f"{ds.converged.size} points (use rotor_loads to see which)")
    out = ds[name].drop_vars([c for c in ds[name].coords if c not in ds[name].dims])
    return out.assign_attrs(turbine=t.name, wind_speed=u)


def _default_wind_speed(t: Turbine, wind_speed: Any) -> float:
    if wind_speed is None:
        return float(t.controller.rated_wind_speed)
    a = as_float_array(wind_speed, "wind_speed", minimum=0.0, strictly=True, unit="m/s")
    if a.ndim != 0:
        raise InputDataError(f"wind_speed must be a scalar here, got shape {a.shape}")
    return float(a)


def thrust_coefficient(turbine: Turbine | str, tsr: Any, pitch_deg: Any, *,
                       air_density: float | None = None, wind_speed: float | None = None,
                       quadrature: str = "elements") -> xr.DataArray:
    """Steady BEM thrust coefficient C_T(lambda, beta).

    Parameters
    ----------
    turbine : Turbine or str
    tsr : array_like (-)
        Tip-speed ratio Omega R / U, >= 0.
    pitch_deg : array_like (deg)
        Broadcast against ``tsr`` (NumPy rules, as in :func:`rotor_loads`).
    air_density : float (kg/m^3), optional
    wind_speed : float (m/s), optional
        Wind speed at which the coefficient is evaluated (default: the
        turbine's rated wind speed). Without Reynolds or Mach effects the
        coefficients do not depend on it.
    quadrature : {"elements", "trapezoid"}, optional
        Radial integration rule (see :func:`quadrature_weights`).

    Returns
    -------
    xarray.DataArray (-)

    Raises
    ------
    ConvergenceError
        If any element did not converge (use :func:`rotor_loads` for the flags).

    Examples
    --------
    >>> from towerwind.aero import thrust_coefficient
    >>> float(thrust_coefficient("windpact-1.5mw", 7.0, 0.0)) > 0.7
    True
    """
    return _coefficient(turbine, tsr, pitch_deg, air_density, wind_speed, quadrature, "CT")


def power_coefficient(turbine: Turbine | str, tsr: Any, pitch_deg: Any, *,
                      air_density: float | None = None, wind_speed: float | None = None,
                      quadrature: str = "elements") -> xr.DataArray:
    """Steady BEM power coefficient C_P(lambda, beta); see :func:`thrust_coefficient`.

    Returns
    -------
    xarray.DataArray (-)

    Raises
    ------
    ConvergenceError
        If any element did not converge.
    """
    return _coefficient(turbine, tsr, pitch_deg, air_density, wind_speed, quadrature, "CP")


def torque_coefficient(turbine: Turbine | str, tsr: Any, pitch_deg: Any, *,
                       air_density: float | None = None, wind_speed: float | None = None,
                       quadrature: str = "elements") -> xr.DataArray:
    """Steady BEM torque coefficient C_Q = C_P / lambda; see :func:`thrust_coefficient`.

    Returns
    -------
    xarray.DataArray (-)

    Raises
    ------
    ConvergenceError
        If any element did not converge.
    """
    return _coefficient(turbine, tsr, pitch_deg, air_density, wind_speed, quadrature, "CQ")
