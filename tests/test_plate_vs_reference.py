"""The product's Mindlin and Kirchhoff models against the independent Legendre-polynomial Ritz model of
``tests/reference`` (different basis, point-wise B-matrix assembly, converged to ~1e-6)."""

import numpy as np
import pytest

from solver import Slab, SpringSupport, modal_analysis
from tests.reference.legendre_plate import reference_elastic_hz, reference_plate_frequencies

W = 3.15


def _reference(slab, theory, springs=None):
    return reference_elastic_hz(slab, theory, springs=springs, n_modes=20)


@pytest.mark.parametrize("theory", ["mindlin", "kirchhoff"])
def test_reference_slab_first_20_modes_within_half_a_percent(theory):
    slab = Slab()  # 9.06 × 3.15 × 0.5 m
    ours = modal_analysis(slab, theory).elastic_frequencies_hz[:20]
    err = ours / _reference(slab, theory) - 1
    assert np.all(err < 5e-3)  # the target
    assert np.all(err < 5e-4)  # what the default basis actually reaches (0.02 % measured)
    assert np.all(err > -1e-6)  # Ritz bounds from above: a frequency below the converged one is a bug


@pytest.mark.slow
@pytest.mark.parametrize(
    ("thickness_ratio", "aspect_ratio"), [(0.05, 1.0), (0.05, 8.0), (0.1, 4.0), (0.25, 1.0), (0.25, 8.0)]
)
def test_mindlin_over_the_range_of_slab_proportions(thickness_ratio, aspect_ratio):
    slab = Slab(length=aspect_ratio * W, width=W, thickness=thickness_ratio * W)
    err = modal_analysis(slab, "mindlin").elastic_frequencies_hz[:20] / _reference(slab, "mindlin") - 1
    assert np.all(err < 5e-3) and np.all(err > -1e-6)


def test_slab_on_springs_against_the_reference():
    slab = Slab()
    xs = np.arange(0.63, 8.44, 0.65)
    positions = np.array([(x, y) for x in xs for y in (0.495, 2.655)])
    springs = SpringSupport(6.9e6, 7.5e4, positions)
    modes = modal_analysis(slab, "mindlin", springs=springs)
    ref = reference_plate_frequencies(
        9.06,
        W,
        0.5,
        3.6e10,
        0.2,
        2500,
        theory="mindlin",
        springs=np.column_stack([positions, np.full(len(positions), 6.9e6)]),
    )
    np.testing.assert_allclose(modes.rigid_frequencies_hz, ref["rigid_hz"], rtol=1e-4)
    np.testing.assert_allclose(modes.elastic_frequencies_hz[:20], ref["elastic_hz"], rtol=5e-4)
