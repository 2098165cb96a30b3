"""The warm-up prepares every time-stepping kernel for the argument types real runs use.

With Numba's JIT (``CVFST_KERNELS=jit``, what runs where no ahead-of-time build can be made): after the
warm-up, a random-irregularity simulation, a smooth one, a two-theory one and an impact test add no new
compiled signature (so none of them compiles inside a job), and the signatures the JIT compiled are exactly
the ones the ahead-of-time build declares (``solver._aot.ENTRY_POINTS``): a kernel called with other types
would not find its ahead-of-time version.  Run in a fresh interpreter, since this one may hold the
ahead-of-time build."""

from __future__ import annotations

import json

from tests.probe import run_fresh

_PROBE = """
import json
from numba.core.sigutils import normalize_signature
from app.contract.registry import run
from solver import _aot, _kernels
from solver.warmup import compile_kernels

assert _kernels.KERNELS == "jit", _kernels.KERNELS
compile_kernels()
def signatures():
    return {name: sorted(str(tuple(s)) for s in getattr(_kernels, name).signatures) for name in _kernels.ENTRIES}
before = signatures()
short = {"speed": 22.22, "duration": 0.003, "track": {"n_slabs": 2, "slab_cutoff_hz": 150}}
run("simulation", short)
run("simulation", {**short, "irregularity": {"type": "none"}})
run("simulation", {**short, "theories": ["mindlin", "kirchhoff"]})
run("impact_test", {"track": {"n_slabs": 1, "slab_cutoff_hz": 150}, "duration": 0.01, "mounted": True})
declared = {name: [str(tuple(normalize_signature(s)[0]))] for name, s in _aot.ENTRY_POINTS.items()}
print(json.dumps({"before": before, "after": signatures(), "declared": declared}))
"""


def test_after_the_warmup_real_runs_compile_nothing_new_and_the_signatures_are_the_declared_ones():
    out = json.loads(run_fresh(_PROBE, timeout=600, env={"CVFST_KERNELS": "jit"}).stdout.splitlines()[-1])
    assert all(len(s) == 1 for s in out["before"].values()), out["before"]
    assert out["after"] == out["before"]
    assert out["before"] == out["declared"]
