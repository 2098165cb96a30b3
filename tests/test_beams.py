"""Free-free beam functions against truth: published roots, the differential equations and boundary
conditions they must satisfy, orthogonality, and an independent 1-D finite element model."""

import numpy as np
import pytest

from solver.beams import (
    count_roots_below_cutoff,
    euler_free_free_roots,
    free_free_beam_functions,
    frequency_equation,
    second_spectrum_cutoff,
    timoshenko_free_free_roots,
    timoshenko_parameters,
)
from tests.reference.timoshenko_fe import timoshenko_free_free_b

# cos λ cosh λ = 1, published to 15 digits (e.g. Blevins, Formulas for natural frequency and mode shape).
EULER_ROOTS = [
    4.730040744862704,
    7.853204624095838,
    10.995607838001671,
    14.137165491257464,
    17.278759657399482,
]


def _gauss01(n):
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1), 0.5 * w


def test_euler_roots_match_published_values():
    roots = euler_free_free_roots(5)
    np.testing.assert_allclose(roots, EULER_ROOTS, rtol=1e-12)
    # The 7-digit values, to the 1e-8 relative their rounding allows.
    assert np.all(np.abs(roots - [4.730041, 7.853205, 10.995608, 14.137165, 17.278760]) < 5e-7)


def test_euler_roots_tend_to_the_asymptote_without_gaps():
    roots = euler_free_free_roots(40)
    j = np.arange(1, 41)
    # λ_j → (j + ½)π with an error ~ 2 (−1)^j e^{−λ}: no root missed or duplicated.
    np.testing.assert_allclose(roots, (j + 0.5) * np.pi, atol=0.02)
    assert np.all(np.diff(roots) > 3.0)


def test_timoshenko_reduces_to_euler_for_vanishing_shear():
    r2, s2 = timoshenko_parameters(1.0, 1e-5, 0.3, 5 / 6)
    np.testing.assert_allclose(np.sqrt(timoshenko_free_free_roots(5, r2, s2)), EULER_ROOTS, rtol=1e-8)


@pytest.mark.parametrize("h_over_l", [0.05, 0.1, 0.2])
def test_timoshenko_roots_match_an_independent_finite_element_model(h_over_l):
    r2, s2 = timoshenko_parameters(1.0, h_over_l, 0.2, 5 / 6)
    ours = timoshenko_free_free_roots(6, r2, s2)
    reference = timoshenko_free_free_b(h_over_l, 0.2, 5 / 6, 6)
    np.testing.assert_allclose(ours, reference, rtol=1e-6)


def test_second_spectrum_cutoff_is_a_clear_error():
    r2, s2 = timoshenko_parameters(1.0, 0.2, 0.2, 5 / 6)
    available = count_roots_below_cutoff(r2, s2)
    assert available == 6
    roots = timoshenko_free_free_roots(available, r2, s2)
    assert roots[-1] < second_spectrum_cutoff(r2, s2)
    with pytest.raises(ValueError, match="cut-off"):
        timoshenko_free_free_roots(available + 1, r2, s2)
    with pytest.raises(ValueError, match="cut-off"):
        free_free_beam_functions(available + 3, 1.0, r2, s2)


@pytest.mark.parametrize("h_over_l", [0.02, 0.1, 0.2])
def test_timoshenko_modes_satisfy_the_equations_and_free_end_conditions(h_over_l):
    r2, s2 = timoshenko_parameters(1.0, h_over_l, 0.25, 5 / 6)
    n = 2 + count_roots_below_cutoff(r2, s2, limit=30)
    f = free_free_beam_functions(n, 1.0, r2, s2)
    xi = np.linspace(0, 1, 11)
    b = f.b[2:, None]
    X = [f.X(xi, d)[2:] for d in range(3)]
    P = [f.Psi(xi, d)[2:] for d in range(3)]
    scale = np.abs(X[2]).max(axis=1, keepdims=True)
    # X'' − Ψ' + b² s² X = 0   and   s² Ψ'' + X' − (1 − b² r² s²) Ψ = 0
    assert np.abs(X[2] - P[1] + b**2 * s2 * X[0]).max() < 1e-10 * scale.max()
    assert np.abs(s2 * P[2] + X[1] - (1 - b**2 * r2 * s2) * P[0]).max() < 1e-10 * scale.max()
    ends = np.array([0.0, 1.0])
    assert np.abs(f.Psi(ends, 1)[2:]).max() < 1e-9 * np.abs(P[1]).max()  # moment-free
    assert np.abs((f.X(ends, 1) - f.Psi(ends))[2:]).max() < 1e-9 * np.abs(X[1]).max()  # shear-free


def test_timoshenko_modes_are_orthogonal_in_the_beam_mass_inner_product():
    r2, s2 = timoshenko_parameters(1.0, 0.05, 0.2, 5 / 6)
    f = free_free_beam_functions(20, 1.0, r2, s2)
    xi, w = _gauss01(300)
    X, P = f.X(xi), f.Psi(xi)
    # ρA∫w_i w_j + ρI∫ψ_i ψ_j ∝ ∫X_i X_j + r²∫Ψ_i Ψ_j (w = l X, ψ = Ψ)
    mass = (X * w) @ X.T + r2 * (P * w) @ P.T
    off = mass - np.diag(np.diag(mass))
    assert np.abs(off).max() < 1e-10
    np.testing.assert_allclose(np.diag((X * w) @ X.T), 1.0, rtol=1e-12)


def test_forty_euler_functions_keep_all_digits():
    """High modes in the textbook cosh/sinh form lose every digit; the e^{−kξ} form must not."""
    f = free_free_beam_functions(42, 1.0)
    xi, w = _gauss01(400)
    X = f.X(xi)
    np.testing.assert_allclose((X * w) @ X.T, np.eye(42), atol=1e-11)
    ends = np.array([0.0, 1.0])
    lam = np.sqrt(f.b[2:, None])
    assert np.abs(f.X(ends, 2)[2:] / lam**2).max() < 1e-11
    assert np.abs(f.X(ends, 3)[2:] / lam**3).max() < 1e-11
    # Stiffness orthogonality: ∫X_i'' X_j'' = λ_i⁴ δ_ij.
    k = (f.X(xi, 2) * w) @ f.X(xi, 2).T
    np.testing.assert_allclose(np.diag(k)[2:], f.b[2:] ** 2, rtol=1e-10)
    assert np.abs(k - np.diag(np.diag(k))).max() < 1e-9 * f.b[-1] ** 2


def test_rigid_modes_and_parity():
    f = free_free_beam_functions(8, 2.0, *timoshenko_parameters(2.0, 0.1, 0.2, 5 / 6))
    xi = np.array([0.0, 0.3, 1.0])
    np.testing.assert_allclose(f.X(xi)[0], 1.0)
    np.testing.assert_allclose(f.X(xi)[1], np.sqrt(3) * (1 - 2 * xi))
    np.testing.assert_allclose(f.Psi(xi)[0], 0.0)
    np.testing.assert_allclose(f.Psi(xi)[1], -2 * np.sqrt(3))  # = X2': no shear strain
    assert f.parity.tolist() == [1, -1, 1, -1, 1, -1, 1, -1]


def test_frequency_equation_is_bounded_and_vanishes_at_the_rigid_limit():
    r2, s2 = timoshenko_parameters(1.0, 0.1, 0.2, 5 / 6)
    b = np.linspace(1e-3, 0.99 * second_spectrum_cutoff(r2, s2), 5000)
    f = frequency_equation(b, r2, s2)
    assert np.all(np.isfinite(f))
    assert abs(frequency_equation(1e-4, r2, s2)) < 1e-6
