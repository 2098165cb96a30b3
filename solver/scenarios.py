"""Scenario runners: validated request model in, JSON-ready result out.

This is the one entry point the CLI and the job worker call (``run(kind, request, progress)``); it
knows nothing of HTTP, queues or databases.  ``progress(fraction, message)`` is called at stage
boundaries (and every 500 time steps by the time-domain scenarios); a caller that wants to cancel
raises from inside it and the exception propagates.

Time-domain scenarios (``simulation``, ``impact_test``) also produce large arrays (time series, full
FRFs): their ``Scenario.series_runner`` returns ``(result, arrays)``, where ``result`` is the small JSON
result and ``arrays`` maps array names to float arrays (``time`` 1-D; each signal channel-major,
``(n_channels, n_samples)``); the result records every array's shape under ``"arrays"``.
``run_with_series`` gives both; ``run`` only the JSON.  The worker stores the arrays with
``app.arrays``; ``cvfst simulate --series out.npz`` saves them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel

from . import __version__
from ._blas import single_threaded_blas
from .contact import ContactParameters
from .impact import HalfSine, SampledForce, hammer_test
from .irregularity import TrackIrregularity, contact_filtered, profile_irregularity, random_irregularity
from .plate import PlateModes, modal_analysis
from .plausible import input_warnings
from .postprocess import compare_runs, signal_summary, vlz_from_levels, wk_weighted_rms
from .schemas import (
    ImpactTestRequest,
    ImpactTestResult,
    ModalAnalysisRequest,
    ModalAnalysisResult,
    ProfileIrregularityModel,
    RandomIrregularityModel,
    SignalAnalysisRequest,
    SignalAnalysisResult,
    SimulationRequest,
    SimulationRunResult,
    TrackSpec,
    simulation_channel_count,
)
from .simulation import Signal, car_placement, simulate
from .slab import SpringSupport
from .track import TrackModel
from .vehicle import Vehicle

__all__ = [
    "SCENARIOS",
    "Arrays",
    "Progress",
    "Scenario",
    "estimate_cost",
    "estimate_impact_cost",
    "estimate_simulation_cost",
    "run",
    "run_impact_test",
    "run_modal_analysis",
    "run_signal_analysis",
    "run_simulation",
    "run_with_series",
]

Arrays = dict[str, np.ndarray]

Progress = Callable[[float, str], None]


def _no_progress(fraction: float, message: str) -> None:
    return None


#: Rigid-body motion of a mode by its dominant beam-function pair (m, n): 1 the translation, 2 the rotation
#: function, m along the track (x), n across it (y).
RIGID_LABELS = {(1, 1): "heave", (2, 1): "pitch", (1, 2): "roll"}


def _mode_infos(modes: PlateModes, indices: np.ndarray, kind: str) -> list[dict[str, Any]]:
    omega = modes.omega_parameter
    return [
        {
            "order": k + 1,
            "label": RIGID_LABELS.get(tuple(int(v) for v in modes.dominant_terms[i])) if kind == "rigid" else None,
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


@single_threaded_blas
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
    # Mode shapes on the grid: (3 rigid + n_modes) shapes per field (w; ψx, ψy for Mindlin) per theory.
    values = 0
    if request.mode_shape_grid is not None:
        points = request.mode_shape_grid.nx * request.mode_shape_grid.ny
        fields = sum(3 if theory == "mindlin" else 1 for theory in request.theories)
        values = (3 + request.n_modes) * points * fields
    # Peak memory: the dense Ritz matrices and eigenvectors (~4 dof² doubles), and each result value held
    # as a Python float in a list, as JSON text and as the database driver's copy (~120 bytes together).
    memory = 8 * 4 * dof**2 + 120 * values
    return {
        "unknowns": float(dof),
        "seconds": float(seconds),
        "result_values": float(values),
        "memory_bytes": float(memory),
    }


# --------------------------------------------------------------------------------------------------
# Time-domain scenarios: a car over the track, and the hammer impact test

# Cost model of one time step of the coupled model (one core, one BLAS thread), calibrated on this
# project's development machine (2-core x86-64 VM, NumPy/OpenBLAS, the Numba force kernel of
# solver/_kernels.py) by timing runs of ``run_simulation`` pinned to one core (``taskset -c 0``,
# OPENBLAS_NUM_THREADS=1), 2500-5000 steps each, kernel cache warm:
#
#   track                     DOFs   rail modes N   µs per step   model
#   3 slabs, 300 Hz cut-off    464        62            23          25
#   8 slabs, 1000 Hz          1251       132            40-47       60
#   20 slabs, 1000 Hz         2895       300           249         249
#   20 slabs, 2000 Hz         3935       300           218         249
#
# The step is dominated by the products of the rail modes with the fastener and wheel positions
# (n_fasteners × N, with n_fasteners ≈ N): it grows as N², not linearly with the DOFs (a model linear in
# the DOFs under-predicts a 20-slab track threefold).  Model: STEP_BASE + STEP_PER_RAIL_MODE2 × N².
# The static equilibrium evaluates the forces once per DOF (its Jacobian) and LU-factorises it
# ((2/3) DOFs³ flops at ~1e10 flop/s: 2.3 s measured for 2895 DOFs, 4.9 s for 3935).
# Re-calibrate when solver/dynamics.py changes (bench/simulation.py prints the per-step cost).
# The moving start state (dynamics.moving_equilibrium) adds two static solves from the first one: about 20
# chord steps, each a solve with the factorised track stiffness and a force evaluation (measured: +2.9 s for
# 2895 DOFs, +0.1 s for 1251), modelled on the larger case as START_STATE_PER_DOF2_S × DOFs².
START_STATE_PER_DOF2_S = 3.5e-7
STEP_BASE_S = 15e-6
STEP_PER_RAIL_MODE2_S = 2.6e-9
LU_FLOP_S = 1e-10
SETUP_BASE_S = 0.5  # modal analysis of the slab, kernel (JIT cache) load, placement
# The bare slab of a hammer test: a dense (n_m × n_m) update per step (pure NumPy, ~25 µs for 51 modes).
BARE_STEP_BASE_S = 25e-6
BARE_STEP_PER_MODE2_S = 2e-9


def _slab_modes_estimate(track: TrackSpec) -> int:
    """Slab modes kept below the cut-off, from the plate's asymptotic modal density (no modal analysis).

    ``N(ω) ≈ A ω / (4π) · sqrt(ρh / D)`` for a thin plate; free edges and shear deformation put about
    twice as many modes below a given frequency (checked on the reference slab: 17 at 300 Hz, 51 at
    1000 Hz, against 16 and 51 by this estimate), plus the three rigid modes.
    """
    s = track.slab
    D = s.youngs_modulus * s.thickness**3 / (12 * (1 - s.poisson_ratio**2))
    density = s.length * s.width / (4 * np.pi) * math.sqrt(s.density * s.thickness / D)
    return int(min(3 + 2 * density * 2 * np.pi * track.slab_cutoff_hz, 1500))


def _track_dofs(track: TrackSpec) -> dict[str, int]:
    n_rail = math.ceil(track.rail_length / track.fasteners.pitch)
    n_slab = _slab_modes_estimate(track)
    dofs = 35 + 6 * n_rail + track.n_slabs * (n_slab + 2)
    return {"degrees_of_freedom": dofs, "rail_modes": n_rail, "slab_modes": n_slab}


def _step_seconds(rail_modes: int) -> float:
    return STEP_BASE_S + STEP_PER_RAIL_MODE2_S * rail_modes**2


def estimate_simulation_cost(request: SimulationRequest) -> dict[str, float]:
    """Seconds on one core: set-up (modal analysis, irregularity, static equilibrium) + steps × per-step cost,
    times the number of plate theories run."""
    sizes = _track_dofs(request.track)
    dofs = sizes["degrees_of_freedom"]
    steps = request.steps
    per_step = _step_seconds(sizes["rail_modes"])
    setup = SETUP_BASE_S + dofs * per_step + LU_FLOP_S * (2 / 3) * dofs**3 + START_STATE_PER_DOF2_S * dofs**2
    irr = request.irregularity
    if isinstance(irr, RandomIrregularityModel):
        setup += 2e-7 * (request.track.rail_length / irr.dx) * (6 if irr.short_wave else 4)
    n_out = steps // request.record_every + 1
    n_points = len(request.observe.points) if request.observe.points else 3
    values = n_out * simulation_channel_count(request.track, n_points)
    runs = len(request.run_theories)  # each theory is a full run (same size: the slab modes are estimated alike)
    seconds = runs * (setup + steps * per_step + 2e-8 * values)  # storing the arrays (compression) included
    return {
        "seconds": float(seconds),
        "runs": float(runs),
        "steps": float(steps),
        "degrees_of_freedom": float(dofs),
        "rail_modes": float(sizes["rail_modes"]),
        "per_step_s": float(per_step),
        "setup_s": float(setup),
        "recorded_values": float(values),
    }


def estimate_impact_cost(request: ImpactTestRequest) -> dict[str, float]:
    """Seconds on one core of a hammer test: the bare slab (small dense system) or the mounted track."""
    sizes = _track_dofs(request.track)
    steps = request.steps
    if request.mounted:
        dofs = sizes["degrees_of_freedom"]
        per_step = _step_seconds(sizes["rail_modes"])
    else:
        dofs = sizes["slab_modes"]
        per_step = BARE_STEP_BASE_S + BARE_STEP_PER_MODE2_S * dofs**2
    n_out = steps // request.record_every + 1
    seconds = SETUP_BASE_S + steps * per_step + 1e-6 * n_out * len(request.response_points or [0])  # + FRF FFTs
    return {"seconds": float(seconds), "steps": float(steps), "degrees_of_freedom": float(dofs), "per_step_s": per_step}


def _plain(value: Any) -> Any:
    """NumPy scalars and arrays to JSON-ready Python values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


SPECTRUM_FREQUENCY_ARRAY = "spectrum_frequency_hz"


def spectrum_array_name(signal: str) -> str:
    """Name of the stored full amplitude spectra of ``signal``."""
    return f"{signal}_spectrum"


def _signals(
    signals: dict[str, Signal],
    arrays: Arrays,
    dt: float,
    reference: float | None = None,
    f_min: float = 1.0,
    f_max: float = 1000.0,
    prefix: str = "",
    transient: bool = False,
) -> dict[str, Any]:
    """JSON summaries of the signals (statistics, spectrum peak, one-third-octave levels per channel).

    Their data go into ``arrays`` channel-major, (n_channels, n_samples); the full spectra as
    ``<name>_spectrum``, (n_channels, n_freq), over the shared ``spectrum_frequency_hz``: amplitude spectra,
    or for ``transient`` records (hammer tests) Fourier transforms (each block names its convention).
    """
    out = {}
    for name, sig in signals.items():
        raw = np.asarray(sig.data, dtype=float)
        data = np.ascontiguousarray(raw.T)
        stored = prefix + name
        arrays[stored] = data
        spectra = signal_summary(raw, dt, sig.unit, reference=reference, f_min=f_min, f_max=f_max, transient=transient)
        arrays.setdefault(SPECTRUM_FREQUENCY_ARRAY, np.asarray(spectra.spectrum.frequency_hz, dtype=float))
        arrays[spectrum_array_name(stored)] = np.ascontiguousarray(spectra.values.T)
        out[name] = {
            "unit": sig.unit,
            "channels": list(sig.channels),
            "stats": sig.stats(),
            "array": stored,
            "shape": list(data.shape),
            **spectra.channel_summaries(list(sig.channels)),
            "spectrum_array": spectrum_array_name(stored),
        }
        if sig.unit == "m/s^2":
            out[name]["weighted"] = _weighted(raw, dt, spectra, list(sig.channels))
    return out


def _weighted(raw: np.ndarray, dt: float, spectra: Any, channels: list[str]) -> dict[str, dict[str, Any]]:
    """VLz (from the band levels already computed) and the Wk-weighted RMS of each acceleration channel."""
    x = raw if raw.ndim == 2 else raw[:, None]
    vlz = vlz_from_levels(spectra.third_octave)
    levels = np.atleast_1d(vlz.level_db)
    wk = np.atleast_1d(wk_weighted_rms(x, dt))
    missing = [float(d["nominal_hz"]) for d in vlz.dropped]
    return {
        ch: {
            "vlz_db": round(float(levels[j]), 2) if np.isfinite(levels[j]) else None,
            "vlz_missing_bands_hz": missing,
            "wk_rms": float(wk[j]),
        }
        for j, ch in enumerate(channels)
    }


def _irregularity(model: Any, length: float, semi_axis: float) -> tuple[TrackIrregularity | None, dict[str, Any]]:
    """The request's irregularity sample and its summary; ``semi_axis``: the contact patch's along the track, m."""
    if isinstance(model, RandomIrregularityModel):
        irr = random_irregularity(
            length,
            model.dx,
            class_=model.track_class,
            short_wave=model.short_wave,
            seed=model.seed,
            wavelength_range=model.wavelength_range,
            short_wave_range=model.short_wave_range,
        )
        info = {"type": "random", "class": model.track_class, "short_wave": model.short_wave, "seed": model.seed}
        info |= {"dx_m": model.dx, "samples": int(irr.x.size)}
    elif isinstance(model, ProfileIrregularityModel):
        zeros = np.zeros(len(model.x))
        irr = profile_irregularity(
            model.x,
            model.z_left,
            model.z_right,
            zeros if model.y_left is None else model.y_left,
            zeros if model.y_right is None else model.y_right,
        )
        info = {"type": "profile", "samples": int(irr.x.size)}
    else:
        return None, {"type": "none"}
    info["contact_filter"] = model.contact_filter
    if model.contact_filter == "hertz":
        irr = contact_filtered(irr, semi_axis)  # a non-uniform profile comes back on a uniform grid
        info |= {"contact_semi_axis_m": semi_axis, "samples": int(irr.x.size)}
    info |= {
        "length_m": irr.length,
        "rms_z_left_m": float(np.sqrt(np.mean(irr.z_left**2))),
        "rms_z_right_m": float(np.sqrt(np.mean(irr.z_right**2))),
        "rms_y_left_m": float(np.sqrt(np.mean(irr.y_left**2))),
        "rms_y_right_m": float(np.sqrt(np.mean(irr.y_right**2))),
    }
    return irr, info


def _fade_in_note(model: dict[str, Any]) -> str:
    """What ``simulate`` did to the irregularity before the run, from the numbers it reports."""
    fade = model["irregularity_fade_in"]
    return (
        f"before the run the profile is zeroed up to the leading wheelset's start (x = {fade['zero_before_m']:.2f} m) "
        f"and faded in over {fade['ramp_length_m']:g} m (half-cosine), so every wheel starts on a smooth track"
    )


@single_threaded_blas
def run_simulation_with_series(request: SimulationRequest, progress: Progress = _no_progress) -> tuple[dict, Arrays]:
    """Run a simulation request: the JSON result (:class:`SimulationRunResult`) and the time series.

    With ``theories`` every theory runs on the same track, car and irregularity sample; the first one's run
    is the top level (arrays ``<signal>``), each other one's is ``runs.<theory>`` (arrays
    ``<theory>.<signal>``), and with both theories ``comparison`` holds the kirchhoff − mindlin differences.
    """
    t0 = time.perf_counter()
    theories = request.run_theories
    vehicle = Vehicle(request.vehicle.to_parameters())
    points = None if request.observe.points is None else np.asarray(request.observe.points, dtype=float)
    dt_out = request.record_every * request.time_step
    arrays: Arrays = {}
    runs: dict[str, dict[str, Any]] = {}
    irr = irr_info = None
    for k, theory in enumerate(theories):
        t_run = time.perf_counter()

        def step_progress(fraction: float, message: str, k: int = k, theory: str = theory) -> None:
            label = f"{theory}: {message}" if len(theories) > 1 else message
            progress((k + fraction) / len(theories), label)

        step_progress(0.0, f"{theory} slab modal analysis")
        track = request.track.to_track(theory, request.method, request.basis)
        tm = TrackModel(track)
        if irr_info is None:
            # One irregularity sample for every theory (the placement depends on the geometry only).
            place = car_placement(track, vehicle, request.speed, request.duration, request.observe.slab)
            step_progress(0.0, "track irregularity")
            # The patch of the static wheel load (it varies as load^(1/3): ±10 % for ±30 % of force).
            semi_axis = ContactParameters(wheel_radius=vehicle.params.R0).semi_axes(vehicle.static_wheel_load)[0]
            irr, irr_info = _irregularity(request.irregularity, place.x_front_end + 1.0, semi_axis)
        t_prep = time.perf_counter() - t_run
        r = simulate(
            vehicle,
            tm,
            request.speed,
            irr,
            time_step=request.time_step,
            duration=request.duration,
            observe_slab=request.observe.slab,
            slab_points=points,
            output_interval=request.resolved_output_interval,
            progress=step_progress,
            trace_memory=False,
        )
        t = np.asarray(r.time, dtype=float)
        if "time" not in arrays:
            arrays["time"] = t
        elif t.shape != arrays["time"].shape:  # pragma: no cover - same geometry, same step: same record
            raise RuntimeError(f"the {theory} run recorded {t.size} samples, the first {arrays['time'].size}")
        prefix = "" if k == 0 else f"{theory}."
        timing = {key: float(r.timing[key]) for key in ("simulated_s", "steps", "real_time_factor")}
        timing["setup_s"] = float(r.timing["setup_s"]) + t_prep
        timing["wall_s"] = time.perf_counter() - t_run
        runs[theory] = {
            "signals": _signals(r.signals, arrays, dt_out, prefix=prefix),
            "model": _plain(
                {**r.model, "theory": theory, "speed": request.speed, "time_step": request.time_step, "vehicle_dof": 35}
            ),
            "timing": timing,
        }
    first = runs[theories[0]]
    if irr_info["type"] != "none":
        irr_info["note"] = _fade_in_note(first["model"])
    if len(theories) == 1:
        first["timing"]["wall_s"] = time.perf_counter() - t0
    else:
        first["timing"]["total_wall_s"] = time.perf_counter() - t0
    result = {
        **first,
        "time": {"array": "time", "samples": int(arrays["time"].size), "interval_s": dt_out},
        "irregularity": _plain(irr_info),
        "arrays": {name: list(a.shape) for name, a in arrays.items()},
        "units": {"time": "s", "force": "N", "displacement": "m (z positive down)", "acceleration": "m/s^2"},
        "solver_version": __version__,
    }
    if request.theories is not None:
        result["theories"] = theories
        result["runs"] = {theory: runs[theory] for theory in theories[1:]} or None
        if {"mindlin", "kirchhoff"} <= runs.keys():
            result["comparison"] = compare_runs(runs["mindlin"]["signals"], runs["kirchhoff"]["signals"])
    progress(1.0, "done")
    out = SimulationRunResult.model_validate(result).model_dump(mode="json")
    for key in ("theories", "runs", "comparison"):  # multi-theory blocks only
        if out[key] is None:
            del out[key]
    return out, arrays


def run_simulation(request: SimulationRequest, progress: Progress = _no_progress) -> dict[str, Any]:
    return run_simulation_with_series(request, progress)[0]


@single_threaded_blas
def run_impact_test_with_series(request: ImpactTestRequest, progress: Progress = _no_progress) -> tuple[dict, Arrays]:
    """Run a hammer test request: the JSON result (:class:`ImpactTestResult`) and the full series and FRFs."""
    t0 = time.perf_counter()
    progress(0.0, f"{request.theory} slab modal analysis")
    tm = TrackModel(request.track.to_track(request.theory, request.method, request.basis))
    p = request.pulse
    pulse = HalfSine(p.peak, p.duration) if p.type == "half_sine" else SampledForce(np.asarray(p.t), np.asarray(p.f))
    responses = None if request.response_points is None else np.asarray(request.response_points, dtype=float)
    r = hammer_test(
        tm,
        request.resolved_point(),
        responses,
        pulse,
        slab=request.slab,
        mounted=request.mounted,
        duration=request.duration,
        time_step=request.time_step,
        output_interval=request.record_every * request.time_step,
        progress=progress,
    )
    arrays: Arrays = {"time": np.asarray(r.time, dtype=float)}
    signals = _signals(r.signals, arrays, request.record_every * request.time_step, transient=True)
    labels = list(r.frf)
    freq = np.asarray(r.frf[labels[0]]["frequency_hz"], dtype=float)
    arrays["frf_frequency_hz"] = freq
    arrays["frf_magnitude"] = np.array([r.frf[k]["magnitude"] for k in labels], dtype=float)
    arrays["frf_phase_rad"] = np.array([r.frf[k]["phase_rad"] for k in labels], dtype=float)
    band = np.flatnonzero(freq <= request.frf_max_hz)
    step = max(1, math.ceil(band.size / 2000))
    keep = band[::step]
    frf = {
        label: {
            "frequency_hz": freq[keep].tolist(),
            "magnitude": arrays["frf_magnitude"][j, keep].tolist(),
            "phase_rad": arrays["frf_phase_rad"][j, keep].tolist(),
            "decimation": step,
            "window": r.frf[label]["window"],
            "exp_tau_s": r.frf[label]["exp_tau_s"],
            "excited_band_hz": list(r.frf[label]["excited_band_hz"]),
        }
        for j, label in enumerate(labels)
    }
    result = {
        "signals": signals,
        "time": {"array": "time", "samples": int(r.time.size), "interval_s": request.record_every * request.time_step},
        "frf": frf,
        "model": _plain({**r.model, "time_step": request.time_step, "point": list(request.resolved_point())}),
        "timing": {"simulated_s": request.duration, "steps": float(request.steps), "wall_s": time.perf_counter() - t0},
        "arrays": {name: list(a.shape) for name, a in arrays.items()},
        "units": {
            "time": "s",
            "force": "N",
            "displacement": "m (z positive down)",
            "acceleration": "m/s^2",
            "frf": "accelerance, m/s^2 per N",
            "spectrum": "Fourier transform |X(f)| of each record, signal unit × s",
        },  # fmt: skip
        "solver_version": __version__,
    }
    progress(1.0, "done")
    return ImpactTestResult.model_validate(result).model_dump(mode="json"), arrays


def run_impact_test(request: ImpactTestRequest, progress: Progress = _no_progress) -> dict[str, Any]:
    return run_impact_test_with_series(request, progress)[0]


@single_threaded_blas
def run_signal_analysis_with_series(
    request: SignalAnalysisRequest, progress: Progress = _no_progress
) -> tuple[dict, Arrays]:
    """Spectrum summary and one-third-octave levels of a measured signal (:class:`SignalAnalysisResult`)."""
    progress(0.0, "spectra and one-third-octave levels")
    dt = request.resolved_time_step
    n = request.n_samples
    t0 = 0.0 if request.time is None else float(request.time[0])
    names = list(request.channels)
    data = np.column_stack([np.asarray(request.channels[k], dtype=float) for k in names])
    arrays: Arrays = {"time": t0 + np.arange(n) * dt if request.time is None else np.asarray(request.time, float)}
    sig = Signal(request.name, request.unit, names, data)
    signals = _signals(
        {request.name: sig},
        arrays,
        dt,
        request.reference,
        request.f_min,
        request.f_max,
        transient=request.record == "transient",
    )
    result = {
        "signals": signals,
        "time": {"array": "time", "samples": n, "interval_s": dt},
        "quantity": request.quantity,
        "arrays": {name: list(a.shape) for name, a in arrays.items()},
        "units": {"time": "s", "signal": request.unit, "frequency": "Hz"},
        "solver_version": __version__,
    }
    progress(1.0, "done")
    return SignalAnalysisResult.model_validate(result).model_dump(mode="json"), arrays


def run_signal_analysis(request: SignalAnalysisRequest, progress: Progress = _no_progress) -> dict[str, Any]:
    return run_signal_analysis_with_series(request, progress)[0]


def estimate_signal_analysis_cost(request: SignalAnalysisRequest) -> dict[str, float]:
    """Seconds on one core: a few FFTs of the record plus storing the arrays (about 0.1 µs per value)."""
    values = request.n_samples * len(request.channels)
    return {"seconds": 0.01 + 1e-7 * values, "values": float(values)}


@dataclass(frozen=True)
class Scenario:
    """A kind of job: its request model, its runner and its cost estimate.

    ``series_runner``, when given, returns ``(result, arrays)``: the JSON result and the large float arrays
    that belong to it (stored separately by the service); ``runner`` then returns the JSON part only.
    """

    kind: str
    request_model: type[BaseModel]
    runner: Callable[[Any, Progress], dict[str, Any]]
    estimate: Callable[[Any], dict[str, float]]
    series_runner: Callable[[Any, Progress], tuple[dict[str, Any], Arrays]] | None = None
    result_model: type[BaseModel] | None = None  # the JSON result's model, for the API's documentation

    def run_with_series(self, request: Any, progress: Progress = _no_progress) -> tuple[dict[str, Any], Arrays]:
        if self.series_runner is not None:
            result, arrays = self.series_runner(request, progress)
        else:
            result, arrays = self.runner(request, progress), {}
        return _with_warnings(result, request), arrays


def _with_warnings(result: dict[str, Any], request: BaseModel) -> dict[str, Any]:
    """The result with the request's accepted-but-unusual inputs listed (``warnings``)."""
    result["warnings"] = input_warnings(request)
    return result


SCENARIOS: dict[str, Scenario] = {
    "modal_analysis": Scenario(
        "modal_analysis",
        ModalAnalysisRequest,
        run_modal_analysis,
        estimate_modal_cost,
        result_model=ModalAnalysisResult,
    ),
    "simulation": Scenario(
        "simulation",
        SimulationRequest,
        run_simulation,
        estimate_simulation_cost,
        run_simulation_with_series,
        result_model=SimulationRunResult,
    ),
    "impact_test": Scenario(
        "impact_test",
        ImpactTestRequest,
        run_impact_test,
        estimate_impact_cost,
        run_impact_test_with_series,
        result_model=ImpactTestResult,
    ),
    "signal_analysis": Scenario(
        "signal_analysis",
        SignalAnalysisRequest,
        run_signal_analysis,
        estimate_signal_analysis_cost,
        run_signal_analysis_with_series,
        result_model=SignalAnalysisResult,
    ),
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
    return _with_warnings(scenario.runner(model, progress), model)


def run_with_series(
    kind: str, request: dict[str, Any] | BaseModel, progress: Progress = _no_progress
) -> tuple[dict[str, Any], Arrays]:
    """As :func:`run`, plus the scenario's large arrays (empty for scenarios without any)."""
    scenario = _scenario(kind)
    model = request if isinstance(request, BaseModel) else scenario.request_model.model_validate(request)
    return scenario.run_with_series(model, progress)


def estimate_cost(kind: str, request: dict[str, Any] | BaseModel) -> dict[str, float]:
    """Cost estimate (``seconds`` and scenario-specific sizes) of a validated request."""
    scenario = _scenario(kind)
    model = request if isinstance(request, BaseModel) else scenario.request_model.model_validate(request)
    return scenario.estimate(model)
