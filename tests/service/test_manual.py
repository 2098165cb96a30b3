"""The API manual works offline: /docs (Swagger UI) and /redoc (ReDoc) reference only assets the service
itself serves, and each of them is served."""

from __future__ import annotations

import re

import pytest

ASSET = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']|url:\s*['"]([^'"]+)['"]|spec-url=["']([^"']+)["']""")


@pytest.mark.parametrize("page", ["/docs", "/redoc"])
def test_the_manual_pages_need_no_outside_host(client, page):
    r = client.get(page)
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    html = r.text
    assert not re.search(r"https?://", html), re.findall(r"https?://[^\s\"'<>]+", html)
    urls = {next(g for g in m.groups() if g) for m in ASSET.finditer(html)}
    assert "/openapi.json" in urls and len(urls) >= 3, urls
    for url in urls:
        asset = client.get(url)
        assert asset.status_code == 200 and len(asset.content) > 0, url
    js = [u for u in urls if u.endswith(".js")]
    assert js and all(client.get(u).headers["content-type"].startswith("text/javascript") for u in js)


def test_an_unknown_manual_asset_is_404(client):
    assert client.get("/static/vendor/manual/evil.js").status_code == 404
    assert client.get("/static/vendor/manual/..%2Fcore.py").status_code == 404
