"""What a process pays for at start: the registry names its runners and cost estimates ("module:function")
and imports each at its first call; the solver package loads its submodules at first use.  The import sets
themselves are checked in fresh interpreters in tests/test_layers.py; here the mechanism that makes them
small, without timing anything."""

from __future__ import annotations

import importlib

import pytest

import solver
from app.contract import costs, runners
from app.contract.registry import SCENARIOS, lazy
from tests.probe import run_fresh


def test_every_lazy_runner_and_estimate_is_the_function_it_names():
    for kind, s in SCENARIOS.items():
        for field in (s.runner, s.estimate):
            assert isinstance(field, lazy), (kind, field)
            module, name = field.target.split(":")
            assert field.resolve() is getattr(importlib.import_module(module), name)
    assert SCENARIOS["simulation"].runner.resolve() is runners.build_simulation
    assert SCENARIOS["modal_analysis"].estimate.resolve() is costs.estimate_modal_cost


def test_every_lazy_model_is_the_model_it_names():
    from pydantic import BaseModel

    for kind, s in SCENARIOS.items():
        for field, model in ((s.request_type, s.request_model), (s.result_type, s.result_model)):
            assert isinstance(field, lazy), (kind, field)
            module, name = field.target.split(":")
            assert model is getattr(importlib.import_module(module), name)
            assert issubclass(model, BaseModel), (kind, model)
    from app.contract.simulation import SimulationRequest

    assert SCENARIOS["simulation"].request_model is SimulationRequest


def test_a_scenario_given_its_models_reads_them_back():
    from app.contract.testing import TEST_SCENARIOS, SleepRequest

    s = TEST_SCENARIOS["_sleep"]
    assert s.request_model is SleepRequest and s.result_model is None
    assert s.validate({"seconds": 0}).seconds == 0


def test_a_lazy_function_passes_its_arguments_and_result_through():
    join = lazy("os.path:join")
    assert join("a", "b") == "a/b"
    assert repr(join) == "lazy('os.path:join')"


def test_a_lazy_function_imports_nothing_before_its_first_call():
    probe = (
        "import sys\n"
        "from app.contract.registry import lazy\n"
        "f = lazy('json.tool:main')\n"
        "assert 'json.tool' not in sys.modules\n"
        "f.resolve()\n"
        "assert 'json.tool' in sys.modules\n"
    )
    run_fresh(probe)


def test_a_target_without_a_function_name_is_refused():
    with pytest.raises(ValueError, match="module:function"):
        lazy("app.contract.runners")


def test_the_solver_package_exports_load_at_first_use():
    # The names of ``from solver import ...`` are the submodules' own objects.
    from solver.plate import modal_analysis
    from solver.slab import Slab

    assert solver.Slab is Slab and solver.modal_analysis is modal_analysis
    assert set(solver.__all__) <= set(dir(solver))
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        solver.nonexistent  # noqa: B018


def test_importing_the_solver_package_loads_no_scipy():
    probe = "import sys, solver\nassert not [m for m in sys.modules if m.split('.')[0] in ('scipy', 'numba')]\n"
    run_fresh(probe)
