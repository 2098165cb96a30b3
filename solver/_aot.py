"""The time-stepping kernels compiled ahead of time: a native extension module built from
``solver/_kernels.py`` by Numba's ``pycc``, loaded without importing Numba.

Why: a process that loads the kernels from Numba's JIT cache pays about half a second before its first step
(importing Numba, initialising its compiler's target, linking the cached code), more than the set-up of the
reference case.  The same functions built once into an extension module load in milliseconds, and compute
the same numbers bit for bit (``tests/test_aot.py``: every signal of a run equal to the JIT-compiled kernels').

* :data:`ENTRY_POINTS` are the kernels Python calls, with their one signature each (the JIT compiles the same
  signatures; ``tests/test_warmup.py`` checks them against the JIT's);
* :func:`build` compiles them (about 6 s, in a subprocess that imports ``_kernels`` with the JIT) into the
  kernel cache, atomically, as ``_cvfst_kernels_<key>`` where the key hashes the source of ``_kernels.py``:
  an edited kernel (a planted mutation, a new version) never runs an old build, it falls back to the JIT
  until the next warm-up builds it again;
* :func:`load` returns the build for this source, or None (none built, ``CVFST_KERNELS=jit``, or a build that
  does not load on this machine).

The code is generic for the architecture (``pycc``'s default CPU), so an image built on one machine runs on
another; at these sizes it steps as fast as the host-tuned JIT code (the time goes to the BLAS products,
which OpenBLAS dispatches at run time).  Building needs a C compiler and setuptools (``pycc`` links the
module); without them the warm-up says so and the kernels stay JIT-compiled, as before.

The kernel cache is ``NUMBA_CACHE_DIR`` where it is set (the Docker image, tests), else the package's
``__pycache__`` beside the sources (as Numba's own cache), else the user's cache directory.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

__all__ = ["ENTRY_POINTS", "build", "built_path", "cache_dir", "load", "mode"]

SOURCE = Path(__file__).with_name("_kernels.py")
PREFIX = "_cvfst_kernels_"
# Bump when the way a build is made changes (its options), so that older builds are not loaded.
BUILD_VERSION = b"pycc-generic-1"

_F1, _F2, _I1 = "f8[::1]", "f8[:, ::1]", "i8[::1]"
ENTRY_POINTS = {
    "coupled_forces": f"void({_F1}, {_F1}, f8, {_F1}, {_I1}, {_F1}, {_F2}, {_F1})",
    "zhai_run": f"void({_F2}, {_F1}, i8, i8, f8, f8, f8, {_I1}, {_F1}, {_F2}, {_F1})",
    "zhai_record": f"void({_F2}, {_F1}, i8, i8, f8, f8, f8, {_I1}, {_F1}, {_F2}, {_F1}, i8, {_I1}, {_I1}, {_F1}, "
    f"{_F2})",
    "record_row": f"void({_F2}, {_F1}, {_I1}, {_I1}, {_F1}, {_F1})",
    "fd_columns": f"void({_F1}, {_F1}, f8, {_I1}, f8, {_F1}, {_F2}, {_F1}, {_I1}, {_F1}, {_F2}, {_F1})",
}
MODES = ("auto", "jit")


def mode() -> str:
    """``CVFST_KERNELS``: ``auto`` (default: the ahead-of-time build where one exists, else the JIT) or ``jit``."""
    value = os.environ.get("CVFST_KERNELS", "auto").strip().lower() or "auto"
    if value not in MODES:
        raise ValueError(f"CVFST_KERNELS={value!r}: expected one of {', '.join(MODES)}")
    return value


def _key() -> str:
    import numpy as np

    h = hashlib.sha256(SOURCE.read_bytes())
    h.update(BUILD_VERSION + b"\0" + np.__version__.split(".")[0].encode())
    return h.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK)


def cache_dir() -> Path:
    """Where the build lives (see the module docstring)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    beside = SOURCE.parent / "__pycache__"
    if _writable(beside):
        return beside
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cvfst"


def built_path() -> Path:
    """The file of the build for the present source (which may not exist yet)."""
    return cache_dir() / (PREFIX + _key() + importlib.machinery.EXTENSION_SUFFIXES[0])


def load() -> ModuleType | None:
    """The ahead-of-time build for the present source, or None."""
    if mode() == "jit":
        return None
    path = built_path()
    if not path.is_file():
        return None
    try:
        spec = importlib.util.spec_from_file_location(path.name.split(".")[0], path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        missing = [name for name in ENTRY_POINTS if not callable(getattr(module, name, None))]
        if missing:
            raise ImportError(f"no {', '.join(missing)}")
    except Exception as exc:  # a build this machine cannot load: the JIT serves instead
        print(f"solver: the ahead-of-time kernels {path} do not load ({exc!r}); using the JIT", file=sys.stderr)
        return None
    return module


def build(timeout: float = 600.0) -> Path:
    """Build the kernels for the present source into the kernel cache (unless a build that loads is there
    already: a damaged one is replaced); their file.

    Raises ``RuntimeError`` with the compiler's output when the build fails (no C compiler, say).
    """
    target = built_path()
    if target.is_file() and load() is not None:
        return target
    env = dict(os.environ, CVFST_KERNELS="jit")  # the builder needs the Numba-decorated kernels
    done = subprocess.run(
        [sys.executable, "-m", "solver._aot", str(target)], env=env, capture_output=True, text=True, timeout=timeout
    )
    if done.returncode != 0 or not target.is_file():
        raise RuntimeError(f"building the ahead-of-time kernels failed:\n{done.stdout}\n{done.stderr}".strip())
    return target


def _build_into(target: Path) -> None:
    """Compile :data:`ENTRY_POINTS` with ``pycc`` and move the module to ``target`` in one rename (processes
    building at once each write their own temporary directory; the last rename wins, with equal content)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending-deprecation notice
        from numba.pycc import CC

    from . import _kernels

    name = target.name.split(".")[0]
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as tmp:
        cc = CC(name)
        cc.output_dir = tmp
        cc.verbose = False
        for entry, signature in ENTRY_POINTS.items():
            cc.export(entry, signature)(getattr(_kernels, entry).py_func)
        cc.compile()
        (built,) = Path(tmp).glob(name + "*")
        os.replace(built, target)
    if target.parent == SOURCE.parent / "__pycache__":  # this tree's own cache: drop builds of earlier sources
        for old in target.parent.glob(PREFIX + "*"):
            if old != target:
                old.unlink(missing_ok=True)


if __name__ == "__main__":
    _build_into(Path(sys.argv[1]))
