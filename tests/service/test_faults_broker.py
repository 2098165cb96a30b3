"""Fault test: the broker (a private Redis) is SIGKILLed while workers are busy, then restarted.

Production layout: a uvicorn API and two Celery workers on Redis and a private PostgreSQL, each worker
under a supervisor that restarts it when it exits (docker-compose's ``restart: unless-stopped``).  A worker
whose running job outlived the broker cannot acknowledge it and, left alone, never consumes again; the
worker notices that it is idle while its queue holds messages and exits, and its supervisor restarts it.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from .conftest import FAST_TIMINGS, Stack, fault_report, running_stack, serve_stack, service_env, wait_for

pytestmark = [pytest.mark.services, pytest.mark.slow, pytest.mark.timeout(240)]
TERMINAL = {"succeeded", "failed", "cancelled"}


class Supervisor:
    """Restart a stack's workers when they exit, as an orchestrator's restart policy would."""

    def __init__(self, stack: Stack):
        self.stack, self.restarts = stack, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Supervisor:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)

    def _run(self) -> None:
        while not self._stop.wait(0.5):
            for k, w in enumerate(list(self.stack.workers)):
                if not w.alive():
                    self.restarts += 1
                    self.stack.workers[k] = self.stack.start_worker()
                    self.stack.workers.pop()  # start_worker appended it; it now sits in slot k


@pytest.fixture(scope="module")
def stack(pg_server, redis_server, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    tmp = tmp_path_factory.mktemp("broker-faults")
    env = service_env(
        database_url=pg_server.url,
        broker_url=redis_server.url,
        var_dir=str(tmp / "var"),
        test_scenarios="1",
        **FAST_TIMINGS,
        requeue_seconds="4",
        consume_stall_seconds="4",
    )
    with running_stack(env, tmp, workers=2) as s:
        yield s


def test_redis_sigkill_while_workers_are_busy_every_job_finishes(stack: Stack, redis_server):
    with Supervisor(stack) as sup:
        jobs = [stack.submit("/v1/sleeps", {"seconds": 2.0, "steps": 20, "tag": f"busy-{k}"}) for k in range(8)]
        wait_for(
            lambda: sum(stack.job(j["id"])["status"] == "running" for j in jobs) == 2, 30, 0.1,
            what=f"both workers busy\n{stack.logs()}",
        )  # fmt: skip
        redis_server.stop()  # SIGKILL: the running jobs cannot be acknowledged, the queued messages are lost
        time.sleep(4.0)  # longer than the running jobs: they finish, and try to ack, while Redis is away
        redis_server.start()
        back = time.monotonic()
        done = [stack.wait_status(j["id"], TERMINAL, 120) for j in jobs]
        recovery = time.monotonic() - back
        numbers = fault_report("production", "Redis SIGKILL + restart, workers busy", done, recovery)
        print(f"[fault] worker restarts by the supervisor: {sup.restarts}")
    assert numbers["succeeded"] == len(jobs), (done, stack.logs())
    assert numbers["run_twice"] == 0, done
    # Every job ran once; the worker that exited came back and health is ok again.
    wait_for(lambda: stack.http.get("/health").status_code == 200, 60, 0.5, what="health after the fault")
    # The bound is wait_status's 120 s: re-send (4 s) + stall detection (4 s) + restart + 8 × 2 s of work
    # on 2 workers, with slack; without the stall detection the queue is never consumed again.


def _children_of_serve(serve_pid: int) -> list[int]:
    """The worker processes started by ``cvfst serve``: every descendant of it.  (By parent pid: their
    environment cannot be read back, Celery's process title - setproctitle - overwrites that memory.)"""
    parent_of = {}
    for d in Path("/proc").glob("[0-9]*"):
        try:
            # the command name in /proc/<pid>/stat is parenthesised and may hold spaces: split after it
            parent_of[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
    found, frontier = [], [serve_pid]
    while frontier:
        kids = [pid for pid, ppid in parent_of.items() if ppid in frontier]
        found += kids
        frontier = kids
    return found


def test_embedded_serve_restarts_a_worker_that_exits(tmp_path: Path):
    """``cvfst serve`` is the embedded layout's supervisor: a worker that exits (here SIGKILLed with its
    pool, mid-job) is restarted, and the job it was running is recovered and finishes."""
    env = service_env(var_dir=str(tmp_path / "var"), test_scenarios="1", **FAST_TIMINGS)
    with serve_stack(env, tmp_path) as s:
        job = s.submit("/v1/sleeps", {"seconds": 3.0, "steps": 30, "tag": "serve-kill"})
        s.wait_status(job["id"], {"running"}, 30)
        old = _children_of_serve(s.api.popen.pid)
        assert old, s.api.tail()
        for pid in old:
            os.kill(pid, signal.SIGKILL)
        killed = time.monotonic()
        later = s.submit("/v1/sleeps", {"seconds": 0.5, "tag": "after-kill"})
        done = [s.wait_status(j["id"], TERMINAL, 90) for j in (job, later)]
        recovery = time.monotonic() - killed
        numbers = fault_report("embedded", "worker SIGKILLed mid-job (cvfst serve restarts it)", done, recovery)
        assert "worker exited with" in s.api.log_path.read_text(errors="replace")
        assert set(_children_of_serve(s.api.popen.pid)).isdisjoint(old)
    assert numbers["succeeded"] == 2, done
    assert done[0]["attempts"] == 2 and done[1]["attempts"] == 1, done  # the killed attempt, then one more
