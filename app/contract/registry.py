"""The scenario registry: each kind of job is one :class:`Scenario`, which owns everything about its kind (its
name, request and result models, collection URL, CLI command, label, whether and how a study varies it, its
summary card, cost estimate and runner).  Every list of kinds in the service (routes, OpenAPI, worker,
studies, dashboard, CLI) is derived from :data:`SCENARIOS`.

``run(kind, request, progress)`` is the one entry point the CLI and the job worker call: it knows nothing of
HTTP, queues or databases.  Time-domain scenarios also produce large arrays (time series, full FRFs):
``run_with_series`` gives the JSON result and those arrays; ``run`` only the JSON.  The worker stores the
arrays with the array store; ``cvfst simulate --series out.npz`` saves them.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel

from .card import IMPACT_CARD, MODAL_CARD, SIMULATION_CARD, TRACK_RECEPTANCE_CARD, Card
from .common import InputWarning, ResultModel
from .plausible import input_warnings
from .studies import IMPACT_STUDY, MODAL_STUDY, SIMULATION_STUDY, TRACK_RECEPTANCE_STUDY, StudyRole

__all__ = [
    "SCENARIOS",
    "Arrays",
    "Progress",
    "Scenario",
    "estimate_cost",
    "lazy",
    "no_progress",
    "public_scenarios",
    "run",
    "run_with_series",
    "scenario",
]

#: The large float arrays of a result, by name (stored beside the JSON result by the service).
Arrays = dict[str, np.ndarray]

#: ``progress(fraction, message)``: a runner reports how far it is (0..1) and what it is doing.
Progress = Callable[[float, str], None]


def no_progress(fraction: float, message: str) -> None:
    """The progress callback of a run nobody watches."""
    return None


class lazy:  # noqa: N801 - used like a function: ``lazy("module:function")``
    """A function (or a class) named ``"module:name"``, imported at its first call (its first :meth:`resolve`).

    The runners and cost estimates import the time-stepping solver (Numba, SciPy's signal processing), and
    each kind's request and result models are pydantic models built when their module is imported: a
    command that runs one kind, or only validates requests, must not pay for every other kind's imports.

    Parameters
    ----------
    target : str
        ``"package.module:function"``, e.g. ``"app.contract.runners:build_simulation"`` or
        ``"app.contract.modal:ModalAnalysisRequest"``.
    """

    __slots__ = ("_function", "target")

    def __init__(self, target: str) -> None:
        if ":" not in target:
            raise ValueError(f"lazy needs 'module:function', not {target!r}")
        self.target = target
        self._function: Callable[..., Any] | None = None

    def resolve(self) -> Callable[..., Any]:
        """The function (or class) itself (imported now if it was not yet)."""
        if self._function is None:
            module, name = self.target.split(":", 1)
            self._function = getattr(importlib.import_module(module), name)
        return self._function

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.resolve()(*args, **kwargs)

    def __repr__(self) -> str:
        return f"lazy({self.target!r})"


@dataclass(frozen=True)
class Scenario:
    """A kind of job and everything about it.

    ``runner(request, progress)`` returns ``(result, arrays)``: the result model (or a JSON-ready dict) and
    the large float arrays that belong to it (stored separately by the service; ``{}`` when there are none).
    ``runner`` and ``estimate`` are any callables; the registry's own are :class:`lazy` (imported at their
    first call), so that importing the registry, or validating a request, loads no solver it does not need.
    ``request_type`` and ``result_type`` are the models themselves or :class:`lazy` names of them; the
    registry's are lazy, so that a command loads (and pydantic builds) the models of its own kind only.
    Read them as :attr:`request_model` and :attr:`result_model`.
    """

    kind: str
    request_type: type[BaseModel] | lazy
    runner: Callable[[Any, Progress], tuple[BaseModel | dict[str, Any], Arrays]]
    estimate: Callable[[Any], dict[str, float]]
    result_type: type[BaseModel] | lazy | None = None  # the JSON result's model, for the API's documentation
    collection: str = ""  # the submission URL's last segment: POST /v1/<collection>; default kind + "s"
    label: str = ""  # for people: "Modal analysis"; default from the kind
    title: str = ""  # the report's title; default the label
    command: str | None = None  # the local CLI subcommand (``cvfst <command> REQUEST.json``), if any
    study: StudyRole | None = None  # how a parameter study varies it; None: not studyable
    card: Card | None = None  # its summary card; None: no card items
    size_field: str | None = None  # the request field that makes its result large (named in a size 422)
    form: bool = False  # offered in the dashboard's new-design form

    def __post_init__(self) -> None:
        words = self.kind.strip("_").replace("_", " ")
        if not self.collection:
            object.__setattr__(self, "collection", words.replace(" ", "-") + "s")
        if not self.label:
            object.__setattr__(self, "label", words[:1].upper() + words[1:])
        if not self.title:
            object.__setattr__(self, "title", self.label)

    @property
    def request_model(self) -> type[BaseModel]:
        """The request model (imported now if the registry named it and it was not yet)."""
        return _resolved(self.request_type)

    @property
    def result_model(self) -> type[BaseModel] | None:
        """The JSON result's model, if the kind has one (imported now if named and not yet)."""
        return None if self.result_type is None else _resolved(self.result_type)

    @property
    def url(self) -> str:
        """The collection URL, e.g. ``/v1/simulations``."""
        return f"/v1/{self.collection}"

    @property
    def studyable(self) -> bool:
        return self.study is not None

    def validate(self, request: dict[str, Any] | BaseModel) -> Any:
        """The validated request (a request model passes through: its derived facts are kept)."""
        return request if isinstance(request, BaseModel) else self.request_model.model_validate(request)

    def run_with_series(self, request: Any, progress: Progress = no_progress) -> tuple[dict[str, Any], Arrays]:
        """Run a validated request: its JSON result with the input warnings, serialised here once, and its
        arrays."""
        result, arrays = self.runner(request, progress)
        warnings = input_warnings(request)
        if isinstance(result, ResultModel):
            result.warnings = [InputWarning(**w) for w in warnings]
            return result.dump(), arrays
        if isinstance(result, BaseModel):  # pragma: no cover - every result model is a ResultModel
            raise TypeError(f"the {self.kind} runner returned a {type(result).__name__}, not a ResultModel")
        return {**result, "warnings": warnings}, arrays


def _resolved(model: type[BaseModel] | lazy) -> type[BaseModel]:
    return model.resolve() if isinstance(model, lazy) else model


SCENARIOS: dict[str, Scenario] = {
    s.kind: s
    for s in (
        Scenario(
            "modal_analysis",
            lazy("app.contract.modal:ModalAnalysisRequest"),
            lazy("app.contract.runners:build_modal_analysis"),
            lazy("app.contract.costs:estimate_modal_cost"),
            lazy("app.contract.modal:ModalAnalysisResult"),
            collection="modal-analyses",
            title="Modal analysis of a floating slab",
            command="modal",
            study=MODAL_STUDY,
            card=MODAL_CARD,
            size_field="mode_shape_grid",
            form=True,
        ),
        Scenario(
            "simulation",
            lazy("app.contract.simulation:SimulationRequest"),
            lazy("app.contract.runners:build_simulation"),
            lazy("app.contract.costs:estimate_simulation_cost"),
            lazy("app.contract.simulation:SimulationRunResult"),
            title="Vehicle - floating slab track simulation",
            command="simulate",
            study=SIMULATION_STUDY,
            card=SIMULATION_CARD,
            form=True,
        ),
        Scenario(
            "impact_test",
            lazy("app.contract.impact:ImpactTestRequest"),
            lazy("app.contract.runners:build_impact_test"),
            lazy("app.contract.costs:estimate_impact_cost"),
            lazy("app.contract.impact:ImpactTestResult"),
            title="Hammer impact test",
            command="impact",
            study=IMPACT_STUDY,
            card=IMPACT_CARD,
            form=True,
        ),
        Scenario(
            "signal_analysis",
            lazy("app.contract.signal:SignalAnalysisRequest"),
            lazy("app.contract.runners:build_signal_analysis"),
            lazy("app.contract.costs:estimate_signal_analysis_cost"),
            lazy("app.contract.signal:SignalAnalysisResult"),
            collection="signal-analyses",
            title="Analysis of a measured signal",
            command="spectrum",
            # a measured signal has no design to vary: not studyable
        ),
        Scenario(
            "track_receptance",
            lazy("app.contract.receptance:TrackReceptanceRequest"),
            lazy("app.contract.runners:build_track_receptance"),
            lazy("app.contract.costs:estimate_track_receptance_cost"),
            lazy("app.contract.receptance:TrackReceptanceResult"),
            label="Track receptance",
            title="Track receptance, decay rate and force transmissibility",
            command="receptance",
            study=TRACK_RECEPTANCE_STUDY,
            card=TRACK_RECEPTANCE_CARD,
        ),
    )
}


def public_scenarios(test_kinds: bool = False) -> dict[str, Scenario]:
    """The kinds a service accepts and its workers run: :data:`SCENARIOS`, plus the test-only kinds (names
    starting with ``_``, :mod:`app.contract.testing`) when ``test_kinds`` (the service's
    ``CVFST_TEST_SCENARIOS=1``)."""
    kinds = dict(SCENARIOS)
    if test_kinds:
        from .testing import TEST_SCENARIOS  # imports this module: loaded only when asked for

        kinds.update(TEST_SCENARIOS)
    return kinds


def scenario(kind: str) -> Scenario:
    """The scenario of ``kind`` (ValueError naming the known kinds otherwise)."""
    try:
        return SCENARIOS[kind]
    except KeyError:
        raise ValueError(f"unknown scenario kind {kind!r}; known: {sorted(SCENARIOS)}") from None


def run(kind: str, request: dict[str, Any] | BaseModel, progress: Progress = no_progress) -> dict[str, Any]:
    """Validate ``request`` for scenario ``kind`` and run it; returns the JSON-ready result."""
    return run_with_series(kind, request, progress)[0]


def run_with_series(
    kind: str, request: dict[str, Any] | BaseModel, progress: Progress = no_progress
) -> tuple[dict[str, Any], Arrays]:
    """As :func:`run`, plus the scenario's large arrays (empty for scenarios without any)."""
    s = scenario(kind)
    return s.run_with_series(s.validate(request), progress)


def estimate_cost(kind: str, request: dict[str, Any] | BaseModel) -> dict[str, float]:
    """Cost estimate (``seconds`` and scenario-specific sizes) of a validated request."""
    s = scenario(kind)
    return s.estimate(s.validate(request))
