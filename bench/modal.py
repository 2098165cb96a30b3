"""Benchmark: modal analysis of the reference slab, product solver against the independent reference.

Prints, for each model, the best-of-N wall time, the accuracy of the first 20 elastic frequencies
against a converged reference, and the time ratios — all measured in this run, on this machine.

    make bench        # or: .venv/bin/python bench/modal.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from solver import Slab, modal_analysis  # noqa: E402
from tests.reference.legendre_plate import default_degrees, reference_plate_frequencies  # noqa: E402


def best_time(fn, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    slab = Slab()
    print(
        f"machine: {platform.machine()} {platform.processor()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, NumPy {np.__version__}, BLAS threads 1"
    )
    print("slab: 9.06 x 3.15 x 0.5 m, first 20 elastic modes, free edges\n")

    def ref(theory, px=None, py=None):
        return reference_plate_frequencies(
            slab.length,
            slab.width,
            slab.thickness,
            slab.youngs_modulus,
            slab.poisson_ratio,
            slab.density,
            slab.shear_factor,
            theory=theory,
            px=px,
            py=py,
        )["elastic_hz"]

    truth = {}
    for theory in ("mindlin", "kirchhoff"):
        px, py = default_degrees(slab.length, slab.width, slab.thickness, theory)
        truth[theory] = np.asarray(ref(theory, px + 8, py + 8))  # converged beyond the default degrees

    rows = []
    total = 0.0
    for theory in ("mindlin", "kirchhoff"):
        t, modes = best_time(lambda th=theory: modal_analysis(slab, th), args.repeat)
        err = np.max(np.abs(modes.elastic_frequencies_hz[:20] / truth[theory] - 1))
        total += t
        rows.append((f"CVFST coupled {theory} {modes.terms}", t, err))
        t, modes = best_time(lambda th=theory: modal_analysis(slab, th, "decoupled"), args.repeat)
        err = np.max(np.abs(modes.elastic_frequencies_hz[:20] / truth[theory] - 1))
        rows.append((f"CVFST decoupled {theory} {modes.terms}", t, err))
    # The independent route at (about) equal accuracy: the smallest polynomial degrees whose error
    # does not exceed the product's Mindlin error, and at its converged default.
    target = rows[0][2]
    px0, py0 = default_degrees(slab.length, slab.width, slab.thickness, "mindlin")
    for scale in np.linspace(0.25, 1.0, 31):
        px, py = int(np.ceil(scale * px0)), int(np.ceil(scale * py0))
        f = np.asarray(ref("mindlin", px, py))
        if np.max(np.abs(f / truth["mindlin"] - 1)) <= target:
            break
    t_eq, f = best_time(lambda: ref("mindlin", px, py), max(1, args.repeat // 2))
    rows.append(
        (
            f"reference Legendre Ritz mindlin, degrees ({px}, {py}) [equal accuracy]",
            t_eq,
            np.max(np.abs(np.asarray(f) / truth["mindlin"] - 1)),
        )
    )
    t_def, f = best_time(lambda: ref("mindlin"), 1)
    rows.append(
        (
            "reference Legendre Ritz mindlin, default degrees",
            t_def,
            np.max(np.abs(np.asarray(f) / truth["mindlin"] - 1)),
        )
    )

    print(f"{'model':70s} {'time (s)':>10s} {'max err':>10s}")
    for name, t, err in rows:
        print(f"{name:70s} {t:10.4f} {err:10.2e}")
    print(f"\nboth theories, coupled, default basis: {total:.3f} s (target < 0.5 s)")
    print(f"reference at equal accuracy / CVFST Mindlin: {t_eq / rows[0][1]:.1f}x slower")
    print(f"reference at default degrees / CVFST Mindlin: {t_def / rows[0][1]:.1f}x slower")


if __name__ == "__main__":
    main()
