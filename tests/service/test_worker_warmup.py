"""A worker prepares the time-stepping kernels when it starts, before it takes a job: with an empty kernel
cache (``NUMBA_CACHE_DIR``), the cache holds their ahead-of-time build once the worker is up, before anything
was submitted, and the first job compiles nothing."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from .conftest import SHORT_SIMULATION, serve_stack, service_env, start_worker, wait_for


def test_a_worker_builds_the_kernels_before_its_first_job(tmp_path: Path):
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    env = service_env(var_dir=str(tmp_path / "var")) | {"NUMBA_CACHE_DIR": str(cache)}
    log = tmp_path / "worker.log"
    worker = start_worker(env, log, "warm")
    try:
        wait_for(lambda: "kernels ready" in log.read_text(), 240, 0.5, what=f"the worker's warm-up\n{worker.tail()}")
        if "no ahead-of-time build (" in log.read_text() and not os.environ.get("CI"):
            pytest.skip("this machine cannot build the kernels ahead of time (no C compiler?)")
        built = [p.name for p in cache.glob("_cvfst_kernels_*")]
        assert len(built) == 1, sorted(p.name for p in cache.rglob("*"))
        assert "kernels ready (aot)" in log.read_text(), worker.tail()
        # ... and before the worker announced itself ready to consume
        wait_for(lambda: " ready." in log.read_text(), 60, 0.5, what=f"the worker's ready line\n{worker.tail()}")
        text = log.read_text()
        assert text.index("kernels ready") < text.index(" ready."), worker.tail()
    finally:
        worker.stop()


def test_the_first_job_of_a_fresh_embedded_service_compiles_nothing(tmp_path: Path):
    # cvfst serve (API + supervised worker, SQLite + filesystem broker) on an empty kernel cache: the worker
    # builds the kernels at its start; its first simulation then writes nothing into the cache (a compile would).
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    env = service_env(var_dir=str(tmp_path / "var")) | {"NUMBA_CACHE_DIR": str(cache)}
    with serve_stack(env, tmp_path) as stack:
        log = tmp_path / "serve.log"
        wait_for(lambda: "kernels ready" in log.read_text(), 240, 0.5, what=f"the warm-up\n{stack.api.tail()}")
        warmed = {str(p.relative_to(cache)): p.stat().st_mtime_ns for p in cache.rglob("*") if p.is_file()}
        job = stack.submit("/v1/simulations", SHORT_SIMULATION)
        done = stack.wait_status(job["id"], {"succeeded", "failed"}, 240)
        assert done["status"] == "succeeded", done
        after = {str(p.relative_to(cache)): p.stat().st_mtime_ns for p in cache.rglob("*") if p.is_file()}
        assert after == warmed
