"""Operations: ``GET /health`` (no authentication) and ``GET /metrics`` (Prometheus text)."""

from __future__ import annotations

from fastapi import APIRouter, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import PlainTextResponse

from ..deps import CallerDep, SessionDep, SettingsDep
from ..schemas import Health
from ..services import ops

router = APIRouter(tags=["operations"])


@router.get(
    "/health",
    response_model=Health,
    responses={503: {"model": Health, "description": "Database or broker unreachable, or no worker seen"}},
    summary="Database and broker reachable, a worker heartbeat seen",
)
async def health(response: Response, session: SessionDep, settings: SettingsDep) -> Health:
    db_ok, db_msg = await run_in_threadpool(ops.check_database, session)
    broker_ok, broker_msg = await run_in_threadpool(ops.check_broker)
    workers = await run_in_threadpool(ops.workers_seen, session, settings.worker_seen_seconds) if db_ok else []
    ok = db_ok and broker_ok and bool(workers)
    response.status_code = 200 if ok else 503
    return Health(
        status="ok" if ok else "degraded",
        database=db_ok,
        broker=broker_ok,
        worker_seen=bool(workers),
        workers=workers,
        detail={"database": db_msg, "broker": broker_msg},
    )


@router.get(
    "/metrics",
    response_class=PlainTextResponse,
    summary="Prometheus metrics: jobs by kind and status, run-time histogram",
    responses={200: {"content": {"text/plain": {}}}},
)
def metrics(session: SessionDep, settings: SettingsDep, _caller: CallerDep) -> PlainTextResponse:
    return PlainTextResponse(
        ops.prometheus_text(session, settings), media_type="text/plain; version=0.0.4; charset=utf-8"
    )
