"""Unit tests of the fault-handling logic that the process-level fault tests exercise end to end."""

from __future__ import annotations

import pytest

from worker.tasks import ConsumeWatch


def test_consume_watch_flags_only_a_long_idle_stretch_with_messages_waiting():
    watch = ConsumeWatch(stall_seconds=10)
    assert not watch.observe(idle=True, depth=3, now=0.0)
    assert not watch.observe(idle=True, depth=3, now=9.0)
    assert watch.observe(idle=True, depth=3, now=10.0)
    # Any observation of a busy worker, an empty queue or a broker that cannot answer starts over.
    for idle, depth in ((False, 3), (True, 0), (True, None)):
        watch = ConsumeWatch(stall_seconds=10)
        watch.observe(idle=True, depth=3, now=0.0)
        assert not watch.observe(idle=idle, depth=depth, now=5.0)
        assert not watch.observe(idle=True, depth=3, now=12.0)
        assert watch.observe(idle=True, depth=3, now=22.0)


def test_database_continuity_restarts_after_a_failed_or_slow_write():
    from worker.tasks import DatabaseContinuity

    c = DatabaseContinuity(slow_seconds=1.0)
    assert c.available_for(0.0) == 0.0
    c.observe(True, 0.01, now=0.0)
    c.observe(True, 0.01, now=5.0)
    assert c.available_for(7.0) == 7.0
    c.observe(False, 0.0, now=8.0)  # the write failed: nobody could write
    assert c.available_for(9.0) == 0.0
    c.observe(True, 0.01, now=10.0)
    assert c.available_for(12.0) == 2.0
    c.observe(True, 25.0, now=40.0)  # the write waited 25 s on a lock: available again only from now
    assert c.available_for(41.0) == 1.0


def test_database_unavailable_answers_503_with_retry_after_other_database_errors_500(client, monkeypatch):
    from sqlalchemy.exc import OperationalError, ProgrammingError
    from sqlalchemy.orm import Session

    def refused(*_a, **_k):
        raise OperationalError("SELECT 1", {}, ConnectionRefusedError("connection refused"))

    monkeypatch.setattr(Session, "get", refused)
    r = client.get("/v1/jobs/abc")
    assert r.status_code == 503 and float(r.headers["Retry-After"]) > 0, r.text

    def bug(*_a, **_k):
        raise ProgrammingError("SELECT nonsense", {}, Exception("syntax error"))

    monkeypatch.setattr(Session, "get", bug)
    from fastapi.testclient import TestClient

    from app.main import create_app

    with TestClient(create_app(), raise_server_exceptions=False) as c:
        assert c.get("/v1/jobs/abc").status_code == 500


def test_retry_unavailable_retries_only_unavailability_within_its_budget():
    from sqlalchemy.exc import IntegrityError, OperationalError

    from app.db import retry_unavailable

    calls = []

    def flaky() -> str:
        calls.append(1)
        if len(calls) < 3:
            raise OperationalError("UPDATE", {}, Exception("database is locked"))
        return "ok"

    assert retry_unavailable(flaky, 10, "test") == "ok" and len(calls) == 3
    calls.clear()

    def broken() -> None:
        calls.append(1)
        raise IntegrityError("INSERT", {}, Exception("duplicate"))

    with pytest.raises(IntegrityError):
        retry_unavailable(broken, 10, "test")
    assert len(calls) == 1
    with pytest.raises(OperationalError):
        retry_unavailable(refuse, 0.5, "test")  # still away when the budget is spent: the error propagates


def refuse() -> None:
    from sqlalchemy.exc import OperationalError

    raise OperationalError("SELECT 1", {}, Exception("connection refused"))
