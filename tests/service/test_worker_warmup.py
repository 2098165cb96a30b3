"""A worker compiles the time-stepping kernels when it starts, before it takes a job: with an empty Numba
cache, the cache holds the compiled kernels once the worker is up, before anything was submitted."""

from __future__ import annotations

from pathlib import Path

from .conftest import service_env, start_worker, wait_for


def test_a_worker_compiles_the_kernels_before_its_first_job(tmp_path: Path):
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    env = service_env(var_dir=str(tmp_path / "var")) | {"NUMBA_CACHE_DIR": str(cache)}
    log = tmp_path / "worker.log"
    worker = start_worker(env, log, "warm")
    try:
        wait_for(lambda: "kernels ready" in log.read_text(), 240, 0.5, what=f"the worker's warm-up\n{worker.tail()}")
        compiled = {p.name.split("-")[0] for p in cache.rglob("*.nbi")}
        assert {"_kernels.coupled_forces", "_kernels.zhai_run"} <= compiled, compiled
        # ... and before the worker announced itself ready to consume
        wait_for(lambda: " ready." in log.read_text(), 60, 0.5, what=f"the worker's ready line\n{worker.tail()}")
        text = log.read_text()
        assert text.index("kernels ready") < text.index(" ready."), worker.tail()
    finally:
        worker.stop()
