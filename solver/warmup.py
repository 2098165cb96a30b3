"""Build (or find) the time-stepping kernels before the first real run.

``python -m solver.warmup`` first builds the kernels ahead of time for this source (:mod:`solver._aot`, about
6 s once; a process then loads them without importing Numba), then runs a few steps of a tiny simulation
through the library's own code path, so that whichever kernels this process uses are ready: the
ahead-of-time build, or — where it cannot be made (no C compiler) or ``CVFST_KERNELS=jit`` — Numba's JIT,
compiled for the argument types real runs use and written to its cache.  Both live in the kernel cache
(``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR`` where the package directory is read-only).
``make install`` and the Docker image run it once; a worker runs it before it takes its first job, so no
user pays the ~20 s JIT compile inside a job whose estimate did not include it.
"""

from __future__ import annotations

import subprocess
import time

__all__ = ["build_ahead_of_time", "compile_kernels", "prepare", "will_compile"]


def compile_kernels() -> float:
    """Run a 2 ms simulation on a one-slab track and 2 steps of the track alone with a record callback;
    returns the wall time, s (about 20 s cold, < 1 s cached).

    The run is the one ``{"speed": 22.22, "duration": 0.002, "irregularity": {"type": "none"}, "track":
    {"n_slabs": 1, "slab_cutoff_hz": 100}}`` makes through the service: the defaults of the track and car, the
    default step and recording interval.
    """
    import numpy as np

    from .dynamics import parked_system, zhai_integrate
    from .simulation import simulate
    from .track import FloatingSlabTrack, TrackModel
    from .vehicle import Vehicle, VehicleParameters

    t0 = time.perf_counter()
    track = TrackModel(FloatingSlabTrack(n_slabs=1, slab_cutoff_hz=100.0))
    vehicle = Vehicle(VehicleParameters.preset("metro-b"))
    simulate(vehicle, track, 22.22, None, time_step=5e-5, duration=0.002, output_interval=2e-4, trace_memory=False)
    # simulate records in compiled code; a record callback (the impact test's) steps with the other loop
    hammer = parked_system(track)
    zhai_integrate(hammer, np.zeros(hammer.n_dof), 5e-5, 2, lambda k, X, V, A, state: None)
    return time.perf_counter() - t0


def will_compile() -> bool:
    """Whether running the kernels in this process would compile them first (about 20 s): no ahead-of-time
    build is loaded and Numba's cache holds no compiled code of a kernel for the present source.

    Reads Numba's cache index through its (private) cache object; where that is not there, says False
    rather than guess.
    """
    from . import _kernels

    if _kernels.KERNELS != "jit":
        return False
    for name in _kernels.ENTRIES:
        kernel = getattr(_kernels, name)
        if kernel.signatures:  # compiled (or loaded) in this process already
            continue
        try:
            cached = kernel._cache._cache_file._load_index()  # {} when absent or stale (another source)
        except Exception:
            return False
        if not cached:
            return True
    return False


def build_ahead_of_time() -> str:
    """Build the ahead-of-time kernels unless ``CVFST_KERNELS=jit``; a line saying what happened."""
    from . import _aot

    if _aot.mode() == "jit":
        return "CVFST_KERNELS=jit: no ahead-of-time build"
    t0 = time.perf_counter()
    try:
        path = _aot.build()
    except (RuntimeError, OSError, subprocess.SubprocessError) as exc:
        first = str(exc).strip().splitlines()
        return f"no ahead-of-time build ({first[-1] if first else exc!r}); the JIT serves"
    return f"ahead-of-time kernels {path.name} ready in {time.perf_counter() - t0:.1f} s"


def prepare() -> str:
    """:func:`build_ahead_of_time`, then :func:`compile_kernels` with whatever this process loads; one line."""
    built = build_ahead_of_time()
    from ._kernels import COMPILED, KERNELS

    if not COMPILED:
        return f"{built}; Numba is not installed: nothing to compile"
    return f"{built}; time-stepping kernels ready ({KERNELS}) in {compile_kernels():.1f} s"


def main() -> None:
    print(f"solver.warmup: {prepare()}")


if __name__ == "__main__":
    main()
