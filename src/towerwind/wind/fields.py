"""Full-field turbulence on a y–z grid: IEC Kaimal (Veers/Sandia FFT method) or Mann (hipersim).

Field representation (the wind subpackage's contract, see ``docs/wind.md``): an
:class:`xarray.Dataset` with dims (``time``, ``y``, ``z``), variables ``u``, ``v``, ``w`` (m/s,
float32), coordinates ``time`` (s, from 0), ``y`` (m, positive to the left looking downwind, 0 at
the hub), ``z`` (m above ground), and attrs ``hub_height``, ``mean_wind_speed``,
``turbulence_intensity``, ``seed``, ``shear_exponent``, ``time_offset_s``, ``periodic``,
``source``. Slice ``k`` reaches the plane ``x`` (m, downwind positive, 0 = tower axis) at
simulation time ``k dt + time_offset_s + x / mean_wind_speed``.

Kaimal method (Veers 1988, as TurbSim's IECKAI): per frequency ``f_k = k / T`` the Fourier
coefficients of the u fluctuation at the ``n`` grid points are
``X(f_k) = sqrt(S_1(f_k) df / 2) B(f_k) xi``, with ``B B^H`` the IEC coherence matrix
``exp(-a(f_k) R)`` (``R`` the point-distance matrix, ``a`` the scalar decay rate of
:func:`~towerwind.wind.spectra.coherence_decay_rate`), ``xi`` independent unit phasors
``exp(i theta)``, then an inverse real FFT. v and w get independent phases per point (no
coherence, as TurbSim's IEC models). The factor ``B``:

* identity where every off-diagonal coherence is below ``coherence_tolerance`` (high f);
* the block-circulant embedding where it is non-negative definite: on a regular grid the
  coherence matrix is block-Toeplitz with Toeplitz blocks, its periodic extension to a
  ``2(ny-1) x 2(nz-1)`` torus is diagonalised by the 2-D DFT, and
  ``B = F^H diag(sqrt(lambda)) / M`` restricted to the grid rows gives ``B B^H`` equal to the
  coherence matrix exactly (Dietrich & Newsam 1997; Wood & Chan 1994): O(n log n) per frequency;
* the Cholesky factor at the lowest frequencies, where the embedding has negative eigenvalues.
"""

from __future__ import annotations

import time as _time

import numpy as np
import scipy.fft
import xarray as xr
from threadpoolctl import threadpool_limits

from towerwind.exceptions import ConfigurationError
from towerwind.wind import _checks
from towerwind.wind.spectra import (
    TurbulenceParameters,
    coherence_decay_rate,
    iec_turbulence_parameters,
    kaimal_spectrum,
)

_MODELS = ("kaimal", "mann")
_STACK_BYTES = 256 * 2**20
_FACTORIZATIONS = ("auto", "cholesky")
# Negative embedding eigenvalues down to this fraction of the largest are rounding (clipped).
_EMBEDDING_RTOL = 1e-10


def grid_coordinates(
    hub_height: float, grid_width: float, grid_height: float, ny: int, nz: int
) -> tuple[np.ndarray, np.ndarray]:
    """y and z of a TurbSim-style grid centred on the hub.

    Parameters
    ----------
    hub_height : float (m)
    grid_width, grid_height : float (m)
        Distance between the outermost points (TurbSim ``GridWidth`` / ``GridHeight``).
    ny, nz : int
        Number of points.

    Returns
    -------
    y : ndarray (m)
        ``-W/2 ... W/2``.
    z : ndarray (m)
        ``hub_height - H/2 ... hub_height + H/2``.

    Raises
    ------
    ConfigurationError
        Grid reaching the ground or bad sizes.
    """
    zh = _checks.positive(hub_height, "hub_height")
    w = _checks.positive(grid_width, "grid_width")
    h = _checks.positive(grid_height, "grid_height")
    ny = _checks.count(ny, "ny", 2)
    nz = _checks.count(nz, "nz", 2)
    y = np.linspace(-0.5 * w, 0.5 * w, ny)
    z = zh + np.linspace(-0.5 * h, 0.5 * h, nz)
    if z[0] <= 0.0:
        raise ConfigurationError(
            f"grid_height={h:g} m around hub_height={zh:g} m puts the lowest grid point at "
            f"z={z[0]:g} m, below ground; use grid_height < {2 * zh:g} m"
        )
    return y, z


def _distance_matrix(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    yy, zz = np.meshgrid(y, z, indexing="ij")
    p = np.column_stack([yy.ravel(), zz.ravel()])
    return np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1))


def _unit_phasors(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    theta = rng.random(shape)
    theta *= 2.0 * np.pi
    return np.exp(1j * theta)


def _torus_distances(ny: int, nz: int, dy: float, dz: float) -> np.ndarray:
    """Wrap-around distances on the (2(ny-1), 2(nz-1)) torus that embeds the grid."""
    my, mz = max(2 * (ny - 1), 1), max(2 * (nz - 1), 1)
    ky = np.minimum(np.arange(my), my - np.arange(my)) * dy
    kz = np.minimum(np.arange(mz), mz - np.arange(mz)) * dz
    return np.hypot(ky[:, None], kz[None, :])


def _embedding_eigenvalues(decay: np.ndarray, torus: np.ndarray) -> np.ndarray:
    """Eigenvalues (nb, my, mz) of the block-circulant embedding of ``exp(-decay r)``."""
    uniq, inverse = np.unique(torus, return_inverse=True)
    c = np.exp(-decay[:, None] * uniq[None, :])[:, inverse.reshape(torus.shape)]
    return scipy.fft.fft2(c, axes=(1, 2)).real


def _embedding_apply(sqrt_lam: np.ndarray, xi: np.ndarray, ny: int, nz: int) -> np.ndarray:
    """``Z = B xi`` restricted to the grid, with ``B B^H`` the torus coherence matrix.

    ``B = F^H diag(sqrt(lambda)) / M`` (``F`` the unnormalised 2-D DFT, ``M^2`` torus points),
    i.e. ``Z = M ifft2(sqrt(lambda) * xi)``; xi (nb, my, mz) white.
    """
    my, mz = sqrt_lam.shape[1:]
    z = scipy.fft.ifft2(sqrt_lam * xi, axes=(1, 2)) * np.sqrt(my * mz)
    return z[:, :ny, :nz].reshape(z.shape[0], ny * nz)


def _cholesky_apply(decay: np.ndarray, distance: np.ndarray, x: np.ndarray, chunk: int):
    """``L(decay[k]) x[k]`` with ``L L^T = exp(-decay[k] distance)``, in frequency chunks."""
    n = distance.shape[0]
    out = np.empty_like(x)
    # Bound the two (chunk, n, n) float64 stacks to ~_STACK_BYTES each on large grids.
    chunk = max(1, min(chunk, _STACK_BYTES // (8 * n * n)))
    # Distances on a regular grid repeat: one exp per distinct value, then a gather.
    uniq, inverse = np.unique(distance, return_inverse=True)
    inverse = inverse.reshape(n, n)
    # Single-threaded BLAS: these small factorisations gain little from threads, and on a shared
    # machine OpenBLAS's spinning threads made the same call up to 4x slower.
    with threadpool_limits(limits=1, user_api="blas"):
        for start in range(0, decay.size, chunk):
            sl = slice(start, start + chunk)
            coh = np.exp(-decay[sl, None] * uniq[None, :])[:, inverse]
            chol = np.linalg.cholesky(coh)
            re = np.matmul(chol, x[sl].real[:, :, None])[:, :, 0]
            im = np.matmul(chol, x[sl].imag[:, :, None])[:, :, 0]
            out[sl] = re + 1j * im
    return out


def _coherent_coefficients(
    phasors: np.ndarray,
    decay: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    rng: np.random.Generator,
    tolerance: float,
    chunk: int,
    factorization: str,
) -> tuple[np.ndarray, dict]:
    """Unit-variance coherent Fourier coefficients (nf, n) of the u component.

    Per frequency ``E[X X^H] = exp(-decay[k] R)`` by one of three exact (to ``tolerance``)
    factors: identity where every off-diagonal coherence is below ``tolerance``; the
    block-circulant embedding (``factorization="auto"``) where its eigenvalues are all
    non-negative; the Cholesky factor otherwise (only the lowest frequencies, whose coherence
    length exceeds the grid).
    """
    ny, nz = y.size, z.size
    dy, dz = float(y[1] - y[0]), float(z[1] - z[0])
    out = phasors.copy()
    need = np.nonzero(np.exp(-decay * min(dy, dz)) >= tolerance)[0]
    embed = np.zeros(0, dtype=int)
    if factorization == "auto" and need.size:
        torus = _torus_distances(ny, nz, dy, dz)
        ok = np.zeros(need.size, dtype=bool)
        sqrt_lam = []
        for start in range(0, need.size, 4 * chunk):
            lam = _embedding_eigenvalues(decay[need[start : start + 4 * chunk]], torus)
            lo = lam.min(axis=(1, 2))
            hi = lam.max(axis=(1, 2))
            good = lo >= -_EMBEDDING_RTOL * hi
            ok[start : start + lam.shape[0]] = good
            sqrt_lam.append(np.sqrt(np.clip(lam[good], 0.0, None)))
        embed = need[ok]
        need = need[~ok]
        if embed.size:
            sqrt_lam = np.concatenate(sqrt_lam)
            # White torus phasors drawn after all grid phasors, in one block (fixed order).
            xi = _unit_phasors(rng, (embed.size, torus.size)).reshape(-1, *torus.shape)
            for start in range(0, embed.size, 4 * chunk):
                sl = slice(start, start + 4 * chunk)
                out[embed[sl]] = _embedding_apply(sqrt_lam[sl], xi[sl], ny, nz)
    if need.size:
        out[need] = _cholesky_apply(decay[need], _distance_matrix(y, z), out[need], chunk)
    return out, {"n_cholesky": int(need.size), "n_embedding": int(embed.size)}


def _kaimal_field(
    params: TurbulenceParameters,
    y: np.ndarray,
    z: np.ndarray,
    nt: int,
    dt: float,
    rng: np.random.Generator,
    tolerance: float,
    chunk: int,
    factorization: str,
    dtype,
) -> tuple[dict[str, np.ndarray], dict]:
    ny, nz = y.size, z.size
    n = ny * nz
    nf = nt // 2 + 1
    df = 1.0 / (nt * dt)
    f = np.arange(nf) * df
    v_hub = params.mean_wind_speed
    # Phases first, in a fixed order, so a seed gives the same field whatever the chunking.
    phasors = [_unit_phasors(rng, (nf, n)) for _ in range(3)]
    decay = coherence_decay_rate(f, v_hub, params.coherence_scale)
    phasors[0], info = _coherent_coefficients(
        phasors[0], decay, y, z, rng, tolerance, chunk, factorization
    )
    out = {}
    for name, ph, sigma, length in zip(
        ("u", "v", "w"), phasors, params.sigma, params.length_scale, strict=True
    ):
        amp = np.sqrt(0.5 * kaimal_spectrum(f, sigma, length, v_hub) * df) * nt
        amp[0] = 0.0  # the mean is set separately
        if nt % 2 == 0:
            amp[-1] = 0.0  # a real-valued Nyquist term would need its own amplitude; negligible
        ph *= amp[:, None]
        series = scipy.fft.irfft(ph, n=nt, axis=0)
        out[name] = series.reshape(nt, ny, nz).astype(dtype, copy=False)
        del series
    info["n_frequencies"] = nf
    return out, info


def _mann_field(
    params: TurbulenceParameters,
    hub_height: float,
    y: np.ndarray,
    z: np.ndarray,
    nt: int,
    dt: float,
    seed: int,
    dtype,
) -> dict[str, np.ndarray]:
    try:
        from hipersim import MannTurbulenceField
    except ImportError:  # pragma: no cover - depends on the environment
        raise ConfigurationError(
            "model='mann' needs the optional package hipersim (pip install hipersim)"
        ) from None
    v_hub = params.mean_wind_speed
    lam1 = 0.7 * min(hub_height, 60.0)
    dx = v_hub * dt
    box = MannTurbulenceField.generate(
        alphaepsilon=1.0,
        L=0.8 * lam1,
        Gamma=3.9,
        Nxyz=(nt, y.size, z.size),
        dxyz=(dx, y[1] - y[0], z[1] - z[0]),
        seed=int(seed) % (2**31),
        HighFreqComp=0,
        double_xyz=(False, True, True),
    )
    box.scale_TI(TI=params.turbulence_intensity, U=v_hub)
    uvw = np.asarray(box.uvw)
    # hipersim's x points downwind, so its last plane is the first to reach the turbine.
    return {name: np.ascontiguousarray(uvw[i, ::-1]).astype(dtype) for i, name in enumerate("uvw")}


def generate_field(
    *,
    mean_wind_speed: float,
    hub_height: float,
    grid_width: float,
    duration: float,
    dt: float,
    grid_height: float | None = None,
    ny: int = 15,
    nz: int | None = None,
    turbulence_intensity: float | None = None,
    turbulence_class: str | None = None,
    shear_exponent: float = 0.2,
    seed: int | None = None,
    model: str = "kaimal",
    periodic: bool = False,
    coherence_tolerance: float = 1e-6,
    factorization: str = "auto",
    frequency_chunk: int = 64,
    dtype=np.float32,
) -> xr.Dataset:
    """Generate a turbulent full wind field on a y–z grid around the hub.

    Parameters
    ----------
    mean_wind_speed : float (m/s)
        Mean u at hub height ``V_hub``.
    hub_height : float (m)
        Height of the grid centre (and of ``V_hub``) above ground.
    grid_width : float (m)
        Distance between the outermost y points (TurbSim ``GridWidth``).
    duration : float (s)
        Length of the field ``nt dt`` (``nt = round(duration / dt)``). A non-periodic field used
        for a simulation of length ``T`` needs ``duration >= T + grid_width / V_hub`` (TurbSim
        adds the same).
    dt : float (s)
        Time step of the slices.
    grid_height : float (m), optional
        Distance between the outermost z points; default ``grid_width``.
    ny, nz : int
        Number of grid points along y and z; ``nz`` defaults to ``ny``.
    turbulence_intensity : float (-), optional
        Explicit ``sigma_u / V_hub`` (TurbSim ``IECturbc`` = number). Exclusive with
        ``turbulence_class``.
    turbulence_class : {"A", "B", "C"}, optional
        IEC 61400-1 ed. 3 normal turbulence model class.
    shear_exponent : float (-)
        Power-law exponent ``alpha`` of the mean profile ``V_hub (z / hub_height)^alpha``.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng` (Kaimal) or of hipersim (Mann). ``None`` draws
        one; the seed used is stored in ``attrs["seed"]``.
    model : {"kaimal", "mann"}
        IEC Kaimal spectra with the IEC exponential u coherence (Veers FFT method, this module),
        or the IEC Mann model (``L = 0.8 Lambda_1``, ``Gamma = 3.9``, scaled to the requested
        sigma_u) via the optional package ``hipersim``.
    periodic : bool
        Mark the field periodic in time (FFT fields are periodic by construction). Periodic
        fields have ``time_offset_s = 0`` (InflowWind wraps them); non-periodic ones
        ``-(grid_width / 2) / V_hub``.
    coherence_tolerance : float (-)
        Frequencies at which the largest off-diagonal coherence (nearest neighbours) is below this
        value use the identity factor; the coherence error is below it.
    factorization : {"auto", "cholesky"}
        Square root of the u coherence matrix below that frequency. ``"auto"``: the exact
        block-circulant embedding (two-dimensional FFT on a ``2(ny-1) x 2(nz-1)`` torus) wherever
        its eigenvalues are non-negative, the Cholesky factor at the remaining (lowest)
        frequencies. ``"cholesky"``: Cholesky everywhere (Veers/TurbSim; slower). Both give the
        same cross-spectra; the random realisations differ.
    frequency_chunk : int
        Frequencies factorised together (memory ``8 frequency_chunk (ny nz)^2`` bytes, twice;
        reduced automatically to keep each stack below 256 MiB).
    dtype : numpy dtype
        Output float type (float32 default).

    Returns
    -------
    xarray.Dataset
        Field in the representation described in the module docstring; ``attrs`` also hold
        ``model``, ``turbulence_class`` (``""`` when TI was explicit), ``sigma_u``, ``sigma_v``,
        ``sigma_w`` (m/s), ``length_scale_u`` (m), ``coherence_scale`` (m) and ``generation_s``.

    Raises
    ------
    ConfigurationError
        Non-positive speed, height, width, duration or dt; negative TI; unknown class, model or
        factorization;
        grid below ground; fewer than 4 time steps; hipersim missing for ``model="mann"``.

    Examples
    --------
    >>> ds = generate_field(mean_wind_speed=12.0, hub_height=90.0, grid_width=140.0, ny=5,
    ...                     duration=60.0, dt=0.5, turbulence_class="B", seed=1)
    >>> ds.u.dims, ds.u.shape, float(ds.attrs["time_offset_s"])
    (('time', 'y', 'z'), (120, 5, 5), -5.833333333333333)
    """
    t_start = _time.perf_counter()
    if model not in _MODELS:
        raise ConfigurationError(f"model must be one of {_MODELS}, got {model!r}")
    if factorization not in _FACTORIZATIONS:
        raise ConfigurationError(
            f"factorization must be one of {_FACTORIZATIONS}, got {factorization!r}"
        )
    if turbulence_intensity is not None:
        ti = _checks.finite(turbulence_intensity, "turbulence_intensity")
        if ti <= 0.0:
            raise ConfigurationError(f"turbulence_intensity must be > 0, got {ti!r}")
    params = iec_turbulence_parameters(
        mean_wind_speed,
        hub_height,
        turbulence_intensity=turbulence_intensity,
        turbulence_class=turbulence_class,
    )
    duration = _checks.positive(duration, "duration")
    dt = _checks.positive(dt, "dt")
    alpha = _checks.finite(shear_exponent, "shear_exponent")
    tol = _checks.positive(coherence_tolerance, "coherence_tolerance")
    chunk = _checks.count(frequency_chunk, "frequency_chunk", 1)
    nz = ny if nz is None else nz
    grid_height = grid_width if grid_height is None else grid_height
    y, z = grid_coordinates(hub_height, grid_width, grid_height, ny, nz)
    nt = int(round(duration / dt))
    if nt < 4:
        raise ConfigurationError(
            f"duration={duration:g} s with dt={dt:g} s gives {nt} time steps; need >= 4"
        )
    if seed is None:
        seed = int(np.random.default_rng().integers(0, 2**31 - 1))
    elif isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigurationError(f"seed must be a non-negative integer or None, got {seed!r}")
    seed = int(seed)
    dtype = np.dtype(dtype)
    if dtype.kind != "f":
        raise ConfigurationError(f"dtype must be a float type, got {dtype}")

    v_hub = params.mean_wind_speed
    extra: dict = {}
    if model == "kaimal":
        comps, info = _kaimal_field(
            params, y, z, nt, dt, np.random.default_rng(seed), tol, chunk, factorization, dtype
        )
        extra["n_cholesky"] = info["n_cholesky"]
        extra["n_embedding"] = info["n_embedding"]
        extra["factorization"] = factorization
        source = "towerwind.wind.generate_field (IEC Kaimal, Veers FFT method)"
    else:
        comps = _mann_field(params, float(hub_height), y, z, nt, dt, seed, dtype)
        source = "towerwind.wind.generate_field (IEC Mann model via hipersim)"
    mean_profile = (v_hub * (z / float(hub_height)) ** alpha).astype(dtype)
    comps["u"] += mean_profile[None, None, :]

    time_offset = 0.0 if periodic else -0.5 * (y[-1] - y[0]) / v_hub
    units = {"units": "m/s"}
    ds = xr.Dataset(
        {
            "u": (("time", "y", "z"), comps["u"], {**units, "long_name": "streamwise velocity"}),
            "v": (("time", "y", "z"), comps["v"], {**units, "long_name": "lateral velocity"}),
            "w": (("time", "y", "z"), comps["w"], {**units, "long_name": "vertical velocity"}),
        },
        coords={
            "time": ("time", np.arange(nt) * dt, {"units": "s"}),
            "y": ("y", y, {"units": "m", "long_name": "lateral, positive left looking downwind"}),
            "z": ("z", z, {"units": "m", "long_name": "height above ground"}),
        },
        attrs={
            "hub_height": float(hub_height),
            "mean_wind_speed": v_hub,
            "turbulence_intensity": params.turbulence_intensity,
            "turbulence_class": "" if turbulence_class is None else str(turbulence_class).upper(),
            "seed": seed,
            "shear_exponent": alpha,
            "time_offset_s": float(time_offset),
            "periodic": int(bool(periodic)),
            "components": "uvw",
            "model": model,
            "sigma_u": params.sigma[0],
            "sigma_v": params.sigma[1],
            "sigma_w": params.sigma[2],
            "length_scale_u": params.length_scale[0],
            "coherence_scale": params.coherence_scale,
            "coherence_tolerance": tol,
            "source": source,
            **extra,
        },
    )
    ds.attrs["generation_s"] = _time.perf_counter() - t_start
    return ds


__all__ = ["generate_field", "grid_coordinates", "rotor_grid_width"]

#: The thesis's field side (Table 5.1, m), enough for the 70-m WindPACT rotor.
THESIS_GRID_WIDTH = 120.0
#: Field side per tip radius for larger rotors (145 m for the 63-m NREL 5 MW), a margin of
#: about 15 % beyond the rotor disk.
GRID_WIDTH_PER_TIP_RADIUS = 2.3


def rotor_grid_width(tip_radius: float, minimum: float = THESIS_GRID_WIDTH) -> float:
    """Side (m) of a turbulence grid that covers a rotor of `tip_radius` (m).

    ``minimum`` (default the thesis's 120 m) for rotors it covers, else ``ceil(2.3 R)``.
    """
    return max(float(minimum), float(np.ceil(GRID_WIDTH_PER_TIP_RADIUS * tip_radius)))
