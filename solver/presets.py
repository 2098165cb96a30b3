"""Ready-made inputs: the default car and track, the paper's Table 2 slab designs and request sets for its
figures.  Pure data building (no web, no solver runs); ``GET /v1/presets`` serves :func:`presets`.

**The designs P1–P15 are reconstructed.**  The paper's Table 2 is not available (SPEC §8); SPEC §7 gives
its ranges only: "W = 3.15 m, L = 9.06 m with h = 0.20 … 0.50 m, and h = 0.5 m with L = 6.46 … 24.66 m".
The lists used here:

* P1–P7, the thickness series: L = 9.06 m (the default slab) and h from 0.20 to 0.50 m in steps of
  0.05 m (seven values, the even step that spans the range);
* P8–P15, the length series: h = 0.5 m and L = 6.46, 7.76, 9.06, 11.66, 14.26, 16.86, 19.46, 24.66 m.
  Every length is 6.46 + 1.3 k m (k = 0, 1, 2, 4, 6, 8, 10, 14): with the fastener layout of
  ``solver/data/defaults.json`` (0.305 m end distance, 0.65 m pitch) slab lengths differ by whole pairs of
  fastener pitches (1.3 m), the rule the defaults file notes for Table 2.  The eight values of k are our
  choice (short slabs finely, long ones coarsely); P10 (h = 0.5 m, L = 9.06 m) is the same slab as P7.

W = 3.15 m for all; everything else (material, springs, fasteners, rail, car) is the default.
"""

from __future__ import annotations

from typing import Any

from .schemas import TrackSpec
from .vehicle import VehicleParameters

__all__ = [
    "DESIGN_WIDTH",
    "LENGTH_SERIES",
    "REFERENCE_LENGTH",
    "REFERENCE_THICKNESS",
    "THICKNESS_SERIES",
    "default_track",
    "default_vehicle",
    "designs",
    "modal_request",
    "presets",
    "request_sets",
    "simulation_request",
    "study_request",
]

DESIGN_WIDTH = 3.15
REFERENCE_LENGTH = 9.06
REFERENCE_THICKNESS = 0.5
THICKNESS_SERIES = (0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50)
LENGTH_SERIES = (6.46, 7.76, 9.06, 11.66, 14.26, 16.86, 19.46, 24.66)

# The default track's floating section (8 slabs of 9.06 m + 0.04 m gaps = 72.8 m): other slab lengths use
# about as long a section, and never fewer than 3 slabs (the observed one in the middle).
_SECTION_LENGTH = 8 * (REFERENCE_LENGTH + 0.04)
SPEED = 22.22  # m/s, 80 km/h
MODAL_MODES = 20


def default_vehicle() -> dict[str, Any]:
    """The "metro-b" car: every :class:`~solver.vehicle.VehicleParameters` value (SI units)."""
    return {"name": "metro-b", "parameters": VehicleParameters.preset("metro-b").as_dict()}


def default_track() -> dict[str, Any]:
    """The default track (slab, fasteners, springs, rail, n_slabs, joint_gap, …) as a request's ``track``."""
    return TrackSpec().model_dump(mode="json")


def _n_slabs(length: float, joint_gap: float = 0.04) -> int:
    return max(3, round(_SECTION_LENGTH / (length + joint_gap)))


def modal_request(length: float, thickness: float, width: float = DESIGN_WIDTH) -> dict[str, Any]:
    """Modal analysis of the free (FFFF) slab by both theories: the frequency ratio k_f of every mode."""
    return {
        "slab": {"length": length, "width": width, "thickness": thickness},
        "springs": None,
        "theories": ["mindlin", "kirchhoff"],
        "method": "coupled",
        "terms": None,
        "n_modes": MODAL_MODES,
    }


def simulation_request(length: float, thickness: float, width: float = DESIGN_WIDTH) -> dict[str, Any]:
    """The default car at 80 km/h over slabs of this size, both theories on one irregularity sample."""
    return {
        "vehicle": "metro-b",
        "speed": SPEED,
        "track": {"slab": {"length": length, "width": width, "thickness": thickness}, "n_slabs": _n_slabs(length)},
        "theories": ["mindlin", "kirchhoff"],
        "method": "coupled",
        "irregularity": {"type": "random", "class": 6, "short_wave": True, "seed": 1},
        "observe": {"slab": None, "points": [[round(length / 2, 6), 0.825], [round(length / 2, 6), 1.575]]},
    }


def _design(name: str, series: str, length: float, thickness: float) -> dict[str, Any]:
    return {
        "name": name,
        "series": series,
        "length": length,
        "width": DESIGN_WIDTH,
        "thickness": thickness,
        "eta1": thickness / DESIGN_WIDTH,
        "eta2": length / DESIGN_WIDTH,
        "modal_analysis_request": modal_request(length, thickness),
        "simulation_request": simulation_request(length, thickness),
    }


def designs() -> list[dict[str, Any]]:
    """P1–P15 (reconstructed, see the module docstring), each with η1 = h/W, η2 = L/W and request bodies."""
    out = [_design(f"P{i + 1}", "thickness", REFERENCE_LENGTH, h) for i, h in enumerate(THICKNESS_SERIES)]
    out += [
        _design(f"P{len(THICKNESS_SERIES) + i + 1}", "length", L, REFERENCE_THICKNESS)
        for i, L in enumerate(LENGTH_SERIES)
    ]
    return out


def _differences(base: Any, other: Any, path: str = "") -> dict[str, Any]:
    """{dotted.path: value} where ``other`` differs from ``base`` (whole lists and new keys as one value)."""
    if isinstance(base, dict) and isinstance(other, dict) and base.keys() == other.keys():
        out: dict[str, Any] = {}
        for k in base:
            out.update(_differences(base[k], other[k], f"{path}{k}."))
        return out
    return {} if base == other else {path.rstrip("."): other}


def study_request(kind: str, rows: list[dict[str, Any]], name: str) -> dict[str, Any]:
    """A ``POST /v1/studies`` body whose designs are exactly these designs' request bodies: the reference
    design's request as the base, each design as the paths where its request differs."""
    key = "modal_analysis_request" if kind == "modal_analysis" else "simulation_request"
    base = (modal_request if kind == "modal_analysis" else simulation_request)(REFERENCE_LENGTH, REFERENCE_THICKNESS)
    return {
        "name": name,
        "kind": kind,
        "base": base,
        "overrides": [_differences(base, d[key]) for d in rows],
        "labels": [d["name"] for d in rows],
    }


def request_sets(table: list[dict[str, Any]] | None = None) -> dict[str, dict[str, Any]]:
    """Named lists of request bodies for the paper's figures, to POST one by one, or as one study (``study``)."""
    table = designs() if table is None else table
    by_series = {s: [d for d in table if d["series"] == s] for s in ("thickness", "length")}
    sets: dict[str, dict[str, Any]] = {}
    for series, eta in (("thickness", "eta1"), ("length", "eta2")):
        rows = by_series[series]
        sets[f"frequency_ratio_{series}"] = {
            "figures": "13-16",
            "kind": "modal_analysis",
            "endpoint": "/v1/modal-analyses",
            "description": f"Frequency ratio k_f = f_Mindlin / f_Kirchhoff per mode order against {eta} "
            f"({series} series, free slab, both theories in each request)",
            "designs": [d["name"] for d in rows],
            "requests": [d["modal_analysis_request"] for d in rows],
            "study": study_request("modal_analysis", rows, f"k_f vs mode order, {series} series (Figs. 13-16)"),
        }
        sets[f"size_effect_{series}"] = {
            "figures": "17-19",
            "kind": "simulation",
            "endpoint": "/v1/simulations",
            "description": f"Vehicle-induced responses (spring forces, slab acceleration, band levels) against "
            f"{eta} ({series} series, both theories in each request, same irregularity seed)",
            "designs": [d["name"] for d in rows],
            "requests": [d["simulation_request"] for d in rows],
            "study": study_request("simulation", rows, f"size effect, {series} series (Figs. 17-19)"),
        }
    return sets


def presets() -> dict[str, Any]:
    """Everything ``GET /v1/presets`` answers: defaults, the designs and the figure request sets."""
    table = designs()
    return {
        "vehicle": default_vehicle(),
        "track": default_track(),
        "designs": {
            "table": "Table 2 of Luo, Zhu & Zhai (2020)",
            "reconstructed": True,
            "note": "The paper's exact list is not available. Built from its ranges (W = 3.15 m; L = 9.06 m with "
            "h = 0.20 ... 0.50 m in 0.05 m steps: P1-P7; h = 0.5 m with L = 6.46 + 1.3 k m, k = 0, 1, 2, 4, 6, 8, "
            "10, 14: P8-P15, lengths differing by pairs of 0.65 m fastener pitches). P10 is the same slab as P7.",
            "eta1": "h / W (thickness ratio)",
            "eta2": "L / W (aspect ratio)",
            "items": table,
        },
        "request_sets": request_sets(table),
        "units": {"length": "m", "speed": "m/s", "vehicle": "SI (kg, kg*m^2, N/m, N*s/m, m)"},
    }
