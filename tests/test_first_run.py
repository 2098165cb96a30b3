"""The first ``cvfst simulate`` after the warm-up compiles nothing.

This is what ``make install`` (and the Docker image) promise: ``python -m solver.warmup`` prepares the
kernels, and no user pays for a compile in their first run.  Counted, not timed, in fresh processes with a
private, initially empty kernel cache (``NUMBA_CACHE_DIR``):

* by default the warm-up builds the kernels ahead of time; the first simulation then loads that build, does
  not even import Numba, and writes nothing into the cache;
* with ``CVFST_KERNELS=jit`` (what runs where no build can be made) the warm-up fills Numba's cache; the first
  simulation loads every kernel it calls from it (a cache hit for each, no miss) and writes nothing new.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Runs ``cvfst simulate REQUEST`` through the CLI's entry point in this interpreter, then prints which kernels
# ran, whether Numba was imported, and (JIT) the cache statistics of every kernel the run called.
_PROBE = """
import contextlib, io, json, sys
from app.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(["simulate", sys.argv[1]])
from solver import _kernels
stats = {}
if _kernels.KERNELS == "jit":
    from numba.core.registry import CPUDispatcher
    for name in dir(_kernels):
        f = getattr(_kernels, name)
        if isinstance(f, CPUDispatcher) and f.signatures:
            stats[name] = {"hits": sum(f.stats.cache_hits.values()), "misses": sum(f.stats.cache_misses.values())}
print(json.dumps({"code": code, "kernels": _kernels.KERNELS, "stats": stats,
                  "numba": sorted(m for m in sys.modules if m.split(".")[0] in ("numba", "llvmlite"))[:3]}))
"""


COMPILING = "compiling the time-stepping kernels first"


def _env(cache: Path, **extra: str) -> dict[str, str]:
    keep = {k: v for k, v in os.environ.items() if not k.startswith(("CVFST_", "NUMBA_"))}
    return keep | {"NUMBA_CACHE_DIR": str(cache), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"} | extra


def _cache_files(cache: Path) -> dict[str, int]:
    return {str(p.relative_to(cache)): p.stat().st_mtime_ns for p in cache.rglob("*") if p.is_file()}


def _first_run(tmp_path: Path, **extra: str) -> tuple[dict, dict[str, int], dict[str, int]]:
    """The warm-up into an empty cache, then a first simulation: its probe output, the cache before and after."""
    cache = tmp_path / "kernel-cache"  # empty: the warm-up below fills it, as make install does
    cache.mkdir()
    env = _env(cache, **extra)
    command = [sys.executable, "-m", "solver.warmup"]
    warmup = subprocess.run(command, cwd=ROOT, env=env, check=True, timeout=600, capture_output=True, text=True)
    if "no ahead-of-time build (" in warmup.stdout and not os.environ.get("CI"):
        pytest.skip(f"this machine cannot build the kernels ahead of time: {warmup.stdout.strip()}")
    warmed = _cache_files(cache)
    # A request unlike the warm-up's (random irregularity, three slabs, another speed): the same types.
    request = tmp_path / "simulation.json"
    request.write_text(json.dumps({"speed": 16.7, "duration": 0.01, "track": {"n_slabs": 3}}))
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, str(request)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.splitlines()[-1])
    assert out["code"] == 0, done.stderr
    assert COMPILING not in done.stderr  # the CLI's notice: nothing to compile
    return out, warmed, _cache_files(cache)


def test_the_first_simulation_after_the_warmup_runs_the_ahead_of_time_build_without_numba(tmp_path: Path):
    out, warmed, after = _first_run(tmp_path)
    assert any(name.startswith("_cvfst_kernels_") for name in warmed), warmed
    assert out["kernels"] == "aot", out
    assert out["numba"] == [], out
    assert after == warmed


def test_with_the_jit_the_first_simulation_loads_every_kernel_from_the_cache(tmp_path: Path):
    out, warmed, after = _first_run(tmp_path, CVFST_KERNELS="jit")
    assert not any(name.startswith("_cvfst_kernels_") for name in warmed), warmed
    assert any(name.endswith(".nbi") for name in warmed), warmed
    assert out["kernels"] == "jit", out
    assert out["stats"], "the simulation called no compiled kernel"
    for name, counts in out["stats"].items():
        assert counts["misses"] == 0 and counts["hits"] >= 1, (name, counts)
    assert after == warmed  # a compile would have written its result


def test_without_the_warmup_the_cli_says_that_it_compiles_first(tmp_path: Path):
    # An empty cache and the JIT (an install that skipped the warm-up, or a machine without a C compiler):
    # the check says a compile is coming, without compiling anything itself; in this checkout, which
    # make install prepared, it says nothing is.
    cache = tmp_path / "kernel-cache"
    cache.mkdir()
    check = [sys.executable, "-c", "from solver.warmup import will_compile; print(will_compile())"]
    prepared = {k: v for k, v in os.environ.items() if not k.startswith("CVFST_")}
    for env, expected in ((_env(cache, CVFST_KERNELS="jit"), "True"), (prepared, "False")):
        done = subprocess.run(check, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == expected, (done.stdout, done.stderr)
    assert not [p for p in cache.rglob("*") if p.is_file()], "the check compiled something"


def test_the_cli_gives_the_notice_when_a_compile_is_coming(tmp_path: Path, monkeypatch, capsys):
    # will_compile itself is checked above; here the CLI's use of it: the notice before a simulation's
    # first step, none for a run that does not step with the kernels (a bare slab's hammer test).
    from app.cli import main
    from solver import warmup

    monkeypatch.setattr(warmup, "will_compile", lambda: True)
    sim = tmp_path / "sim.json"
    sim.write_text(json.dumps({"speed": 22.22, "duration": 0.002, "track": {"n_slabs": 3, "slab_cutoff_hz": 100}}))
    hit = tmp_path / "hit.json"
    hit.write_text(json.dumps({"track": {"n_slabs": 1, "slab_cutoff_hz": 100}, "duration": 0.005}))
    assert main(["simulate", str(sim)]) == 0
    assert COMPILING in capsys.readouterr().err
    assert main(["impact", str(hit)]) == 0
    assert COMPILING not in capsys.readouterr().err
