"""Unit mistakes over HTTP: 422 naming the field and the likely unit, nothing stored; an unusual but legal
input runs and its result (and so the dashboard) carries the warning."""

from __future__ import annotations

from .conftest import run_in_process


def test_a_millimetre_slab_is_422_at_each_field_and_stores_nothing(client):
    before = client.get("/v1/jobs").json()
    r = client.post("/v1/modal-analyses", json={"slab": {"length": 9060, "width": 3150, "thickness": 500}})
    assert r.status_code == 422
    detail = {tuple(e["loc"]): e["msg"] for e in r.json()["detail"]}
    assert set(detail) == {("body", "slab", k) for k in ("length", "width", "thickness")}
    assert "did you mean 0.5 m (500 mm)?" in detail[("body", "slab", "thickness")]
    r = client.post("/v1/simulations", json={"speed": 22.22, "track": {"slab": {"youngs_modulus": 36}}})
    assert r.status_code == 422
    assert "36 GPa" in r.json()["detail"][0]["msg"]
    assert client.get("/v1/jobs").json() == before


def test_an_unusual_speed_runs_and_the_result_warns(client):
    body = {"speed": 80, "duration": 0.01, "track": {"n_slabs": 3, "slab_cutoff_hz": 200},
            "irregularity": {"type": "none"}}  # fmt: skip
    job = client.post("/v1/simulations", json=body).json()
    assert run_in_process(job["id"]) == "succeeded"
    warnings = client.get(f"/v1/jobs/{job['id']}/result").json()["warnings"]
    assert [w["loc"] for w in warnings] == [["speed"]] and "80 km/h" in warnings[0]["msg"]
