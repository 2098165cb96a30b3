"""Public request and result models (pydantic), shared by the CLI and the HTTP API.

All quantities are SI; each field's description states its unit.  Requests forbid unknown fields so
that a misspelt parameter is an error, not a silently ignored default.  Validation errors name the
field (pydantic's ``loc``) and give the reason; cross-field checks (springs inside the slab, basis
size against the second-spectrum cut-off, ``n_modes`` against the basis) run here too, so that a
request that validates is a request the solver can run.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from . import plausible as P
from .beams import count_roots_below_cutoff, timoshenko_parameters
from .impact import SampledForce
from .irregularity import DEFAULT_SEED, profile_irregularity
from .plate import default_terms, paper_terms
from .simulation import car_placement, stability_estimate
from .slab import Slab
from .track import FastenerParameters, FloatingSlabTrack, RailParameters, SpringParameters
from .vehicle import VehicleParameters

__all__ = [
    "FastenersModel",
    "ImpactTestRequest",
    "ImpactTestResult",
    "ModalAnalysisRequest",
    "ModalAnalysisResult",
    "ModeInfo",
    "ModeShapeGrid",
    "RailModel",
    "SignalAnalysisRequest",
    "SignalAnalysisResult",
    "SimulationRequest",
    "SimulationRunResult",
    "SlabModel",
    "SpringsModel",
    "Terms",
    "TheoryResult",
    "TrackSpec",
    "TrackSpringsModel",
    "VehicleModel",
]

MAX_TERMS = 40

Basis = Literal["default", "paper"]
BASIS_DESCRIPTION = (
    "'default': the slab basis given by 'method' and 'terms'; 'paper': as the paper computed (§5.3), the "
    "decoupled method (whatever 'method' says) with 10 beam functions each way, fewer where the Timoshenko "
    "cut-off allows no more - reproduces its numbers but is not converged (docs/validation.md)"
)


def _resolve_basis(model: Any, has_terms: bool) -> None:
    """``basis: "paper"`` sets the method to "decoupled" whatever ``method`` says (so that a study can vary
    ``basis`` alone over a canonical base that spells out ``"method": "coupled"``); explicit ``terms`` with
    it are a 422.  The canonical request then reads "decoupled"."""
    if model.basis != "paper":
        return
    if has_terms and model.terms is not None:
        raise _invalid(("terms",), "basis 'paper' fixes the terms (10 each way, fewer past the cut-off): give null")
    object.__setattr__(model, "method", "decoupled")


Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class SlabModel(_Strict):
    """A rectangular floating slab with free edges (x along the track, 0 ≤ x ≤ length; 0 ≤ y ≤ width)."""

    length: Annotated[Positive, P.SLAB_LENGTH] = Field(9.06, description="Slab length L along the track, m (L ≥ W)")
    width: Annotated[Positive, P.SLAB_WIDTH] = Field(3.15, description="Slab width W across the track, m")
    thickness: Annotated[Positive, P.SLAB_THICKNESS] = Field(0.5, description="Slab thickness h, m")
    youngs_modulus: Annotated[Positive, P.SLAB_MODULUS] = Field(3.6e10, description="Young's modulus E, Pa")
    poisson_ratio: float = Field(0.2, gt=-1.0, lt=0.5, description="Poisson's ratio ν, dimensionless, −1 < ν < 0.5")
    density: Annotated[Positive, P.SLAB_DENSITY] = Field(2500.0, description="Density ρ, kg/m³")
    shear_factor: float = Field(
        5.0 / 6.0, gt=0.0, le=1.0, description="Mindlin shear correction factor κ, dimensionless, 0 < κ ≤ 1"
    )
    damping_ratio: Annotated[float, P.DAMPING_RATIO] = Field(
        0.05, ge=0.0, lt=1.0, description="Modal damping ratio ζ of the slab modes, dimensionless"
    )

    @model_validator(mode="after")
    def _length_is_the_long_side(self) -> SlabModel:
        if self.width > self.length:
            raise ValueError(
                f"width ({self.width:g} m) exceeds length ({self.length:g} m): x runs along the longer "
                "side of the slab; swap the two values (and the x, y of any points)"
            )
        return self

    def to_slab(self) -> Slab:
        return Slab(**self.model_dump())


class SpringsModel(_Strict):
    """Discrete steel springs (vertical spring-dampers to a rigid base) under the slab."""

    stiffness: Annotated[Positive, P.SPRING_STIFFNESS] = Field(
        6.9e6, description="Vertical stiffness k_ss of one spring, N/m"
    )
    damping: Annotated[float, P.SPRING_DAMPING] = Field(
        7.5e4, ge=0.0, description="Viscous damping c_ss of one spring, N·s/m"
    )
    positions: list[tuple[float, float]] = Field(
        ...,
        min_length=1,
        max_length=2000,
        description="Spring positions (x, y) in slab coordinates, m",
        examples=[[[0.63, 0.495], [0.63, 2.655]]],
    )


class Terms(_Strict):
    """Number of beam functions along each direction, the two rigid-body functions included."""

    x: int = Field(..., ge=2, le=MAX_TERMS, description="Beam functions along the length (Nx)")
    y: int = Field(..., ge=2, le=MAX_TERMS, description="Beam functions along the width (Ny)")


class ModeShapeGrid(_Strict):
    """A regular grid on which mode shapes are returned (for plots)."""

    nx: int = Field(31, ge=2, le=201, description="Grid points along the length")
    ny: int = Field(11, ge=2, le=201, description="Grid points along the width")


class ModalAnalysisRequest(_Strict):
    """Natural frequencies and mode shapes of a floating slab by the thick and/or thin plate theory."""

    slab: SlabModel = Field(default_factory=SlabModel, description="The slab: sizes (m), material (Pa, kg/m³), κ, ζ")
    springs: SpringsModel | None = Field(
        None, description="Steel springs under the slab; null for the free (FFFF) slab"
    )
    theories: list[Literal["mindlin", "kirchhoff"]] = Field(
        ["mindlin", "kirchhoff"],
        min_length=1,
        max_length=2,
        description="Plate theories to run: 'mindlin' (thick plate) and/or 'kirchhoff' (thin plate)",
    )
    method: Literal["coupled", "decoupled"] = Field(
        "coupled",
        description="'coupled': full Rayleigh-Ritz eigenproblem (accurate, default); 'decoupled': the "
        "paper's one-(m, n)-at-a-time approximation (stiff for twisting modes)",
    )
    terms: Terms | None = Field(None, description="Basis size; null chooses one that meets the accuracy target")
    basis: Basis = Field("default", description=BASIS_DESCRIPTION)
    n_modes: int = Field(20, ge=1, le=500, description="Number of elastic modes to report")
    mode_shape_grid: ModeShapeGrid | None = Field(
        None, description="Return mode shapes on this grid (deflection w; rotations ψx, ψy for Mindlin)"
    )

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        json_schema_extra={
            "examples": [
                {
                    "slab": {
                        "length": 9.06,
                        "width": 3.15,
                        "thickness": 0.5,
                        "youngs_modulus": 3.6e10,
                        "poisson_ratio": 0.2,
                        "density": 2500,
                        "shear_factor": 0.8333333333,
                        "damping_ratio": 0.05,
                    },
                    "springs": None,
                    "theories": ["mindlin", "kirchhoff"],
                    "method": "coupled",
                    "terms": None,
                    "n_modes": 20,
                    "mode_shape_grid": None,
                }
            ]
        },
    )

    @field_validator("theories")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"theories must not repeat, got {v}")
        return v

    @field_validator("springs")
    @classmethod
    def _springs_inside(cls, v: SpringsModel | None, info: ValidationInfo) -> SpringsModel | None:
        slab = info.data.get("slab")
        if v is None or slab is None:
            return v
        for i, (x, y) in enumerate(v.positions):
            if not (0.0 <= x <= slab.length and 0.0 <= y <= slab.width):
                raise ValueError(
                    f"positions[{i}] = ({x:g}, {y:g}) m lies outside the slab 0 ≤ x ≤ {slab.length:g}, "
                    f"0 ≤ y ≤ {slab.width:g}"
                )
        return v

    @model_validator(mode="after")
    def _paper_basis(self) -> ModalAnalysisRequest:
        _resolve_basis(self, has_terms=True)
        return self

    @model_validator(mode="after")
    def _basis_can_deliver(self) -> ModalAnalysisRequest:
        nx, ny = self.resolved_terms()
        if "mindlin" in self.theories:
            s = self.slab
            for axis, n, span in (("x", nx, s.length), ("y", ny, s.width)):
                available = count_roots_below_cutoff(
                    *timoshenko_parameters(span, s.thickness, s.poisson_ratio, s.shear_factor),
                    limit=MAX_TERMS,
                )
                if n - 2 > available:
                    raise ValueError(
                        f"terms.{axis} = {n}: a Timoshenko beam of length {span:g} m and thickness "
                        f"{s.thickness:g} m has only {available} flexural beam functions below its "
                        f"second-spectrum cut-off, so terms.{axis} can be at most {available + 2}"
                    )
        capacity = nx * ny - 3
        if self.n_modes > capacity:
            raise ValueError(
                f"n_modes = {self.n_modes} exceeds what a {nx} × {ny} basis can give ({capacity} elastic "
                "modes); ask for fewer modes or more terms"
            )
        return self

    def resolved_terms(self) -> tuple[int, int]:
        """The basis size that will be used: ``terms`` or the default for this slab."""
        if self.terms is not None:
            return self.terms.x, self.terms.y
        if self.basis == "paper":
            return paper_terms(self.slab.to_slab(), mindlin="mindlin" in self.theories)
        return default_terms(self.slab.to_slab(), mindlin="mindlin" in self.theories, n_modes=self.n_modes)


# --------------------------------------------------------------------------------------------------
# Results


class InputWarning(BaseModel):
    """An input outside its usual engineering range (it ran): where, the value, and why it is unusual."""

    loc: list[str | int] = Field(..., description="Path of the field in the request")
    value: float = Field(..., description="The value given, SI units")
    msg: str = Field(..., description="What is unusual and the likely unit mistake, if any")


class ModeInfo(BaseModel):
    order: int = Field(..., description="1-based position among the reported modes of its kind")
    label: Literal["heave", "pitch", "roll"] | None = Field(
        None, description="Rigid modes: the rigid-body motion (from the dominant terms); null for flexural modes"
    )
    frequency_hz: float = Field(..., description="Natural frequency, Hz")
    omega: float = Field(..., description="Non-dimensional frequency Ω = ω W²/π² sqrt(ρh/D) (paper Eq. 38)")
    dominant_terms: tuple[int, int] = Field(
        ..., description="(m, n) of the largest beam-function product in w; m, n = 1 translation, 2 rotation"
    )
    kind: str = Field(..., description="'rigid' (heave, pitch, roll) or 'flexural'")
    vertical_mass_fraction: float = Field(
        ...,
        description="Vertical effective mass of the mode over the slab mass (how much a uniform "
        "vertical excitation drives it; sums to 1 over all modes)",
    )


class ModeShapes(BaseModel):
    x: list[float] = Field(..., description="Grid x coordinates, m")
    y: list[float] = Field(..., description="Grid y coordinates, m")
    normalisation: str = Field(..., description="How the shapes are scaled")
    w: list[list[list[float]]] = Field(
        ..., description="Deflection per mode [mode][iy][ix], m per unit modal coordinate"
    )
    psix: list[list[list[float]]] | None = Field(None, description="Rotation ψx per mode (Mindlin), rad")
    psiy: list[list[list[float]]] | None = Field(None, description="Rotation ψy per mode (Mindlin), rad")


class TheoryResult(BaseModel):
    theory: Literal["mindlin", "kirchhoff"]
    method: Literal["coupled", "decoupled"]
    terms: Terms
    basis_size: int = Field(..., description="Number of Ritz coefficients")
    damping_ratio: float = Field(..., description="Modal damping ratio ζ carried by every mode")
    rigid_frequencies_hz: list[float] = Field(
        ...,
        description="The three rigid-body modes sorted by frequency (which is which: rigid_modes[i].label); zero "
        "for a free slab, on springs the floating-slab frequencies, Hz",
    )
    floating_slab_frequency_hz: float = Field(
        ...,
        description="Heave frequency on the springs (the 'floating slab frequency'); 0 for a free slab, Hz",
    )
    elastic_frequencies_hz: list[float] = Field(..., description="First n_modes flexural frequencies, Hz")
    omega: list[float] = Field(..., description="Ω of the elastic modes (paper Eq. 38)")
    modes: list[ModeInfo]
    rigid_modes: list[ModeInfo]
    mode_shapes: ModeShapes | None = Field(
        None, description="Shapes of the rigid modes followed by the elastic modes, when a grid was requested"
    )


class SizeRatios(BaseModel):
    thickness_ratio: float = Field(..., description="η1 = h / W")
    aspect_ratio: float = Field(..., description="η2 = L / W")


class SpringSummary(BaseModel):
    count: int
    total_stiffness: float = Field(..., description="Σ k_ss, N/m")
    rigid_heave_estimate_hz: float = Field(..., description="sqrt(Σ k_ss / m_slab) / 2π, Hz (rigid-slab check)")


class ModalAnalysisResult(BaseModel):
    results: dict[str, TheoryResult]
    frequency_ratio: list[float] | None = Field(
        None,
        description="k_f(N) = f_Mindlin,N / f_Kirchhoff,N of the N-th elastic frequencies (paper Eq. 40)",
    )
    size_ratios: SizeRatios
    springs: SpringSummary | None = None
    units: dict[str, str]
    solver_version: str
    warnings: list[InputWarning] = Field(
        default_factory=list, description="Accepted but unusual inputs (solver.plausible): they ran; check them"
    )


# --------------------------------------------------------------------------------------------------
# Simulations (a car running over the track) and hammer impact tests
#
# Every track and vehicle field defaults from ``data/defaults.json`` (through the solver dataclasses
# ``RailParameters``, ``FastenerParameters``, ``SpringParameters``, ``FloatingSlabTrack`` and the preset
# ``VehicleParameters.preset("metro-b")``), so ``{"speed": 22.22}`` is a complete simulation request.
# Validation is fast by design (no modal analysis): geometry, layouts, the car's placement, and the
# explicit-step stability bound of :func:`solver.simulation.stability_estimate`.

MAX_SLABS = 40
MAX_PER_SLAB = 500  # fasteners per rail or springs per slab
MAX_RAIL_MODES = 4000
MAX_POINTS = 100
MAX_OUTPUT_VALUES = 20_000_000  # recorded samples × channels of one run (160 MB of float64)

_RAIL = RailParameters()
_FASTENER = FastenerParameters()
_SPRING = SpringParameters()
_TRACK = FloatingSlabTrack()
_VEHICLE = VehicleParameters.preset("metro-b")
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Point = tuple[float, float]


def _invalid(loc: tuple[str | int, ...], reason: str) -> ValidationError:
    """A validation error at ``loc`` (relative to the model whose validator raises it)."""
    err = PydanticCustomError("value_error", "{reason}", {"reason": reason})
    return ValidationError.from_exception_data("request", [InitErrorDetails(type=err, loc=loc, input=None)])


def _preset_or_mapping(presets: tuple[str, ...], what: str):  # noqa: ANN202 - a validator
    """Before-validator: a preset name becomes ``{}`` (all defaults = the preset), a mapping passes through."""

    def convert(value: Any) -> Any:
        if isinstance(value, str):
            if value not in presets:
                raise ValueError(f"unknown {what} preset {value!r}; known: {list(presets)} (or give the parameters)")
            return {}
        return value

    return BeforeValidator(convert)


def _preset_schema(preset: str):  # noqa: ANN202 - json_schema_extra callable
    """Document ``"preset" | {...}`` in the JSON schema of a field validated as the parameter model."""

    def extra(schema: dict[str, Any]) -> None:
        ref = schema.pop("$ref", None)
        options = schema.pop("allOf", None) or ([{"$ref": ref}] if ref else [])
        schema["anyOf"] = [{"type": "string", "enum": [preset]}, *options]

    return extra


class RailModel(_Strict):
    """A rail section (SI units); the defaults are the CHN60 rail (``defaults.json`` section ``rail``)."""

    youngs_modulus: Annotated[Positive, P.RAIL_MODULUS] = Field(
        _RAIL.youngs_modulus, description="Young's modulus E of the rail, Pa"
    )
    vertical_inertia: Annotated[Positive, P.RAIL_INERTIA] = Field(
        _RAIL.vertical_inertia, description="I_y, bending in the vertical plane, m⁴"
    )
    lateral_inertia: Annotated[Positive, P.RAIL_INERTIA] = Field(
        _RAIL.lateral_inertia, description="I_z, bending in the lateral plane, m⁴"
    )
    torsional_stiffness: Positive = Field(_RAIL.torsional_stiffness, description="G K, N·m²/rad")
    density: Annotated[Positive, P.RAIL_DENSITY] = Field(_RAIL.density, description="ρ_r, kg/m³")
    polar_inertia: Positive = Field(_RAIL.polar_inertia, description="I_0, m⁴")
    mass_per_length: Annotated[Positive, P.RAIL_MASS] = Field(_RAIL.mass_per_length, description="m_r, kg/m")
    centre_to_foot: Positive = Field(_RAIL.centre_to_foot, description="a_p, torsion centre to the pad, m")
    centre_to_head: Positive = Field(_RAIL.centre_to_head, description="h_r, torsion centre to the rail head, m")
    half_foot_width: Positive = Field(_RAIL.half_foot_width, description="b_p, lateral arm of the pad halves, m")
    damping_ratio: Annotated[float, P.DAMPING_RATIO] = Field(
        _RAIL.damping_ratio, ge=0, lt=1, description="Modal damping ratio of the rail modes"
    )

    def to_rail(self) -> RailParameters:
        return RailParameters(**self.model_dump())


class FastenersModel(_Strict):
    """Rail pads (per fastener) and their layout on each slab: first at ``end_distance``, then every ``pitch``."""

    vertical_stiffness: Annotated[Positive, P.PAD_STIFFNESS] = Field(
        _FASTENER.vertical_stiffness, description="k_p, N/m"
    )
    vertical_damping: Annotated[NonNegative, P.PAD_DAMPING] = Field(
        _FASTENER.vertical_damping, description="c_p, N·s/m"
    )
    lateral_stiffness: Annotated[Positive, P.PAD_STIFFNESS] = Field(
        _FASTENER.lateral_stiffness, description="k_pl, N/m"
    )
    lateral_damping: Annotated[NonNegative, P.PAD_DAMPING] = Field(_FASTENER.lateral_damping, description="c_pl, N·s/m")
    end_distance: NonNegative = Field(_FASTENER.end_distance, description="Slab end to the first fastener, m")
    pitch: float = Field(_FASTENER.pitch, ge=0.1, le=10.0, description="Fastener spacing, m")

    def to_fasteners(self) -> FastenerParameters:
        return FastenerParameters(**self.model_dump())


class TrackSpringsModel(_Strict):
    """Steel-spring isolators (per spring) under each slab: a layout rule, or explicit ``positions``."""

    vertical_stiffness: Annotated[Positive, P.SPRING_STIFFNESS] = Field(
        _SPRING.vertical_stiffness, description="k_ss, N/m"
    )
    vertical_damping: Annotated[NonNegative, P.SPRING_DAMPING] = Field(
        _SPRING.vertical_damping, description="c_ss, N·s/m"
    )
    horizontal_stiffness: Annotated[Positive, P.SPRING_STIFFNESS] = Field(
        _SPRING.horizontal_stiffness,
        description="Horizontal stiffness (x and y), holds the rigid lateral slab motion, N/m",
    )
    horizontal_damping: Annotated[NonNegative, P.SPRING_DAMPING] = Field(
        _SPRING.horizontal_damping, description="Horizontal damping, N·s/m"
    )
    end_distance: NonNegative = Field(_SPRING.end_distance, description="Layout rule: slab end to the first row, m")
    pitch: float = Field(_SPRING.pitch, ge=0.1, le=20.0, description="Layout rule: spacing of the rows along x, m")
    lateral_offsets: list[float] = Field(
        list(_SPRING.lateral_offsets),
        min_length=1,
        max_length=20,
        description="Layout rule: lateral offsets of the springs of a row from the slab centreline, m",
    )
    positions: list[Point] | None = Field(
        None,
        min_length=1,
        max_length=MAX_PER_SLAB,
        description="Explicit spring positions (x, y) in slab coordinates, m; overrides the layout rule",
        examples=[[[0.63, 0.495], [0.63, 2.655]]],
    )

    def to_springs(self) -> SpringParameters:
        d = self.model_dump()
        d["lateral_offsets"] = tuple(d["lateral_offsets"])
        d["positions"] = None if self.positions is None else tuple(tuple(p) for p in self.positions)
        return SpringParameters(**d)


def _layout_count(length: float, end_distance: float, pitch: float) -> int:
    """Number of positions of :func:`solver.track.layout_positions`, without building them."""
    return int(math.floor((length - 2 * end_distance) / pitch + 1e-9)) + 1


class TrackSpec(_Strict):
    """The floating slab track: ``n_slabs`` slabs separated by ``joint_gap``, continuous rails on fasteners,
    steel springs under each slab, and ``approach_length`` of rail on a rigid base at both ends."""

    slab: SlabModel = Field(default_factory=SlabModel, description="Every slab of the track (as in modal analyses)")
    n_slabs: int = Field(_TRACK.n_slabs, ge=1, le=MAX_SLABS, description="Number of consecutive floating slabs")
    joint_gap: float = Field(_TRACK.joint_gap, ge=0, le=1.0, description="Gap between consecutive slabs, m")
    fasteners: FastenersModel = Field(
        default_factory=FastenersModel, description="Rail pads per fastener (N/m, N·s/m) and their layout (m)"
    )
    springs: TrackSpringsModel = Field(
        default_factory=TrackSpringsModel,
        description="Steel-spring isolators per spring (N/m, N·s/m) and their layout rule or positions (m)",
    )
    rail: Annotated[RailModel, _preset_or_mapping(("CHN60",), "rail")] = Field(
        default_factory=RailModel,
        description="'CHN60' or the rail section's parameters (missing ones default to CHN60)",
        json_schema_extra=_preset_schema("CHN60"),
    )
    slab_cutoff_hz: float = Field(
        _TRACK.slab_cutoff_hz,
        gt=0,
        le=10_000,
        description="Slab modes kept: the three rigid ones and the flexural modes below this frequency, Hz",
    )
    approach_length: float = Field(
        _TRACK.approach_length,
        ge=0,
        le=100,
        description="Rail on fasteners on a rigid base before and after the slabs, m",
    )

    @model_validator(mode="after")
    def _fits(self) -> TrackSpec:
        s, f, sp = self.slab, self.fasteners, self.springs
        if s.length > 100 or s.width > 20:
            raise _invalid(("slab",), f"slab {s.length:g} m × {s.width:g} m: a floating slab is at most 100 m × 20 m")
        for o in _TRACK.rail_offsets:
            if not 0 < s.width / 2 + o < s.width:
                raise _invalid(
                    ("slab", "width"),
                    f"the rails lie {abs(o):g} m from the centreline: width must exceed {2 * abs(o):g} m",
                )
        if 2 * f.end_distance > s.length:
            raise _invalid(
                ("fasteners", "end_distance"),
                f"{f.end_distance:g} m from both ends does not fit a slab {s.length:g} m long",
            )
        if _layout_count(s.length, f.end_distance, f.pitch) > MAX_PER_SLAB:
            raise _invalid(("fasteners", "pitch"), f"more than {MAX_PER_SLAB} fasteners per rail on one slab")
        if sp.positions is not None:
            for i, (x, y) in enumerate(sp.positions):
                if not (0.0 <= x <= s.length and 0.0 <= y <= s.width):
                    raise _invalid(
                        ("springs", "positions", i),
                        f"({x:g}, {y:g}) m lies outside the slab 0 ≤ x ≤ {s.length:g}, 0 ≤ y ≤ {s.width:g}",
                    )
        else:
            if 2 * sp.end_distance > s.length:
                raise _invalid(
                    ("springs", "end_distance"),
                    f"{sp.end_distance:g} m from both ends does not fit a slab {s.length:g} m long",
                )
            if _layout_count(s.length, sp.end_distance, sp.pitch) * len(sp.lateral_offsets) > MAX_PER_SLAB:
                raise _invalid(("springs", "pitch"), f"more than {MAX_PER_SLAB} springs under one slab")
            for i, o in enumerate(sp.lateral_offsets):
                if not 0.0 <= s.width / 2 + o <= s.width:
                    raise _invalid(
                        ("springs", "lateral_offsets", i),
                        f"offset {o:g} m puts a spring outside the slab width {s.width:g} m",
                    )
        n_rail = math.ceil(self.rail_length / f.pitch)
        if n_rail > MAX_RAIL_MODES:
            raise _invalid(
                ("n_slabs",),
                f"the rails ({self.rail_length:.1f} m) would need {n_rail} modes per direction; "
                f"at most {MAX_RAIL_MODES}",
            )
        return self

    @property
    def rail_length(self) -> float:
        return self.n_slabs * (self.slab.length + self.joint_gap) - self.joint_gap + 2 * self.approach_length

    def to_track(self, theory: str = "mindlin", method: str = "coupled", basis: Basis = "default") -> FloatingSlabTrack:
        """The solver's track; ``basis="paper"`` gives every slab the paper's basis (decoupled, 10 × 10 capped)."""
        paper = basis == "paper"
        return FloatingSlabTrack(
            slab=self.slab.to_slab(),
            n_slabs=self.n_slabs,
            joint_gap=self.joint_gap,
            rail=self.rail.to_rail(),
            fasteners=self.fasteners.to_fasteners(),
            springs=self.springs.to_springs(),
            theory=theory,
            method="decoupled" if paper else method,
            terms=paper_terms(self.slab.to_slab(), mindlin=theory == "mindlin") if paper else None,
            slab_cutoff_hz=self.slab_cutoff_hz,
            approach_length=self.approach_length,
        )


def _vehicle_unit(name: str) -> str:
    if name in ("Mc", "Mt", "Mw"):
        return "kg"
    if name.startswith("J"):
        return "kg·m²"
    if name.startswith("K"):
        return "N/m"
    if name.startswith("C"):
        return "N·s/m"
    return "m"


_VEHICLE_DESCRIPTIONS = {
    "Mc": "car body mass", "Mt": "bogie frame mass", "Mw": "wheelset mass",
    "Kp": "primary suspension stiffness per axle box", "Cp": "primary suspension damping per axle box",
    "Ks": "secondary suspension (air spring) stiffness", "Cs": "secondary suspension (air spring) damping",
    "Lc": "half bogie-centre distance", "Lt": "half wheelbase", "R0": "nominal rolling radius",
    "dw": "lateral half spacing of the axle boxes", "ds": "lateral half spacing of the air springs",
    "Hcb": "car-body CG above the air springs", "Hbt": "air springs above the bogie CG",
    "Htw": "bogie CG above the wheelset centre", "a0": "lateral half distance of the contact points",
}  # fmt: skip


def _vehicle_description(name: str) -> str:
    if name.startswith("J"):
        body = {"c": "car body", "t": "bogie", "w": "wheelset"}[name[1]]
        return f"{body} inertia about {name[2]}, {_vehicle_unit(name)}"
    key = name if name in _VEHICLE_DESCRIPTIONS else name[:2]
    direction = f" ({name[2]})" if key != name else ""
    return f"{_VEHICLE_DESCRIPTIONS[key]}{direction}, {_vehicle_unit(name)}"


def _vehicle_type(name: str) -> Any:
    check = P.vehicle_range(name, getattr(_VEHICLE, name), _vehicle_unit(name))
    return float if check is None else Annotated[float, check]


class _VehicleBase(_Strict):
    @model_validator(mode="after")
    def _valid(self) -> _VehicleBase:
        try:
            VehicleParameters.from_mapping(self.model_dump())
        except ValueError as exc:
            names = re.findall(r"'(\w+)'", str(exc))
            loc = (names[0],) if names and names[0] in VehicleParameters.field_names() else ()
            raise _invalid(loc, str(exc)) from None
        return self

    def to_parameters(self) -> VehicleParameters:
        return VehicleParameters.from_mapping(self.model_dump())


VehicleModel = create_model(
    "VehicleModel",
    __base__=_VehicleBase,
    __doc__="The 35-DOF car's parameters (keys of solver.vehicle.VehicleParameters); missing keys take the "
    "'metro-b' preset's values.",
    **{
        name: (
            _vehicle_type(name),
            Field(getattr(_VEHICLE, name), allow_inf_nan=False, description=_vehicle_description(name)),
        )
        for name in VehicleParameters.field_names()
    },
)


ContactFilter = Literal["none", "hertz"]


def _contact_filter_field() -> Any:
    return Field(
        "hertz",
        description="Contact-patch filter of the vertical profiles: 'hertz' = their mean over the Hertz contact "
        "ellipse of the car's static wheel load, H(k) = 2 J1(ka)/(ka) (a ≈ 6 mm for metro-b: removes the "
        "centimetre waves a wheel cannot follow); 'none' = the wheel follows the profile point by point",
    )


class RandomIrregularityModel(_Strict):
    """A random sample of the FRA spectra (and the short-wave spectrum), reproducible from ``seed``."""

    model_config = ConfigDict(
        extra="forbid", allow_inf_nan=False, validate_by_name=True, validate_by_alias=True, serialize_by_alias=True
    )

    type: Literal["random"] = "random"
    spectrum: Literal["fra"] = Field("fra", description="'fra': the American (FRA) spectra of docs/model.md §6")
    track_class: int = Field(6, ge=1, le=6, alias="class", description="FRA track class, 1 (worst) … 6 (best)")
    short_wave: bool = Field(True, description="Add the short-wave spectrum 0.036 f^-3.15 mm²/(1/m)")
    seed: int = Field(DEFAULT_SEED, ge=0, le=2**63 - 1, description="Seed of the random phases")
    wavelength_range: tuple[float, float] = Field((1.0, 30.0), description="FRA wavelengths (min, max), m")
    short_wave_range: tuple[float, float] = Field((0.01, 1.0), description="Short-wave wavelengths (min, max), m")
    contact_filter: ContactFilter = _contact_filter_field()

    @field_validator("wavelength_range")
    @classmethod
    def _long(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0.1 <= v[0] < v[1] <= 200.0:
            raise ValueError(f"need 0.1 ≤ min < max ≤ 200 m, got {list(v)}")
        return v

    @field_validator("short_wave_range")
    @classmethod
    def _short(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0.005 <= v[0] < v[1] <= 5.0:
            raise ValueError(f"need 0.005 ≤ min < max ≤ 5 m, got {list(v)}")
        return v

    @property
    def dx(self) -> float:
        """Sample spacing: four points per shortest wavelength (2.5 mm with the short wave, 0.25 m without), m."""
        return (self.short_wave_range[0] if self.short_wave else self.wavelength_range[0]) / 4


class ProfileIrregularityModel(_Strict):
    """A measured profile of both rails at positions x (m from the start of the rails; z down, y right)."""

    type: Literal["profile"]
    x: list[float] = Field(..., min_length=2, max_length=200_000, description="Positions, strictly increasing, m")
    z_left: list[float] = Field(
        ..., max_length=200_000, description="Vertical irregularity of the left rail (down +), m"
    )
    z_right: list[float] = Field(..., max_length=200_000, description="Vertical irregularity of the right rail, m")
    y_left: list[float] | None = Field(
        None, max_length=200_000, description="Lateral, left rail (right +), m; null = 0"
    )
    y_right: list[float] | None = Field(None, max_length=200_000, description="Lateral, right rail, m; null = 0")
    contact_filter: ContactFilter = _contact_filter_field()

    @model_validator(mode="after")
    def _valid(self) -> ProfileIrregularityModel:
        zeros = [0.0] * len(self.x)
        try:
            profile_irregularity(self.x, self.z_left, self.z_right, self.y_left or zeros, self.y_right or zeros)
        except ValueError as exc:
            name = str(exc).split(" ", 1)[0]
            loc = (name,) if name in type(self).model_fields else ()
            raise _invalid(loc, re.sub(r"np\.float64\(([^)]*)\)", r"\1", str(exc))) from None
        return self


class NoIrregularityModel(_Strict):
    """A perfectly smooth track."""

    type: Literal["none"]


Irregularity = Annotated[
    RandomIrregularityModel | ProfileIrregularityModel | NoIrregularityModel, Field(discriminator="type")
]


class ObserveModel(_Strict):
    """What is recorded on one slab: its springs and fasteners, and the slab at ``points``."""

    slab: int | None = Field(None, ge=1, description="1-based slab observed; null = the middle one")
    points: list[Point] | None = Field(
        None,
        min_length=1,
        max_length=MAX_POINTS,
        description="Slab points (x, y) in slab coordinates, m; null = mid-slab under the left rail, "
        "mid-slab on the centreline, and the first fastener of the left rail",
        examples=[[[4.53, 0.825], [4.53, 1.575]]],
    )


def _inside(points: list[Point], length: float, width: float, loc: tuple[str | int, ...], indexed: bool = True) -> None:
    for i, (x, y) in enumerate(points):
        if not (0.0 <= x <= length and 0.0 <= y <= width):
            where = (*loc, i) if indexed else loc
            raise _invalid(where, f"({x:g}, {y:g}) m lies outside the slab 0 ≤ x ≤ {length:g}, 0 ≤ y ≤ {width:g} m")


def _check_step(track: FloatingSlabTrack, time_step: float, vehicle: VehicleParameters | None, rails: bool) -> None:
    report = stability_estimate(track, vehicle, rails=rails)
    if time_step > report.largest_stable_step:
        raise _invalid(
            ("time_step",),
            f"{time_step:g} s is unstable for Zhai's method: the limiting component is the {report.component} "
            f"(ω = {report.omega_max:.4g} rad/s); the largest stable time step is {report.largest_stable_step:.3g} s",
        )


def simulation_channel_count(track: TrackSpec, n_points: int, n_rail_points: int = 1) -> int:
    """Recorded channels of a simulation (all signals), for the output-size limit."""
    s = track.slab
    nf = _layout_count(s.length, track.fasteners.end_distance, track.fasteners.pitch)
    sp = track.springs
    ns = (
        len(sp.positions)
        if sp.positions is not None
        else _layout_count(s.length, sp.end_distance, sp.pitch) * len(sp.lateral_offsets)
    )
    return 8 * 4 + 2 * 2 * n_rail_points + 2 * nf + ns + 2 * n_points + 1 + 2


class SimulationRequest(_Strict):
    """A car running over the floating slab track at constant speed (the coupled vehicle-track dynamics)."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        json_schema_extra={
            "examples": [
                {
                    "vehicle": "metro-b",
                    "speed": 22.22,
                    "track": {"n_slabs": 8, "joint_gap": 0.04, "rail": "CHN60", "slab_cutoff_hz": 1000},
                    "theory": "mindlin",
                    "method": "coupled",
                    "irregularity": {"type": "random", "spectrum": "fra", "class": 6, "short_wave": True, "seed": 1},
                    "time_step": 5e-5,
                    "duration": None,
                    "observe": {"slab": 4, "points": [[4.53, 0.825], [4.53, 1.575]]},
                }
            ]
        },
    )

    vehicle: Annotated[VehicleModel, _preset_or_mapping(("metro-b",), "vehicle")] = Field(  # type: ignore[valid-type]
        default_factory=VehicleModel,
        description="'metro-b' or the car's parameters (missing ones default to metro-b)",
        json_schema_extra=_preset_schema("metro-b"),
    )
    speed: Annotated[float, P.SPEED] = Field(..., gt=0, le=150, description="Running speed, m/s (22.22 m/s = 80 km/h)")
    track: TrackSpec = Field(
        default_factory=TrackSpec, description="The floating slab track: slabs, rails, fasteners, springs"
    )
    theory: Literal["mindlin", "kirchhoff"] = Field("mindlin", description="Plate theory of the slabs")
    theories: list[Literal["mindlin", "kirchhoff"]] | None = Field(
        None,
        description="Instead of 'theory': run each of these plate theories on the same irregularity sample "
        "(e.g. ['mindlin', 'kirchhoff'], the thin-vs-thick comparison); the first is the result's top level",
    )
    method: Literal["coupled", "decoupled"] = Field("coupled", description="Modal analysis method of the slabs")
    basis: Basis = Field("default", description="Slab basis of the track's slabs: " + BASIS_DESCRIPTION)
    irregularity: Irregularity = Field(
        default_factory=RandomIrregularityModel,
        description="'random' (FRA class + short wave), 'profile' (measured), or 'none'",
    )
    time_step: float = Field(
        5e-5,
        ge=1e-7,
        le=1e-2,
        description="Integration step Δt of Zhai's method, s (5e-5: every peak converged to 0.5 % on the "
        "reference case; 1e-4 leaves the wheel-rail force and slab acceleration peaks up to 2 % off)",
    )
    duration: float | None = Field(
        None,
        gt=0,
        le=3600,
        description="Simulated time, s; null = until the car's rear wheelset has left the observed slab",
    )
    output_interval: float | None = Field(
        None, gt=0, le=1.0, description="Sampling interval of the recorded signals, s; null = 2e-4 s (or the step)"
    )
    observe: ObserveModel = Field(
        default_factory=ObserveModel, description="What is recorded: the observed slab and points on it (m)"
    )

    @model_validator(mode="after")
    def _one_theory_field(self) -> SimulationRequest:
        if self.theories is None:
            return self
        if "theory" in self.model_fields_set:
            raise _invalid(("theories",), "give either 'theory' or 'theories', not both")
        if not self.theories:
            raise _invalid(("theories",), "must name at least one plate theory ('mindlin', 'kirchhoff')")
        if len(set(self.theories)) != len(self.theories):
            raise _invalid(("theories",), f"theories must not repeat, got {self.theories}")
        # The first theory is the primary run: 'theory' mirrors it.
        object.__setattr__(self, "theory", self.theories[0])
        return self

    @model_serializer(mode="wrap")
    def _canonical(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # One of 'theory' / 'theories' in the dumped (canonical) request, so that it validates again.
        data = handler(self)
        if isinstance(data, dict):
            data.pop("theory" if self.theories is not None else "theories", None)
        return data

    @property
    def run_theories(self) -> list[str]:
        """The plate theories to run, the primary (top-level) one first."""
        return list(self.theories) if self.theories is not None else [self.theory]

    @model_validator(mode="after")
    def _paper_basis(self) -> SimulationRequest:
        _resolve_basis(self, has_terms=False)
        return self

    @model_validator(mode="after")
    def _runnable(self) -> SimulationRequest:
        track = self.track.to_track(self.theory, self.method, self.basis)
        obs = self.observe
        if obs.slab is not None and obs.slab > track.n_slabs:
            raise _invalid(("observe", "slab"), f"slab {obs.slab} does not exist: the track has {track.n_slabs}")
        if obs.points is not None:
            _inside(obs.points, track.slab.length, track.slab.width, ("observe", "points"))
        vehicle = self.vehicle.to_parameters()
        try:
            car_placement(track, vehicle, self.speed, self.duration, obs.slab)
        except ValueError as exc:
            raise _invalid(("duration",) if self.duration is not None else ("track", "n_slabs"), str(exc)) from None
        for theory in self.run_theories:
            _check_step(self.track.to_track(theory, self.method, self.basis), self.time_step, vehicle, rails=True)
        if self.output_interval is not None and self.output_interval < self.time_step:
            raise _invalid(
                ("output_interval",), f"{self.output_interval:g} s is shorter than time_step {self.time_step:g} s"
            )
        n_out = self.steps // self.record_every + 1
        n_values = n_out * simulation_channel_count(self.track, len(obs.points) if obs.points else 3)
        if n_values > MAX_OUTPUT_VALUES:
            raise _invalid(
                ("output_interval",),
                f"the run would record {n_values:.3g} values (limit {MAX_OUTPUT_VALUES:.3g}); "
                "increase output_interval or shorten the duration",
            )
        return self

    # Derived sizes (valid requests only)
    @property
    def resolved_duration(self) -> float:
        track = self.track.to_track(self.theory, self.method, self.basis)
        return car_placement(track, self.vehicle.to_parameters(), self.speed, self.duration, self.observe.slab).duration

    @property
    def resolved_output_interval(self) -> float:
        return self.output_interval if self.output_interval is not None else max(2e-4, self.time_step)

    @property
    def steps(self) -> int:
        return int(round(self.resolved_duration / self.time_step))

    @property
    def record_every(self) -> int:
        return max(1, int(round(self.resolved_output_interval / self.time_step)))


class HalfSinePulse(_Strict):
    """``F(t) = peak · sin(π t / duration)`` for ``0 ≤ t ≤ duration``."""

    type: Literal["half_sine"] = "half_sine"
    peak: Annotated[float, P.HAMMER_PEAK] = Field(5.0e3, gt=0, le=1e8, description="Peak force, N")
    duration: Annotated[float, P.HAMMER_DURATION] = Field(2.0e-3, gt=0, le=1.0, description="Pulse length, s")


class SampledPulse(_Strict):
    """A measured force record, linearly interpolated, zero outside."""

    type: Literal["sampled"]
    t: list[float] = Field(..., min_length=2, max_length=100_000, description="Times, strictly increasing, s")
    f: list[float] = Field(..., min_length=2, max_length=100_000, description="Forces, N")

    @model_validator(mode="after")
    def _valid(self) -> SampledPulse:
        if len(self.t) != len(self.f):
            raise _invalid(("f",), f"f has {len(self.f)} values but t has {len(self.t)}")
        try:
            SampledForce(self.t, self.f)
        except ValueError as exc:
            raise _invalid(("t",), str(exc)) from None
        return self


class ImpactTestRequest(_Strict):
    """A hammer impact on one slab (no vehicle): the slab's response and its accelerance FRF."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        json_schema_extra={
            "examples": [
                {
                    "track": {"n_slabs": 1},
                    "theory": "mindlin",
                    "method": "coupled",
                    "slab": 1,
                    "point": [4.53, 0.825],
                    "response_points": [[4.53, 0.825], [2.0, 2.325]],
                    "mounted": False,
                    "pulse": {"type": "half_sine", "peak": 5000, "duration": 0.002},
                    "duration": 2.0,
                    "time_step": 1e-4,
                }
            ]
        },
    )

    track: TrackSpec = Field(
        default_factory=TrackSpec, description="The floating slab track: slabs, rails, fasteners, springs"
    )
    theory: Literal["mindlin", "kirchhoff"] = Field("mindlin", description="Plate theory of the slabs")
    method: Literal["coupled", "decoupled"] = Field("coupled", description="Modal analysis method of the slabs")
    basis: Basis = Field("default", description="Slab basis: " + BASIS_DESCRIPTION)
    slab: int = Field(1, ge=1, description="1-based slab that is hit")
    point: Point | None = Field(
        None, description="Impact point (x, y) in slab coordinates, m; null = mid-slab under the left rail"
    )
    response_points: list[Point] | None = Field(
        None, min_length=1, max_length=MAX_POINTS, description="Response points (x, y), m; null = the impact point"
    )
    mounted: bool = Field(
        False, description="false: the bare slab on its springs; true: the whole track (rails on fasteners), no car"
    )
    pulse: Annotated[HalfSinePulse | SampledPulse, Field(discriminator="type")] = Field(
        default_factory=HalfSinePulse, description="The hammer force"
    )
    duration: float = Field(2.0, gt=0, le=60.0, description="Recorded time after the impact, s")
    time_step: float = Field(1e-4, ge=1e-7, le=1e-2, description="Integration step Δt, s")
    output_interval: float | None = Field(None, gt=0, le=0.1, description="Sampling interval, s; null = the step")
    frf_max_hz: float = Field(500.0, gt=0, le=5000, description="FRF band reported in the JSON result, Hz")

    @model_validator(mode="after")
    def _paper_basis(self) -> ImpactTestRequest:
        _resolve_basis(self, has_terms=False)
        return self

    @model_validator(mode="after")
    def _runnable(self) -> ImpactTestRequest:
        track = self.track.to_track(self.theory, self.method, self.basis)
        L, W = track.slab.length, track.slab.width
        if self.slab > track.n_slabs:
            raise _invalid(("slab",), f"slab {self.slab} does not exist: the track has {track.n_slabs}")
        if self.point is not None:
            _inside([self.point], L, W, ("point",), indexed=False)
        if self.response_points is not None:
            _inside(self.response_points, L, W, ("response_points",))
        _check_step(track, self.time_step, None, rails=self.mounted)
        if self.output_interval is not None and self.output_interval < self.time_step:
            raise _invalid(
                ("output_interval",), f"{self.output_interval:g} s is shorter than time_step {self.time_step:g} s"
            )
        n_out = self.steps // self.record_every + 1
        n_values = n_out * (1 + 2 * len(self.response_points or [0]))
        if n_values > MAX_OUTPUT_VALUES:
            raise _invalid(
                ("output_interval",), f"the run would record {n_values:.3g} values (limit {MAX_OUTPUT_VALUES:.3g})"
            )
        return self

    def resolved_point(self) -> Point:
        if self.point is not None:
            return self.point
        s = self.track.slab
        return (s.length / 2, s.width / 2 + _TRACK.rail_offsets[0])

    @property
    def resolved_output_interval(self) -> float:
        return self.output_interval if self.output_interval is not None else self.time_step

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.time_step))

    @property
    def record_every(self) -> int:
        return max(1, int(round(self.resolved_output_interval / self.time_step)))


# ------------------------------------------------------------------ results of simulations and impact tests


class Stats(BaseModel):
    max: float
    min: float
    mean: float
    rms: float
    abs_max: float = Field(..., description="max |·|")


class ChannelSpectrum(BaseModel):
    convention: Literal["amplitude", "fourier_transform"] = Field(
        "amplitude",
        description="'amplitude': one-sided amplitude spectrum of a stationary record (a sine of amplitude A "
        "shows A; Hann window, mean removed); 'fourier_transform': |X(f)| = |∫ x(t) e^(-i2πft) dt| of a "
        "transient record (hammer tests), in the signal unit × s",
    )
    unit: str | None = Field(None, description="Unit of the spectrum values, e.g. 'm/s^2' or 'N*s'")
    window: str = Field(..., description="'hann' (amplitude), 'rect' (no window) or 'exponential' (transient)")
    exp_tau_s: float | None = Field(
        None, description="Time constant τ of the exponential window exp(-t/τ), s (adds 1/τ to every decay rate)"
    )
    df_hz: float = Field(..., description="Frequency-line spacing 1/T, Hz")
    peak_hz: float = Field(
        ..., description="Frequency of the largest line (above DC for 'amplitude'; any line for a transient), Hz"
    )
    peak_amplitude: float = Field(..., description="Its value, in 'unit'")


class ThirdOctaveBlock(BaseModel):
    nominal_hz: list[float] = Field(..., description="Nominal mid-band frequencies of the kept bands, Hz")
    exact_hz: list[float] = Field(..., description="Exact mid-band frequencies 1000·10^(k/10), Hz")
    level_db: list[float | None] = Field(..., description="20 log10(band rms / reference), dB; null: no power")
    reference: float = Field(..., description="Level reference, in reference_unit")
    reference_unit: str
    level: str = Field(..., description="What the levels are, e.g. 'dB re 1e-06 m/s^2'")
    dropped: dict[Literal["above_nyquist", "too_few_bins"], list[float]] = Field(
        ..., description="Nominal frequencies (Hz) of the requested bands the record cannot resolve, by reason"
    )


class WeightedVibration(BaseModel):
    """Frequency-weighted vibration of one acceleration channel (docs/model.md §7)."""

    vlz_db: float | None = Field(
        ..., description="VLz: ISO 2631-1 z-weighted 1–80 Hz band levels summed, dB re the band reference"
    )
    vlz_missing_bands_hz: list[float] = Field(
        ..., description="1–80 Hz bands the record could not resolve (then VLz is a lower bound)"
    )
    wk_rms: float = Field(..., description="ISO 2631-1:1997 Wk-weighted RMS acceleration a_w, m/s^2")


class SignalSummary(BaseModel):
    unit: str = Field(..., description="SI unit of the values")
    channels: list[str] = Field(..., description="Channel names (wheels w1L…w4R, points p1(x,y), springs s1…)")
    stats: dict[str, Stats] = Field(..., description="Statistics of each channel over the record")
    array: str = Field(..., description="Name of the stored array holding the time series")
    shape: list[int] = Field(..., description="[n_channels, n_samples]: the array is channel-major (C order)")
    spectrum: dict[str, ChannelSpectrum] = Field(..., description="Amplitude-spectrum summary of each channel")
    spectrum_array: str = Field(
        ..., description="Stored full amplitude spectra, (n_channels, n_freq), over 'spectrum_frequency_hz'"
    )
    third_octave: dict[str, ThirdOctaveBlock] = Field(..., description="One-third-octave levels of each channel")
    weighted: dict[str, WeightedVibration] | None = Field(
        None, description="Accelerations only: VLz and the Wk-weighted RMS of each channel"
    )


class SeriesInfo(BaseModel):
    array: str = Field("time", description="Name of the stored time vector, s")
    samples: int
    interval_s: float = Field(..., description="Sampling interval, s")


class TheoryRun(BaseModel):
    """One plate theory's run of a multi-theory simulation (arrays named ``<theory>.<signal>``)."""

    signals: dict[str, SignalSummary]
    model: dict[str, Any]
    timing: dict[str, float]


class StatDifference(BaseModel):
    mindlin: float
    kirchhoff: float
    difference: float = Field(..., description="kirchhoff − mindlin, in the signal's unit")
    relative: float | None = Field(..., description="(kirchhoff − mindlin) / |mindlin|; null when mindlin is 0")


class BandDifference(BaseModel):
    nominal_hz: list[float] = Field(..., description="Bands both runs report")
    mindlin_db: list[float | None]
    kirchhoff_db: list[float | None]
    difference_db: list[float | None] = Field(..., description="kirchhoff − mindlin, dB; null if either is null")


class ChannelComparison(BaseModel):
    stats: dict[str, StatDifference] = Field(..., description="max, min, mean, rms, abs_max")
    third_octave: BandDifference


class SignalComparison(BaseModel):
    unit: str
    level: str = Field(..., description="Reference of the band levels, e.g. 'dB re 1e-06 m/s^2'")
    channels: dict[str, ChannelComparison]


class TheoryComparison(BaseModel):
    difference: Literal["kirchhoff - mindlin"] = "kirchhoff - mindlin"
    signals: dict[str, SignalComparison]


class SimulationRunResult(BaseModel):
    signals: dict[str, SignalSummary]
    time: SeriesInfo
    model: dict[str, Any] = Field(..., description="Degrees of freedom, modes kept, stable step, placement")
    timing: dict[str, float] = Field(..., description="simulated_s, wall_s, setup_s, steps, real_time_factor")
    theories: list[str] | None = Field(
        None, description="Multi-theory request: the theories run; the top level is the first one's run"
    )
    runs: dict[str, TheoryRun] | None = Field(
        None, description="Multi-theory request: the runs of the other theories (signals, model, timing)"
    )
    comparison: TheoryComparison | None = Field(
        None, description="Both theories run: statistic and one-third-octave level differences, kirchhoff − mindlin"
    )
    irregularity: dict[str, Any]
    arrays: dict[str, list[int]] = Field(..., description="Every stored array and its shape")
    units: dict[str, str]
    solver_version: str
    warnings: list[InputWarning] = Field(
        default_factory=list, description="Accepted but unusual inputs (solver.plausible): they ran; check them"
    )


class FRFSummary(BaseModel):
    frequency_hz: list[float]
    magnitude: list[float] = Field(..., description="|acceleration / force|, m/s²/N")
    phase_rad: list[float]
    decimation: int = Field(..., description="Every n-th frequency line of the full FRF (stored as arrays)")
    window: str = Field(
        "rect", description="'rect' (records decayed: no window) or 'exponential' (on force and response alike)"
    )
    exp_tau_s: float | None = Field(
        None, description="Exponential window time constant τ, s: every mode's decay rate is raised by 1/τ"
    )
    excited_band_hz: list[float] | None = Field(
        None, description="[f_low, f_high]: where the hammer's force spectrum lies within 20 dB of its peak, Hz"
    )


class ImpactTestResult(BaseModel):
    signals: dict[str, SignalSummary]
    time: SeriesInfo
    frf: dict[str, FRFSummary]
    model: dict[str, Any]
    timing: dict[str, float]
    arrays: dict[str, list[int]]
    units: dict[str, str]
    solver_version: str
    warnings: list[InputWarning] = Field(
        default_factory=list, description="Accepted but unusual inputs (solver.plausible): they ran; check them"
    )


# ------------------------------------------------------------------ a measured signal supplied by the user

MAX_SIGNAL_VALUES = 2_000_000
_KNOWN_UNITS = ("m/s^2", "m/s", "m", "N", "-")


class SignalAnalysisRequest(_Strict):
    """A signal measured by the user: its spectrum summary and one-third-octave levels, per channel."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        json_schema_extra={
            "examples": [
                {
                    "name": "slab_acceleration",
                    "quantity": "acceleration",
                    "unit": "m/s^2",
                    "reference": None,
                    "time_step": 0.001,
                    "channels": {"a1": [0.0, 0.01, 0.0, -0.01] * 8},
                }
            ]
        },
    )

    name: str = Field(
        "signal", min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.-]+$", description="Name of the signal"
    )
    quantity: str = Field("acceleration", max_length=100, description="What was measured (free text)")
    unit: str = Field(
        "m/s^2",
        min_length=1,
        max_length=32,
        description="Unit of the values; m/s^2, m/s, m, N and - have default level references",
    )
    reference: float | None = Field(
        None,
        gt=0,
        description="Level reference in `unit`; null = 1e-6 m/s^2, 1e-9 m/s, 1e-12 m, 1 N or 1 (dimensionless)",
    )
    time_step: float | None = Field(None, gt=0, le=10.0, description="Sampling interval, s (or give `time`)")
    time: list[float] | None = Field(
        None, min_length=16, description="Sample times, s, uniformly spaced (or give `time_step`)"
    )
    channels: dict[Annotated[str, Field(min_length=1, max_length=100)], list[float]] = Field(
        ..., min_length=1, max_length=64, description="Channel name → samples (all of equal length ≥ 16)"
    )
    f_min: float = Field(1.0, gt=0, le=1e5, description="Lowest nominal one-third-octave band, Hz")
    f_max: float = Field(1000.0, gt=0, le=1e5, description="Highest nominal one-third-octave band, Hz")
    record: Literal["stationary", "transient"] = Field(
        "stationary",
        description="'stationary' (running train, ambient): Hann amplitude spectrum; 'transient' (a measured "
        "impact, starting at the blow): Fourier transform |X(f)| in unit × s, exponential window if truncated",
    )

    @model_validator(mode="after")
    def _consistent(self) -> SignalAnalysisRequest:
        lengths = {len(v) for v in self.channels.values()}
        if len(lengths) != 1:
            raise _invalid(("channels",), f"all channels need the same number of samples, got {sorted(lengths)}")
        (n,) = lengths
        if n < 16:
            raise _invalid(("channels",), f"at least 16 samples per channel are needed, got {n}")
        if n * len(self.channels) > MAX_SIGNAL_VALUES:
            raise _invalid(("channels",), f"{n * len(self.channels)} values exceed the limit of {MAX_SIGNAL_VALUES}")
        if (self.time is None) == (self.time_step is None):
            raise _invalid(("time_step",), "give exactly one of time_step and time")
        if self.time is not None:
            if len(self.time) != n:
                raise _invalid(("time",), f"time has {len(self.time)} values but the channels have {n}")
            steps = [b - a for a, b in zip(self.time[:-1], self.time[1:], strict=True)]
            dt = (self.time[-1] - self.time[0]) / (n - 1)
            if not (dt > 0 and math.isfinite(dt)) or not max(abs(d - dt) for d in steps) <= 1e-6 * dt:
                raise _invalid(("time",), "time must be increasing and uniformly spaced (to 1e-6 of the step)")
        if self.f_max < self.f_min:
            raise _invalid(("f_max",), f"f_max ({self.f_max:g} Hz) is below f_min ({self.f_min:g} Hz)")
        if self.reference is None and self.unit not in _KNOWN_UNITS:
            raise _invalid(("reference",), f"unit {self.unit!r} has no default level reference: give `reference`")
        return self

    @property
    def resolved_time_step(self) -> float:
        if self.time_step is not None:
            return self.time_step
        return (self.time[-1] - self.time[0]) / (len(self.time) - 1)  # type: ignore[index]

    @property
    def n_samples(self) -> int:
        return len(next(iter(self.channels.values())))


class SignalAnalysisResult(BaseModel):
    signals: dict[str, SignalSummary]
    time: SeriesInfo
    quantity: str
    arrays: dict[str, list[int]]
    units: dict[str, str]
    solver_version: str
    warnings: list[InputWarning] = Field(
        default_factory=list, description="Accepted but unusual inputs (solver.plausible): they ran; check them"
    )
