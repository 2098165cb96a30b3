"""Tenant boundaries: one API key never sees, reuses or is answered with another key's jobs and studies.

Every route that reads a job or a study is asked under the owner's key (200), another key (404: the other
tenant's ids do not exist for it, not even as 403) and no key (401).  Idempotency-Key and the deduplication of
equal requests are scoped to the caller: a second tenant sending the same key or the same request gets its
own new job, never the first tenant's id.
"""

from __future__ import annotations

import pytest

from .conftest import SHORT_SIMULATION, make_client, reset_settings, run_in_process

SMALL = {"n_modes": 4, "theories": ["kirchhoff"]}
STUDY = {"kind": "modal_analysis", "base": {**SMALL, "terms": {"x": 6, "y": 4}}, "grid": {"slab.thickness": [0.3, 0.5]}}
A, B = {"Authorization": "Bearer key-a"}, {"Authorization": "Bearer key-b"}


@pytest.fixture
def two_tenants(settings_env, monkeypatch):
    with make_client(monkeypatch, CVFST_API_KEYS="key-a,key-b") as c:
        yield c
    reset_settings()


def _only_owner_sees(c, path: str, **params) -> None:
    """200 under key A, 404 under key B, 401 without a key."""
    assert c.get(path, headers=A, params=params).status_code == 200, path
    other = c.get(path, headers=B, params=params)
    assert other.status_code == 404, (path, other.status_code, other.text)
    assert c.get(path, params=params).status_code == 401, path


def test_idempotency_key_is_scoped_to_the_api_key(two_tenants):
    c = two_tenants
    key = {"Idempotency-Key": "retry-1"}
    first = c.post("/v1/modal-analyses?force=true", json=SMALL, headers={**A, **key})
    assert first.status_code == 202
    # the same key and request under B: B's own new job, not A's
    theirs = c.post("/v1/modal-analyses?force=true", json=SMALL, headers={**B, **key})
    assert theirs.status_code == 202 and theirs.json()["id"] != first.json()["id"]
    # B's retry finds B's job; A's retry finds A's
    assert c.post("/v1/modal-analyses?force=true", json=SMALL, headers={**B, **key}).json()["id"] == theirs.json()["id"]
    assert c.post("/v1/modal-analyses?force=true", json=SMALL, headers={**A, **key}).json()["id"] == first.json()["id"]
    # the key used by A with another request is a conflict for A only; B may use it for anything
    other = {**SMALL, "n_modes": 6}
    assert c.post("/v1/modal-analyses", json=other, headers={**A, **key}).status_code == 409
    fresh = c.post("/v1/modal-analyses", json=other, headers={**B, "Idempotency-Key": "retry-2"})
    assert fresh.status_code == 202 and fresh.json()["id"] not in (first.json()["id"], theirs.json()["id"])
    assert c.get("/v1/jobs", headers=A).json()["total"] == 1
    assert c.get("/v1/jobs", headers=B).json()["total"] == 2


def test_deduplication_never_answers_with_another_tenants_finished_job(two_tenants):
    c = two_tenants
    mine = c.post("/v1/modal-analyses", json=SMALL, headers=A).json()
    assert run_in_process(mine["id"]) == "succeeded"
    assert c.post("/v1/modal-analyses", json=SMALL, headers=A).json()["id"] == mine["id"]  # A's dedup works
    theirs = c.post("/v1/modal-analyses", json=SMALL, headers=B)
    assert theirs.status_code == 202
    assert theirs.json()["id"] != mine["id"] and theirs.json()["status"] == "queued"
    assert theirs.json()["input_hash"] == mine["input_hash"]  # the same request, another tenant's job


def test_job_routes_are_404_under_another_key(two_tenants):
    c = two_tenants
    job = c.post("/v1/simulations", json=SHORT_SIMULATION, headers=A).json()["id"]
    assert run_in_process(job) == "succeeded"
    arrays = c.get(f"/v1/jobs/{job}/arrays", headers=A).json()
    assert arrays, "a simulation stores its large arrays"
    name = next(iter(arrays))
    for path in (
        f"/v1/jobs/{job}",
        f"/v1/jobs/{job}/result",
        f"/v1/jobs/{job}/input",
        f"/v1/jobs/{job}/arrays",
        f"/v1/jobs/{job}/arrays/{name}",
        f"/v1/jobs/{job}/signals/spring_force",
        f"/v1/jobs/{job}/plots/spring_force.png",
    ):
        _only_owner_sees(c, path)
    assert c.delete(f"/v1/jobs/{job}", headers=B).status_code == 404
    assert c.get("/v1/jobs", headers=B).json()["total"] == 0
    assert c.get(f"/v1/jobs/{job}", headers=A).json()["status"] == "succeeded"  # B's DELETE did nothing


def test_study_routes_are_404_under_another_key(two_tenants):
    c = two_tenants
    key = {"Idempotency-Key": "study-1"}
    r = c.post("/v1/studies", json=STUDY, headers={**A, **key})
    assert r.status_code == 202
    sid = r.json()["id"]
    kids = c.get("/v1/jobs", headers=A, params={"study_id": sid}).json()["items"]
    for kid in kids:
        assert run_in_process(kid["id"]) == "succeeded"
    curve = c.get(f"/v1/studies/{sid}", headers=A).json()["curves"][0]["key"]
    for path, params in (
        (f"/v1/studies/{sid}", {}),
        (f"/v1/studies/{sid}/table", {}),
        (f"/v1/studies/{sid}/table", {"format": "csv"}),
        (f"/v1/studies/{sid}/plots/{curve}.png", {}),
        (f"/v1/studies/{sid}/plots/{curve}.svg", {}),
    ):
        _only_owner_sees(c, path, **params)
    assert c.get("/v1/jobs", headers=B, params={"study_id": sid}).json()["total"] == 0
    # the same Idempotency-Key for the same study under B: B's own study
    theirs = c.post("/v1/studies", json=STUDY, headers={**B, **key})
    assert theirs.status_code == 202 and theirs.json()["id"] != sid
    assert c.delete(f"/v1/studies/{sid}", headers=B).status_code == 404
    assert c.get("/v1/studies", headers=A).json()["total"] == 1
