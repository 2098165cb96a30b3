"""Fault test: a connection storm.  Many concurrent authenticated reads, anonymous ``/health`` calls and
``Prefer: wait`` re-submissions of an unfinished job, at once, in both layouts: every request gets an
answer (none a 500), and a request that waits holds no database connection while it waits.
"""

from __future__ import annotations

import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from .conftest import FAST_TIMINGS, Stack, running_stack, serve_stack, service_env

pytestmark = [pytest.mark.services, pytest.mark.slow, pytest.mark.timeout(300)]
KEY = "storm-key"
AUTH = {"Authorization": f"Bearer {KEY}"}
N_READS, N_HEALTH, N_WAITS = 120, 120, 30


def storm(stack: Stack, layout: str) -> None:
    body = {"seconds": 30.0, "steps": 300, "tag": f"storm-{layout}"}
    job = stack.submit("/v1/sleeps", body)
    stack.wait_status(job["id"], {"running"}, 30)

    def call(kind: str) -> tuple[str, int, float, str | None]:
        start = time.monotonic()
        with httpx.Client(base_url=stack.url, timeout=60) as http:
            if kind == "read":
                r = http.get("/v1/jobs", headers=AUTH)
            elif kind == "health":
                r = http.get("/health")  # anonymous, although keys are set
            else:
                r = http.post("/v1/sleeps", json=body, headers={**AUTH, "Prefer": "wait=5"})
        return kind, r.status_code, time.monotonic() - start, r.headers.get("Retry-After")

    kinds = ["read"] * N_READS + ["health"] * N_HEALTH + ["wait"] * N_WAITS
    with ThreadPoolExecutor(len(kinds)) as pool:
        answers = list(pool.map(call, kinds))
    by_kind = {k: Counter(code for kind, code, _, _ in answers if kind == k) for k in ("read", "health", "wait")}
    slowest = {k: max(t for kind, _, t, _ in answers if kind == k) for k in by_kind}
    slowest_s = {k: round(v, 1) for k, v in slowest.items()}
    print(f"\n[storm] {layout}: statuses {dict(by_kind)}; slowest answer per kind {slowest_s} s")
    assert by_kind["read"] == Counter({200: N_READS}), by_kind
    assert by_kind["health"] == Counter({200: N_HEALTH}), by_kind
    assert by_kind["wait"] == Counter({202: N_WAITS}), by_kind  # the job is still running after 5 s
    health = httpx.get(f"{stack.url}/health", timeout=30).json()
    assert health["workers"] == [] and health["detail"] == {}, health  # anonymous: no internals
    assert stack.http.get("/health").json()["workers"], "an authenticated caller sees the workers"
    stack.http.post(f"/v1/jobs/{job['id']}/cancel")


def test_connection_storm_production(pg_server, redis_server, tmp_path: Path):
    env = service_env(
        database_url=pg_server.url, broker_url=redis_server.url, var_dir=str(tmp_path / "var"),
        test_scenarios="1", api_keys=KEY, **FAST_TIMINGS,
    )  # fmt: skip
    with running_stack(env, tmp_path) as s:
        s.http.headers.update(AUTH)
        storm(s, "production")


def test_connection_storm_embedded(tmp_path: Path):
    env = service_env(var_dir=str(tmp_path / "var"), test_scenarios="1", api_keys=KEY, **FAST_TIMINGS)
    with serve_stack(env, tmp_path, AUTH) as s:
        storm(s, "embedded")
