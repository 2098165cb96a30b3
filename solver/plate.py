"""Rayleigh-Ritz modal analysis of free (FFFF) rectangular slabs, optionally on discrete springs.

The pipeline reads like the mathematics (docs/model.md §1.2-1.5):

    beam functions (``solver.beams``)  →  1-D integrals  →  Ritz matrices K, M  →  eigen-solution

Every trial function is a product ``F(x) G(y)`` of 1-D functions, so each 2-D energy integral is the
product of two 1-D integrals and each block of K and M is a Kronecker product of 1-D Gram matrices.
The energies are written once as lists of bilinear terms (:func:`mindlin_forms`,
:func:`kirchhoff_forms`); the same assembly serves both plate theories and both methods.

``method="coupled"`` solves the full generalized eigenproblem ``K a = ω² M a``.
``method="decoupled"`` keeps only the couplings inside one index pair (m, n) — the paper's 3×3 problem
per (m, n) for the Mindlin plate (Eqs. 24-27) and the Rayleigh quotient of Eq. B8 for the thin plate.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Literal

import numpy as np

from ._blas import single_threaded_blas
from .beams import BeamFunctions, count_roots_below_cutoff, free_free_beam_functions, timoshenko_parameters
from .slab import Slab, SpringSupport

__all__ = [
    "FunctionSet",
    "PlateBasis",
    "PlateModes",
    "default_terms",
    "paper_terms",
    "PAPER_TERMS",
    "kirchhoff_forms",
    "mindlin_forms",
    "modal_analysis",
    "plate_basis",
]

Theory = Literal["mindlin", "kirchhoff"]
Method = Literal["coupled", "decoupled"]
# A term of an energy density: (field, order of x-derivative, order of y-derivative).
Term = tuple[str, int, int]


# --------------------------------------------------------------------------------------------------
# 1-D function sets and the tensor-product basis


@dataclass(frozen=True)
class FunctionSet:
    """Functions ``f_i(ξ)`` on ``0 ≤ ξ ≤ 1`` used along one direction for one field.

    Attributes
    ----------
    evaluate : callable ``(xi, derivative) -> ndarray (n, len(xi))``, derivatives with respect to ξ
    length : the physical length the set is mapped onto, m
    index : 1-based beam-function number of each member (m or n of the paper)
    """

    evaluate: Callable[[np.ndarray, int], np.ndarray]
    length: float
    index: np.ndarray

    def __len__(self) -> int:
        return len(self.index)

    def at(self, x: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Values (``derivative`` = 0) or physical derivatives ``d^j/dx^j`` at physical ``x`` (m)."""
        xi = np.asarray(x, dtype=float) / self.length
        return self.evaluate(xi, derivative) / self.length**derivative

    @cached_property
    def parity(self) -> np.ndarray:
        """+1 / −1 for members symmetric / antisymmetric about the middle of the span."""
        xi = np.array([0.1234, 0.3141, 0.4321])
        f, fr = self.evaluate(xi, 0), self.evaluate(1.0 - xi, 0)
        return np.where(np.abs(f - fr).sum(axis=1) <= np.abs(f + fr).sum(axis=1), 1, -1)


def _deflection_set(beam: BeamFunctions) -> FunctionSet:
    return FunctionSet(beam.X, beam.length, np.arange(1, beam.n_terms + 1))


def _legendre_set(degrees: Sequence[int], length: float) -> FunctionSet:
    """Shifted Legendre polynomials ``P_k(2ξ − 1)``: enrichment functions (index 0 marks them)."""
    degrees = list(degrees)
    coeffs = [np.eye(max(degrees) + 1)[k] for k in degrees]

    def evaluate(xi: np.ndarray, d: int) -> np.ndarray:
        t = 2.0 * np.asarray(xi) - 1.0
        return np.array(
            [
                np.polynomial.legendre.legval(t, np.polynomial.legendre.legder(c, d)) * 2.0**d
                if d
                else np.polynomial.legendre.legval(t, c)
                for c in coeffs
            ]
        ).reshape(len(coeffs), -1)

    return FunctionSet(evaluate, length, np.zeros(len(degrees), dtype=int))


def _join(*sets: FunctionSet) -> FunctionSet:
    """One set made of the members of several sets, in order."""
    sets = [s for s in sets if len(s)]
    return FunctionSet(
        lambda xi, d: np.vstack([s.evaluate(xi, d) for s in sets]),
        sets[0].length,
        np.concatenate([s.index for s in sets]),
    )


def _rotation_set(beam: BeamFunctions) -> FunctionSet:
    """The Ψ functions without Ψ1 ≡ 0 (the translation mode carries no rotation)."""
    return FunctionSet(lambda xi, d: beam.Psi(xi, d)[1:], beam.length, np.arange(2, beam.n_terms + 1))


@dataclass(frozen=True)
class PlateBasis:
    """Tensor-product trial functions of each field: ``field -> (set along x, set along y)``.

    Degrees of freedom are ordered field by field (in ``fields`` order), and inside a field by the
    x-index first: ``dof = offset[field] + i * len(set_y) + j``.
    """

    fields: dict[str, tuple[FunctionSet, FunctionSet]]

    @cached_property
    def offsets(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, (fx, fy) in self.fields.items():
            out[name] = slice(start, start + len(fx) * len(fy))
            start += len(fx) * len(fy)
        return out

    @property
    def size(self) -> int:
        return sum(len(fx) * len(fy) for fx, fy in self.fields.values())

    @cached_property
    def index_pairs(self) -> np.ndarray:
        """(m, n) of every degree of freedom, shape (size, 2)."""
        return np.vstack(
            [
                np.column_stack([np.repeat(fx.index, len(fy)), np.tile(fy.index, len(fx))])
                for fx, fy in self.fields.values()
            ]
        )

    @cached_property
    def symmetry_class(self) -> np.ndarray:
        """Parity class (0..3) of the deflection that each degree of freedom belongs to.

        A rotation ψx ~ −∂w/∂x has the opposite x-parity to the deflection it goes with, ψy the
        opposite y-parity; on a doubly symmetric slab the four classes do not couple.
        """
        flips = {"w": (1, 1), "psix": (-1, 1), "psiy": (1, -1)}
        classes = []
        for name, (fx, fy) in self.fields.items():
            sx, sy = flips[name]
            px = np.repeat(sx * fx.parity, len(fy))
            py = np.tile(sy * fy.parity, len(fx))
            classes.append((px < 0) * 2 + (py < 0))
        return np.concatenate(classes)

    def field_values(self, name: str, x: np.ndarray, y: np.ndarray, dx: int = 0, dy: int = 0) -> np.ndarray:
        """Trial functions of ``name`` at points ``(x, y)``: shape (n_points, n_dof_of_field)."""
        fx, fy = self.fields[name]
        vx = fx.at(x, dx)  # (nx, P)
        vy = fy.at(y, dy)  # (ny, P)
        return (vx[:, None, :] * vy[None, :, :]).reshape(len(fx) * len(fy), -1).T


def default_terms(slab: Slab, mindlin: bool = True, n_modes: int = 20) -> tuple[int, int]:
    """Default basis size ``(Nx, Ny)``: beam functions along x and y, the two rigid ones included.

    Chosen (see ``docs/validation.md``) so that the first ``n_modes`` elastic frequencies of the
    coupled, enriched model lie within 0.1 % of the converged values for 1 ≤ L/W ≤ 8 and
    0.05 ≤ h/W ≤ 0.25: about two beam functions per unit of aspect ratio along the length, eight
    across, more for more modes; for the Mindlin plate never more than the beam has below its
    second-spectrum cut-off (the enrichment polynomials take over there).

    Examples
    --------
    >>> from solver import Slab
    >>> default_terms(Slab()), default_terms(Slab(), mindlin=False)
    ((12, 8), (12, 8))
    """
    scale = max(1.0, np.sqrt(n_modes / 20.0))
    nx = int(np.clip(np.ceil((6 + 2 * slab.aspect_ratio) * scale), 8, 40))
    ny = int(np.clip(np.ceil(8 * scale), 8, 40))
    return _below_cutoff(slab, nx, ny) if mindlin else (nx, ny)


def _below_cutoff(slab: Slab, nx: int, ny: int) -> tuple[int, int]:
    """``(nx, ny)`` capped at what the slab section's Timoshenko beams have below their second-spectrum
    cut-off along each direction (plus the two rigid functions)."""
    nu, kappa, h = slab.poisson_ratio, slab.shear_factor, slab.thickness
    nx = min(nx, 2 + count_roots_below_cutoff(*timoshenko_parameters(slab.length, h, nu, kappa), limit=40))
    ny = min(ny, 2 + count_roots_below_cutoff(*timoshenko_parameters(slab.width, h, nu, kappa), limit=40))
    return nx, ny


PAPER_TERMS = (10, 10)


def paper_terms(slab: Slab, mindlin: bool = True) -> tuple[int, int]:
    """The basis of the paper's §5.3 ("Nx = 10 and Ny = 10"): 10 beam functions each way, the two rigid ones
    included; for the Mindlin plate no more than the Timoshenko beam has below its cut-off (10 × 8 for a
    0.6 m slab 3.15 m wide, 10 × 6 at h/W = 0.25).  Used with ``method="decoupled"`` (``basis: "paper"``).

    It is not converged: 10 functions along a long or thick slab miss some of its first 50 modes, so the
    paper's k_f(50) of such slabs compares a shorter wave than the 50th mode (docs/validation.md).

    Examples
    --------
    >>> from solver import Slab
    >>> paper_terms(Slab())
    (10, 10)
    """
    return _below_cutoff(slab, *PAPER_TERMS) if mindlin else PAPER_TERMS


ENRICHMENT_DEGREES = (2, 3, 4, 5)


def plate_basis(
    slab: Slab,
    theory: Theory,
    terms: tuple[int, int] | None = None,
    enrichment: Sequence[int] = ENRICHMENT_DEGREES,
) -> PlateBasis:
    """Trial functions of paper Eq. 22 (Mindlin) or Appendix B (Kirchhoff), optionally enriched.

    Mindlin: ``w = Σ A X_m Y_n``, ``ψx = Σ B Ψx_m Y_n``, ``ψy = Σ C X_m Ψy_n`` with Timoshenko beam
    functions of the slab's section along each direction.  Kirchhoff: ``w = Σ A X_m Y_n`` with
    Euler-Bernoulli beam functions.

    Why the enrichment: every free-free beam function has zero second and third derivatives (Euler)
    or a zero rotation gradient (Timoshenko) at its ends, whereas a free plate edge has
    ``w,xx = −ν w,yy`` and ``ψx,x = −ν ψy,y``.  Products of beam functions therefore impose a wrong edge
    condition that the Ritz method only relaxes slowly (errors ~1/N: 0.2 % at 24 × 24 terms for the
    square thin plate).  Adding the polynomials ``P_k(2ξ − 1)``, k = 2..5, to every 1-D set restores
    the edge freedom; the thin square plate then converges to 1e-5 with 6 × 6 beam functions.

    Examples
    --------
    >>> from solver import Slab
    >>> basis = plate_basis(Slab(), "mindlin", terms=(4, 3), enrichment=())
    >>> {name: s.stop - s.start for name, s in basis.offsets.items()}  # the translation has no rotation
    {'w': 12, 'psix': 9, 'psiy': 8}
    >>> basis.size
    29
    """
    nx, ny = terms or default_terms(slab)

    def sets(beam: BeamFunctions) -> tuple[FunctionSet, FunctionSet]:
        X, Psi = _deflection_set(beam), _rotation_set(beam)
        if not len(enrichment):
            return X, Psi
        # The rotation set also gets the derivatives of the deflection polynomials (degree k − 1), so
        # that ψ = −∇w is representable and thin slabs do not lock in shear.
        rotation_degrees = sorted(set(enrichment) | {k - 1 for k in enrichment if k > 1} - {0})
        return (
            _join(X, _legendre_set(enrichment, beam.length)),
            _join(Psi, _legendre_set(rotation_degrees, beam.length)),
        )

    if theory == "kirchhoff":
        X, _ = sets(free_free_beam_functions(nx, slab.length))
        Y, _ = sets(free_free_beam_functions(ny, slab.width))
        return PlateBasis({"w": (X, Y)})
    if theory != "mindlin":
        raise ValueError(f"theory must be 'mindlin' or 'kirchhoff', got {theory!r}")
    nu, kappa = slab.poisson_ratio, slab.shear_factor
    X, Psix = sets(
        free_free_beam_functions(nx, slab.length, *timoshenko_parameters(slab.length, slab.thickness, nu, kappa))
    )
    Y, Psiy = sets(
        free_free_beam_functions(ny, slab.width, *timoshenko_parameters(slab.width, slab.thickness, nu, kappa))
    )
    return PlateBasis({"w": (X, Y), "psix": (Psix, Y), "psiy": (X, Psiy)})


# --------------------------------------------------------------------------------------------------
# Energies as bilinear forms


Form = list[tuple[float, Term, Term]]


def mindlin_forms(slab: Slab) -> tuple[Form, Form]:
    """Stiffness and mass forms of the Mindlin plate: ``U = ½ Σ c ∬ t1 t2 dA`` (docs/model.md §1.2)."""
    D, nu = slab.flexural_rigidity, slab.poisson_ratio
    kGh = slab.shear_factor * slab.shear_modulus * slab.thickness
    rho_h, rho_J = slab.density * slab.thickness, slab.density * slab.thickness**3 / 12.0
    stiffness = [
        (D, ("psix", 1, 0), ("psix", 1, 0)),
        (D, ("psiy", 0, 1), ("psiy", 0, 1)),
        (2 * nu * D, ("psix", 1, 0), ("psiy", 0, 1)),
        # (1−ν)/2 · D (ψx,y + ψy,x)²
        ((1 - nu) / 2 * D, ("psix", 0, 1), ("psix", 0, 1)),
        ((1 - nu) / 2 * D, ("psiy", 1, 0), ("psiy", 1, 0)),
        ((1 - nu) * D, ("psix", 0, 1), ("psiy", 1, 0)),
        # κGh (w,x + ψx)² + κGh (w,y + ψy)²
        (kGh, ("w", 1, 0), ("w", 1, 0)),
        (kGh, ("psix", 0, 0), ("psix", 0, 0)),
        (2 * kGh, ("w", 1, 0), ("psix", 0, 0)),
        (kGh, ("w", 0, 1), ("w", 0, 1)),
        (kGh, ("psiy", 0, 0), ("psiy", 0, 0)),
        (2 * kGh, ("w", 0, 1), ("psiy", 0, 0)),
    ]
    mass = [
        (rho_h, ("w", 0, 0), ("w", 0, 0)),
        (rho_J, ("psix", 0, 0), ("psix", 0, 0)),
        (rho_J, ("psiy", 0, 0), ("psiy", 0, 0)),
    ]
    return stiffness, mass


def kirchhoff_forms(slab: Slab) -> tuple[Form, Form]:
    """Stiffness and mass forms of the thin plate (docs/model.md §1.3).

    ``(w,xx + w,yy)² − 2(1−ν)(w,xx w,yy − w,xy²) = w,xx² + w,yy² + 2ν w,xx w,yy + 2(1−ν) w,xy²``.
    """
    D, nu = slab.flexural_rigidity, slab.poisson_ratio
    stiffness = [
        (D, ("w", 2, 0), ("w", 2, 0)),
        (D, ("w", 0, 2), ("w", 0, 2)),
        (2 * nu * D, ("w", 2, 0), ("w", 0, 2)),
        (2 * (1 - nu) * D, ("w", 1, 1), ("w", 1, 1)),
    ]
    mass = [(slab.density * slab.thickness, ("w", 0, 0), ("w", 0, 0))]
    return stiffness, mass


def _gauss(n: int, length: float) -> tuple[np.ndarray, np.ndarray]:
    x, w = _leggauss(n)
    return 0.5 * length * (x + 1.0), 0.5 * length * w


@lru_cache(maxsize=32)
def _leggauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [−1, 1] (cached, read-only): an analysis asks for the same three
    orders six times per theory, 1.5 ms each (an eigen-solution of the companion matrix)."""
    x, w = np.polynomial.legendre.leggauss(n)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def assemble(basis: PlateBasis, form: Form) -> np.ndarray:
    """Ritz matrix of a bilinear form: ``Σ c · ½(B1ᵀB2 + B2ᵀB1)`` with Kronecker-product blocks.

    Examples
    --------
    The mass of the rigid translation ``X1 Y1 = 1`` is the slab's mass, and it stores no strain energy:

    >>> from solver import Slab
    >>> slab = Slab()
    >>> basis = plate_basis(slab, "kirchhoff", terms=(4, 3), enrichment=())
    >>> K, M = (assemble(basis, form) for form in kirchhoff_forms(slab))
    >>> bool(np.isclose(M[0, 0], slab.mass)), bool(np.allclose(K[:, 0], 0.0)), bool(np.allclose(K, K.T))
    (True, True, True)
    """
    n_max = max(max(len(fx), len(fy)) for fx, fy in basis.fields.values())
    any_set = next(iter(basis.fields.values()))
    nodes = {axis: _gauss(4 * n_max + 60, s.length) for axis, s in zip("xy", any_set, strict=True)}
    cache: dict[tuple[str, str, int], np.ndarray] = {}

    def values(name: str, axis: int, d: int) -> np.ndarray:
        key = (name, "xy"[axis], d)
        if key not in cache:
            x, w = nodes["xy"[axis]]
            cache[key] = basis.fields[name][axis].at(x, d) * np.sqrt(w)
        return cache[key]

    K = np.zeros((basis.size, basis.size))
    for c, (f1, dx1, dy1), (f2, dx2, dy2) in form:
        gx = values(f1, 0, dx1) @ values(f2, 0, dx2).T
        gy = values(f1, 1, dy1) @ values(f2, 1, dy2).T
        block = 0.5 * c * np.kron(gx, gy)
        s1, s2 = basis.offsets[f1], basis.offsets[f2]
        K[s1, s2] += block
        K[s2, s1] += block.T
    return K


# --------------------------------------------------------------------------------------------------
# Eigen-solution


def _generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K v = λ M v`` with M-orthonormal ``v``, robust to a nearly singular M (redundant trial functions)."""
    lam, V = np.linalg.eigh(M)
    keep = lam > 1e-13 * lam.max()
    T = V[:, keep] / np.sqrt(lam[keep])
    w2, Z = np.linalg.eigh(T.T @ K @ T)
    return w2, T @ Z


def _blocks(K: np.ndarray, M: np.ndarray, classes: np.ndarray) -> list[np.ndarray]:
    """Index groups that K and M leave uncoupled (symmetry classes), or one group if they couple."""
    # The classes present, ascending (np.unique would import numpy.ma, 15 ms of a modal process).
    groups = [np.nonzero(classes == c)[0] for c in np.flatnonzero(np.bincount(classes))]
    scale_k, scale_m = np.abs(np.diag(K)).max(), np.abs(np.diag(M)).max()
    for i, gi in enumerate(groups):
        for gj in groups[i + 1 :]:
            if (
                np.abs(K[np.ix_(gi, gj)]).max(initial=0) > 1e-10 * scale_k
                or np.abs(M[np.ix_(gi, gj)]).max(initial=0) > 1e-10 * scale_m
            ):
                return [np.arange(len(classes))]
    return groups


def _solve(K: np.ndarray, M: np.ndarray, groups: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues ascending and M-orthonormal eigenvectors in the canonical basis of each eigenspace."""
    n = K.shape[0]
    values, vectors = [], []
    for g in groups:
        Mg = M[np.ix_(g, g)]
        w2, v = _generalized_eigh(K[np.ix_(g, g)], Mg)
        # The sign of a mode by a rule of the mode (not the eigen-solver's arbitrary choice, which round-off
        # flips): positive at its largest entry of M v, the rule of _canonical_basis for one column.
        dual = Mg @ v
        size = np.abs(dual)
        pivot = np.argmax(size >= (1.0 - PIVOT_TIE) * size.max(axis=0), axis=0)
        v *= np.where(dual[pivot, np.arange(v.shape[1])] < 0, -1.0, 1.0)
        full = np.zeros((n, v.shape[1]))
        full[g] = v
        values.append(w2)
        vectors.append(full)
    w2, vec = np.concatenate(values), np.hstack(vectors)
    order = np.argsort(w2)
    w2, vec = w2[order], vec[:, order]
    # A repeated eigenvalue's eigenspace (possibly across groups) gets the basis of a rule of the space.
    for cluster in _degenerate_clusters(w2):
        vec[:, cluster] = _canonical_basis(vec[:, cluster], M @ vec[:, cluster])
    return w2, vec


# Eigenvalues closer than this (relative) are one repeated eigenvalue.  The pairs that a square slab's
# symmetry repeats come out 1e-15..1e-11 apart for its first modes, but the nearly dependent enriched basis
# splits higher pairs by up to ~1e-6 (a pair split more is ordered by the noise); distinct eigenvalues of the
# 15 non-square slabs of docs/validation.md §5 lie more than 1e-7 apart (the closest, 1.6e-6, at mode 227).
DEGENERACY_RTOL = 1e-7
# ... and eigenvalues this small against the largest are zero (a free slab's rigid modes: ~1e-17).
ZERO_RTOL = 1e-12
# Entries within this (relative) of the largest tie as pivots, and the first of them is taken: symmetric
# twins (equal in size by the slab's symmetry, unequal by round-off) do not swap with the noise.
PIVOT_TIE = 1e-4


def _degenerate_clusters(w2: np.ndarray) -> list[np.ndarray]:
    """Runs of ascending eigenvalues ``w2`` equal to round-off, each of two or more indices."""
    if len(w2) < 2:
        return []
    floor = ZERO_RTOL * np.abs(w2).max()
    same = np.diff(w2) <= DEGENERACY_RTOL * np.maximum(np.abs(w2[:-1]), np.abs(w2[1:])) + floor
    clusters, start = [], 0
    for i, joined in enumerate(np.append(same, False)):
        if not joined:
            if i > start:
                clusters.append(np.arange(start, i + 1))
            start = i + 1
    return clusters


def _canonical_basis(V: np.ndarray, D: np.ndarray) -> np.ndarray:
    """The canonical M-orthonormal basis of the eigenspace spanned by the columns of ``V``; ``D = M V``.

    An eigen-solver returns an arbitrary basis of a repeated eigenvalue's eigenspace, and any round-off
    (a root of the beam functions one unit in the last place away) turns it.  This basis depends on the
    space alone.  It is read from ``D``, the inner products of the modes with every trial function: unlike
    the Ritz coefficients, which the nearly dependent enriched basis leaves poorly determined, these
    depend on the shapes only.  Pivot trial functions are chosen greedily (the largest row of ``D``, then
    the largest once that row's direction is removed, ...; a rotation of ``V`` leaves the choice
    unchanged); in their ascending order, the basis is rotated so that ``D`` at the pivots is lower
    triangular with a positive diagonal.  The rotation is orthogonal, so the modes stay M-orthonormal.
    For a free slab's rigid modes the pivots are the heave, roll and pitch functions, (1, 1), (1, 2) and
    (2, 1) in this order.
    """
    rows = D.copy()
    pivots = []
    for _ in range(D.shape[1]):
        norms = np.linalg.norm(rows, axis=1)
        p = int(np.argmax(norms >= (1.0 - PIVOT_TIE) * norms.max()))
        pivots.append(p)
        u = rows[p] / norms[p]
        rows -= np.outer(rows @ u, u)
    pivots.sort()
    Q, R = np.linalg.qr(D[pivots].T)  # D[pivots] Q = Rᵀ, lower triangular
    return V @ (Q * np.where(np.diag(R) < 0, -1.0, 1.0))


# --------------------------------------------------------------------------------------------------
# Result


@dataclass
class PlateModes:
    """Natural frequencies and mass-normalised mode shapes of a slab (``Φᵀ M Φ = I``).

    Attributes
    ----------
    slab, theory, method, terms, springs : the inputs
    omega : ndarray (n_modes,) circular frequencies in rad/s, ascending
    vectors : ndarray (n_dof, n_modes) Ritz coefficients of each mode
    kind : ndarray of str: ``"rigid"`` (heave, pitch, roll; on springs the spring-supported rigid-body
        modes), ``"flexural"`` or ``"thickness_shear"`` (Mindlin second-spectrum modes, whose kinetic
        energy is mostly rotary inertia)
    dominant_terms : ndarray (n_modes, 2) the (m, n) of the largest deflection coefficient (1-based:
        m = 1 translation, m = 2 rotation, m ≥ 3 elastic beam functions)

    Examples
    --------
    On its 26 default springs the slab's heave is close to the rigid-body value ``sqrt(Σk / m) / 2π``:

    >>> from solver import Slab, SpringSupport, modal_analysis
    >>> from solver.track import SpringParameters
    >>> slab = Slab()
    >>> springs = SpringSupport(6.9e6, 7.5e4, SpringParameters().on(slab))
    >>> modes = modal_analysis(slab, springs=springs)
    >>> round(modes.floating_slab_frequency_hz, 2)
    11.25
    >>> rigid_heave_hz = np.sqrt(springs.total_stiffness / slab.mass) / (2 * np.pi)
    >>> bool(np.isclose(modes.floating_slab_frequency_hz, rigid_heave_hz, rtol=0.01))
    True
    >>> str(modes.kind[modes.heave]), modes.modal_damping_ratio
    ('rigid', 0.05)
    """

    slab: Slab
    theory: Theory
    method: Method
    terms: tuple[int, int]
    springs: SpringSupport | None
    basis: PlateBasis
    omega: np.ndarray
    vectors: np.ndarray
    kind: np.ndarray
    dominant_terms: np.ndarray
    rigid_fraction: np.ndarray = field(repr=False)
    vertical_mass_fraction: np.ndarray = field(repr=False)

    @property
    def heave(self) -> int:
        """Index of the heave mode: the rigid mode with the largest vertical effective mass."""
        return int(self.rigid[np.argmax(self.vertical_mass_fraction[self.rigid])])

    @property
    def floating_slab_frequency_hz(self) -> float:
        """Frequency of the heave mode (the "floating slab frequency"; zero for a free slab), Hz."""
        return float(self.frequencies_hz[self.heave])

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2 * np.pi)

    @property
    def rigid(self) -> np.ndarray:
        return np.nonzero(self.kind == "rigid")[0]

    @property
    def elastic(self) -> np.ndarray:
        """Indices of the flexural (elastic, non-rigid, not thickness-shear) modes, ascending."""
        return np.nonzero(self.kind == "flexural")[0]

    @property
    def rigid_frequencies_hz(self) -> np.ndarray:
        return self.frequencies_hz[self.rigid]

    @property
    def elastic_frequencies_hz(self) -> np.ndarray:
        return self.frequencies_hz[self.elastic]

    @property
    def omega_parameter(self) -> np.ndarray:
        """Ω = ω W²/π² sqrt(ρh/D) of every mode (paper Eq. 38)."""
        return self.slab.omega_parameter(self.omega)

    @property
    def modal_damping_ratio(self) -> float:
        return self.slab.damping_ratio

    def shapes_at(
        self, points: np.ndarray, modes: np.ndarray | None = None, field: str = "w", dx: int = 0, dy: int = 0
    ) -> np.ndarray:
        """Mass-normalised mode shapes at slab points ``(x, y)`` (m); shape (n_points, n_modes).

        ``field`` is ``"w"`` (deflection, m per unit modal coordinate) or, for Mindlin, ``"psix"`` /
        ``"psiy"`` (rotations).  ``modes`` selects columns (default: all).

        Examples
        --------
        Mode shapes are mass-normalised: the free slab's heave is ``1/sqrt(m)`` everywhere.

        >>> from solver import Slab, modal_analysis
        >>> modes = modal_analysis(Slab())
        >>> phi = modes.shapes_at([[1.0, 0.5], [8.0, 3.0]], modes.heave)
        >>> phi.shape, bool(np.allclose(np.abs(phi), 1 / np.sqrt(Slab().mass)))
        ((2,), True)
        >>> modes.shapes_at([[1.0, 0.5], [8.0, 3.0]]).shape  # (n_points, n_modes)
        (2, 533)
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        phi = self.basis.field_values(field, pts[:, 0], pts[:, 1], dx, dy)
        vec = self.vectors[self.basis.offsets[field]]
        return phi @ (vec if modes is None else vec[:, modes])

    def shapes_on_grid(
        self, nx: int = 41, ny: int = 15, modes: np.ndarray | None = None, field: str = "w"
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mode shapes on a regular ``nx × ny`` grid: ``(x, y, values)`` with values (n_modes, ny, nx).

        Examples
        --------
        >>> from solver import Slab, modal_analysis
        >>> x, y, values = modal_analysis(Slab()).shapes_on_grid(nx=5, ny=3, modes=[3, 4])
        >>> x.tolist(), y.tolist(), values.shape
        ([0.0, 2.265, 4.53, 6.795, 9.06], [0.0, 1.575, 3.15], (2, 3, 5))
        """
        x = np.linspace(0.0, self.slab.length, nx)
        y = np.linspace(0.0, self.slab.width, ny)
        gx, gy = np.meshgrid(x, y)
        vals = self.shapes_at(np.column_stack([gx.ravel(), gy.ravel()]), modes, field)
        return x, y, vals.T.reshape(-1, ny, nx)


def _deflection_content(basis: PlateBasis, w_coeff: np.ndarray, slab: Slab) -> tuple[np.ndarray, np.ndarray]:
    """Dominant (m, n) and vertical effective mass (kg) of each mode from its deflection coefficients.

    The dominant pair is the beam-function product with the largest L2 projection of w (not the
    largest raw coefficient: the enriched basis is not orthogonal).  The vertical effective mass is
    ``(∬ ρh w dA)²`` for a mass-normalised mode; the modal values sum to the slab mass.
    """
    fx, fy = basis.fields["w"]
    x, wx = _gauss(3 * len(fx) + 40, slab.length)
    y, wy = _gauss(3 * len(fy) + 40, slab.width)
    Fx, Fy = fx.at(x) * wx, fy.at(y) * wy
    gx = fx.at(x)[fx.index > 0] @ Fx.T  # ∫ X_m F_i dx, (beam members, all members)
    gy = fy.at(y)[fy.index > 0] @ Fy.T
    A = w_coeff.reshape(len(fx), len(fy), -1)
    proj = np.einsum("mi,nj,ijk->mnk", gx, gy, A)
    flat = np.abs(proj).reshape(-1, A.shape[2]).argmax(axis=0)
    m, n = np.unravel_index(flat, proj.shape[:2])
    dominant = np.column_stack([fx.index[fx.index > 0][m], fy.index[fy.index > 0][n]])
    vertical = (slab.density * slab.thickness * np.einsum("i,j,ijk->k", Fx.sum(axis=1), Fy.sum(axis=1), A)) ** 2
    return dominant, vertical


@single_threaded_blas
def modal_analysis(
    slab: Slab,
    theory: Theory = "mindlin",
    method: Method = "coupled",
    terms: tuple[int, int] | None = None,
    springs: SpringSupport | None = None,
    enrichment: Sequence[int] = ENRICHMENT_DEGREES,
) -> PlateModes:
    """Natural frequencies and mode shapes of a free slab, or of the slab on its springs.

    Parameters
    ----------
    slab : Slab
    theory : "mindlin" (thick plate, default) or "kirchhoff" (thin plate)
    method : "coupled" (full Rayleigh-Ritz, default) or "decoupled" (the paper's per-(m, n) problems)
    terms : (Nx, Ny) beam functions along x and y including the two rigid ones; default
        :func:`default_terms`
    springs : optional SpringSupport; adds ``k_ss Σ φ(x_b, y_b) φ(x_b, y_b)ᵀ`` to the stiffness

    Examples
    --------
    The reference slab, free: three rigid modes at 0 Hz, the first flexural mode (the (3, 1) beam-function
    pair, first bending along the length) at 23.5 Hz; the thin plate is stiffer (it has no shear deformation):

    >>> from solver import Slab, modal_analysis
    >>> modes = modal_analysis(Slab(length=9.06, width=3.15, thickness=0.5))
    >>> modes.rigid_frequencies_hz.tolist(), modes.terms
    ([0.0, 0.0, 0.0], (12, 8))
    >>> np.round(modes.elastic_frequencies_hz[:3], 2)
    array([23.55, 40.77, 63.87])
    >>> modes.dominant_terms[modes.elastic[0]].tolist()
    [3, 1]
    >>> bool(modal_analysis(Slab(), theory="kirchhoff").elastic_frequencies_hz[0] > modes.elastic_frequencies_hz[0])
    True
    """
    if method not in ("coupled", "decoupled"):
        raise ValueError(f"method must be 'coupled' or 'decoupled', got {method!r}")
    terms = tuple(terms or default_terms(slab, mindlin=theory == "mindlin"))
    # The decoupled method is the paper's: plain beam functions, one (m, n) at a time.
    basis = plate_basis(slab, theory, terms, enrichment if method == "coupled" else ())
    stiffness_form, mass_form = (mindlin_forms if theory == "mindlin" else kirchhoff_forms)(slab)
    K, M = assemble(basis, stiffness_form), assemble(basis, mass_form)
    if method == "decoupled":
        pairs = basis.index_pairs
        same = (pairs[:, None, 0] == pairs[None, :, 0]) & (pairs[:, None, 1] == pairs[None, :, 1])
        K, M = np.where(same, K, 0.0), np.where(same, M, 0.0)
        groups = [np.nonzero((pairs == p).all(axis=1))[0] for p in np.unique(pairs, axis=0)]
    else:
        groups = _blocks(K, M, basis.symmetry_class)
    w2, vectors = _solve(K, M, groups)
    # The free plate's null space (heave, pitch, roll) defines the rigid-body content of every mode.
    rigid_subspace = vectors[:, :3]
    if springs is not None and len(springs.positions):
        springs.check_inside(slab)
        phi = basis.field_values("w", springs.positions[:, 0], springs.positions[:, 1])
        s = basis.offsets["w"]
        K_springs = np.zeros_like(K)
        K_springs[s, s] = springs.stiffness * phi.T @ phi
        if method == "decoupled":
            K_springs = np.where(same, K_springs, 0.0)
        K = K + K_springs
        w2, vectors = _solve(K, M, groups if method == "decoupled" else _blocks(K, M, basis.symmetry_class))
    omega = np.sqrt(np.clip(w2, 0.0, None))
    rigid_fraction = np.sum((rigid_subspace.T @ M @ vectors) ** 2, axis=0)
    kind = np.full(len(omega), "flexural", dtype=object)
    if theory == "mindlin":
        rotary = sum(
            np.sum(
                vectors[basis.offsets[f]] * (M[basis.offsets[f], basis.offsets[f]] @ vectors[basis.offsets[f]]),
                axis=0,
            )
            for f in ("psix", "psiy")
        )
        kind[rotary > 0.5] = "thickness_shear"
    # The three rigid-body modes: the modes with the largest rigid-body content.
    kind[np.argsort(-rigid_fraction)[:3]] = "rigid"
    if springs is None:
        # A free plate's rigid-body eigenvalues are zero up to round-off: report them as exactly zero.
        omega[kind == "rigid"] = 0.0
    dominant, vertical_mass = _deflection_content(basis, vectors[basis.offsets["w"]], slab)
    return PlateModes(
        slab,
        theory,
        method,
        terms,
        springs,
        basis,
        omega,
        vectors,
        kind.astype(str),
        dominant,
        rigid_fraction,
        vertical_mass / slab.mass,
    )
