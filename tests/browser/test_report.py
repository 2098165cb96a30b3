"""Result pages and reports in Chromium: the summary card on screen shows the API's numbers, the Report
button is there, and each kind's report renders with every outside request refused and prints to PDF.
The PDFs and a PNG of each first page are kept in tests/browser/output/ (CI artefacts)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from ..service.conftest import SHORT_SIMULATION, Proc, free_port, service_env, unavailable, wait_for
from .test_dashboard import CHROMIUM, CHROMIUM_ARGS, JOB_TIMEOUT_MS, OUTPUT, refuse_outside

pytestmark = [pytest.mark.services, pytest.mark.timeout(420)]

JOBS = {
    "simulation": ("/v1/simulations", SHORT_SIMULATION),
    "modal_analysis": ("/v1/modal-analyses", {"n_modes": 6, "theories": ["mindlin", "kirchhoff"],
                                               "mode_shape_grid": {"nx": 21, "ny": 9}}),
    "impact_test": ("/v1/impact-tests", {"track": {"n_slabs": 1}, "duration": 0.3}),
}  # fmt: skip
SPRINGS = [[x, y] for x in (0.63, 4.53, 8.43) for y in (0.495, 2.655)]
ON_SPRINGS = {"n_modes": 4, "theories": ["mindlin"], "mode_shape_grid": {"nx": 21, "ny": 9},
              "springs": {"stiffness": 6.9e6, "damping": 0.0, "positions": SPRINGS}}  # fmt: skip


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, dict[str, str]]]:
    if not CHROMIUM.exists():
        unavailable(f"{CHROMIUM} is not installed (apt-get install -y chromium): the report's browser test needs it")
    tmp = tmp_path_factory.mktemp("reports")
    port = free_port()
    env = service_env(var_dir=str(tmp / "var"), api_keys="", progress_seconds="0.2", heartbeat_seconds="0.5")
    args = [sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(port), "--workers", "1"]
    proc = Proc(args, env, tmp / "serve.log")
    url = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: httpx.get(f"{url}/health", timeout=2).json()["worker_seen"], 90, 0.3,
                 what=f"cvfst serve with a worker\n{proc.tail()}")  # fmt: skip
        ids = {kind: httpx.post(url + path, json=body, timeout=30).json()["id"] for kind, (path, body) in JOBS.items()}
        ids["on_springs"] = httpx.post(f"{url}/v1/modal-analyses", json=ON_SPRINGS, timeout=30).json()["id"]
        for job_id in ids.values():
            wait_for(lambda j=job_id: httpx.get(f"{url}/v1/jobs/{j}", timeout=5).json()["status"] == "succeeded",
                     JOB_TIMEOUT_MS / 1000, 0.3, what=f"job {job_id}\n{proc.tail()}")  # fmt: skip
        yield url, ids
    finally:
        proc.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.mark.parametrize("kind", list(JOBS))
def test_the_summary_card_on_screen_equals_the_api(served, browser, kind):
    url, ids = served
    card = httpx.get(f"{url}/v1/jobs/{ids[kind]}/summary").json()
    page = browser.new_page(base_url=url, viewport={"width": 1400, "height": 1000})
    try:
        page.goto(f"/#/jobs/{ids[kind]}")
        page.wait_for_selector("#summary-card tbody tr", timeout=30_000)
        assert page.locator("#job-report").count() == 1
        for item in card["items"]:
            cell = page.locator(f'#summary-card tr[data-key="{item["key"]}"] td.num')
            shown = cell.get_attribute("data-value")
            assert (float(shown) if shown else None) == item["value"], item["key"]
            row_class = page.locator(f'#summary-card tr[data-key="{item["key"]}"]').get_attribute("class")
            assert (f"verdict-{item['verdict']}" in row_class) if item["verdict"] else "verdict" not in row_class
        if kind == "modal_analysis":
            rigid = page.inner_text("#rigid-modes")
            assert all(word in rigid for word in ("heave", "pitch", "roll")), rigid
        OUTPUT.mkdir(exist_ok=True)
        page.screenshot(path=str(OUTPUT / f"result-{kind}.png"), full_page=True)
    finally:
        page.close()


@pytest.mark.parametrize("kind", list(JOBS))
def test_the_report_renders_offline_and_prints_to_pdf(served, browser, kind, tmp_path: Path):
    url, ids = served
    page = browser.new_page()
    try:
        outside = refuse_outside(page)
        page.goto(f"{url}/v1/jobs/{ids[kind]}/report")
        assert page.locator("figure svg").count() >= 2
        assert page.locator("h1").inner_text()
        pdf = tmp_path / f"report-{kind}.pdf"
        page.pdf(path=str(pdf), format="A4", print_background=True)
    finally:
        page.close()
    assert not outside, outside
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF") and data.count(b"/Type /Page") - data.count(b"/Type /Pages") >= 1
    OUTPUT.mkdir(exist_ok=True)
    shutil.copy(pdf, OUTPUT / pdf.name)
    if shutil.which("pdftoppm"):
        subprocess.run(
            ["pdftoppm", "-png", "-r", "60", "-f", "1", "-l", "1", str(pdf), str(OUTPUT / pdf.stem)], check=True
        )


def test_the_springs_are_drawn_on_the_mode_shapes(served, browser):
    url, ids = served
    page = browser.new_page(base_url=url, viewport={"width": 1400, "height": 1000})
    try:
        page.goto(f"/#/jobs/{ids['on_springs']}")
        page.wait_for_function("() => { const el = document.querySelector('#plot-shape');"
                               " return el && el.data && el.data.length === 2; }", timeout=30_000)  # fmt: skip
        xy = page.evaluate("() => { const t = document.querySelector('#plot-shape').data[1]; return [t.x, t.y]; }")
        assert sorted(zip(*xy, strict=True)) == sorted(map(tuple, SPRINGS))
        OUTPUT.mkdir(exist_ok=True)
        page.screenshot(path=str(OUTPUT / "mode-shape-springs.png"), full_page=True)
    finally:
        page.close()
