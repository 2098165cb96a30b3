"""The track stiffness assembled from its parts (``TrackModel.stiffness``) and the structured static solve
(``solver._static.TrackSolver``), against independent methods: the finite-difference columns of the force
function (``track_stiffness``: the track is linear, so a unit step gives a column exactly, to round-off) and
a dense LU solve.  No timing here: ``bench/simulation.py`` measures the set-up."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from solver import _kernels
from solver._static import TrackSolver, _cholesky_vlt
from solver.contact import ContactParameters
from solver.dynamics import CoupledSystem, parked_system, static_equilibrium, track_stiffness
from solver.irregularity import TrackIrregularity, random_irregularity
from solver.track import FloatingSlabTrack, SpringParameters, TrackModel
from solver.vehicle import Vehicle

TRACKS = {
    "one slab": FloatingSlabTrack(n_slabs=1, slab_cutoff_hz=300.0),
    "three slabs, own rail modes": FloatingSlabTrack(n_slabs=3, slab_cutoff_hz=600.0, rail_modes=57),
    # off-centre rails, an irregular spring layout and no approach track: nothing symmetric to lean on
    "asymmetric": FloatingSlabTrack(
        n_slabs=2,
        slab_cutoff_hz=400.0,
        rail_offsets=(-0.6, 0.8),
        approach_length=0.0,
        springs=SpringParameters(positions=((0.7, 0.5), (4.0, 2.9), (8.1, 0.6), (8.5, 2.6), (2.2, 1.4))),
    ),
}


def _blocks(system: CoupledSystem) -> dict[str, slice]:
    """The track's DOF blocks, as slices of the track vector."""
    t0 = system.slices["rail_v"].start
    return {k: slice(s.start - t0, s.stop - t0) for k, s in system.slices.items() if k != "vehicle"}


@pytest.fixture(params=list(TRACKS), scope="module")
def track(request):
    return TrackModel(TRACKS[request.param])


@pytest.mark.parametrize("forces", ["kernel", "reference"])
def test_assembled_stiffness_equals_the_force_functions_unit_steps(track, forces):
    """Block by block (each against its own largest entry): rails' bending and torsion with their pads, the
    rail-slab couplings through the pads, the slab modes on their springs, the slabs' rigid lateral motion."""
    system = parked_system(track)
    if forces == "reference":
        system.use_kernel = False  # the NumPy force function
    elif not _kernels.COMPILED:
        pytest.skip("numba is not installed")
    K_fd, tr = track_stiffness(system)
    K = track.stiffness.matrix()
    assert K.shape == K_fd.shape and np.array_equal(tr, np.arange(system.slices["rail_v"].start, system.n_dof))
    np.testing.assert_allclose(K, K_fd, rtol=0, atol=1e-12 * np.abs(K_fd).max())
    for row, rs in _blocks(system).items():
        for col, cs in _blocks(system).items():
            scale = np.abs(K_fd[rs, cs]).max()
            if scale == 0:
                assert not K[rs, cs].any(), (row, col)
                continue
            np.testing.assert_allclose(K[rs, cs], K_fd[rs, cs], rtol=0, atol=1e-10 * scale, err_msg=f"{row}, {col}")
    assert np.array_equal(K, K.T)  # assembled symmetric (Maxwell-Betti), not merely to round-off


def test_products_and_diagonal_by_blocks_equal_the_dense_matrix(track):
    Ks = track.stiffness
    K = Ks.matrix()
    x = np.random.default_rng(4).standard_normal((Ks.n, 3))
    np.testing.assert_allclose(Ks.apply(x), K @ x, rtol=0, atol=1e-12 * np.abs(K @ x).max())
    np.testing.assert_allclose(Ks.apply(x[:, 0]), K @ x[:, 0], rtol=0, atol=1e-12 * np.abs(K @ x[:, 0]).max())
    np.testing.assert_array_equal(Ks.diagonal(), np.diag(K))


def test_structured_solve_equals_a_dense_solve(track):
    """Slabs eliminated slab by slab, the rails' Schur complement factorised: against LU of the dense K_t."""
    K = track_stiffness(parked_system(track))[0]
    solve = TrackSolver(track.stiffness)
    b = K @ np.random.default_rng(5).standard_normal((len(K), 4))
    ref = np.linalg.solve(K, b)
    np.testing.assert_allclose(solve(b), ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    np.testing.assert_allclose(solve(b[:, 1]), ref[:, 1], rtol=0, atol=1e-10 * np.abs(ref[:, 1]).max())


def test_a_track_without_stiffness_on_a_dof_is_refused():
    """Slabs on springs without horizontal stiffness and pads without lateral stiffness: the slabs' rigid
    lateral motion has no stiffness at all, K_t is singular and the structured factorisation says so."""
    design = dataclasses.replace(
        FloatingSlabTrack(n_slabs=2, slab_cutoff_hz=100.0),
        springs=SpringParameters(horizontal_stiffness=0.0),
        fasteners=dataclasses.replace(FloatingSlabTrack().fasteners, lateral_stiffness=0.0),
    )
    with pytest.raises(np.linalg.LinAlgError):
        TrackSolver(TrackModel(design).stiffness)


@pytest.mark.skipif(not _kernels.COMPILED, reason="numba is not installed")
@pytest.mark.parametrize("cars", [1, 2])
def test_static_equilibrium_by_the_structured_solve_equals_the_dense_route(cars):
    """The car(s) at rest on the track: Woodbury over the contact + the structured K_t solve, against the NumPy
    forces with the dense Jacobian (differences on every DOF) and its LU."""
    tm = TrackModel(FloatingSlabTrack(n_slabs=5, slab_cutoff_hz=300.0))  # 58 m of rail: both cars on it
    raw = random_irregularity(tm.track.rail_length, 0.25, class_=6, short_wave=False, seed=3)
    # a tenth of class 6, not faded in: every wheel of the start guess is in contact (the chord iteration's
    # start, as in simulate, where the irregularity fades in under the train)
    irr = TrackIrregularity(
        raw.x, *(0.1 * np.asarray(getattr(raw, k)) for k in ("z_left", "z_right", "y_left", "y_right"))
    )
    x_front = 23.9 + (cars - 1) * Vehicle().params.car_length
    system = CoupledSystem(Vehicle(), tm, ContactParameters(), irr, 22.22, x_front=x_front, cars=cars)
    assert system._track_cholesky() is not None
    X_fast = static_equilibrium(system)
    dense = dataclasses.replace(system)
    dense.use_kernel = False
    X_dense = static_equilibrium(dense)
    np.testing.assert_allclose(X_fast, X_dense, rtol=0, atol=1e-9 * np.abs(X_dense).max())


@pytest.mark.parametrize("coupled", [False, True])
def test_block_cholesky_of_the_rails_equals_the_dense_one(coupled):
    """The factor by blocks (vertical and lateral modes uncoupled) against LAPACK's on the whole matrix; with
    a vertical-lateral coupling the dense factor is taken."""
    rng = np.random.default_rng(6)
    n = 7
    A = rng.standard_normal((3 * n, 3 * n))
    S = A @ A.T + 3 * n * np.eye(3 * n)
    if not coupled:
        S[:n, n : 2 * n] = S[n : 2 * n, :n] = 0.0
    R = _cholesky_vlt(S, n)
    np.testing.assert_allclose(R, scipy.linalg.cholesky(S), rtol=0, atol=1e-12 * np.abs(R).max())
    np.testing.assert_array_equal(R, np.triu(R))
