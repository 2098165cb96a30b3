"""The ahead-of-time build of the kernels (solver/_aot.py) computes what Numba's JIT computes, bit for bit,
and is loaded only for the source it was built from.

The comparison runs the same requests in a fresh interpreter with ``CVFST_KERNELS=jit`` and here, where the
build made by ``make install`` (``python -m solver.warmup``) is loaded: every array of the results — time
series of a random-irregularity run over three slabs with both theories, a two-car train, an impact test on a
mounted slab — must be equal, not close.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from app.contract.registry import run_with_series
from solver import _aot, _kernels
from tests.probe import run_fresh

REQUESTS = {
    "simulation": {
        "speed": 22.22, "duration": 0.04, "time_step": 1e-4, "theories": ["mindlin", "kirchhoff"],
        "track": {"n_slabs": 3, "slab_cutoff_hz": 300},
    },
    "train": {"speed": 16.7, "cars": 2, "duration": 0.03, "time_step": 1e-4, "irregularity": {"type": "none"},
              "track": {"n_slabs": 10, "slab_cutoff_hz": 150}},
    "impact_test": {"track": {"n_slabs": 1, "slab_cutoff_hz": 200}, "duration": 0.02, "mounted": True},
}  # fmt: skip
KIND = {"simulation": "simulation", "train": "simulation", "impact_test": "impact_test"}

_PROBE = """
import json, sys
import numpy as np
from app.contract.registry import run_with_series
from solver import _kernels
assert _kernels.KERNELS == "jit", _kernels.KERNELS
requests, kinds = json.loads(sys.argv[1]), json.loads(sys.argv[2])
out = {}
for name, request in requests.items():
    out.update({f"{name}/{k}": v for k, v in run_with_series(kinds[name], request)[1].items()})
np.savez(sys.argv[3], **out)
"""


def _require_build() -> None:
    if _kernels.KERNELS != "aot":
        message = f"the kernels here are {_kernels.KERNELS!r}: python -m solver.warmup made no ahead-of-time build"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)


def test_the_entry_points_are_the_declared_ones():
    assert sorted(_kernels.ENTRIES) == sorted(_aot.ENTRY_POINTS)


def test_the_built_kernels_give_the_jit_kernels_numbers_bit_for_bit(tmp_path: Path):
    _require_build()
    saved = tmp_path / "jit.npz"
    code = f"import sys; sys.argv[1:] = {[json.dumps(REQUESTS), json.dumps(KIND), str(saved)]!r}\n" + _PROBE
    run_fresh(code, timeout=600, env={"CVFST_KERNELS": "jit"})
    jit = dict(np.load(saved))
    built = {}
    for name, request in REQUESTS.items():
        built.update({f"{name}/{k}": v for k, v in run_with_series(KIND[name], request)[1].items()})
    assert sorted(built) == sorted(jit)
    assert any(k.startswith("train/") for k in built) and any(k.startswith("impact_test/") for k in built)
    unequal = [k for k in built if not np.array_equal(built[k], jit[k])]
    assert not unequal, unequal


def _copy_build(cache: Path) -> Path:
    """The loaded build, copied under its own name into ``cache``."""
    source = Path(_kernels._BUILT.__file__)
    target = cache / source.name
    shutil.copy(source, target)
    return target


def test_a_build_is_loaded_for_its_own_source_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    _require_build()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("CVFST_KERNELS", raising=False)
    copied = _copy_build(tmp_path)
    assert _aot.built_path() == copied
    module = _aot.load()
    assert module is not None and sorted(n for n in _aot.ENTRY_POINTS if callable(getattr(module, n))) == sorted(
        _aot.ENTRY_POINTS
    )
    edited = tmp_path / "_kernels.py"  # the same source with one comment more: another key, no build
    edited.write_text(_aot.SOURCE.read_text() + "# edited\n")
    monkeypatch.setattr(_aot, "SOURCE", edited)
    assert _aot.built_path() != copied
    assert _aot.load() is None


def test_a_damaged_build_falls_back_to_the_jit_with_a_message_and_the_warmup_replaces_it(
    tmp_path: Path, monkeypatch, capsys
):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("CVFST_KERNELS", raising=False)
    damaged = _aot.built_path()
    damaged.write_bytes(b"not a shared library")
    assert _aot.load() is None
    assert "do not load" in capsys.readouterr().err
    # the warm-up's build: a fresh one in its place (compiled in a subprocess into this empty cache, ~20 s)
    assert _aot.build() == damaged
    module = _aot.load()
    assert module is not None and all(callable(getattr(module, name)) for name in _aot.ENTRY_POINTS)


def test_cvfst_kernels_jit_ignores_a_build_and_other_values_are_refused(tmp_path: Path, monkeypatch):
    _require_build()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    _copy_build(tmp_path)
    monkeypatch.setenv("CVFST_KERNELS", "jit")
    assert _aot.load() is None
    monkeypatch.setenv("CVFST_KERNELS", "AUTO")
    assert _aot.load() is not None
    monkeypatch.setenv("CVFST_KERNELS", "fast")
    with pytest.raises(ValueError, match="CVFST_KERNELS"):
        _aot.mode()
