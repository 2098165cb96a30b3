"""``solver.presets``: the default car and track, the reconstructed Table 2 designs and the figure sets."""

from __future__ import annotations

import json
import math

import pytest

from solver.presets import presets
from solver.schemas import ModalAnalysisRequest, SimulationRequest, TrackSpec
from solver.vehicle import VehicleParameters

DATA = presets()
DESIGNS = DATA["designs"]["items"]


def test_defaults_are_the_vehicle_preset_and_the_track_defaults():
    assert DATA["vehicle"]["name"] == "metro-b"
    assert DATA["vehicle"]["parameters"] == VehicleParameters.preset("metro-b").as_dict()
    assert set(DATA["vehicle"]["parameters"]) == set(VehicleParameters.field_names())
    track = DATA["track"]
    assert {"slab", "fasteners", "springs", "rail", "n_slabs", "joint_gap"} <= set(track)
    assert track == TrackSpec().model_dump(mode="json") and track["slab"]["length"] == 9.06
    TrackSpec.model_validate(track)
    json.dumps(DATA, allow_nan=False)  # plain JSON


def test_designs_p1_to_p15_are_reconstructed_from_the_spec_ranges():
    assert DATA["designs"]["reconstructed"] is True
    assert [d["name"] for d in DESIGNS] == [f"P{i}" for i in range(1, 16)]
    thick, long = DESIGNS[:7], DESIGNS[7:]
    assert [d["thickness"] for d in thick] == [0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50]
    assert all(d["length"] == 9.06 and d["series"] == "thickness" for d in thick)
    assert [d["length"] for d in long] == [6.46, 7.76, 9.06, 11.66, 14.26, 16.86, 19.46, 24.66]
    assert all(d["thickness"] == 0.5 and d["series"] == "length" for d in long)
    for d in long:  # whole pairs of 0.65 m fastener pitches beyond 6.46 m
        k = (d["length"] - 6.46) / 1.3
        assert abs(k - round(k)) < 1e-9
    for d in DESIGNS:
        assert d["width"] == 3.15
        assert math.isclose(d["eta1"], d["thickness"] / 3.15) and math.isclose(d["eta2"], d["length"] / 3.15)
    assert math.isclose(DESIGNS[0]["eta1"], 0.0634920634920635) and math.isclose(DESIGNS[-1]["eta2"], 7.828571428571428)


@pytest.mark.parametrize("design", DESIGNS, ids=[d["name"] for d in DESIGNS])
def test_every_design_request_validates(design):
    modal = ModalAnalysisRequest.model_validate(design["modal_analysis_request"])
    sim = SimulationRequest.model_validate(design["simulation_request"])
    for req in (modal, sim):
        assert (req.slab if req is modal else req.track.slab).thickness == design["thickness"]
        assert (req.slab if req is modal else req.track.slab).length == design["length"]
    assert modal.theories == ["mindlin", "kirchhoff"] and sim.run_theories == ["mindlin", "kirchhoff"]


def test_request_sets_cover_the_figures_and_validate():
    sets = DATA["request_sets"]
    assert set(sets) == {
        "frequency_ratio_thickness",
        "frequency_ratio_length",
        "size_effect_thickness",
        "size_effect_length",
    }
    models = {"modal_analysis": ModalAnalysisRequest, "simulation": SimulationRequest}
    for name, s in sets.items():
        assert len(s["requests"]) == len(s["designs"]) == (7 if name.endswith("thickness") else 8)
        assert s["figures"] == ("13-16" if name.startswith("frequency") else "17-19")
        for body in s["requests"]:
            models[s["kind"]].model_validate(body)
