"""The Celery application: broker from app.settings, no result backend (the database holds results)."""

from __future__ import annotations

from functools import lru_cache

from celery import Celery

from app.settings import Settings, get_settings

TASK_NAME = "cvfst.run_job"


def make_celery(s: Settings) -> Celery:
    s.ensure_dirs()
    celery = Celery("cvfst", broker=s.resolved_broker_url, include=["worker.tasks"])
    if s.resolved_broker_url.startswith("filesystem"):
        # kombu's filesystem transport with an atomic publish (see worker/fs_broker.py).
        celery.conf.broker_transport = "worker.fs_broker:Transport"
    celery.conf.update(
        broker_transport_options=s.broker_transport_options,
        broker_connection_retry_on_startup=True,
        broker_connection_timeout=5,
        task_default_queue=s.queue,
        task_ignore_result=True,
        task_serializer="json",
        accept_content=["json"],
        # At-least-once delivery: ack after the run, requeue if the worker process dies; the Job row
        # (atomic claim, attempts cap) makes redelivery harmless.
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        worker_prefetch_multiplier=1,
        worker_concurrency=1,
        task_soft_time_limit=s.soft_time_limit,
        task_time_limit=s.time_limit,
        worker_hijack_root_logger=False,
        worker_enable_remote_control=False,
        worker_send_task_events=False,
        broker_heartbeat=0,
    )
    return celery


@lru_cache(maxsize=4)
def _client(broker_url: str, var_dir: str) -> Celery:
    return make_celery(get_settings())


def client() -> Celery:
    """The Celery app for sending, for the current settings (tests switch settings in one process)."""
    s = get_settings()
    return _client(s.resolved_broker_url, str(s.var_dir))


app = make_celery(get_settings())  # what `celery -A worker.celery_app worker` runs
