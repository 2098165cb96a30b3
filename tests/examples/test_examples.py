"""The example scripts (examples/*.py) end to end, on their ``--quick`` settings, against one embedded
service (``cvfst serve``, SQLite + filesystem broker, 2 workers) started for this module: each must exit 0
and write figures that decode as images of a sensible size."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import ROOT, Proc, free_port, service_env, wait_for

pytestmark = pytest.mark.services

EXAMPLES = ROOT / "examples"
# The k_f values the paper prints for the slabs of Figs. 13 and 15 (§5.3), which `frequency_ratio.py --quick`
# computes: with the paper basis it must reproduce each within 0.5 % (measured: 0.32 % at most).
PAPER_KF = {
    ("13(a)", 1): 0.998, ("13(a)", 50): 0.882, ("13(c)", 1): 0.985, ("13(c)", 50): 0.550,
    ("15(a)", 1): 0.998, ("15(a)", 50): 0.904, ("15(b)", 1): 0.998, ("15(b)", 50): 0.783,
    ("15(c)", 1): 0.998, ("15(c)", 50): 0.652,
}  # fmt: skip
KF_LINE = re.compile(r"^k_f Fig\. (\S+) N=(\d+): paper ([\d.]+) \| paper basis ([\d.]+) \| default ([\d.]+)$", re.M)
SCRIPTS = {
    "frequency_ratio": ["frequency_ratio.png", "frequency_ratio_fig16.png"],
    "thin_vs_thick": ["thin_vs_thick_histories.png", "thin_vs_thick_third_octave.png"],
    "size_effect": ["size_effect_spring_force.png", "size_effect_third_octave.png"],
    "hammer_test": ["hammer_test.png"],
}


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    tmp = tmp_path_factory.mktemp("examples-service")
    port = free_port()
    cvfst = str(Path(sys.executable).with_name("cvfst"))
    args = [cvfst, "serve", "--host", "127.0.0.1", "--port", str(port), "--workers", "2"]
    proc = Proc(args, service_env(var_dir=str(tmp / "var")), tmp / "serve.log")
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: httpx.get(f"{base}/health", timeout=2).json().get("worker_seen"), 90, 0.3,
                 what=f"cvfst serve and its worker\n{proc.tail()}")  # fmt: skip
        yield base
    finally:
        proc.stop(timeout=30)


@pytest.mark.parametrize("name", list(SCRIPTS))
def test_example_quick(service: str, name: str, tmp_path: Path):
    out = tmp_path / "figures"
    args = [sys.executable, str(EXAMPLES / f"{name}.py"), "--quick", "--url", service, "--out", str(out)]
    env = service_env() | {"MPLBACKEND": "Agg"}
    run = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    report = f"{name} exited {run.returncode}\nstdout:\n{run.stdout[-4000:]}\nstderr:\n{run.stderr[-4000:]}"
    assert run.returncode == 0, report
    assert "paper" in run.stdout, report  # the comparison table was printed
    # progress lines count the study's designs (they once read "0/0 designs done")
    totals = [int(m.group(2)) for m in re.finditer(r"(\d+)/(\d+) designs done", run.stderr)]
    assert not totals or min(totals) > 0, report
    if name == "frequency_ratio":
        got = {(m[1], int(m[2])): (float(m[3]), float(m[4]), float(m[5])) for m in KF_LINE.finditer(run.stdout)}
        assert set(got) == set(PAPER_KF), report
        for key, printed in PAPER_KF.items():
            shown, paper_basis, default = got[key]
            assert shown == printed, key
            assert abs(paper_basis / printed - 1) < 0.005, (key, paper_basis, printed)
        # the converged basis is well above the paper's k_f(50) of the thick and the narrow slab
        assert got[("13(c)", 50)][2] > 1.05 * 0.550 and got[("15(c)", 50)][2] > 1.2 * 0.652

    import matplotlib.image as mpimg
    import numpy as np

    for png in SCRIPTS[name]:
        path = out / png
        assert path.is_file(), f"{png} was not written\n{report}"
        assert path.stat().st_size < 300_000, f"{png} is {path.stat().st_size} bytes"
        image = mpimg.imread(path)
        height, width = image.shape[:2]
        assert width >= 600 and height >= 300, f"{png} is {width} x {height} px"
        assert float(np.ptp(image[..., :3])) > 0.1, f"{png} is blank"
