"""The remote subcommands of ``cvfst``: submit to, and query, a running service over HTTP.

``cvfst submit REQUEST.json [--kind K] [--wait]``, ``cvfst status ID``, ``cvfst result ID [--signal NAME
[--channel C] [--csv]]``, ``cvfst cancel ID``, ``cvfst jobs``.  Each takes ``--url`` (default ``$CVFST_URL``,
else http://127.0.0.1:8000) and ``--api-key`` (default ``$CVFST_API_KEY``).  JSON goes to standard output,
progress and errors to standard error, so that the output can be piped.

Exit status: 0 ok; 1 the job failed or was cancelled, or the API refused the call; 2 invalid input (an
unreadable request file, or 422 from the API); 3 the service could not be reached after the retries.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

COMMANDS = ("submit", "status", "result", "cancel", "jobs")
# The registry's kinds (app.contract.registry.SCENARIOS; not imported: the remote commands load no solver) and
# the study; tests/test_contract_registry.py holds the two lists equal.
KINDS = ("modal_analysis", "simulation", "impact_test", "signal_analysis", "track_receptance", "study")
EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_UNREACHABLE = 0, 1, 2, 3

# Keys that only one request model has (app/contract); the modal analysis is the fallback.
_SIMULATION_KEYS = {"speed", "vehicle", "irregularity", "observe", "output_interval"}
_IMPACT_KEYS = {"pulse", "point", "response_points", "mounted", "force", "impact"}
_RECEPTANCE_KEYS = {"f_min", "f_max", "rail", "x", "points_per_band"}


def infer_kind(payload: Any) -> str:
    """Guess the scenario kind of a request body from the keys only that kind has."""
    if not isinstance(payload, dict):
        return "modal_analysis"  # the API will explain what is wrong with it
    keys = set(payload)
    if "kind" in keys and "base" in keys:
        return "study"
    if "channels" in keys:
        return "signal_analysis"
    if keys & _SIMULATION_KEYS:
        return "simulation"
    if keys & _RECEPTANCE_KEYS:
        return "track_receptance"
    if keys & _IMPACT_KEYS or isinstance(payload.get("slab"), int):
        return "impact_test"
    return "simulation" if "track" in keys else "modal_analysis"


def add_remote_parsers(sub: Any) -> None:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--url", default=None, help="service URL (default $CVFST_URL, else http://127.0.0.1:8000)")
    common.add_argument("--api-key", default=None, help="API key (default $CVFST_API_KEY)")
    common.add_argument("--retries", type=int, default=3, help="retries of a failed connection (default 3)")

    p = sub.add_parser("submit", parents=[common], help="submit a request to a running service (JSON file or -)")
    p.add_argument("request", help="path of the request JSON, or - for standard input")
    p.add_argument("--kind", choices=KINDS, help="scenario kind (default: inferred from the request's keys)")
    p.add_argument("--wait", action="store_true", help="wait for the job and print it with its result")
    p.add_argument("--timeout", type=float, default=600.0, help="give up waiting after this many s (default 600)")
    p.add_argument("--force", action="store_true", help="a new job even if an equal request already has one")

    p = sub.add_parser("status", parents=[common], help="a job's (or a study's) state")
    p.add_argument("id", help="job or study id")

    p = sub.add_parser("result", parents=[common], help="a job's result, one of its signals, or a study's table")
    p.add_argument("id", help="job or study id")
    p.add_argument("--signal", metavar="NAME", help="a stored signal instead of the whole result")
    p.add_argument("--channel", help="with --signal: one channel (default all)")
    p.add_argument("--start", type=float, help="with --signal: window start time, s")
    p.add_argument("--end", type=float, help="with --signal: window end time, s")
    p.add_argument("--max-points", type=int, help="with --signal: downsample to at most this many samples")
    p.add_argument("--theory", choices=("mindlin", "kirchhoff"), help="with --signal: run of a two-theory job")
    p.add_argument("--csv", action="store_true", help="CSV instead of JSON (a signal, or a study's table)")

    p = sub.add_parser("cancel", parents=[common], help="cancel a job (or a study)")
    p.add_argument("id", help="job or study id")

    p = sub.add_parser("jobs", parents=[common], help="list recent jobs")
    p.add_argument("--status", choices=("queued", "running", "succeeded", "failed", "cancelled"))
    p.add_argument("--kind", help="only this scenario kind")
    p.add_argument("--limit", type=int, default=20, help="how many (default 20)")
    p.add_argument("--json", action="store_true", help="the jobs as JSON (for scripts) instead of a table")


class _ProgressBar:
    """A one-line bar redrawn with ``\\r`` on a terminal; elsewhere (a log, CI) a line now and then."""

    WIDTH = 30

    def __init__(self, stream: Any = None, every: float = 2.0):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every, self.last_line, self.last_state = every, 0.0, None
        self.drawn = False

    def __call__(self, obj: Any) -> None:
        fraction, message = obj.progress.fraction, obj.progress.message
        if self.tty:
            filled = int(round(fraction * self.WIDTH))
            bar = "#" * filled + "-" * (self.WIDTH - filled)
            text = f"\r[{bar}] {fraction * 100:5.1f}% {obj.status}: {message}"[:200]
            self.stream.write(text.ljust(100))
            self.stream.flush()
            self.drawn = True
            return
        state = (obj.status, round(fraction, 2))
        now = time.monotonic()
        new_status = self.last_state is None or obj.status != self.last_state[0]
        if new_status or (state != self.last_state and now - self.last_line >= self.every):
            self.stream.write(f"{obj.id} {obj.status} {fraction * 100:.0f}% {message}\n")
            self.stream.flush()
            self.last_state, self.last_line = state, now

    def finish(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False


def print_json(data: Any) -> None:
    """``data`` as indented JSON on stdout, in one write: ``json.dump`` writes each of its (tens of thousands
    of) pieces to the stream, one system call each when Python's output is unbuffered (``PYTHONUNBUFFERED=1``,
    as in the Docker image): 30 ms of a ``cvfst simulate`` process against 8 ms."""
    sys.stdout.write(json.dumps(data, indent=1) + "\n")


def _fail(message: str, code: int) -> int:
    print(f"cvfst: {message}", file=sys.stderr)
    return code


def _read_request(path: str) -> Any:
    text = sys.stdin.read() if path == "-" else Path(path).read_text()
    return json.loads(text)


def _summary(study: Any) -> dict[str, Any]:
    return study.model_dump(mode="json", exclude={"children", "table", "curves"})


def _submit(client: Any, args: argparse.Namespace) -> int:
    try:
        payload = _read_request(args.request)
    except (OSError, ValueError) as exc:
        return _fail(f"cannot read request {args.request!r}: {exc}", EXIT_INVALID)
    kind = args.kind
    if kind is None:
        kind = infer_kind(payload)
        print(f"cvfst: kind inferred from the request: {kind} (--kind to choose)", file=sys.stderr)
    bar = _ProgressBar() if args.wait else None
    try:
        if kind == "study":
            if not isinstance(payload, dict):
                return _fail("a study request must be a JSON object", EXIT_INVALID)
            fields = ("kind", "base", "overrides", "grid", "labels", "name")
            unknown = set(payload) - set(fields)
            if unknown:
                return _fail(f"unknown study field(s): {', '.join(sorted(unknown))}", EXIT_INVALID)
            if "kind" not in payload:
                return _fail("a study request needs 'kind' (the scenario kind of its designs)", EXIT_INVALID)
            study = client.submit_study(
                **{k: payload[k] for k in fields if k in payload}, wait=args.wait, timeout=args.timeout, on_progress=bar
            )
            print_json(study.model_dump(mode="json") if args.wait else _summary(study))
            return EXIT_OK
        job = client.submit(kind, payload, wait=args.wait, timeout=args.timeout, force=args.force, on_progress=bar)
    finally:
        if bar is not None:
            bar.finish()
    print_json(job.model_dump(mode="json"))
    return EXIT_OK


def _find(client: Any, job_id: str, on_job: Any, on_study: Any) -> Any:
    """Run ``on_job`` for a job id, ``on_study`` if no job has it (ids of both are UUIDs)."""
    from cvfst.client import NotFound

    try:
        return on_job(job_id)
    except NotFound as job_missing:
        try:
            return on_study(job_id)
        except NotFound:
            raise job_missing from None


def _status(client: Any, args: argparse.Namespace) -> int:
    obj = _find(client, args.id, client.job, client.study)
    print_json(_summary(obj) if hasattr(obj, "designs") else obj.model_dump(mode="json", exclude={"result"}))
    return EXIT_OK


def _result(client: Any, args: argparse.Namespace) -> int:
    if args.signal:
        query = {
            "channel": args.channel,
            "start": args.start,
            "end": args.end,
            "max_points": args.max_points,
            "theory": args.theory,
        }
        if args.csv:
            sys.stdout.write(client.signal_csv(args.id, args.signal, **query))
        else:
            print_json(client.signal(args.id, args.signal, **query))
        return EXIT_OK

    def study_table(study_id: str) -> Any:
        if args.csv:
            return client.study_table_csv(study_id)
        table = client.study(study_id).table
        return None if table is None else table.model_dump(mode="json")

    out = _find(client, args.id, client.result, study_table)
    if isinstance(out, str):
        sys.stdout.write(out)
    else:
        print_json(out)
    return EXIT_OK


def _cancel(client: Any, args: argparse.Namespace) -> int:
    obj = _find(client, args.id, client.cancel, client.cancel_study)
    print_json(_summary(obj) if hasattr(obj, "designs") else obj.model_dump(mode="json", exclude={"result"}))
    return EXIT_OK


def _design_text(design: dict[str, Any] | None) -> str:
    """A job's design summary on one line: ``slab 9.06x3.15x0.5 m, 22.22 m/s``."""
    if not design:
        return ""
    slab = design.get("slab") or (design.get("track") or {}).get("slab") or {}
    parts = []
    if slab:
        parts.append("slab " + "x".join(f"{slab[k]:g}" for k in ("length", "width", "thickness") if k in slab) + " m")
    if design.get("speed") is not None:
        parts.append(f"{design['speed']:g} m/s")
    if design.get("theories"):
        parts.append("+".join(design["theories"]))
    return ", ".join(parts)


def jobs_table(jobs: list[Any]) -> str:
    """The job list as a fixed-width table (newest first), one job per line."""
    header = ("ID", "KIND", "STATUS", "PROGRESS", "CREATED (UTC)", "TOOK", "DESIGN")
    rows = [header]
    for j in jobs:
        took = f"{j.duration_seconds:.1f} s" if j.duration_seconds is not None else ""
        rows.append((j.id, j.kind, j.status, f"{100 * j.progress.fraction:.0f} %",
                     j.created_at.strftime("%Y-%m-%d %H:%M:%S"), took, _design_text(j.design)))  # fmt: skip
    widths = [max(len(r[i]) for r in rows) for i in range(len(header) - 1)]
    return "\n".join(
        "  ".join(cell.ljust(w) for cell, w in zip(r[:-1], widths, strict=True)) + "  " + r[-1] for r in rows
    )


def _jobs(client: Any, args: argparse.Namespace) -> int:
    jobs = client.jobs(status=args.status, kind=args.kind, limit=args.limit)
    if args.json:
        print_json([j.model_dump(mode="json", exclude={"result"}) for j in jobs])
    else:
        print(jobs_table(jobs) if jobs else "no jobs")
    return EXIT_OK


def run_remote(args: argparse.Namespace) -> int:
    from cvfst.client import ApiError, Client, ConnectionFailed, JobFailed, WaitTimeout

    handlers = {"submit": _submit, "status": _status, "result": _result, "cancel": _cancel, "jobs": _jobs}
    url = args.url or os.environ.get("CVFST_URL") or None
    try:
        with Client(url, args.api_key, retries=max(0, args.retries)) as client:
            return handlers[args.command](client, args)
    except JobFailed as exc:
        print_json(exc.job.model_dump(mode="json", exclude={"result", "children", "table", "curves"}))
        return _fail(str(exc), EXIT_FAILED)
    except WaitTimeout as exc:
        print_json(exc.job.model_dump(mode="json", exclude={"result", "children", "table", "curves"}))
        return _fail(f"{exc}; it keeps running (cvfst status {exc.job.id})", EXIT_FAILED)
    except ApiError as exc:
        if exc.status_code == 422:
            return _fail(f"invalid request ({exc.method} {exc.url}):\n{exc.detail_text()}", EXIT_INVALID)
        return _fail(str(exc), EXIT_FAILED)
    except ConnectionFailed as exc:
        return _fail(str(exc), EXIT_UNREACHABLE)
    except BrokenPipeError:  # e.g. piped into head: the reader wanted no more
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - nothing else may be written to the closed pipe
        return EXIT_OK
    except KeyboardInterrupt:
        return _fail("interrupted (a submitted job keeps running on the service)", 130)
