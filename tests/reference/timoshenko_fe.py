"""Free-free Timoshenko and Euler-Bernoulli beams by a high-order Legendre Ritz model.

An independent reference for the product's Timoshenko beam functions (docs/model.md §1.1). It shares
no code with ``solver/``: the beam is discretised by a single p-version element (a global Ritz basis)
of orthonormal Legendre polynomials and the frequencies come from a generalized eigenproblem.

Model
-----
Beam ``0 <= x <= l`` of rectangular section, unit width, thickness ``h``: ``A = h``, ``I = h**3 / 12``.
Deflection ``w`` and cross-section rotation ``psi`` are both polynomials of degree ``p``::

    U = 1/2 int EI psi'**2 + kappa G A (w' - psi)**2 dx
    T = 1/2 int rho A w_dot**2 + rho I psi_dot**2 dx

All boundary conditions of a free end are natural, so no constraint is imposed.  The integrals are
evaluated exactly by Gauss-Legendre quadrature at ``p + 2`` points (integrands have degree ``<= 2 p``).
The frequency parameter is ``b**2 = rho A l**4 omega**2 / (E I)``; a slender Euler beam has
``b = lambda**2`` with ``cos(lambda) cosh(lambda) = 1``.

Numerics
--------
The basis is orthonormal, so the mass matrix is diagonal and well conditioned, while the stiffness
grows like ``p**4``.  The eigenproblem is therefore solved in shift-inverted form,
``M a = mu (K + sigma M) a`` with ``lambda = 1 / mu - sigma``: the wanted low eigenvalues are then the
largest ``mu`` and carry full relative precision (about 1e-15), whereas ``eigh(K, M)`` loses about
``eps * lambda_max / lambda`` (1e-7 already at p = 60 for the Euler beam).

Two spectra
-----------
A Timoshenko beam has a second (thickness-shear) spectrum above the cut-off ``b_c = 1 / (r s)`` with
``r**2 = h**2 / (12 l**2)`` and ``s**2 = r**2 * 2 (1 + nu) / kappa``.  Every FE mode is classified by
its rotary kinetic energy fraction ``T_psi / (T_w + T_psi)``: flexural (first-spectrum) modes move
mostly in deflection, thickness-shear modes mostly in rotation.  Modes with ``b < b_c`` are always
flexural (the second spectrum starts at ``b_c``, and the FE finds no rotation-dominated mode
below it); above ``b_c`` a flexural mode must have a fraction below ``ROTARY_FRACTION_SPLIT``.
Above ``b_c`` free-free modes mix both wave families (fractions cluster around 0.5 for h / l = 0.2),
so the split there is a convention: :func:`timoshenko_free_free_b` refuses such roots unless asked.
For nu = 0.2, kappa = 5/6 the first 6 roots lie below ``b_c`` for h / l <= 0.2 (b_6 = 169.46 <
b_c = 176.78 at h / l = 0.2).

The Euler-Bernoulli reference (:func:`euler_free_free_lambda`) is a separate ``w``-only Ritz model.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import scipy.linalg

#: Rotary kinetic-energy fraction above which a mode belongs to the thickness-shear spectrum.
ROTARY_FRACTION_SPLIT = 0.5

#: Default polynomial degree of the beam models (converged to ~1e-14 for the first 6 roots).
DEFAULT_DEGREE = 40


def gauss_legendre(n_points: int, half: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[-1, 1]``.

    Parameters
    ----------
    n_points : int
        Number of nodes; exact for polynomials of degree ``<= 2 n_points - 1``.
    half : bool
        Keep only the nodes ``xi > 0`` with doubled weights.  Exact for *even* integrands when
        ``n_points`` is even (there is then no node at ``xi = 0``).

    Returns
    -------
    nodes, weights : ndarray, shape (n,)
    """
    nodes, weights = np.polynomial.legendre.leggauss(n_points)
    if half:
        if n_points % 2:
            raise ValueError(f"half quadrature needs an even number of points, got {n_points}")
        keep = nodes > 0.0
        nodes, weights = nodes[keep], 2.0 * weights[keep]
    return nodes, weights


def orthonormal_legendre(xi: np.ndarray, degree: int, n_derivatives: int = 1) -> np.ndarray:
    """Orthonormal Legendre polynomials and their derivatives.

    ``phi_n(xi) = sqrt((2 n + 1) / 2) P_n(xi)``, so that ``int_{-1}^{1} phi_m phi_n dxi = delta_mn``.
    Values by the three-term recurrence, derivatives by ``P'_{n+1} = P'_{n-1} + (2 n + 1) P_n``
    (applied to each derivative order), both stable for any degree.

    Parameters
    ----------
    xi : ndarray, shape (n_points,)
        Points in ``[-1, 1]``.
    degree : int
        Highest degree ``p``.
    n_derivatives : int
        Highest derivative order ``d`` (with respect to ``xi``).

    Returns
    -------
    ndarray, shape (d + 1, n_points, p + 1)
        ``table[k, q, n] = d^k phi_n / dxi^k (xi_q)``.
    """
    xi = np.asarray(xi, dtype=float)
    table = np.zeros((n_derivatives + 1, xi.size, degree + 1))
    table[0, :, 0] = 1.0
    if degree >= 1:
        table[0, :, 1] = xi
    for n in range(1, degree):
        table[0, :, n + 1] = ((2 * n + 1) * xi * table[0, :, n] - n * table[0, :, n - 1]) / (n + 1)
    for k in range(1, n_derivatives + 1):
        for n in range(degree):
            previous = table[k, :, n - 1] if n >= 1 else 0.0
            table[k, :, n + 1] = previous + (2 * n + 1) * table[k - 1, :, n]
    return table * np.sqrt(np.arange(degree + 1) + 0.5)


def _openblas_thread_controls() -> list[tuple]:
    """``(get, set)`` thread-count functions of every OpenBLAS loaded in this process (Linux)."""
    if not os.path.exists("/proc/self/maps"):
        return []
    with open("/proc/self/maps") as maps:
        paths = {line.split()[-1] for line in maps if "openblas" in line.rsplit("/", 1)[-1].lower()}
    controls = []
    for path in sorted(paths):
        lib = ctypes.CDLL(path)
        for prefix in ("scipy_openblas", "openblas"):
            for suffix in ("64_", ""):
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    controls.append((get, put))
                    break
            else:
                continue
            break
    return controls


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run OpenBLAS single-threaded inside the block, restoring the thread counts afterwards.

    Multi-threaded OpenBLAS eigensolvers of a few thousand dofs slow down 5-10x when the cores are
    shared with other processes (spinning threads); one thread is robust and hardly slower here.
    A no-op where no OpenBLAS is loaded or ``/proc/self/maps`` does not exist.
    """
    controls = _openblas_thread_controls()
    saved = [get() for get, _ in controls]
    for _, put in controls:
        put(1)
    try:
        yield
    finally:
        for (_, put), count in zip(controls, saved, strict=True):
            put(count)


def shift_invert_eigh(
    stiffness: np.ndarray, mass: np.ndarray, shift: float, n_lowest: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Lowest eigenpairs of ``K a = lambda M a`` through ``M a = mu (K + shift M) a``.

    Parameters
    ----------
    stiffness, mass : ndarray, shape (n, n)
        Symmetric ``K`` (positive semi-definite) and ``M`` (positive definite).
    shift : float
        ``sigma > 0``, of the order of the wanted eigenvalues (same units as ``lambda``).
    n_lowest : int, optional
        Number of eigenpairs wanted (all by default).

    Returns
    -------
    eigenvalues : ndarray, shape (k,)
        ``lambda`` ascending (rigid modes come out as tiny values of either sign).
    vectors : ndarray, shape (n, k)
        Eigenvectors, columns in the same order.
    """
    n = stiffness.shape[0]
    k = n if n_lowest is None else min(n_lowest, n)
    mu, vectors = scipy.linalg.eigh(mass, stiffness + shift * mass, subset_by_index=[n - k, n - 1])
    eigenvalues = 1.0 / mu - shift
    order = np.argsort(eigenvalues)
    return eigenvalues[order], vectors[:, order]


def timoshenko_cutoff_b(h_over_l: float, poisson_ratio: float, shear_factor: float) -> float:
    """Second-spectrum cut-off ``b_c = 1 / (r s)`` of the frequency parameter (dimensionless).

    ``r**2 = h**2 / (12 l**2)``, ``s**2 = r**2 * 2 (1 + nu) / kappa``.
    """
    r2 = h_over_l**2 / 12.0
    s2 = r2 * 2.0 * (1.0 + poisson_ratio) / shear_factor
    return 1.0 / np.sqrt(r2 * s2)


@dataclass(frozen=True)
class BeamModes:
    """All modes of the free-free Timoshenko beam FE model (dimensionless).

    Attributes
    ----------
    b : ndarray, shape (n,)
        Frequency parameters ``b = sqrt(rho A l**4 omega**2 / (E I))``, ascending, rigid modes included
        (``|b|`` tiny; a negative sign marks a round-off negative eigenvalue).
    rotary_fraction : ndarray, shape (n,)
        ``T_psi / (T_w + T_psi)`` of each mode.
    flexural : ndarray of bool, shape (n,)
        True for elastic first-spectrum modes (rigid modes are False).
    cutoff_b : float
        ``b_c = 1 / (r s)``.
    """

    b: np.ndarray
    rotary_fraction: np.ndarray
    flexural: np.ndarray
    cutoff_b: float


def _timoshenko_matrices(
    h_over_l: float, poisson_ratio: float, shear_factor: float, degree: int
) -> tuple[np.ndarray, np.ndarray, int]:
    """Ritz stiffness and mass of the beam with ``l = E = rho = 1`` (unit width).

    Returns
    -------
    K, M : ndarray, shape (2 (p + 1), 2 (p + 1))
        Dofs ordered ``[w_0 .. w_p, psi_0 .. psi_p]``.
    n_w : int
        Number of deflection dofs ``p + 1``.
    """
    h = h_over_l
    ei, rho_a, rho_i = h**3 / 12.0, h, h**3 / 12.0
    kga = shear_factor * h / (2.0 * (1.0 + poisson_ratio))
    xi, weight = gauss_legendre(degree + 2)
    table = orthonormal_legendre(xi, degree, 1)
    phi, dphi = table[0], 2.0 * table[1]  # d/dx = (2 / l) d/dxi with l = 1
    weight = 0.5 * weight  # dx = (l / 2) dxi
    zero = np.zeros_like(phi)
    # Strain rows at each quadrature point: [psi', w' - psi] scaled by sqrt(material * weight).
    bend = np.sqrt(ei * weight)[:, None] * np.hstack([zero, dphi])
    shear = np.sqrt(kga * weight)[:, None] * np.hstack([dphi, -phi])
    strains = np.vstack([bend, shear])
    velocities = np.vstack(
        [
            np.sqrt(rho_a * weight)[:, None] * np.hstack([phi, zero]),
            np.sqrt(rho_i * weight)[:, None] * np.hstack([zero, phi]),
        ]
    )
    return strains.T @ strains, velocities.T @ velocities, degree + 1


def timoshenko_free_free_modes(
    h_over_l: float, poisson_ratio: float, shear_factor: float, degree: int = DEFAULT_DEGREE
) -> BeamModes:
    """All FE modes of a free-free Timoshenko beam, classified into rigid / flexural / shear.

    Parameters
    ----------
    h_over_l : float
        Thickness over length (dimensionless).
    poisson_ratio, shear_factor : float
        ``nu`` (enters through ``G = E / (2 (1 + nu))``) and ``kappa``.
    degree : int
        Polynomial degree ``p`` of ``w`` and ``psi``.

    Returns
    -------
    BeamModes
    """
    stiffness, mass, n_w = _timoshenko_matrices(h_over_l, poisson_ratio, shear_factor, degree)
    to_b = 12.0 / h_over_l**2  # b**2 = omega**2 * rho A / (E I) with l = E = rho = 1
    eigenvalues, vectors = shift_invert_eigh(stiffness, mass, shift=500.0 / to_b)
    b = np.sign(eigenvalues) * np.sqrt(np.abs(eigenvalues) * to_b)
    kinetic_w = np.einsum("in,ij,jn->n", vectors[:n_w], mass[:n_w, :n_w], vectors[:n_w])
    kinetic_psi = np.einsum("in,ij,jn->n", vectors[n_w:], mass[n_w:, n_w:], vectors[n_w:])
    rotary_fraction = kinetic_psi / (kinetic_w + kinetic_psi)
    cutoff = timoshenko_cutoff_b(h_over_l, poisson_ratio, shear_factor)
    elastic = np.arange(b.size) >= 2
    flexural = elastic & ((b < cutoff) | (rotary_fraction < ROTARY_FRACTION_SPLIT))
    return BeamModes(b=b, rotary_fraction=rotary_fraction, flexural=flexural, cutoff_b=cutoff)


def timoshenko_free_free_b(
    h_over_l: float,
    poisson_ratio: float,
    shear_factor: float,
    n_roots: int,
    degree: int = DEFAULT_DEGREE,
    allow_above_cutoff: bool = False,
) -> np.ndarray:
    """First elastic first-spectrum frequency parameters of a free-free Timoshenko beam.

    Parameters
    ----------
    h_over_l : float
        Thickness over length of the rectangular section (dimensionless).
    poisson_ratio : float
        ``nu``; the shear modulus is ``G = E / (2 (1 + nu))``.
    shear_factor : float
        Shear correction factor ``kappa`` (5/6 for a rectangle).
    n_roots : int
        Number of roots wanted (the two rigid modes are skipped).
    degree : int
        Polynomial degree of ``w`` and ``psi``.
    allow_above_cutoff : bool
        Above the cut-off ``b_c`` (:func:`timoshenko_cutoff_b`) the split of free-free modes into two
        spectra is a convention (here the rotary-energy criterion, where fractions come out close to
        0.5); by default asking for such a root raises ``ValueError``.

    Returns
    -------
    ndarray, shape (n_roots,)
        ``b`` with ``b**2 = rho A l**4 omega**2 / (E I)``, ascending.
    """
    modes = timoshenko_free_free_modes(h_over_l, poisson_ratio, shear_factor, degree)
    roots = modes.b[modes.flexural]
    if roots.size < n_roots:
        raise ValueError(f"degree {degree} resolves only {roots.size} flexural roots, {n_roots} asked")
    roots = roots[:n_roots]
    if not allow_above_cutoff and roots[-1] >= modes.cutoff_b:
        below = int(np.sum(roots < modes.cutoff_b))
        raise ValueError(
            f"only {below} roots lie below the cut-off b_c = {modes.cutoff_b:.6g} for h/l = {h_over_l}; "
            f"{n_roots} asked (pass allow_above_cutoff=True to accept the energy classification)"
        )
    return roots


def euler_free_free_lambda(n_roots: int, degree: int = DEFAULT_DEGREE) -> np.ndarray:
    """Free-free Euler-Bernoulli beam roots ``lambda`` (``cos(lambda) cosh(lambda) = 1``).

    Ritz with ``w`` only, a polynomial of degree ``p``: ``U = 1/2 int EI w''**2``,
    ``T = 1/2 int rho A w_dot**2``, with ``l = EI = rho A = 1`` so that ``lambda**4 = omega**2``.

    Parameters
    ----------
    n_roots : int
        Number of elastic roots (the 2 rigid modes are skipped).
    degree : int
        Polynomial degree ``p`` of ``w``.

    Returns
    -------
    ndarray, shape (n_roots,)
        ``lambda = (rho A omega**2 l**4 / (E I)) ** (1/4)``, ascending.
    """
    xi, weight = gauss_legendre(degree + 2)
    table = orthonormal_legendre(xi, degree, 2)
    curvature = np.sqrt(0.5 * weight)[:, None] * 4.0 * table[2]
    value = np.sqrt(0.5 * weight)[:, None] * table[0]
    eigenvalues, _ = shift_invert_eigh(curvature.T @ curvature, value.T @ value, shift=500.0, n_lowest=n_roots + 2)
    if eigenvalues.size < n_roots + 2:
        raise ValueError(f"degree {degree} gives only {eigenvalues.size - 2} elastic roots")
    return eigenvalues[2 : n_roots + 2] ** 0.25
