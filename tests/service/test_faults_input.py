"""Odd input and answers: NUL bytes and lone surrogates are 4xx (not 500), an unexpected error is a JSON 500
that leaves the connection usable, security headers on every answer and a CSP that the dashboard satisfies
(checked in a real browser)."""

from __future__ import annotations

import sys
from pathlib import Path

import httpx
import pytest

from .conftest import Proc, free_port, make_client, service_env, unavailable, wait_for

NUL_URLS = [
    "/static/x%00.js",
    "/v1/jobs/a%00b",
    "/v1/jobs?status=%00",
    "/v1/jobs?kind=a%00",
    "/v1/jobs?study_id=%00",
    "/v1/studies/a%00b",
    "/v1/jobs/a%00b/result",
]
STUDY = {"kind": "modal_analysis", "base": {"n_modes": 2, "theories": ["kirchhoff"]}}


def test_security_headers_everywhere_and_a_csp_except_on_the_api_manual(client):
    for url in ("/", "/v1/jobs", "/health", "/static/app.js", "/v1/jobs/nope"):
        r = client.get(url)
        assert r.headers["x-content-type-options"] == "nosniff", url
        assert r.headers["referrer-policy"] == "no-referrer", url
        assert "script-src 'self'" in r.headers["content-security-policy"], url
    assert "content-security-policy" not in client.get("/docs").headers  # Swagger UI needs its CDN


@pytest.mark.parametrize("url", NUL_URLS)
def test_nul_byte_in_the_url_is_400(client, url: str):
    assert client.get(url).status_code == 400


def test_lone_surrogate_in_a_study_grid_path_is_422(client):
    body = '{"kind": "modal_analysis", "base": {"n_modes": 2}, "grid": {"slab.thick\\ud800ness": [0.2, 0.3]}}'
    r = client.post("/v1/studies", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text


@pytest.mark.services
def test_nul_in_a_study_name_is_422_on_postgresql(settings_env, monkeypatch, pg_server):
    with make_client(monkeypatch, CVFST_DATABASE_URL=pg_server.url) as c:
        r = c.post("/v1/studies", json={**STUDY, "name": "a\x00b", "grid": {"slab.thickness": [0.2, 0.3]}})
        assert r.status_code == 422, r.text
        assert c.get("/v1/studies").status_code == 200  # the failed insert left nothing broken


def test_unexpected_error_is_a_json_500_that_does_not_reach_the_server(settings_env):
    """The error is answered inside the app: the server sees a completed request (and keeps the
    connection alive), where before the exception went on to the server, which closed the connection."""
    from fastapi.testclient import TestClient

    from app.main import create_app

    app = create_app()

    @app.get("/boom")
    def boom() -> None:
        raise RuntimeError("a bug")

    with TestClient(app) as c:  # raise_server_exceptions=True: an exception leaving the app fails here
        r = c.get("/boom")
        assert r.status_code == 500 and r.json() == {"detail": "internal server error"}
        assert r.headers["x-content-type-options"] == "nosniff"


@pytest.mark.services
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_dashboard_satisfies_its_csp_in_a_browser(tmp_path: Path):
    """The job list and a modal result page with its charts (2-D and the 3-D WebGL view) under the CSP: the
    browser reports no violation."""
    chromium = Path("/usr/bin/chromium")
    if not chromium.exists():
        unavailable(f"{chromium} is not installed: the CSP browser check needs it")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as exc:
        unavailable(f"the Python 'playwright' package is not installed: {exc}")
    port = free_port()
    env = service_env(var_dir=str(tmp_path / "var"))
    cvfst = str(Path(sys.executable).with_name("cvfst"))
    proc = Proc([cvfst, "serve", "--host", "127.0.0.1", "--port", str(port)], env, tmp_path / "serve.log")
    url = f"http://127.0.0.1:{port}"
    try:
        wait_for(lambda: httpx.get(f"{url}/health", timeout=2).status_code == 200, 60, 0.3, what=proc.tail())
        body = {"n_modes": 6, "theories": ["mindlin"], "mode_shape_grid": {"nx": 15, "ny": 7}}
        r = httpx.post(f"{url}/v1/modal-analyses", json=body, headers={"Prefer": "wait=60"}, timeout=70)
        assert r.status_code == 200, r.text
        job_id = r.json()["id"]
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(chromium), args=["--headless", "--no-sandbox"])
            page = browser.new_page(base_url=url)
            page.add_init_script(
                "window.__csp = []; document.addEventListener('securitypolicyviolation',"
                " e => window.__csp.push(e.violatedDirective + ' ' + e.blockedURI))"
            )
            page.goto("/")
            page.wait_for_selector(f'#jobs-table tr[data-job-id="{job_id}"]')
            page.goto(f"/#/jobs/{job_id}")
            page.wait_for_selector("#plot-shape.js-plotly-plot .main-svg path", state="attached")
            page.click('#ms-view button[data-v="surface"]')
            page.wait_for_selector("#plot-shape .gl-container canvas", state="attached")
            page.wait_for_timeout(500)
            violations = page.evaluate("window.__csp")
            browser.close()
    finally:
        proc.stop()
    assert violations == [], violations


def test_study_idempotency_key_reused_with_another_body_is_409(client):
    a = {**STUDY, "name": "t", "grid": {"slab.thickness": [0.2, 0.3]}}
    key = {"Idempotency-Key": "study-key-1"}
    first = client.post("/v1/studies", json=a, headers=key)
    assert first.status_code == 202, first.text
    again = client.post("/v1/studies", json=a, headers=key)
    assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
    for other in ({**a, "grid": {"slab.thickness": [0.2, 0.4]}}, {**a, "name": "u"}, {**a, "base": {"n_modes": 3}}):
        r = client.post("/v1/studies", json=other, headers=key)
        assert r.status_code == 409, (other, r.text)


def test_metrics_count_only_the_callers_jobs_when_keys_are_on(settings_env, monkeypatch):
    with make_client(monkeypatch, CVFST_API_KEYS="key-a,key-b") as c:
        a, b = {"Authorization": "Bearer key-a"}, {"Authorization": "Bearer key-b"}
        for k in range(3):
            assert c.post("/v1/sleeps", json={"seconds": 0, "tag": f"a{k}"}, headers=a).status_code == 202
        assert c.post("/v1/sleeps", json={"seconds": 0, "tag": "b"}, headers=b).status_code == 202
        assert 'cvfst_jobs{kind="_sleep",status="queued"} 3' in c.get("/metrics", headers=a).text
        assert 'cvfst_jobs{kind="_sleep",status="queued"} 1' in c.get("/metrics", headers=b).text
