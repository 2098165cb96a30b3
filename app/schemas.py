"""Response models of the HTTP API (the request models are the solver's, see solver.schemas)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .models import Job, as_utc

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]


class Links(BaseModel):
    self: str = Field(..., description="This job", examples=["/v1/jobs/3f0c2a4e-6d1b-4a53-9a57-0c6c1b1f8f10"])
    result: str = Field(..., description="Its result (404 until it succeeded)")


class Progress(BaseModel):
    fraction: float = Field(..., ge=0, le=1, description="Share of the work done, 0–1")
    message: str = Field(..., description="What the worker is doing")


_JOB_EXAMPLE = {
    "id": "3f0c2a4e-6d1b-4a53-9a57-0c6c1b1f8f10",
    "kind": "modal_analysis",
    "status": "running",
    "progress": {"fraction": 0.5, "message": "kirchhoff plate: assembling and solving"},
    "attempts": 1,
    "max_attempts": 3,
    "error": None,
    "input_hash": "5551beaa6b5bf20b66c626fa3c2c84326fe7926c5012c716056d5102c4cd96a8",
    "estimate_seconds": 1.42,
    "created_at": "2026-12-12T05:46:33.296430Z",
    "started_at": "2026-12-12T05:46:33.412001Z",
    "finished_at": None,
    "heartbeat_at": "2026-12-12T05:46:34.001215Z",
    "duration_seconds": None,
    "links": {
        "self": "/v1/jobs/3f0c2a4e-6d1b-4a53-9a57-0c6c1b1f8f10",
        "result": "/v1/jobs/3f0c2a4e-6d1b-4a53-9a57-0c6c1b1f8f10/result",
    },
}


class JobOut(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [_JOB_EXAMPLE]})

    id: str
    kind: str = Field(..., description="Scenario kind, e.g. 'modal_analysis'")
    status: JobStatus
    progress: Progress
    attempts: int = Field(..., description="Runs started so far (a lost worker makes another)")
    max_attempts: int
    error: str | None = Field(None, description="Why the job failed")
    input_hash: str = Field(..., description="SHA-256 of the canonical request: equal requests, equal jobs")
    estimate_seconds: float | None = Field(None, description="Cost estimate at submission, s")
    created_at: datetime
    started_at: datetime | None = None
    finished_at: datetime | None = None
    heartbeat_at: datetime | None = None
    duration_seconds: float | None = Field(None, description="Run time of the successful attempt, s")
    links: Links

    @classmethod
    def of(cls, job: Job) -> JobOut:
        def t(v: datetime | None) -> datetime | None:
            return None if v is None else as_utc(v)

        return cls(
            id=job.id,
            kind=job.kind,
            status=job.status,  # type: ignore[arg-type]
            progress=Progress(fraction=job.progress or 0.0, message=job.progress_message or ""),
            attempts=job.attempts,
            max_attempts=job.max_attempts,
            error=job.error,
            input_hash=job.input_hash,
            estimate_seconds=job.estimate_seconds,
            created_at=as_utc(job.created_at),
            started_at=t(job.started_at),
            finished_at=t(job.finished_at),
            heartbeat_at=t(job.heartbeat_at),
            duration_seconds=job.duration_seconds,
            links=links(job.id),
        )


class JobWithResult(JobOut):
    result: dict[str, Any] | None = Field(
        None,
        description="The result, when the job succeeded within Prefer: wait (same JSON as GET .../result)",
    )


class JobPage(BaseModel):
    items: list[JobOut]
    total: int = Field(..., description="Jobs matching the filter")
    limit: int
    offset: int
    next: str | None = Field(None, description="URL of the next page, if any")


class ArrayWindow(BaseModel):
    name: str
    total: int = Field(..., description="Length of the whole array")
    start: int = Field(..., description="Index of values[0]")
    values: list[float]


class SignalWindow(BaseModel):
    """A time window of one stored signal (``GET /v1/jobs/{id}/signals/{name}``)."""

    signal: str
    unit: str = Field(..., description="Unit of the values")
    time_unit: Literal["s"] = "s"
    channels: list[str] = Field(..., description="The channels returned, in order")
    time: list[float] = Field(..., description="Sample times, s")
    values: dict[str, list[float]] = Field(..., description="Per channel, the values at those times")
    window_samples: int = Field(..., description="Samples in the time window before downsampling")
    first_index: int = Field(..., description="Index in the record of the window's first sample")
    downsampled: bool = Field(..., description="True when max_points reduced the window (bucket min/max kept)")


class Health(BaseModel):
    status: Literal["ok", "degraded"]
    database: bool
    broker: bool
    worker_seen: bool = Field(..., description="A worker heartbeat was seen recently")
    workers: list[str] = Field(default_factory=list, description="Workers seen recently")
    detail: dict[str, str] = Field(default_factory=dict)


class ErrorOut(BaseModel):
    detail: Any


def links(job_id: str) -> Links:
    return Links(self=f"/v1/jobs/{job_id}", result=f"/v1/jobs/{job_id}/result")
