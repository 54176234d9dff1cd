"""Reduced-order structural model: tower bending modes, drivetrain and blade flap.

The structure is linearised about the undeflected turbine (small deflections), with
the rotor azimuth as the one large motion. Generalised coordinates, in this order:

- ``fa1``, ``fa2``: tower fore-aft modes (m, modal amplitudes; the shapes are 1 at the top),
- ``ss1`` (``ss2``): tower side-side modes (m),
- ``rotor``: rotor azimuth (rad); ``generator``: generator azimuth referred to the
  low-speed shaft (rad), present when the drivetrain is torsionally flexible,
- ``flap1..3``: first flapwise mode of each blade (m, tip deflection out of plane).

Assumed modes (Rayleigh–Ritz) as in ElastoDyn: the tower shapes are the ElastoDyn
polynomials of the turbine (``turbine.tower.fa_mode_shapes``) or, when the description
has none, the modes of a finite-element model of the tower carrying the nacelle and
rotor as a rigid top body (what BModes is used for when ElastoDyn decks are made).
The nacelle, hub and blades enter the tower's mass matrix as rigid bodies on the
deflected, rotating tower top, gravity softens the tower (axial shortening of the
bent tower under the weight above it and the overturning of the top mass), and the
structural damping follows ElastoDyn: ``C = K diag(2 zeta / omega_iso)`` with
``omega_iso`` the frequency of each shape on the *isolated* tower (no top mass, no
gravity), so the damping ratio of the coupled 1st mode is much smaller than the input.

``StructuralModel.M`` holds the azimuth-independent part of the mass matrix (tower, top
bodies, drivetrain, collective flap against the tower-top translation and tilt); the
cyclic coupling of each blade's flap with the tower-top tilt (``cos psi_k``) is added at
the current azimuth by :func:`mass_matrix` and by the simulator's kernel, which also
adds the Coriolis and centrifugal terms of that coupling in the rotating rotor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from towerwind.exceptions import ConfigurationError
from towerwind.turbine.model import Turbine

__all__ = [
    "GRAVITY",
    "StructuralModel",
    "beam_modes",
    "build_structure",
    "mass_matrix",
    "modal_analysis",
    "tower_mode_shapes",
]

GRAVITY = 9.80665
"""Gravitational acceleration (m/s^2), OpenFAST's default."""

_N_GRID = 201
_N_FE = 60


# --------------------------------------------------------------------------- beams (FE)
def _hermite(xi: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite shape functions and their first/second derivatives in x."""
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, h * (-(xi**2) + xi**3)])
    d1 = np.stack([(-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2,
                   (6 * xi - 6 * xi**2) / h, -2 * xi + 3 * xi**2])
    d2 = np.stack([(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h,
                   (6 - 12 * xi) / h**2, (-2 + 6 * xi) / h])
    return n, d1, d2


def _beam_matrices(length: float, frac: np.ndarray, mass_density: np.ndarray,
                   stiffness: np.ndarray, axial_force, n_el: int):
    """Clamped-free Euler–Bernoulli beam: global M, K (+ geometric K) without the root DOFs.

    ``axial_force(x)`` is the tension (N, negative in compression) at position x (m).
    Properties are taken at element midpoints (linear interpolation of the tables).
    """
    nodes = np.linspace(0.0, length, n_el + 1)
    h = length / n_el
    ndof = 2 * (n_el + 1)
    M = np.zeros((ndof, ndof))
    K = np.zeros((ndof, ndof))
    ke0 = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                    [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h**2, -6 * h, 4 * h**2]]) / h**3
    me0 = np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                    [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h**2, -22 * h, 4 * h**2]]) * h / 420
    kg0 = np.array([[36, 3 * h, -36, 3 * h], [3 * h, 4 * h**2, -3 * h, -(h**2)],
                    [-36, -3 * h, 36, -3 * h], [3 * h, -(h**2), -3 * h, 4 * h**2]]) / (30 * h)
    mid = 0.5 * (nodes[1:] + nodes[:-1])
    mu = np.interp(mid / length, frac, mass_density)
    ei = np.interp(mid / length, frac, stiffness)
    for e in range(n_el):
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += ei[e] * ke0 + axial_force(mid[e]) * kg0
        M[sl, sl] += mu[e] * me0
    return nodes, M[2:, 2:], K[2:, 2:]


def beam_modes(length: float, frac, mass_density, stiffness, *, n_modes: int = 2,
               top_body: np.ndarray | None = None, top_stiffness: np.ndarray | None = None,
               axial_force=None, n_el: int = _N_FE, grid: np.ndarray | None = None):
    """Bending modes of a clamped-free beam with an optional rigid body at the free end.

    Parameters
    ----------
    length : float (m)
        Flexible length.
    frac, mass_density, stiffness : array_like
        Station positions as fractions of ``length`` (0 root .. 1 tip), mass per length
        (kg/m) and bending stiffness EI (N m^2) at the stations.
    n_modes : int
        Number of modes returned.
    top_body : ndarray of shape (2, 2), optional
        Mass matrix (kg, kg m, kg m^2) of a rigid body on the (deflection, slope) of the
        free end.
    top_stiffness : ndarray of shape (2, 2), optional
        Stiffness (N/m, N, N m) added on the free end (e.g. the overturning of a weight
        above it, negative).
    axial_force : callable, optional
        Tension (N) as a function of the position x (m); negative in compression.
    n_el : int
        Number of finite elements.
    grid : ndarray (m), optional
        Positions at which the shapes are returned (default ``_N_GRID`` points).

    Returns
    -------
    freq_hz : ndarray of shape (n_modes,) (Hz)
    grid : ndarray (m)
    shapes : ndarray of shape (3, n_modes, n_grid)
        Value, first and second derivative of each mode on ``grid``, normalised to a
        tip deflection of 1.
    """
    if axial_force is None:
        def axial_force(x):
            return 0.0
    nodes, M, K = _beam_matrices(length, np.asarray(frac, float), np.asarray(mass_density, float),
                                 np.asarray(stiffness, float), axial_force, n_el)
    if top_body is not None:
        M[-2:, -2:] += top_body
    if top_stiffness is not None:
        K[-2:, -2:] += top_stiffness
    w2, vec = scipy.linalg.eigh(K, M)
    order = np.argsort(w2)[:n_modes]
    w2, vec = w2[order], vec[:, order]
    if np.any(w2 <= 0):
        raise ConfigurationError(
            f"beam of length {length:g} m is unstable under its axial load (buckles); "
            "check the mass and stiffness tables")
    full = np.zeros((2 * (n_el + 1), n_modes))
    full[2:] = vec
    full /= full[-2]
    if grid is None:
        grid = np.linspace(0.0, length, _N_GRID)
    h = length / n_el
    e = np.minimum((grid / h).astype(int), n_el - 1)
    xi = grid / h - e
    n, d1, d2 = _hermite(xi, h)
    shapes = np.zeros((3, n_modes, grid.size))
    for k, basis in enumerate((n, d1, d2)):
        for j in range(4):
            shapes[k] += basis[j] * full[2 * e + j].T
    return np.sqrt(w2) / (2 * np.pi), grid, shapes


# --------------------------------------------------------------------------- geometry
def _shaft_frame(turbine: Turbine):
    tilt = np.radians(turbine.rotor.shaft_tilt_deg)
    xs = np.array([np.cos(tilt), 0.0, -np.sin(tilt)])  # downwind along the shaft
    zs = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    ys = np.array([0.0, 1.0, 0.0])
    return xs, ys, zs


def _apex(turbine: Turbine) -> np.ndarray:
    """Rotor apex relative to the tower top (m): Twr2Shft up, overhang upwind along the shaft."""
    xs, _, _ = _shaft_frame(turbine)
    return np.array([0.0, 0.0, turbine.nacelle.tower_to_shaft]) - turbine.rotor.overhang * xs


def _blade_grid(turbine: Turbine, n: int = 81):
    """Blade span s (m from the root), radius r = hub_radius + s and interpolated properties."""
    bs = turbine.blade_structure
    rot = turbine.rotor
    L = rot.tip_radius - rot.hub_radius
    s = np.linspace(0.0, L, n)
    mu = np.interp(s / L, bs.span_fraction, bs.mass_density)
    ei = np.interp(s / L, bs.span_fraction, bs.flap_stiffness)
    return s, rot.hub_radius + s, mu, ei


def _blade_quadrature(turbine: Turbine):
    """Blade span (m from the root), radius from the apex (m) and masses (kg) of the points
    that integrate along the blade: the description's rule (ElastoDyn's element midpoints
    when ``integration_elements`` is set), so the masses match OpenFAST's."""
    bs = turbine.blade_structure
    rot = turbine.rotor
    L = rot.tip_radius - rot.hub_radius
    s, w = bs.quadrature(L)
    return s, rot.hub_radius + s, bs.mass_density_at(s, L) * w


def _trap(y: np.ndarray, x: np.ndarray) -> float:
    return float(np.trapezoid(y, x))


def _top_points(turbine: Turbine):
    """Point masses (kg) at positions (m, relative to the tower top) of the top assembly.

    Nacelle and yaw bearing, hub at the apex and each blade discretised along its
    (coned) axis at azimuths 0, 120, 240 deg with the blade's mass quadrature. For three
    or more equally spaced blades every quadratic inertia quantity of the rotor is
    independent of the azimuth.
    """
    xs, ys, zs = _shaft_frame(turbine)
    apex = _apex(turbine)
    nac = turbine.nacelle
    pts = [(nac.nacelle_mass, np.array([nac.nacelle_cm[0], 0.0, nac.nacelle_cm[1]])),
           (nac.yaw_bearing_mass, np.zeros(3)),
           (nac.hub_mass, apex.copy())]
    if turbine.blade_structure is not None:
        pc = np.radians(turbine.rotor.precone_deg)
        s, r, w = _blade_quadrature(turbine)
        nb = turbine.rotor.n_blades
        for k in range(nb):
            psi = 2 * np.pi * k / nb
            er = np.cos(psi) * zs - np.sin(psi) * ys
            eb = np.cos(pc) * er + np.sin(pc) * xs
            for j in range(s.size):
                pts.append((w[j], apex + r[j] * eb))
    m = np.array([p[0] for p in pts])
    pos = np.array([p[1] for p in pts])
    return m, pos


# --------------------------------------------------------------------------- tower shapes
@dataclass(frozen=True)
class _Shapes:
    z: np.ndarray          # height above the tower base (m)
    phi: np.ndarray        # (3, n_modes, n_grid): value, d/dz, d2/dz2
    source: str


def _poly_shapes(coef: np.ndarray, length: float, z: np.ndarray, n_modes: int) -> np.ndarray:
    x = z / length
    out = np.zeros((3, n_modes, z.size))
    for i in range(n_modes):
        for k, c in enumerate(coef[i], start=2):
            out[0, i] += c * x**k
            out[1, i] += c * k * x ** (k - 1) / length
            out[2, i] += c * k * (k - 1) * x ** (k - 2) / length**2
    return out


def _top_body_2x2(m: np.ndarray, pos: np.ndarray, axis: str, extra_inertia: float) -> np.ndarray:
    """Rigid-body mass matrix on (top deflection, top slope) for bending in x ('fa') or y ('ss').

    A unit slope rate moves a point at height z above the top by z along the bending
    direction and by the point's offset (x for fore-aft, y for side-side) vertically.
    """
    lever = pos[:, 2]
    other = pos[:, 0] if axis == "fa" else pos[:, 1]
    mt = np.array([[m.sum(), m @ lever], [m @ lever, m @ (lever**2 + other**2)]])
    mt[1, 1] += extra_inertia
    return mt


def tower_mode_shapes(turbine: Turbine, direction: str = "fa", n_modes: int = 2, *,
                      source: str = "auto", n_grid: int = _N_GRID) -> _Shapes:
    """Tower bending-mode shapes used as assumed modes.

    Parameters
    ----------
    turbine : Turbine
    direction : {"fa", "ss"}
        Fore-aft or side-side.
    n_modes : int
        1 or 2.
    source : {"auto", "polynomial", "fe"}
        ``"polynomial"``: the ElastoDyn coefficients of the description; ``"fe"``: modes
        of a finite-element model of the tower with the nacelle/rotor as a rigid top body
        and gravity; ``"auto"``: polynomials when the description has them.
    n_grid : int
        Number of heights at which the shapes are sampled.

    Returns
    -------
    _Shapes
        Heights (m above the tower base) and shapes (value, slope, curvature).
    """
    tw = turbine.tower
    L = tw.flexible_length
    z = np.linspace(0.0, L, n_grid)
    coef = tw.fa_mode_shapes if direction == "fa" else tw.ss_mode_shapes
    if source == "auto":
        source = "polynomial" if coef is not None else "fe"
    if source == "polynomial":
        if coef is None:
            raise ConfigurationError(
                f"turbine {turbine.name!r} has no tower {direction} mode-shape polynomials; "
                "use tower_shapes='fe'")
        return _Shapes(z, _poly_shapes(np.asarray(coef), L, z, n_modes), "elastodyn_polynomial")
    m, pos = _top_points(turbine)
    xs, _, _ = _shaft_frame(turbine)
    hub = turbine.nacelle.hub_inertia * (xs[0] ** 2 if direction == "ss" else 0.0)
    top = _top_body_2x2(m, pos, direction, hub)
    m_top = float(m.sum())
    mu_tab = tw.mass_density
    frac = tw.station_fraction
    zz = np.linspace(0.0, L, 401)
    mu_z = np.interp(zz / L, frac, mu_tab)
    above = np.concatenate([[0.0], np.cumsum(0.5 * (mu_z[1:] + mu_z[:-1]) * np.diff(zz))])
    above = above[-1] - above

    def axial(x):
        return -GRAVITY * (m_top + np.interp(x, zz, above))

    stiff = tw.fa_stiffness if direction == "fa" else tw.ss_stiffness
    overturn = np.array([[0.0, 0.0], [0.0, -GRAVITY * float(m @ pos[:, 2])]])
    _, _, shapes = beam_modes(L, frac, mu_tab, stiff, n_modes=n_modes, top_body=top,
                              top_stiffness=overturn, axial_force=axial, grid=z)
    return _Shapes(z, shapes, "finite_element")


# --------------------------------------------------------------------------- the model
@dataclass(frozen=True)
class StructuralModel:
    """Linear structural model ``M q'' + C q' + (K + Omega^2 K_cf) q = Q`` of a turbine.

    Built by :func:`build_structure`; all matrices SI. Attribute names ending in
    ``_idx`` hold positions in the coordinate vector (-1 when absent).

    Attributes
    ----------
    dof_names : tuple of str
    M, C, K, K_cf : ndarray (n, n)
        Mass, damping and stiffness; ``K_cf`` multiplies the squared rotor speed
        (centrifugal stiffening of the blade flap).
    fa_top, fa_slope : ndarray (n,)
        Tower-top fore-aft deflection (m) and rotation (rad, top tilting downwind) per
        unit coordinate (zero outside the fore-aft modes); ``ss_top``, ``ss_slope``
        likewise side-side (slope: top leaning towards +y).
    gravity_force : ndarray (n,)
        Constant generalised gravity force (N or N m) on the undeflected structure.
    """

    turbine_name: str
    dof_names: tuple[str, ...]
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    K_cf: np.ndarray
    fa_top: np.ndarray
    fa_slope: np.ndarray
    ss_top: np.ndarray
    ss_slope: np.ndarray
    gravity_force: np.ndarray
    fa_idx: np.ndarray
    ss_idx: np.ndarray
    rotor_idx: int
    generator_idx: int
    flap_idx: np.ndarray
    flexible_drivetrain: bool
    gearbox_ratio: float
    rotor_inertia: float
    generator_inertia_lss: float
    drivetrain_stiffness: float
    drivetrain_damping: float
    # tower geometry / outputs
    tower_height: float
    tower_z: np.ndarray
    tower_fa_shapes: np.ndarray
    tower_ss_shapes: np.ndarray
    tower_mass_density: np.ndarray
    tower_base_fa_ei: float
    tower_shape_source: str
    isolated_frequency_fa_hz: np.ndarray
    isolated_frequency_ss_hz: np.ndarray
    # top assembly
    apex: np.ndarray
    shaft_tilt: float
    precone: float
    rotor_mass: float
    top_mass: float
    top_mass_moment: np.ndarray
    # blade flap
    flap_shape_r: np.ndarray
    flap_shape: np.ndarray
    flap_frequency_hz: float
    flap_mass: float
    flap_s0: float
    flap_s1: float
    options: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        """Number of generalised coordinates."""
        return len(self.dof_names)


def build_structure(turbine: Turbine, *, tower_fa_modes: int = 2, tower_ss_modes: int = 1,
                    drivetrain: str = "flexible", blade_flap: bool = True,
                    tower_shapes: str = "auto") -> StructuralModel:
    """Build the reduced-order structural model of a turbine.

    Parameters
    ----------
    turbine : Turbine
    tower_fa_modes : {0, 1, 2}
        Tower fore-aft modes.
    tower_ss_modes : {0, 1, 2}
        Tower side-side modes.
    drivetrain : {"flexible", "rigid"}
        Torsionally flexible low-speed shaft (rotor and generator azimuths) or one rigid
        rotor+generator inertia. ``"flexible"`` falls back to rigid when the turbine has
        no torsional stiffness.
    blade_flap : bool
        First flapwise mode of each blade (needs ``turbine.blade_structure``).
    tower_shapes : {"auto", "polynomial", "fe"}
        Source of the tower assumed modes, see :func:`tower_mode_shapes`.

    Returns
    -------
    StructuralModel

    Raises
    ------
    ConfigurationError
        Invalid options (mode counts, drivetrain name, flap without blade structure).
    """
    for nm, v in (("tower_fa_modes", tower_fa_modes), ("tower_ss_modes", tower_ss_modes)):
        if v not in (0, 1, 2):
            raise ConfigurationError(f"{nm} must be 0, 1 or 2, got {v!r}")
    if drivetrain not in ("flexible", "rigid"):
        raise ConfigurationError(f"drivetrain must be 'flexible' or 'rigid', got {drivetrain!r}")
    if tower_shapes not in ("auto", "polynomial", "fe"):
        raise ConfigurationError(
            f"tower_shapes must be 'auto', 'polynomial' or 'fe', got {tower_shapes!r}")
    if blade_flap and turbine.blade_structure is None:
        raise ConfigurationError(
            f"blade_flap=True needs turbine.blade_structure, which {turbine.name!r} lacks; "
            "pass blade_flap=False")
    dtr = turbine.drivetrain
    flexible = drivetrain == "flexible" and dtr.torsional_stiffness > 0
    tw = turbine.tower
    L = tw.flexible_length
    xs, ys, zs = _shaft_frame(turbine)
    apex = _apex(turbine)
    tilt = np.radians(turbine.rotor.shaft_tilt_deg)
    pc = np.radians(turbine.rotor.precone_deg)

    names: list[str] = [f"fa{i + 1}" for i in range(tower_fa_modes)]
    names += [f"ss{i + 1}" for i in range(tower_ss_modes)]
    names.append("rotor")
    if flexible:
        names.append("generator")
    nb = turbine.rotor.n_blades
    if blade_flap:
        names += [f"flap{k + 1}" for k in range(nb)]
    n = len(names)
    idx = {nm: i for i, nm in enumerate(names)}
    fa_idx = np.array([idx[f"fa{i + 1}"] for i in range(tower_fa_modes)], dtype=np.int64)
    ss_idx = np.array([idx[f"ss{i + 1}"] for i in range(tower_ss_modes)], dtype=np.int64)
    ir = idx["rotor"]
    ig = idx.get("generator", -1)
    flap_idx = np.array([idx[f"flap{k + 1}"] for k in range(nb)] if blade_flap else [],
                        dtype=np.int64)

    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    Kcf = np.zeros((n, n))
    Qg = np.zeros(n)

    # velocity fields per unit coordinate rate: translation A and rotation W (about the top)
    A = np.zeros((n, 3))
    W = np.zeros((n, 3))
    fa_top = np.zeros(n)
    fa_slope = np.zeros(n)
    ss_top = np.zeros(n)
    ss_slope = np.zeros(n)

    m_pts, pos = _top_points(turbine)
    m_top = float(m_pts.sum())
    mu_tab = tw.mass_density
    z = np.linspace(0.0, L, _N_GRID)
    mu_z = np.interp(z / L, tw.station_fraction, mu_tab)
    seg = 0.5 * (mu_z[1:] + mu_z[:-1]) * np.diff(z)
    above = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
    axial = m_top + above  # mass carried at each height (kg)

    shapes_fa = np.zeros((3, 0, z.size))
    shapes_ss = np.zeros((3, 0, z.size))
    iso_fa = np.zeros(tower_fa_modes)
    iso_ss = np.zeros(tower_ss_modes)
    src = "none"
    for direction, nmod, ids in (("fa", tower_fa_modes, fa_idx), ("ss", tower_ss_modes, ss_idx)):
        if nmod == 0:
            continue
        sh = tower_mode_shapes(turbine, direction, nmod, source=tower_shapes, n_grid=z.size)
        src = sh.source
        phi = sh.phi
        ei = np.interp(z / L, tw.station_fraction,
                       tw.fa_stiffness if direction == "fa" else tw.ss_stiffness)
        zeta = tw.fa_damping_ratio if direction == "fa" else tw.ss_damping_ratio
        m_tw = np.array([[_trap(mu_z * phi[0, i] * phi[0, j], z) for j in range(nmod)]
                         for i in range(nmod)])
        k_el = np.array([[_trap(ei * phi[2, i] * phi[2, j], z) for j in range(nmod)]
                         for i in range(nmod)])
        k_gr = -GRAVITY * np.array([[_trap(axial * phi[1, i] * phi[1, j], z)
                                     for j in range(nmod)] for i in range(nmod)])
        w_iso = np.sqrt(np.diag(k_el) / np.diag(m_tw))
        c_el = k_el * (2.0 * np.asarray(zeta[:nmod]) / w_iso)[None, :]
        for a, ia in enumerate(ids):
            top = phi[0, a, -1]
            slope = phi[1, a, -1]
            if direction == "fa":
                A[ia] = top * np.array([1.0, 0.0, 0.0])
                W[ia] = slope * np.array([0.0, 1.0, 0.0])
                fa_top[ia], fa_slope[ia] = top, slope
            else:
                A[ia] = top * np.array([0.0, 1.0, 0.0])
                W[ia] = -slope * np.array([1.0, 0.0, 0.0])
                ss_top[ia], ss_slope[ia] = top, slope
            for b, ib in enumerate(ids):
                M[ia, ib] += m_tw[a, b]
                K[ia, ib] += k_el[a, b] + k_gr[a, b]
                C[ia, ib] += c_el[a, b]
        if direction == "fa":
            shapes_fa, iso_fa = phi, w_iso / (2 * np.pi)
        else:
            shapes_ss, iso_ss = phi, w_iso / (2 * np.pi)

    # rigid top assembly on the moving tower top (nacelle, hub, blades)
    tower_ids = np.concatenate([fa_idx, ss_idx])
    vel = np.zeros((tower_ids.size, m_pts.size, 3))
    for a, ia in enumerate(tower_ids):
        vel[a] = A[ia][None, :] + np.cross(W[ia][None, :], pos)
    for a, ia in enumerate(tower_ids):
        for b, ib in enumerate(tower_ids):
            M[ia, ib] += float(np.sum(m_pts[:, None] * vel[a] * vel[b]))
            # overturning of the weight above the top when the top rotates
            K[ia, ib] -= GRAVITY * float(m_pts @ pos[:, 2]) * (W[ia] @ W[ib])
        Qg[ia] = float(np.sum(-m_pts * GRAVITY * vel[a][:, 2]))
    # hub polar inertia: tower-top rotation about axes normal / along the shaft
    hub_j = turbine.nacelle.hub_inertia
    for ia in tower_ids:
        for ib in tower_ids:
            wa, wb = W[ia], W[ib]
            along = (wa @ xs) * (wb @ xs)
            M[ia, ib] += hub_j * along  # ElastoDyn's hub has inertia about the shaft only

    # drivetrain; spin couples with the tower-top rotation about the shaft (roll)
    J_r = dtr.rotor_inertia
    J_g = dtr.generator_inertia * dtr.gearbox_ratio**2
    G = dtr.gearbox_ratio
    if flexible:
        M[ir, ir] = J_r
        M[ig, ig] = J_g
        K[ir, ir] += dtr.torsional_stiffness
        K[ig, ig] += dtr.torsional_stiffness
        K[ir, ig] -= dtr.torsional_stiffness
        K[ig, ir] -= dtr.torsional_stiffness
        C[ir, ir] += dtr.torsional_damping
        C[ig, ig] += dtr.torsional_damping
        C[ir, ig] -= dtr.torsional_damping
        C[ig, ir] -= dtr.torsional_damping
    else:
        M[ir, ir] = J_r + J_g
    for ia in tower_ids:
        roll = W[ia] @ xs
        M[ir, ia] += J_r * roll
        M[ia, ir] += J_r * roll
        gen = ig if flexible else ir
        M[gen, ia] += dtr.generator_inertia * G * roll
        M[ia, gen] += dtr.generator_inertia * G * roll
        M[ia, ia] += dtr.generator_inertia * roll**2

    # blade flap
    flap_r = np.zeros(0)
    flap_phi = np.zeros(0)
    f_flap = 0.0
    m_b = s0 = s1 = 0.0
    if blade_flap:
        bs = turbine.blade_structure
        s, r, _, _ = _blade_grid(turbine, 161)
        Lb = s[-1]
        f0, _, shp = beam_modes(Lb, bs.span_fraction, bs.mass_density, bs.flap_stiffness,
                                n_modes=1, grid=s)
        phi_b, dphi_b = shp[0, 0], shp[1, 0]
        # generalised quantities with the description's mass quadrature (ElastoDyn's nodes)
        sq, wq = bs.quadrature(Lb)
        rq = turbine.rotor.hub_radius + sq
        mq = bs.mass_density_at(sq, Lb) * wq
        phq = np.interp(sq, s, phi_b)
        dphq = np.interp(sq, s, dphi_b)
        m_b = float(mq @ phq**2)
        k_b = m_b * (2 * np.pi * f0[0]) ** 2
        # centrifugal tension at each node: Omega^2 times the first moment of the mass outboard
        mr = mq * rq
        tension = np.cumsum(mr[::-1])[::-1] - 0.5 * mr
        k_cf = np.cos(pc) ** 2 * float(np.sum(tension * dphq**2 * wq))
        s0 = float(mq @ phq)
        s1 = float(mq @ (phq * rq))
        zeta_b = bs.flap_damping_ratio
        c_b = 2.0 * zeta_b * k_b / (2 * np.pi * f0[0])
        # flap direction of a blade at azimuth psi, averaged over azimuth (collective part)
        nvec = np.cos(pc) * xs
        for ik in flap_idx:
            M[ik, ik] = m_b
            K[ik, ik] = k_b
            Kcf[ik, ik] = k_cf
            C[ik, ik] = c_b
            for ia in tower_ids:
                cpl = s0 * (nvec @ (A[ia] + np.cross(W[ia], apex)))
                M[ik, ia] += cpl
                M[ia, ik] += cpl
            Qg[ik] = -GRAVITY * s0 * (nvec @ np.array([0.0, 0.0, 1.0]))
            # weight of the deflected blade about the tilting tower top, and the tilt turning
            # gravity into the flap direction (symmetric geometric stiffness)
            for ia in tower_ids:
                kg = -GRAVITY * s0 * (nvec @ np.array([1.0, 0.0, 0.0])) * (W[ia] @ ys)
                K[ik, ia] += kg
                K[ia, ik] += kg
        flap_r, flap_phi, f_flap = r, phi_b, float(f0[0])

    top_mass_moment = np.array([m_pts @ pos[:, 0], m_pts @ pos[:, 1], m_pts @ pos[:, 2]])
    return StructuralModel(
        turbine_name=turbine.name,
        dof_names=tuple(names),
        M=M, C=C, K=K, K_cf=Kcf,
        fa_top=fa_top, fa_slope=fa_slope, ss_top=ss_top, ss_slope=ss_slope,
        gravity_force=Qg,
        fa_idx=fa_idx, ss_idx=ss_idx, rotor_idx=ir, generator_idx=ig, flap_idx=flap_idx,
        flexible_drivetrain=flexible,
        gearbox_ratio=G,
        rotor_inertia=J_r,
        generator_inertia_lss=J_g,
        drivetrain_stiffness=dtr.torsional_stiffness if flexible else 0.0,
        drivetrain_damping=dtr.torsional_damping if flexible else 0.0,
        tower_height=tw.height,
        tower_z=z,
        tower_fa_shapes=shapes_fa,
        tower_ss_shapes=shapes_ss,
        tower_mass_density=mu_z,
        tower_base_fa_ei=float(tw.fa_stiffness[0]),
        tower_shape_source=src,
        isolated_frequency_fa_hz=iso_fa,
        isolated_frequency_ss_hz=iso_ss,
        apex=apex,
        shaft_tilt=float(tilt),
        precone=float(pc),
        rotor_mass=float(turbine.nacelle.hub_mass + (m_pts[3:].sum() if m_pts.size > 3 else 0.0)),
        top_mass=m_top,
        top_mass_moment=top_mass_moment,
        flap_shape_r=flap_r,
        flap_shape=flap_phi,
        flap_frequency_hz=f_flap,
        flap_mass=m_b,
        flap_s0=s0,
        flap_s1=s1,
        options={"tower_fa_modes": tower_fa_modes, "tower_ss_modes": tower_ss_modes,
                 "drivetrain": "flexible" if flexible else "rigid",
                 "blade_flap": bool(blade_flap), "tower_shapes": src},
    )


def mass_matrix(model: StructuralModel, azimuth: float = 0.0) -> np.ndarray:
    """Mass matrix at rotor azimuth ``azimuth`` (rad), with the cyclic flap-tilt coupling.

    Blade ``k`` (azimuth ``psi_k``) flapping moves its mass along the tower-top tilt in
    proportion to ``cos psi_k`` (the first mass moment of the flap shape about the apex).
    """
    M = model.M.copy()
    nb = model.flap_idx.size
    for k, ik in enumerate(model.flap_idx):
        c = np.cos(azimuth + 2 * np.pi * k / nb)
        M[ik, :] += model.flap_s1 * model.fa_slope * c
        M[:, ik] += model.flap_s1 * model.fa_slope * c
    return M


def modal_analysis(model: StructuralModel, *, rotor_speed: float = 0.0,
                   locked_rotor: bool = True, azimuth: float = 0.0):
    """Natural frequencies, damping ratios and dominant coordinates of the structure.

    Parameters
    ----------
    model : StructuralModel
    rotor_speed : float (rad/s)
        Rotor speed for the centrifugal stiffening of the flap.
    locked_rotor : bool
        Hold the rotor azimuth fixed (parked with the brake on, as ElastoDyn's parked
        linearisation with the generator DOF present but the rotor at rest: the rigid-body
        rotation has zero frequency either way and is removed).
    azimuth : float (rad)
        Rotor azimuth of the (parked) rotor, for the cyclic flap-tilt coupling.

    Returns
    -------
    list of dict
        Per mode, ascending frequency: ``frequency_hz`` (damped natural frequency of the
        undamped system, Hz), ``damping_ratio`` (-), ``dof`` (name of the coordinate with the
        largest share of the modal kinetic energy).
    """
    n = model.n_dof
    keep = np.ones(n, dtype=bool)
    if locked_rotor:
        keep[model.rotor_idx] = False
    M = mass_matrix(model, azimuth)[np.ix_(keep, keep)]
    C = model.C[np.ix_(keep, keep)]
    K = (model.K + rotor_speed**2 * model.K_cf)[np.ix_(keep, keep)]
    names = [nm for nm, k in zip(model.dof_names, keep, strict=True) if k]
    m = keep.sum()
    Minv = np.linalg.inv(M)
    Asys = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ K, -Minv @ C]])
    lam, vec = np.linalg.eig(Asys)
    out = []
    for i in np.argsort(np.abs(lam)):
        li = lam[i]
        if li.imag <= 1e-9:
            continue
        wn = abs(li)
        if wn < 1e-6:
            continue
        v = vec[m:, i]
        energy = np.real(np.conj(v) * (M @ v))
        out.append({"frequency_hz": wn / (2 * np.pi), "damping_ratio": -li.real / wn,
                    "dof": names[int(np.argmax(np.abs(energy)))]})
    return out
