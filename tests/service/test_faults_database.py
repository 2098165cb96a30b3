"""Fault tests: the database goes away (a private PostgreSQL SIGKILLed and restarted) or stalls (a SQLite
write lock held for 40 s) while jobs run and wait.

Production layout: a uvicorn API and two Celery workers on a private Redis and a private PostgreSQL.
Embedded layout: ``cvfst serve`` (API + supervised worker) on SQLite and the filesystem broker.
"""

from __future__ import annotations

import re
import sqlite3
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from .conftest import FAST_TIMINGS, Stack, fault_report, running_stack, serve_stack, service_env, wait_for

pytestmark = [pytest.mark.services, pytest.mark.slow, pytest.mark.timeout(300)]
TERMINAL = {"succeeded", "failed", "cancelled"}


# --------------------------------------------------------------------------------------------------
# Production: PostgreSQL crash


REQUEUE_SECONDS = 60  # the reaper's re-send of a lost message; recovery must not wait for it


@pytest.fixture(scope="module")
def prod(pg_server, redis_server, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    tmp = tmp_path_factory.mktemp("db-faults")
    env = service_env(
        database_url=pg_server.url,
        broker_url=redis_server.url,
        var_dir=str(tmp / "var"),
        test_scenarios="1",
        **FAST_TIMINGS,
        requeue_seconds=str(REQUEUE_SECONDS),
    )
    with running_stack(env, tmp, workers=2) as s:
        yield s


def test_postgres_crash_jobs_wait_and_run_once_api_answers_503(prod: Stack, pg_server):
    jobs = [prod.submit("/v1/sleeps", {"seconds": 3.0, "steps": 30, "tag": f"pg-{k}"}) for k in range(6)]
    wait_for(
        lambda: sum(prod.job(j["id"])["status"] == "running" for j in jobs) == 2, 30, 0.1,
        what=f"both workers busy\n{prod.logs()}",
    )  # fmt: skip
    pg_server.kill()
    down = time.monotonic()
    answers = []
    while time.monotonic() - down < 15:  # a 15 s outage; the API is asked all along
        r = prod.http.get(f"/v1/jobs/{jobs[-1]['id']}")
        answers.append((r.status_code, r.headers.get("Retry-After")))
        if len(answers) == 1:
            post = prod.http.post("/v1/sleeps", json={"seconds": 0.1, "tag": "during-outage"})
            answers.append((post.status_code, post.headers.get("Retry-After")))
        time.sleep(1.0)
    pg_server.start()
    back = time.monotonic()
    done = [prod.wait_status(j["id"], TERMINAL, 120) for j in jobs]
    recovery = time.monotonic() - back
    numbers = fault_report("production", "PostgreSQL SIGKILL for 15 s, workers busy", done, recovery)
    print(f"[fault] API answers during the outage: {sorted(set(answers))}")
    assert {code for code, _ in answers} == {503}, answers
    assert all(after is not None and float(after) > 0 for _, after in answers), answers
    assert numbers["succeeded"] == len(jobs), (done, prod.logs())
    assert numbers["run_twice"] == 0, done
    # The queued jobs kept their messages (the workers waited the outage out): the reaper re-sent none.
    resends = [line for w in prod.workers for line in w.tail(10_000).splitlines() if "sent to the broker" in line]
    assert not [line for line in resends for j in jobs if j["id"] in line.split("sent to the broker")[1]], resends


# --------------------------------------------------------------------------------------------------
# Embedded: a SQLite write lock held for 40 s


def test_sqlite_write_lock_does_not_requeue_the_running_job(tmp_path: Path):
    """A writer holds the SQLite write lock until the running job's heartbeat has failed on it (busy
    timeout, 30 s), and lets go just then: the reaper, waiting on the same lock, writes first and finds
    the heartbeat 30 s old - not written because nobody could write, not because the worker is gone."""
    env = service_env(var_dir=str(tmp_path / "var"), test_scenarios="1", **FAST_TIMINGS)
    with serve_stack(env, tmp_path) as s:
        # One progress call at the start: afterwards only the heartbeat thread writes the row.
        job = s.submit("/v1/sleeps", {"seconds": 40.0, "steps": 1, "tag": "lock"})
        s.wait_status(job["id"], {"running"}, 30)
        time.sleep(1.0)
        failed_beat = f"heartbeat of {job['id']} failed"
        db = sqlite3.connect(tmp_path / "var" / "cvfst.db", isolation_level=None)
        db.execute("BEGIN IMMEDIATE")  # the write lock: every other writer waits (busy_timeout 30 s) or fails
        locked = time.monotonic()
        try:
            while failed_beat not in s.api.log_path.read_text(errors="replace"):
                assert time.monotonic() - locked < 60, s.api.tail()
                assert s.job(job["id"])["status"] == "running"  # reads go on (WAL)
                time.sleep(0.05)
        finally:
            db.execute("ROLLBACK")
            db.close()
        released = time.monotonic()
        done = s.wait_status(job["id"], TERMINAL, 90)
        recovery = time.monotonic() - released
        fault = f"SQLite write lock held {released - locked:.0f} s, job running"
        numbers = fault_report("embedded", fault, [done], recovery)
        log = s.api.log_path.read_text(errors="replace")
    assert numbers["succeeded"] == 1 and done["attempts"] == 1, (done, log[-3000:])
    assert not re.search(rf"re-queued \(no heartbeat[^;]*{job['id']}", log), log[-3000:]
