"""Errors in one shape, saying what to do: every 422 is a list of {loc, msg, type}; a JSON syntax error gives
the parser's reason with line and column; a body without the JSON content type says which header to send."""

from __future__ import annotations

import json

import pytest


def _only(r) -> dict:
    assert r.status_code == 422, r.text
    (entry,) = r.json()["detail"]
    assert set(entry) == {"loc", "msg", "type"}
    return entry


@pytest.mark.parametrize(
    "headers", [{}, {"content-type": "text/plain"}, {"content-type": "application/x-www-form-urlencoded"}]
)
def test_a_body_without_the_json_content_type_says_which_header_to_send(client, headers):
    entry = _only(client.post("/v1/modal-analyses", content=b'{"n_modes": 4}', headers=headers))
    assert entry["loc"] == ["body"] and "Content-Type: application/json" in entry["msg"]


def test_a_json_syntax_error_gives_the_reason_line_and_column(client):
    raw = '{\n  "slab": {\n    "thickness": 0.5\n    "width": 3.15}\n}'
    with pytest.raises(json.JSONDecodeError) as truth:  # the standard library's own reading of the same text
        json.loads(raw)
    entry = _only(client.post("/v1/modal-analyses", content=raw, headers={"content-type": "application/json"}))
    assert entry["type"] == "json_invalid"
    assert entry["msg"] == f"invalid JSON at line {truth.value.lineno}, column {truth.value.colno}: {truth.value.msg}"


def test_a_body_that_is_not_an_object_is_named(client):
    entry = _only(client.post("/v1/modal-analyses", json=[1, 2]))
    assert entry["loc"] == ["body"] and "JSON object" in entry["msg"]
