"""Run a few lines of Python in a fresh interpreter (the project root as working directory), for tests of what
a process loads at start: a module already imported by the test session would hide the import under test."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_fresh(code: str, timeout: float = 120, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run ``code`` with ``python -c`` (``env``: variables set on top of this process's); fails the test with
    the interpreter's stderr if it exits non-zero."""
    full = None if env is None else os.environ | env
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=timeout, env=full
    )
    assert done.returncode == 0, done.stderr
    return done
