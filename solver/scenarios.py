"""Scenario runners: validated request model in, JSON-ready result out.

This is the one entry point the CLI and the job worker call (``run(kind, request, progress)``); it
knows nothing of HTTP, queues or databases.  ``progress(fraction, message)`` is called at stage
boundaries; a caller that wants to cancel raises from inside it and the exception propagates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel

from . import __version__
from .plate import PlateModes, modal_analysis
from .schemas import ModalAnalysisRequest, ModalAnalysisResult
from .slab import SpringSupport

__all__ = ["SCENARIOS", "Progress", "Scenario", "estimate_cost", "run", "run_modal_analysis"]

Progress = Callable[[float, str], None]


def _no_progress(fraction: float, message: str) -> None:
    return None


def _mode_infos(modes: PlateModes, indices: np.ndarray, kind: str) -> list[dict[str, Any]]:
    omega = modes.omega_parameter
    return [
        {
            "order": k + 1,
            "frequency_hz": float(modes.frequencies_hz[i]),
            "omega": float(omega[i]),
            "dominant_terms": [int(v) for v in modes.dominant_terms[i]],
            "kind": kind,
            "vertical_mass_fraction": float(modes.vertical_mass_fraction[i]),
        }
        for k, i in enumerate(indices)
    ]


def _mode_shapes(modes: PlateModes, indices: np.ndarray, nx: int, ny: int) -> dict[str, Any]:
    out: dict[str, Any] = {"normalisation": "mass-normalised: ∬ ρh w² + ρJ(ψx² + ψy²) dA = 1 kg"}
    fields = ["w", "psix", "psiy"] if modes.theory == "mindlin" else ["w"]
    for name in fields:
        x, y, values = modes.shapes_on_grid(nx, ny, indices, field=name)
        out[name] = np.round(values, 12).tolist()
    out["x"], out["y"] = x.tolist(), y.tolist()
    return out


def _theory_result(modes: PlateModes, n_modes: int, grid: tuple[int, int] | None) -> dict[str, Any]:
    elastic = modes.elastic[:n_modes]
    rigid = modes.rigid
    result = {
        "theory": modes.theory,
        "method": modes.method,
        "terms": {"x": modes.terms[0], "y": modes.terms[1]},
        "basis_size": int(modes.vectors.shape[0]),
        "damping_ratio": modes.modal_damping_ratio,
        "rigid_frequencies_hz": modes.frequencies_hz[rigid].tolist(),
        "floating_slab_frequency_hz": modes.floating_slab_frequency_hz,
        "elastic_frequencies_hz": modes.frequencies_hz[elastic].tolist(),
        "omega": modes.omega_parameter[elastic].tolist(),
        "modes": _mode_infos(modes, elastic, "flexural"),
        "rigid_modes": _mode_infos(modes, rigid, "rigid"),
        "mode_shapes": None,
    }
    if grid is not None:
        result["mode_shapes"] = _mode_shapes(modes, np.concatenate([rigid, elastic]), *grid)
    return result


def run_modal_analysis(request: ModalAnalysisRequest, progress: Progress = _no_progress) -> dict[str, Any]:
    """Run a modal analysis request; returns a dict matching :class:`ModalAnalysisResult`."""
    slab = request.slab.to_slab()
    springs = None
    if request.springs is not None:
        springs = SpringSupport(request.springs.stiffness, request.springs.damping, request.springs.positions)
    terms = request.resolved_terms()
    grid = (request.mode_shape_grid.nx, request.mode_shape_grid.ny) if request.mode_shape_grid else None
    results: dict[str, Any] = {}
    per_theory: dict[str, PlateModes] = {}
    for k, theory in enumerate(request.theories):
        progress(k / len(request.theories), f"{theory} plate: assembling and solving")
        modes = modal_analysis(slab, theory, request.method, terms, springs)
        if len(modes.elastic) < request.n_modes:
            raise ValueError(
                f"the {theory} model gave only {len(modes.elastic)} flexural modes, {request.n_modes} requested"
            )
        per_theory[theory] = modes
        results[theory] = _theory_result(modes, request.n_modes, grid)
    ratio = None
    if {"mindlin", "kirchhoff"} <= per_theory.keys():
        ratio = (
            np.asarray(results["mindlin"]["elastic_frequencies_hz"])
            / np.asarray(results["kirchhoff"]["elastic_frequencies_hz"])
        ).tolist()
    summary = None
    if springs is not None:
        summary = {
            "count": len(springs.positions),
            "total_stiffness": springs.total_stiffness,
            "rigid_heave_estimate_hz": float(np.sqrt(springs.total_stiffness / slab.mass) / (2 * np.pi)),
        }
    progress(1.0, "done")
    result = {
        "results": results,
        "frequency_ratio": ratio,
        "size_ratios": {"thickness_ratio": slab.thickness_ratio, "aspect_ratio": slab.aspect_ratio},
        "springs": summary,
        "units": {"frequency": "Hz", "omega": "dimensionless", "length": "m", "mode_shape_w": "m/(kg^0.5)"},
        "solver_version": __version__,
    }
    # Round-trip through the result model: the contract is checked on every run.
    return ModalAnalysisResult.model_validate(result).model_dump(mode="json")


def estimate_modal_cost(request: ModalAnalysisRequest) -> dict[str, float]:
    """Rough cost of a modal analysis: Ritz unknowns and seconds on one core (dense eigen-solution)."""
    nx, ny = request.resolved_terms()
    dof = 0
    for theory in request.theories:
        per_field = (nx + 4) * (ny + 4)
        dof = max(dof, 3 * per_field if theory == "mindlin" else per_field)
    # Dense symmetric eigen-solution in four symmetry blocks, ~1e-9 s per (n/4)^3 flop-unit, plus assembly.
    seconds = len(request.theories) * (2 * 4 * (dof / 4) ** 3 * 1.5e-9 + 2e-6 * dof**2 + 0.01)
    return {"unknowns": float(dof), "seconds": float(seconds)}


@dataclass(frozen=True)
class Scenario:
    """A kind of job: its request model, its runner and its cost estimate."""

    kind: str
    request_model: type[BaseModel]
    runner: Callable[[Any, Progress], dict[str, Any]]
    estimate: Callable[[Any], dict[str, float]]


SCENARIOS: dict[str, Scenario] = {
    "modal_analysis": Scenario("modal_analysis", ModalAnalysisRequest, run_modal_analysis, estimate_modal_cost),
}


def _scenario(kind: str) -> Scenario:
    try:
        return SCENARIOS[kind]
    except KeyError:
        raise ValueError(f"unknown scenario kind {kind!r}; known: {sorted(SCENARIOS)}") from None


def run(kind: str, request: dict[str, Any] | BaseModel, progress: Progress = _no_progress) -> dict[str, Any]:
    """Validate ``request`` for scenario ``kind`` and run it; returns the JSON-ready result."""
    scenario = _scenario(kind)
    model = request if isinstance(request, BaseModel) else scenario.request_model.model_validate(request)
    return scenario.runner(model, progress)


def estimate_cost(kind: str, request: dict[str, Any] | BaseModel) -> dict[str, float]:
    """Cost estimate (``seconds`` and scenario-specific sizes) of a validated request."""
    scenario = _scenario(kind)
    model = request if isinstance(request, BaseModel) else scenario.request_model.model_validate(request)
    return scenario.estimate(model)
