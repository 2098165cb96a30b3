"""Planted-bug campaign: apply each hand-written mutation of ``mutations.toml`` to a temporary copy of the
repository, one at a time, run the tests chosen for it, and report which mutations the tests kill.

A mutation is a list of edits, each an exact piece of source text (``old``, which must occur exactly once in
its file) and its replacement (``new``).  A pattern that no longer matches (the code changed since it was
written) is reported as ``NO MATCH`` / ``AMBIGUOUS`` and makes the run fail, never skipped in silence.  The
working tree is never touched: the copy lives in a temporary directory and is deleted afterwards.

Numba, three cases:

* a mutation of the kernel alone (``solver/_kernels.py``) runs with ``NUMBA_DISABLE_JIT=1``: the mutated kernel
  as plain Python, no recompilation, still the kernel path (choose tests that call it a few times only);
  ``jit = true`` compiles it instead, in a throw-away cache (about 1 min on the loaded machine);
* a physics bug planted in the NumPy reference and the kernel alike runs on the reference path (the copy's
  ``COMPILED`` set false, so ``CoupledSystem`` evaluates ``forces_reference`` and steps in plain Python):
  the same equations, which ``tests/test_kernel_equivalence.py`` holds equal to the kernel, without a
  recompilation per mutation; ``--compiled`` runs them through the recompiled kernel instead;
* every other mutation reuses the copy's warm Numba cache (the kernel keeps its original mtime).

Usage (from the repository root)::

    .venv/bin/python -m tests.mutation.plant                 # every mutation
    .venv/bin/python -m tests.mutation.plant --only ID ...   # some of them
    .venv/bin/python -m tests.mutation.plant --check         # only check that every pattern matches
    .venv/bin/python -m tests.mutation.plant --list

Exit status: 0 if every mutation matched and none survived (equivalent ones excepted), 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).with_name("mutations.toml")
KERNEL = "solver/_kernels.py"
NUMBA_ON, NUMBA_OFF = "COMPILED = _BUILT is not None or HAVE_NUMBA\n", "COMPILED = False\n"
IGNORE = shutil.ignore_patterns(
    ".venv", ".git", "mutants", "var", "__pycache__", "*.pyc", ".pytest_cache", "node_modules"
)


@dataclass
class Mutation:
    id: str
    module: str
    edits: list[dict[str, str]]
    tests: list[str]
    why: str
    jit: bool = False  # kernel-only mutations: compile (True) or run the kernel as plain Python (False)
    equivalent: str = ""  # the reason, for a mutation known to change no observable behaviour


def load(path: Path = DATA) -> tuple[list[Mutation], dict[str, list[str]]]:
    data = tomllib.loads(path.read_text())
    sets = data.get("tests", {})
    out = []
    for m in data["mutation"]:
        edits = m.get("edits") or [{"file": m["file"], "old": m["old"], "new": m["new"]}]
        for e in edits:
            e.setdefault("file", m.get("file", ""))
        tests = [t for name in m["tests"] for t in sets.get(name, [name])]
        out.append(Mutation(m["id"], m.get("module", edits[0]["file"]), edits, tests, m.get("why", ""),
                            m.get("jit", False), m.get("equivalent", "")))  # fmt: skip
    ids = [m.id for m in out]
    if len(set(ids)) != len(ids):
        raise SystemExit(f"duplicate mutation ids in {path}")
    return out, sets


def check(m: Mutation, root: Path = ROOT) -> str | None:
    """None if every edit's ``old`` occurs exactly once in its file (of ``root``), else the problem."""
    for e in m.edits:
        f = root / e["file"]
        if not f.exists():
            return f"NO FILE {e['file']}"
        n = f.read_text().count(e["old"])
        if n != 1:
            return f"{'NO MATCH' if n == 0 else f'AMBIGUOUS ({n}x)'} in {e['file']}: {e['old'][:60]!r}"
        if e["old"] == e["new"]:
            return "old == new"
    return None


def run_tests(copy: Path, tests: list[str], env: dict[str, str], timeout: float) -> tuple[str, float, str]:
    """(outcome, seconds, last line) of pytest on ``tests`` in ``copy``: outcome passed / failed / timeout / error."""
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", "no:random_order",
           "--no-header", "-o", "addopts=", *tests]  # fmt: skip
    start = time.monotonic()
    try:
        p = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - start, ""
    lines = [line for line in p.stdout.splitlines() if line.strip()]
    last = lines[-1] if lines else p.stderr.strip()[-200:]
    outcome = {0: "passed", 1: "failed"}.get(p.returncode, "error")
    return outcome, time.monotonic() - start, last


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", help="mutation ids (default: all)")
    ap.add_argument("--module", help="only the mutations of this source file")
    ap.add_argument("--check", action="store_true", help="only check that every pattern matches")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--timeout", type=float, default=240.0, help="per mutation, s (a timeout counts as killed)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the run of each test set on the unmutated copy")
    ap.add_argument("--out", type=Path, help="write the result table (markdown) here")
    ap.add_argument("--compiled", action="store_true", help="run paired (reference + kernel) bugs compiled")
    args = ap.parse_args(argv)

    mutations, _ = load()
    if args.only:
        unknown = set(args.only) - {m.id for m in mutations}
        if unknown:
            raise SystemExit(f"unknown mutation ids: {sorted(unknown)}")
        mutations = sorted((m for m in mutations if m.id in args.only), key=lambda m: args.only.index(m.id))
    if args.module:
        mutations = [m for m in mutations if m.module == args.module]
    if args.list:
        for m in mutations:
            print(f"{m.id:36s} {m.module:28s} {m.why}")
        return 0
    problems = {m.id: p for m in mutations if (p := check(m)) is not None}
    if (ROOT / KERNEL).read_text().count(NUMBA_ON) != 1:  # the switch to the reference path
        problems["(reference path)"] = f"NO MATCH in {KERNEL}: {NUMBA_ON.strip()!r}"
    for mid, p in problems.items():
        print(f"{mid}: {p}", file=sys.stderr)
    if args.check:
        print(f"{len(mutations) - len(problems)} of {len(mutations)} mutations match the source")
        return 1 if problems else 0

    tmp = Path(tempfile.mkdtemp(prefix="cvfst-plant-"))
    copy = tmp / "repo"
    shutil.copytree(ROOT, copy, ignore=IGNORE)
    base_env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "OPENBLAS_NUM_THREADS": "1",
                "NUMBA_CACHE_DIR": str(tmp / "numba-base"), "PYTHONPATH": str(copy)}  # fmt: skip
    rows: list[tuple[Mutation, str, float, str]] = []
    try:
        # The copy must be what the tests import (not the editable install of ROOT).
        probe = subprocess.run([sys.executable, "-c", "import solver, app; print(solver.__file__, app.__file__)"],
                               cwd=copy, env=base_env, capture_output=True, text=True, check=True)  # fmt: skip
        if not all(Path(p).is_relative_to(copy) for p in probe.stdout.split()):
            raise SystemExit(f"the copy does not shadow the installed package: {probe.stdout}")
        if not args.no_baseline:
            for tests in sorted({tuple(m.tests) for m in mutations if m.id not in problems}):
                outcome, sec, last = run_tests(copy, list(tests), base_env, 3 * args.timeout)
                print(f"baseline {outcome:7s} {sec:6.1f} s  {' '.join(tests)}  [{last}]", flush=True)
                if outcome != "passed":
                    raise SystemExit("a test set fails on the unmutated code: fix that first")
        for m in mutations:
            if m.id in problems:
                rows.append((m, "NO MATCH", 0.0, problems[m.id]))
                continue
            env = dict(base_env)
            files = {e["file"] for e in m.edits}
            edits = list(m.edits)
            if KERNEL in files:
                if files != {KERNEL} and not args.compiled:
                    edits.append({"file": KERNEL, "old": NUMBA_ON, "new": NUMBA_OFF})  # the reference path
                elif m.jit or files != {KERNEL}:
                    env["NUMBA_CACHE_DIR"] = str(tmp / f"numba-{m.id}")
                else:
                    env["NUMBA_DISABLE_JIT"] = "1"
            originals = {}
            for e in edits:
                f = copy / e["file"]
                originals.setdefault(f, f.read_text())
                f.write_text(f.read_text().replace(e["old"], e["new"], 1))
            try:
                outcome, sec, last = run_tests(copy, m.tests, env, args.timeout)
            finally:
                for f in originals:  # the original bytes and mtime: Numba's cache of the copy stays valid
                    shutil.copy2(ROOT / f.relative_to(copy), f)
                shutil.rmtree(tmp / f"numba-{m.id}", ignore_errors=True)
            verdict = {"failed": "killed", "timeout": "killed (timeout)", "passed": "survived"}.get(outcome, "error")
            if verdict == "survived" and m.equivalent:
                verdict = "equivalent"
            rows.append((m, verdict, sec, last))
            print(f"{m.id:36s} {verdict:16s} {sec:6.1f} s  [{last[:90]}]", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    table = summary(rows)
    print(table)
    if args.out:
        args.out.write_text(table)
    bad = [r for r in rows if r[1] in ("survived", "error", "NO MATCH")]
    return 1 if bad else 0


def summary(rows: list[tuple[Mutation, str, float, str]]) -> str:
    """Markdown: per module killed / survived / equivalent / no match, then every mutation."""
    modules: dict[str, dict[str, int]] = {}
    for m, verdict, _, _ in rows:
        key = "killed" if verdict.startswith("killed") else verdict
        modules.setdefault(m.module, {}).setdefault(key, 0)
        modules[m.module][key] += 1
    cols = ["killed", "survived", "equivalent", "error", "NO MATCH"]
    out = ["| module | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for mod, counts in modules.items():
        out.append(f"| {mod} | " + " | ".join(str(counts.get(c, 0)) for c in cols) + " |")
    out += ["", "| mutation | module | verdict | s | what |", "|---|---|---|---|---|"]
    for m, verdict, sec, _ in rows:
        note = m.why + (f" — equivalent: {m.equivalent}" if verdict == "equivalent" else "")
        out.append(f"| {m.id} | {m.module} | {verdict} | {sec:.0f} | {note} |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    sys.exit(main())
