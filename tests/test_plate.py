"""Plate modal analysis against truth: published thin-plate values, exact beam limits (ν = 0), the
thin-plate limit of the thick plate, mass normalisation by independent quadrature, rigid-body modes,
springs, convergence from above."""

import numpy as np
import pytest

from solver import Slab, SpringSupport, modal_analysis
from solver.beams import euler_free_free_roots, timoshenko_free_free_roots, timoshenko_parameters

REFERENCE_SLAB = Slab()  # 9.06 × 3.15 × 0.5 m, E = 36 GPa, ν = 0.2, ρ = 2500 kg/m³

# FFFF square plate, ν = 0.3, λ = ω a² sqrt(ρh/D): Leissa (1973) / Narita; the two 34.801 are a pair.
LEISSA_SQUARE = [13.468, 19.596, 24.270, 34.801, 34.801, 61.093]


def _lambda(modes, slab):
    return modes.omega[modes.elastic] * slab.length**2 * np.sqrt(slab.density * slab.thickness / slab.flexural_rigidity)


@pytest.mark.parametrize("terms", [(6, 6), (10, 10)])
def test_kirchhoff_square_plate_matches_leissa(terms):
    slab = Slab(length=1.0, width=1.0, thickness=0.01, poisson_ratio=0.3)
    lam = _lambda(modal_analysis(slab, "kirchhoff", terms=terms), slab)[:6]
    np.testing.assert_allclose(lam, LEISSA_SQUARE, rtol=3e-3)  # the 0.3 %
    np.testing.assert_allclose(lam, LEISSA_SQUARE, rtol=5e-5)  # what it actually reaches


def test_plain_beam_functions_converge_slowly_and_the_enrichment_fixes_it():
    """Why the basis is enriched (docs/validation.md): beam functions impose X'' = 0 at free edges."""
    slab = Slab(length=1.0, width=1.0, thickness=0.01, poisson_ratio=0.3)
    plain = _lambda(modal_analysis(slab, "kirchhoff", terms=(16, 16), enrichment=()), slab)[:6]
    enriched = _lambda(modal_analysis(slab, "kirchhoff", terms=(6, 6)), slab)[:6]
    err_plain = np.abs(plain / LEISSA_SQUARE - 1).max()
    err_enriched = np.abs(enriched / LEISSA_SQUARE - 1).max()
    assert err_plain > 2e-3 > 50 * err_enriched


@pytest.mark.parametrize("theory", ["kirchhoff", "mindlin"])
def test_with_zero_poisson_ratio_the_plate_contains_the_exact_beam_modes(theory):
    """ν = 0: modes uniform across the width are beam modes (Euler or Timoshenko, same κ)."""
    slab = Slab(length=6.0, width=2.0, thickness=0.4, poisson_ratio=0.0)
    modes = modal_analysis(slab, theory, terms=(10, 6))
    scale = np.sqrt(slab.flexural_rigidity / (slab.density * slab.thickness)) / slab.length**2
    if theory == "kirchhoff":
        beam = euler_free_free_roots(6) ** 2 * scale
    else:
        r2, s2 = timoshenko_parameters(slab.length, slab.thickness, 0.0, slab.shear_factor)
        beam = timoshenko_free_free_roots(6, r2, s2) * scale
    plate = modes.omega[modes.elastic]
    for w in beam:
        assert np.min(np.abs(plate / w - 1)) < 1e-9, f"beam frequency {w:.6g} rad/s missing"


def test_mindlin_tends_to_kirchhoff_as_the_plate_gets_thin():
    """The thick-plate correction vanishes like (h/λ)²: halving h quarters the difference."""
    diff = {}
    for h in (0.1, 0.05, 0.02):
        slab = Slab(thickness=h)
        thick = modal_analysis(slab, "mindlin").elastic_frequencies_hz[:20]
        thin = modal_analysis(slab, "kirchhoff").elastic_frequencies_hz[:20]
        diff[h] = np.abs(thick / thin - 1).max()
        assert np.all(thick < thin)  # shear and rotary inertia only ever lower the frequencies
    assert diff[0.02] < 1e-3
    assert 0.2 < diff[0.05] / diff[0.1] < 0.35
    assert 0.1 < diff[0.02] / diff[0.05] < 0.2


def _quadrature_mass(modes, n=60):
    """∬ ρh w_i w_j + ρJ (ψx_i ψx_j + ψy_i ψy_j) dA on a Gauss grid, from the evaluated shapes only."""
    s = modes.slab
    gx, wx = np.polynomial.legendre.leggauss(n)
    x, y = 0.5 * s.length * (gx + 1), 0.5 * s.width * (gx + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    weights = np.outer(0.5 * s.length * wx, 0.5 * s.width * wx).ravel()
    w = modes.shapes_at(pts)
    m = s.density * s.thickness * (w * weights[:, None]).T @ w
    if modes.theory == "mindlin":
        for f in ("psix", "psiy"):
            p = modes.shapes_at(pts, field=f)
            m += s.density * s.thickness**3 / 12 * (p * weights[:, None]).T @ p
    return m


@pytest.mark.parametrize("theory", ["mindlin", "kirchhoff"])
@pytest.mark.parametrize("method", ["coupled", "decoupled"])
def test_mode_shapes_are_mass_normalised(theory, method):
    modes = modal_analysis(REFERENCE_SLAB, theory, method)
    keep = np.concatenate([modes.rigid, modes.elastic[:25]])
    m = _quadrature_mass(modes)[np.ix_(keep, keep)]
    if method == "coupled":
        np.testing.assert_allclose(m, np.eye(len(keep)), atol=1e-8)
    else:
        # Decoupled modes are single (m, n) products: each has unit mass, but the couplings it drops
        # make them only approximately orthogonal (exactly so for the L2-orthogonal Euler functions).
        np.testing.assert_allclose(np.diag(m), 1.0, atol=1e-8)
        if theory == "kirchhoff":
            np.testing.assert_allclose(m, np.eye(len(keep)), atol=1e-8)


@pytest.mark.parametrize("theory", ["mindlin", "kirchhoff"])
def test_a_free_plate_has_exactly_three_rigid_modes(theory):
    modes = modal_analysis(REFERENCE_SLAB, theory)
    f = modes.frequencies_hz
    assert np.count_nonzero(f < 1e-3 * f[modes.elastic[0]]) == 3
    assert modes.rigid.tolist() == [0, 1, 2]
    assert np.all(modes.rigid_fraction[modes.rigid] > 1 - 1e-9)
    # the rigid modes are heave, pitch and roll: w = a + b (x − L/2) + c (y − W/2), no bending
    pts = np.random.default_rng(0).uniform([0, 0], [REFERENCE_SLAB.length, REFERENCE_SLAB.width], (30, 2))
    w = modes.shapes_at(pts, modes.rigid)
    design = np.column_stack([np.ones(30), pts])
    residual = w - design @ np.linalg.lstsq(design, w, rcond=None)[0]
    assert np.abs(residual).max() < 1e-9 * np.abs(w).max()


def _spring_layout(slab, pitch=0.65, end=0.63, offsets=(-1.08, 1.08)):
    xs = np.arange(end, slab.length - end + 1e-9, pitch)
    return np.array([(x, slab.width / 2 + o) for x in xs for o in offsets])


def test_heave_on_springs_of_a_stiff_slab_is_the_rigid_body_estimate():
    stiff = Slab(youngs_modulus=3.6e13)  # 1000 × stiffer: the slab moves as a rigid body
    springs = SpringSupport(6.9e6, 7.5e4, _spring_layout(stiff))
    modes = modal_analysis(stiff, "mindlin", springs=springs)
    estimate = np.sqrt(springs.total_stiffness / stiff.mass) / (2 * np.pi)
    assert modes.floating_slab_frequency_hz == pytest.approx(estimate, rel=1e-5)
    # pitch and roll of a rigid slab on the springs: sqrt(k Σ d² / J) / 2π, with the Mindlin plate's
    # rotary inertia in J = m (L² + h²) / 12 (resp. W)
    d = springs.positions - [stiff.length / 2, stiff.width / 2]
    J = stiff.mass * (np.array([stiff.length, stiff.width]) ** 2 + stiff.thickness**2) / 12
    rot = np.sqrt(springs.stiffness * (d**2).sum(axis=0) / J) / (2 * np.pi)
    np.testing.assert_allclose(modes.rigid_frequencies_hz, np.sort([estimate, *rot]), rtol=1e-4)


def test_springs_on_the_real_slab_lower_nothing_and_raise_rigid_modes():
    springs = SpringSupport(6.9e6, 7.5e4, _spring_layout(REFERENCE_SLAB))
    free = modal_analysis(REFERENCE_SLAB, "mindlin")
    held = modal_analysis(REFERENCE_SLAB, "mindlin", springs=springs)
    # Adding stiffness can only raise eigenvalues (Rayleigh's theorem), mode by mode in sorted order.
    assert np.all(held.frequencies_hz[:30] >= free.frequencies_hz[:30] - 1e-9)
    heave = held.floating_slab_frequency_hz
    assert 0.9 * np.sqrt(springs.total_stiffness / REFERENCE_SLAB.mass) / (2 * np.pi) < heave
    assert heave < np.sqrt(springs.total_stiffness / REFERENCE_SLAB.mass) / (2 * np.pi) * 1.0001


@pytest.mark.parametrize("theory", ["mindlin", "kirchhoff"])
def test_coupled_ritz_converges_from_above(theory):
    slab = REFERENCE_SLAB
    previous = None
    for nx, ny in [(6, 4), (8, 6), (12, 8)]:
        f = modal_analysis(slab, theory, terms=(nx, ny)).elastic_frequencies_hz[:12]
        if previous is not None:
            assert np.all(f <= previous * (1 + 1e-10))
        previous = f


def test_decoupled_is_the_papers_single_term_problem():
    """Decoupled Kirchhoff = Rayleigh quotient of one product X_m Y_n (paper Eq. B8)."""
    slab = REFERENCE_SLAB
    modes = modal_analysis(slab, "kirchhoff", "decoupled", terms=(8, 6))
    from solver.beams import free_free_beam_functions

    bx, by = free_free_beam_functions(8, slab.length), free_free_beam_functions(6, slab.width)
    g, wq = np.polynomial.legendre.leggauss(120)
    xi, wq = 0.5 * (g + 1), 0.5 * wq
    L, W, D, nu = slab.length, slab.width, slab.flexural_rigidity, slab.poisson_ratio

    def integral(fa, fb, da, db, length):
        return (fa(xi, da) * fb(xi, db) * wq).sum(axis=1) * length / length ** (da + db)

    rows = []
    for m in range(8):
        for n in range(6):
            if m < 2 and n < 2 and (m, n) != (1, 1):
                continue  # rigid
            ix = lambda a, b, m=m: integral(bx.X, bx.X, a, b, L)[m]  # noqa: E731
            iy = lambda a, b, n=n: integral(by.X, by.X, a, b, W)[n]  # noqa: E731
            k = D * (
                ix(2, 2) * iy(0, 0)
                + ix(0, 0) * iy(2, 2)
                + 2 * nu * ix(2, 0) * iy(0, 2)
                + 2 * (1 - nu) * ix(1, 1) * iy(1, 1)
            )
            rows.append(np.sqrt(k / (slab.density * slab.thickness * ix(0, 0) * iy(0, 0))))
    np.testing.assert_allclose(np.sort(rows)[:20], modes.omega[modes.elastic][:20], rtol=1e-9)


def test_shapes_are_vectorised_over_points_and_modes():
    modes = modal_analysis(REFERENCE_SLAB, "mindlin")
    pts = np.array([[0.305, 0.825], [4.53, 2.325], [9.06, 3.15]])
    together = modes.shapes_at(pts)
    one_by_one = np.vstack([modes.shapes_at(p) for p in pts])
    assert together.shape == (3, len(modes.omega))
    np.testing.assert_allclose(together, one_by_one, rtol=0, atol=1e-11 * np.abs(together).max())
    x, y, grid = modes.shapes_on_grid(21, 7, modes.elastic[:4])
    assert grid.shape == (4, 7, 21) and x[-1] == REFERENCE_SLAB.length and y[-1] == REFERENCE_SLAB.width


def test_dominant_terms_of_the_first_modes():
    """First free-slab modes: first bending (3,1), first twist (2,2), second bending (4,1)."""
    modes = modal_analysis(REFERENCE_SLAB, "mindlin")
    assert [tuple(t) for t in modes.dominant_terms[modes.elastic[:3]]] == [(3, 1), (2, 2), (4, 1)]


def test_thickness_shear_modes_are_flagged_not_reported_as_flexural():
    slab = Slab(length=3.15, width=3.15, thickness=0.8)
    modes = modal_analysis(slab, "mindlin", terms=(6, 5))
    ts = modes.frequencies_hz[modes.kind == "thickness_shear"]
    f_ts = np.sqrt(12 * slab.shear_factor * slab.shear_modulus / (slab.density * slab.thickness**2)) / (2 * np.pi)
    assert len(ts) > 0 and ts.min() > 0.9 * f_ts


def test_the_quadrature_rule_is_computed_once_per_order_and_read_only():
    from solver.plate import _leggauss

    x, w = _leggauss(37)
    assert _leggauss(37)[0] is x  # cached: the same arrays
    ref_x, ref_w = np.polynomial.legendre.leggauss(37)
    assert np.array_equal(x, ref_x) and np.array_equal(w, ref_w)
    with pytest.raises(ValueError, match="read-only"):
        x[0] = 0.0
