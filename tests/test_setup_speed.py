"""Structure of the simulation set-up (issue 14): one modal analysis per distinct slab design, and the
mirror-pair shortcut of the force kernel only where the fastener layout is symmetric.  No timing here:
``bench/simulation.py`` measures the speed."""

import numpy as np
import pytest

from solver import _kernels, track
from solver.contact import ContactParameters
from solver.dynamics import CoupledSystem
from solver.irregularity import random_irregularity
from solver.track import FloatingSlabTrack, TrackModel
from solver.vehicle import Vehicle


@pytest.fixture
def counted(monkeypatch):
    """``solver.track.modal_analysis`` counting its calls, on an empty cache."""
    calls = []
    real = track.modal_analysis

    def counting(slab, *args, **kwargs):
        calls.append(slab)
        return real(slab, *args, **kwargs)

    monkeypatch.setattr(track, "modal_analysis", counting)
    track.slab_modes.cache_clear()
    yield calls
    track.slab_modes.cache_clear()


def test_one_modal_analysis_per_distinct_slab_design(counted):
    small = FloatingSlabTrack(n_slabs=24, slab_cutoff_hz=100.0)
    tm = TrackModel(small)
    assert len(counted) == 1  # 24 slabs of one design: one analysis
    assert tm.phi_pads.shape[-1] == tm.n_slab_modes
    TrackModel(FloatingSlabTrack(n_slabs=3, slab_cutoff_hz=100.0))  # another track of the same design
    assert len(counted) == 1
    thicker = TrackModel(small.with_slab(thickness=0.4))
    assert len(counted) == 2  # a new design: its own analysis, its own modes
    assert not np.allclose(thicker.slab_omega[3:6], tm.slab_omega[3:6])
    TrackModel(FloatingSlabTrack(n_slabs=2, slab_cutoff_hz=100.0, theory="kirchhoff"))
    assert len(counted) == 3  # the theory is part of the design


def test_cached_modes_equal_a_fresh_analysis(counted):
    design = FloatingSlabTrack(n_slabs=2, slab_cutoff_hz=100.0)
    first, second = TrackModel(design), TrackModel(design)
    assert second.modes is first.modes and len(counted) == 1
    fresh = track.modal_analysis(design.slab, design.theory, design.method, design.terms)
    np.testing.assert_array_equal(second.modes.omega, fresh.omega)


def test_mirror_pairs_of_the_default_layouts():
    for n_slabs in (1, 3, 8, 24):
        tm = TrackModel(FloatingSlabTrack(n_slabs=n_slabs, slab_cutoff_hz=100.0))
        left, right = _kernels.mirror_pairs(tm.fastener_x, tm.track.rail_length)
        nf = tm.n_fasteners
        assert len(left) == (nf + 1) // 2  # symmetric: half the fasteners carry the product
        assert sorted(np.concatenate([left, right[right >= 0]]).tolist()) == list(range(nf))
        L = tm.track.rail_length
        pairs = right >= 0
        np.testing.assert_allclose(tm.fastener_x[right[pairs]], L - tm.fastener_x[left[pairs]], atol=1e-9 * L)
        # the identity the kernel relies on: mode n at L − x is (−1)^(n+1) times mode n at x
        n = np.arange(1, tm.n + 1)
        mirrored = tm.fastener_sine[right[pairs]]
        np.testing.assert_allclose(mirrored, tm.fastener_sine[left[pairs]] * (-1.0) ** (n + 1), atol=1e-11)


def test_mirror_pairs_fall_back_on_an_asymmetric_layout():
    x = np.array([0.5, 1.0, 2.0, 3.9])
    left, right = _kernels.mirror_pairs(x, 4.0)
    assert left.tolist() == [0, 1, 2, 3] and (right == -1).all()


@pytest.mark.skipif(not _kernels.COMPILED, reason="numba is not installed")
def test_kernel_without_mirror_pairs_matches_the_reference(monkeypatch):
    """The plain-product path of the kernel (an asymmetric layout) against the NumPy reference."""
    monkeypatch.setattr(_kernels, "mirror_pairs", lambda x, length: (np.arange(len(x)), np.full(len(x), -1)))
    tm = TrackModel(FloatingSlabTrack(n_slabs=3, slab_cutoff_hz=600.0))
    irr = random_irregularity(40.0, 0.25, class_=6, short_wave=False, seed=3)
    system = CoupledSystem(Vehicle(), tm, ContactParameters(), irr, 22.22, x_front=23.9)
    assert system._kernel_usable() and int(system._ci[_kernels.HEADER.index("nh")]) == tm.n_fasteners
    rng = np.random.default_rng(2)
    X, V = 1e-4 * rng.standard_normal(system.n_dof), 1e-2 * rng.standard_normal(system.n_dof)
    F, F_ref = system.forces(X, V, 0.05), system.forces_reference(X, V, 0.05)
    for name, sl in system.slices.items():
        np.testing.assert_allclose(F[sl], F_ref[sl], rtol=0, atol=1e-12 * np.abs(F_ref[sl]).max(), err_msg=name)
