"""The ``cvfst`` command line: run scenarios locally (``cvfst modal REQUEST.json``) and, with the
service installed, ``cvfst serve``.  Exit status 2 means the request was invalid; the message names
the offending field."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def _load(path: str) -> Any:
    text = sys.stdin.read() if path == "-" else Path(path).read_text()
    return json.loads(text)


def format_validation_error(exc: Any) -> str:
    """One line per problem: ``field.path: reason``."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err.get("loc", ())) or "(request)"
        lines.append(f"{loc}: {err.get('msg')}")
    return "\n".join(lines)


def _run_scenario(kind: str, path: str) -> int:
    from pydantic import ValidationError

    from solver.scenarios import SCENARIOS, run

    try:
        payload = _load(path)
    except (OSError, json.JSONDecodeError) as exc:
        print(f"cvfst: cannot read request {path!r}: {exc}", file=sys.stderr)
        return 2
    try:
        request = SCENARIOS[kind].request_model.model_validate(payload)
    except ValidationError as exc:
        print(f"cvfst: invalid request:\n{format_validation_error(exc)}", file=sys.stderr)
        return 2
    result = run(kind, request)
    json.dump(result, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cvfst", description="Coupled vehicle - floating slab track dynamics")
    sub = parser.add_subparsers(dest="command", required=True)
    p_modal = sub.add_parser("modal", help="slab natural frequencies and mode shapes (JSON request file or -)")
    p_modal.add_argument("request", help="path of the request JSON, or - for standard input")
    args = parser.parse_args(argv)
    if args.command == "modal":
        return _run_scenario("modal_analysis", args.request)
    parser.error(f"unknown command {args.command}")
    return 2


if __name__ == "__main__":
    sys.exit(main())
