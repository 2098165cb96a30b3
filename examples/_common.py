"""Shared plumbing of the example scripts: arguments, the client, studies, figures and comparison tables.

Every script is ``python examples/NAME.py [--url URL] [--quick] [--out DIR]`` and talks to a running CVFST
service only through :mod:`cvfst.client`.  Not a public API: the examples import it as ``_common``.
"""

from __future__ import annotations

import argparse
import io
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "figures"
DPI = 110
THEORIES = ("mindlin", "kirchhoff")
THEORY_LABEL = {"mindlin": "Mindlin (thick plate)", "kirchhoff": "Kirchhoff (thin plate)"}
THEORY_STYLE = {"mindlin": {"color": "C0", "ls": "-"}, "kirchhoff": {"color": "C3", "ls": "--"}}


class ExampleError(RuntimeError):
    """A check of an example failed (missing data, an unexpected result shape)."""


# --------------------------------------------------------------------------------------------------
# Arguments and the client


def parse_args(description: str, quick: str, argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The common command line; ``quick`` says what ``--quick`` reduces."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument(
        "--url",
        default=None,
        help="CVFST service URL (default: $CVFST_URL or http://127.0.0.1:8000); the API key is $CVFST_API_KEY",
    )
    p.add_argument("--quick", action="store_true", help=f"reduced setting for a smoke test: {quick}")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"directory for the figures (default {DEFAULT_OUT})")
    p.add_argument("--timeout", type=float, default=3600.0, help="seconds to wait for each job or study")
    return p.parse_args(argv)


def connect(args: argparse.Namespace) -> Any:
    from cvfst.client import Client

    return Client(base_url=args.url, api_key=os.environ.get("CVFST_API_KEY") or None)


def run(main: Callable[[argparse.Namespace], None], args: argparse.Namespace) -> None:
    """Run ``main(args)``, print its wall time and exit non-zero (with the reason) on any failure."""
    from cvfst.client import ApiError, JobFailed, WaitTimeout

    t0 = time.monotonic()
    try:
        main(args)
    except (ApiError, JobFailed, WaitTimeout, ExampleError, ConnectionError) as exc:
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(1)
    print(f"done in {time.monotonic() - t0:.1f} s")


def field(obj: Any, key: str, default: Any = None) -> Any:
    """``obj.key`` or ``obj[key]``: studies' children, rows and curves may be objects or plain dicts."""
    if isinstance(obj, dict):
        return obj.get(key, default)
    return getattr(obj, key, default)


def progress_printer(what: str) -> Callable[[Any], None]:
    """An ``on_progress`` callback that prints a line to stderr when the share of finished children moves."""
    last: list[str] = [""]

    def show(study: Any) -> None:
        # The polls are ?view=summary (no children): count from the study's counts.
        counts = field(study, "counts")
        done = sum(field(counts, k, 0) for k in ("succeeded", "failed", "cancelled")) if counts else 0
        line = f"{what}: {done}/{field(study, 'designs', 0)} designs done ({field(study, 'status')})"
        if line != last[0]:
            print(line, file=sys.stderr, flush=True)
            last[0] = line

    return show


# --------------------------------------------------------------------------------------------------
# Designs (GET /v1/presets) and studies


def designs(client: Any, series: str, quick: bool) -> list[dict[str, Any]]:
    """Table 2 designs of one series from the presets, in the series' order: ``"thickness"`` P1–P7, or
    ``"length"`` P8, P9, P7, P10 … P15 (the paper's length series includes P7); ``quick`` keeps three of
    them (the first, the middle and the last)."""
    presets = client.presets()
    names = presets["request_sets"].get(f"size_effect_{series}", {}).get("designs") or []
    by_name = {d["name"]: d for d in presets["designs"]["items"]}
    rows = [by_name[n] for n in names if n in by_name]
    if not rows:
        raise ExampleError(f"GET /v1/presets lists no designs of the {series} series")
    if quick and len(rows) > 3:
        rows = [rows[0], rows[len(rows) // 2], rows[-1]]
    return rows


def run_study(
    client: Any,
    kind: str,
    base: dict[str, Any],
    overrides: list[dict[str, Any]],
    labels: list[str],
    name: str,
    timeout: float,
) -> tuple[Any, list[dict[str, Any]]]:
    """Submit a study (one child job per override), wait for it and return it with the children's full
    results, in the order of ``overrides``."""
    study = client.submit_study(kind, base, overrides=overrides, labels=labels, name=name)
    print(f"study {name!r}: {field(study, 'id')} ({len(overrides)} designs)", file=sys.stderr, flush=True)
    study = client.wait_study(field(study, "id"), timeout=timeout, on_progress=progress_printer(name))
    children = sorted(field(study, "children") or [], key=lambda ch: field(ch, "index", 0))
    if len(children) != len(overrides):
        raise ExampleError(f"study {name!r} has {len(children)} children, expected {len(overrides)}")
    bad = [f"{field(ch, 'label')}: {field(ch, 'status')}" for ch in children if field(ch, "status") != "succeeded"]
    if bad:
        raise ExampleError(f"study {name!r}: children did not succeed: {', '.join(bad)}")
    return study, [client.result(field(ch, "job_id")) for ch in children]


def table_rows(study: Any) -> dict[str, dict[str, float | None]]:
    """The study table as ``{design label: {column key: value}}`` (empty when the study has no table)."""
    table = field(study, "table")
    return {field(row, "label"): dict(field(row, "values") or {}) for row in field(table, "rows") or []}


def curve_series(study: Any, key: str) -> dict[str, tuple[list[float | None], list[float | None]]]:
    """The series of the study's curve ``key`` as ``{name: (x, y)}`` (empty when there is no such curve)."""
    for curve in field(study, "curves") or []:
        if field(curve, "key") == key:
            return {field(s, "name"): (list(field(s, "x")), list(field(s, "y"))) for s in field(curve, "series")}
    return {}


def value(row: dict[str, Any], key: str, fallback: Callable[[], float | None]) -> float | None:
    """``row[key]`` from the study table, or ``fallback()`` (computed from the child's result) if absent."""
    got = row.get(key)
    return float(got) if got is not None else fallback()


# --------------------------------------------------------------------------------------------------
# Results


def spring_force_maxima(run: dict[str, Any]) -> tuple[float, float]:
    """(max over all springs, mean over the springs of each one's max) of a run's spring force, in kN."""
    stats = run["signals"]["spring_force"]["stats"]
    maxima = [s["max"] for s in stats.values()]
    return max(maxima) / 1e3, sum(maxima) / len(maxima) / 1e3


def theory_run(result: dict[str, Any], theory: str) -> dict[str, Any]:
    """One theory's run of a simulation result with ``"theories"``: the top level or ``runs[theory]``."""
    runs = result.get("runs") or {}
    if theory in runs:
        return runs[theory]
    first = (result.get("theories") or [result.get("model", {}).get("theory")])[0]
    if theory == first:
        return result
    raise ExampleError(f"the result has no {theory} run (theories: {result.get('theories')})")


def third_octave(run: dict[str, Any], signal: str, channel: str | None = None) -> tuple[list[float], list[float]]:
    """(nominal band centres Hz, levels dB) of one channel (default the first), bands without power dropped."""
    bands = run["signals"][signal]["third_octave"]
    ch = channel if channel is not None else next(iter(bands))
    pairs = [(f, L) for f, L in zip(bands[ch]["nominal_hz"], bands[ch]["level_db"], strict=True) if L is not None]
    return [f for f, _ in pairs], [L for _, L in pairs]


def peak_band(freqs: Sequence[float], levels: Sequence[float], f_max: float = math.inf) -> tuple[float, float]:
    """(band centre, level) of the highest level among the bands up to ``f_max`` Hz."""
    pairs = [(f, L) for f, L in zip(freqs, levels, strict=True) if f <= f_max]
    if not pairs:
        raise ExampleError("no one-third-octave band with power")
    return max(pairs, key=lambda p: p[1])


# --------------------------------------------------------------------------------------------------
# Figures and tables


def figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (10.0, 4.5), **kw: Any) -> tuple[Any, Any]:
    fig, axes = plt.subplots(nrows, ncols, figsize=size, **kw)
    return fig, axes


def third_octave_axis(ax: Any, freqs: Iterable[float]) -> None:
    """Log-frequency x axis labelled with the nominal one-third-octave centres present."""
    freqs = sorted(set(freqs))
    ax.set_xscale("log")
    ticks = [f for f in freqs if f in (1, 2, 4, 8, 16, 31.5, 63, 125, 250, 500, 1000)]
    ax.set_xticks(ticks)
    ax.set_xticklabels([f"{f:g}" for f in ticks])
    ax.minorticks_off()
    ax.set_xlabel("one-third-octave band centre frequency (Hz)")
    ax.grid(True, which="major", alpha=0.3)


def save(fig: Any, out: Path, name: str) -> Path:
    """Save ``fig`` as ``out/name`` (PNG, dpi 110, 256 colours) and close it."""
    from PIL import Image

    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    # A 256-colour palette keeps line plots unchanged to the eye and the files about three times smaller.
    buf.seek(0)
    with Image.open(buf) as image:
        image.convert("RGB").quantize(colors=256).save(path, format="PNG", optimize=True)
    print(f"saved {path} ({path.stat().st_size / 1024:.0f} kB)")
    return path


def fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def print_table(title: str, headers: Sequence[str], rows: Iterable[Sequence[Any]], digits: int = 3) -> None:
    """A plain-text table: the numbers plotted next to what the paper reports."""
    cells = [[fmt(v, digits) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(headers)]
    print(f"\n{title}")
    print("  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for r in cells:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))
