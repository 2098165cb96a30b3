"""The API manual renders in Chromium with every request outside the service refused: Swagger UI lists the
operations, ReDoc its reference, and no page asks any other host for anything."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from ..service.conftest import free_port, service_env, start_api, unavailable
from .test_dashboard import CHROMIUM, CHROMIUM_ARGS, OUTPUT, refuse_outside

pytestmark = [pytest.mark.services, pytest.mark.timeout(300)]


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    if not CHROMIUM.exists():
        unavailable(f"{CHROMIUM} is not installed (apt-get install -y chromium): the manual's browser test needs it")
    tmp = tmp_path_factory.mktemp("manual")
    port = free_port()
    proc = start_api(service_env(var_dir=str(tmp / "var"), api_keys=""), tmp / "api.log", port)
    yield f"http://127.0.0.1:{port}"
    proc.stop()


@pytest.mark.parametrize(("path", "rendered"), [("/docs", ".opblock-summary-path"), ("/redoc", ".api-content h2")])
def test_the_manual_renders_offline(api: str, path: str, rendered: str, tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            outside = refuse_outside(page)
            page.goto(api + path)
            page.wait_for_selector(rendered, timeout=30_000)
            texts = page.locator(rendered).all_inner_texts()
            shot = tmp_path / f"manual{path.replace('/', '-')}.png"
            page.screenshot(path=str(shot))
            OUTPUT.mkdir(exist_ok=True)
            shutil.copy(shot, OUTPUT / shot.name)
        finally:
            browser.close()
    assert not outside, f"the manual asked outside hosts: {outside}"
    assert not errors, errors
    joined = " ".join(texts)
    assert ("/v1/simulations" in joined) if path == "/docs" else len(texts) >= 3, texts
