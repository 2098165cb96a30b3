"""What a user feels before the numbers: process start-up of the CLI and the first simulation's compile.

Whole processes, each measured in this run against its baseline in the same run:

* ``cvfst modal`` (both theories, reference slab): wall and CPU time of the process, and ``import`` of the
  modules it loads (``python -X importtime``), against two older import paths: session 4's (the same modules
  plus SciPy's optimize, for ``brentq``, and SciPy's FFT and Bessel functions, which ``solver.irregularity``
  loaded at import) and the first (the registry importing every runner and cost model, hence the time
  stepping with Numba and scipy.signal), and the solve itself;
* the imports of ``cvfst spectrum`` (a measured record) against the same with the time stepping it used to
  load (``solver.simulation``, Numba), and of the API application (``app.main``) against the same with the
  scipy.signal and matplotlib it used to load at start;
* the whole ``cvfst simulate`` process of the reference case (8 slabs, 1.27 s simulated at Δt = 1e-4 s) with
  the kernels' ahead-of-time build (:mod:`solver._aot`) against the same with Numba's JIT loading them from
  its warm cache (``CVFST_KERNELS=jit``, the path before the build existed), and its real-time factor
  (simulated time / process wall time);
* the first ``cvfst simulate`` on a **cold** kernel cache (an empty ``NUMBA_CACHE_DIR``: Numba compiles)
  against the same command after ``python -m solver.warmup`` filled that cache (what ``make install`` and a
  worker do), and against a second, warm run;
* with ``--worker``: a fresh ``cvfst serve`` (one worker, an empty kernel cache, a fresh embedded database),
  its first simulation job against its second (the job's run time, ``finished_at − started_at``).

Run: ``.venv/bin/python -m bench.startup [--repeat N] [--skip-cold] [--modal-only]``.  Timings of whole
processes on a shared machine are noisy: the median of ``--repeat`` runs is printed, with the load average,
and the CPU time (user + system) of each process, which a loaded machine inflates far less than the wall
time.  Processes run with Python's bytecode cache on (as for a user; ``PYTHONDONTWRITEBYTECODE`` would add
the compile of every source file to each start), after one untimed run that writes it.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.machine import describe

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
SIM = {"speed": 22.22, "duration": 0.3, "track": {"n_slabs": 3}}
REFERENCE = {"speed": 22.22, "time_step": 1e-4}  # 8 slabs, the car over the whole track: 1.27 s simulated
MODAL = {"theories": ["mindlin", "kirchhoff"]}


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.update(extra)
    return env


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _timed(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of one process."""
    t0, c0 = time.perf_counter(), _cpu()
    subprocess.run(args, cwd=ROOT, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0, _cpu() - c0


def _median(runs: list[tuple[float, float]]) -> tuple[float, float]:
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)


def _request(body: dict, tmp: Path, name: str) -> str:
    path = tmp / name
    path.write_text(json.dumps(body))
    return str(path)


def _import_seconds(*modules: str) -> float:
    """Import time of ``modules`` (in order, one fresh interpreter; ``-X importtime``, summed over the
    top-level imports), s."""
    code = "; ".join(f"import {m}" for m in modules)
    out = subprocess.run([PY, "-X", "importtime", "-c", code], cwd=ROOT, env=_env(),
                         capture_output=True, text=True, check=True).stderr  # fmt: skip
    rows = [line.split("|") for line in out.splitlines() if line.startswith("import time:")]
    # Top-level imports: the name is indented by one space (nested ones by more); the header has no number.
    top = [int(r[1]) for r in rows if r[1].strip().isdigit() and not r[2].startswith("  ")]
    return sum(top) / 1e6


def _import_cpu(*modules: str, repeat: int = 3) -> float:
    """CPU time (user + system) of a fresh interpreter importing ``modules`` beyond a bare one's, s (median of
    ``repeat``): less inflated by a loaded machine than ``-X importtime``'s wall-clock sums."""
    code = "; ".join(f"import {m}" for m in modules)
    runs = [_timed([PY, "-c", code], _env())[1] - _timed([PY, "-c", "pass"], _env())[1] for _ in range(repeat)]
    return statistics.median(runs)


def _solve_seconds() -> float:
    """The modal analysis alone, in this process (imports done), s."""
    from app.contract.registry import run

    run("modal_analysis", {**MODAL, "n_modes": 3})
    t0 = time.perf_counter()
    run("modal_analysis", MODAL)
    return time.perf_counter() - t0


def _reference_process(tmp: Path, cli: list[str], repeat: int) -> None:
    """``cvfst simulate`` of :data:`REFERENCE` as a whole process, ahead-of-time build against the JIT cache."""
    ref = _request(REFERENCE, tmp, "reference.json")
    rows = {}
    for kernels in ("aot", "jit"):
        cache = tmp / f"kernels-{kernels}"
        cache.mkdir()
        env = _env(NUMBA_CACHE_DIR=str(cache), CVFST_KERNELS="auto" if kernels == "aot" else "jit")
        _timed([PY, "-m", "solver.warmup"], env)
        out = subprocess.run([*cli, "simulate", ref], cwd=ROOT, env=env, check=True, capture_output=True, text=True)
        simulated = json.loads(out.stdout)["timing"]["simulated_s"]
        rows[kernels] = (*_median([_timed([*cli, "simulate", ref], env) for _ in range(repeat)]), simulated)
    (a, ac, sim), (j, jc, _) = rows["aot"], rows["jit"]
    print(f"cvfst simulate, reference case ({sim:.2f} s simulated), process, median of {repeat}:")
    print(f"  ahead-of-time kernels: wall {a:.2f} s, CPU {ac:.2f} s, real-time factor {sim / a:.2f} (target ≥ 1)")
    print(f"  JIT kernels from Numba's cache: wall {j:.2f} s, CPU {jc:.2f} s, real-time factor {sim / j:.2f} "
          f"({j / a:.2f} x the wall, {jc / ac:.2f} x the CPU)")  # fmt: skip


def _fresh_worker_jobs(tmp: Path) -> None:
    """A fresh ``cvfst serve``'s first and second simulation jobs (run times, s)."""
    from bench.service import start_service, stop_service
    from cvfst.client import Client

    cache = tmp / "worker-cache"
    cache.mkdir()
    env = _env(NUMBA_CACHE_DIR=str(cache), CVFST_VAR_DIR=str(tmp / "worker-var"))
    t0 = time.perf_counter()
    proc, url = start_service(tmp, workers=1, env=env)
    runs = []
    try:
        with Client(url, timeout=30) as client:
            for seed in (1, 2):  # two designs (no de-duplication of the second)
                body = {**SIM, "irregularity": {"type": "random", "seed": seed}}
                job = client.simulation(body, wait=True, timeout=600)  # JobFailed if it did not succeed
                if not runs:
                    print(f"fresh cvfst serve, empty kernel cache: first job done {time.perf_counter() - t0:.1f} s "
                          "after the start (the worker builds the kernels before it takes a job)")  # fmt: skip
                runs.append((job.finished_at - job.started_at).total_seconds())
    finally:
        stop_service(proc)
    print(f"  its first simulation job ran {runs[0]:.2f} s, the second {runs[1]:.2f} s "
          f"({runs[0] / runs[1]:.2f} x; target ≤ 1.5)")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-cold", action="store_true", help="no run on an empty Numba cache (~20 s CPU each)")
    ap.add_argument("--modal-only", action="store_true", help="the start-up figures only, no cvfst simulate")
    ap.add_argument("--worker", action="store_true", help="also a fresh service's first and second jobs")
    args = ap.parse_args()
    print(f"machine: {describe()}; load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        modal, sim = _request(MODAL, tmp, "modal.json"), _request(SIM, tmp, "sim.json")
        cli = [PY, "-m", "app.cli"]
        _timed([*cli, "modal", modal], _env())  # writes the bytecode cache
        wall, cpu = _median([_timed([*cli, "modal", modal], _env()) for _ in range(args.repeat)])
        solve = _solve_seconds()
        print(f"cvfst modal (both theories), process: median wall {wall:.2f} s, CPU {cpu:.2f} s of {args.repeat}; "
              f"the solve alone {solve:.2f} s")  # fmt: skip
        # the registry names each kind's models: a command imports its own kind's when it validates the request
        modal = ("app.cli", "app.contract.registry", "app.contract.modal", "app.contract.runners")
        now = _import_seconds(*modal)
        session4 = _import_seconds("scipy.optimize", "scipy.fft", "scipy.special", *modal)
        # (Numba named: the time stepping no longer imports it where the kernels' ahead-of-time build exists)
        every = ("numba", "solver.simulation", "solver.impact", "app.contract.shaping", "app.contract.costs")
        old = _import_seconds(*modal, *every)
        print(f"  imports of cvfst modal: {now:.2f} s; with SciPy's optimize, FFT and special functions (session 4): "
              f"{session4:.2f} s ({session4 / now:.1f} x); the first import path (every runner and cost model, Numba, "
              f"scipy.signal): {old:.2f} s ({old / now:.1f} x)")  # fmt: skip
        c_now, c_s4 = _import_cpu(*modal), _import_cpu("scipy.optimize", "scipy.fft", "scipy.special", *modal)
        print(f"  the same as CPU time of the importing process: {c_now:.2f} s; session 4's path {c_s4:.2f} s "
              f"({c_s4 / c_now:.1f} x)")  # fmt: skip
        spectrum = (*modal, "app.contract.signal", "app.contract.shaping", "solver.records")
        sp_now, sp_old = _import_seconds(*spectrum), _import_seconds(*spectrum, "numba", "solver.simulation")
        print(f"  imports of cvfst spectrum: {sp_now:.2f} s; with the time stepping (Numba) it loaded before: "
              f"{sp_old:.2f} s ({sp_old / sp_now:.1f} x)")  # fmt: skip
        api_now, api_old = _import_seconds("app.main"), _import_seconds("scipy.signal", "matplotlib", "app.main")
        print(f"  import app.main (the API): {api_now:.2f} s; with scipy.signal and matplotlib at start as before: "
              f"{api_old:.2f} s ({api_old / api_now:.1f} x)")  # fmt: skip
        for module in ("solver.plate", "numba", "scipy.signal", "scipy.optimize"):
            print(f"  import {module}: {_import_seconds(module):.2f} s (fresh interpreter)")
        if args.modal_only:
            return
        _reference_process(tmp, cli, args.repeat)
        cold, after_warmup, warm = [], [], []
        for k in range(args.repeat):
            if not args.skip_cold:
                cache = tmp / f"numba-{k}"
                cache.mkdir()
                cold.append(_timed([*cli, "simulate", sim], _env(NUMBA_CACHE_DIR=str(cache))))
            cache2 = tmp / f"numba-w{k}"
            cache2.mkdir()
            env2 = _env(NUMBA_CACHE_DIR=str(cache2))
            _timed([PY, "-m", "solver.warmup"], env2)
            after_warmup.append(_timed([*cli, "simulate", sim], env2))
            warm.append(_timed([*cli, "simulate", sim], env2))
        (a, ac), (w, wc) = _median(after_warmup), _median(warm)
        if cold:
            c, cc = _median(cold)
            print(f"first cvfst simulate (3 slabs, 0.3 s), cold Numba cache: wall {c:.2f} s, CPU {cc:.2f} s "
                  f"(cold / warm = {c / w:.1f})")  # fmt: skip
        print(f"first cvfst simulate after python -m solver.warmup:     wall {a:.2f} s, CPU {ac:.2f} s  "
              f"({a / w:.2f} x the warm run's wall, {ac / wc:.2f} x its CPU; target ≤ 1.5)")  # fmt: skip
        print(f"second cvfst simulate (warm cache):                       wall {w:.2f} s, CPU {wc:.2f} s")
        if args.worker:
            _fresh_worker_jobs(tmp)


if __name__ == "__main__":
    main()
