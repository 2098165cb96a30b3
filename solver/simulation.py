"""A car running over the floating slab track: set-up, run, and the output signals (SPEC §7).

``simulate`` places the car on the rails with its rear wheelset at the start of the second slab (the
first and last slabs keep the car clear of the rails' pinned ends), solves the static equilibrium of
the whole system under gravity, and integrates with Zhai's method, streaming the selected signals into
preallocated arrays every ``output_interval``.
"""

from __future__ import annotations

import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .contact import ContactParameters
from .dynamics import ContactState, CoupledSystem, StabilityReport, static_equilibrium, zhai_integrate
from .irregularity import TrackIrregularity, fade_in_window, profile_irregularity
from .track import FloatingSlabTrack, TrackModel
from .vehicle import Vehicle

__all__ = ["Signal", "SimulationResult", "simulate", "stability_estimate"]

WHEELS = [f"w{j}{side}" for j in range(1, 5) for side in ("L", "R")]


@dataclass
class Signal:
    """A recorded time history: ``data`` has shape (n_samples, n_channels)."""

    name: str
    unit: str
    channels: list[str]
    data: np.ndarray

    def stats(self) -> dict[str, dict[str, float]]:
        d = self.data
        return {
            ch: {
                "max": float(d[:, i].max()),
                "min": float(d[:, i].min()),
                "mean": float(d[:, i].mean()),
                "rms": float(np.sqrt(np.mean(d[:, i] ** 2))),
                "abs_max": float(np.abs(d[:, i]).max()),
            }
            for i, ch in enumerate(self.channels)
        }


@dataclass
class SimulationResult:
    time: np.ndarray  # s
    signals: dict[str, Signal]
    model: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)


def stability_estimate(system: CoupledSystem, static_wheel_load: float) -> StabilityReport:
    """Highest frequency of the components (rails with their pads, slab modes, wheel on rail), rad/s.

    The wheel-rail contact mode is a Hertz spring (tangent stiffness at the static load) between the
    wheel and the rail's effective point mass at the modal truncation, ``1 / Σ_k Z_k(x)²``.
    """
    tm = system.track
    comps = dict(tm.highest_frequencies)
    k_h = 1.5 * np.cbrt(static_wheel_load) / system.G
    m_rail = tm.track.rail.mass_per_length * tm.track.rail_length / tm.n  # 1/ΣZ² ≈ m L / N (sin² averages ½·2)
    comps["wheel-rail contact"] = float(np.sqrt(k_h * (1 / m_rail + 1 / system.vehicle.params.Mw)))
    name = max(comps, key=comps.get)
    w = comps[name]
    # Zhai's method (ψ = φ = ½) is stable for ω Δt < 2 without damping; keep a margin for damping.
    return StabilityReport(omega_max=w, component=name, largest_stable_step=1.8 / w)


def simulate(
    vehicle: Vehicle,
    track: FloatingSlabTrack | TrackModel,
    speed: float,
    irregularity: TrackIrregularity | None = None,
    time_step: float = 1e-4,
    duration: float | None = None,
    observe_slab: int | None = None,
    slab_points: np.ndarray | None = None,
    rail_points: np.ndarray | None = None,
    output_interval: float = 2e-4,
    contact: ContactParameters | None = None,
    progress: Callable[[float, str], None] | None = None,
    fade_in_length: float = 5.0,
) -> SimulationResult:
    """Run the coupled vehicle - track simulation.

    Parameters
    ----------
    observe_slab : 1-based slab whose springs, fasteners and points are recorded (default: the middle one)
    slab_points : (n, 2) points (x, y) in the observed slab's coordinates, m
    rail_points : (n,) x positions on the rails, m in track coordinates (default: the observed slab's middle)
    duration : simulated time, s (default: until the rear wheelset has left the observed slab by 1 m)
    fade_in_length : the irregularity ramps in (half-cosine) over this length ahead of the rear wheelset
    """
    t_wall = time.perf_counter()
    tracemalloc.start()
    if speed <= 0:
        raise ValueError(f"speed must be positive, got {speed}")
    tm = track if isinstance(track, TrackModel) else TrackModel(track)
    trk = tm.track
    contact = contact or ContactParameters(wheel_radius=vehicle.params.R0)
    n_s = trk.n_slabs
    observe_slab = observe_slab or (n_s + 1) // 2
    if not 1 <= observe_slab <= n_s:
        raise ValueError(f"observe_slab must be between 1 and {n_s}, got {observe_slab}")
    k_obs = observe_slab - 1
    L, W = trk.slab.length, trk.slab.width
    y_rails = trk.rail_y_on_slab
    if slab_points is None:
        slab_points = np.array([[L / 2, y_rails[0]], [L / 2, W / 2], [trk.fastener_x_on_slab[0], y_rails[0]]])
    slab_points = np.asarray(slab_points, dtype=float).reshape(-1, 2)
    out = (slab_points[:, 0] < 0) | (slab_points[:, 0] > L) | (slab_points[:, 1] < 0) | (slab_points[:, 1] > W)
    if out.any():
        raise ValueError(f"slab point {slab_points[np.argmax(out)].tolist()} lies outside the slab {L} × {W} m")
    x0_obs = trk.slab_starts[k_obs]
    rail_points = np.atleast_1d(x0_obs + L / 2 if rail_points is None else np.asarray(rail_points, dtype=float))

    # Placement: rear wheelset at the start of slab 2 (of slab 1 for a single slab).
    span = vehicle.wheelset_offsets[0] - vehicle.wheelset_offsets[-1]
    x_rear = trk.slab_starts[1 if n_s > 1 else 0]
    x_front = x_rear + span
    if duration is None:
        duration = max(0.0, x0_obs + L + 1.0 - x_rear) / speed
    x_front_end = x_front + speed * duration
    if x_front > trk.rail_length or x_front_end > trk.rail_length:
        raise ValueError(
            f"the car does not fit on the track: its leading wheelset would reach x = {x_front_end:.2f} m "
            f"but the rails end at {trk.rail_length:.2f} m; add slabs or shorten the duration"
        )
    irr = _windowed(irregularity, x_rear, fade_in_length, x_front_end + 1.0)
    system = CoupledSystem(vehicle, tm, contact, irr, speed, x_front)
    stability = stability_estimate(system, vehicle.static_wheel_load)
    stability.check(time_step)

    if progress:
        progress(0.0, "static equilibrium")
    X0 = static_equilibrium(system)
    n_steps = int(round(duration / time_step))
    every = max(1, int(round(output_interval / time_step)))
    n_out = n_steps // every + 1
    recorder = _Recorder(system, k_obs, slab_points, rail_points, n_out)
    t_setup = time.perf_counter() - t_wall
    zhai_integrate(system, X0, time_step, n_steps, recorder, record_every=every, progress=progress)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    wall = time.perf_counter() - t_wall
    signals = recorder.signals()
    return SimulationResult(
        time=np.arange(n_out) * every * time_step,
        signals=signals,
        model={
            "degrees_of_freedom": system.n_dof,
            "vehicle_dof": 35,
            "rail_modes_per_direction": tm.n,
            "slab_modes_kept": int(tm.n_slab_modes),
            "slab_mode_cutoff_hz": trk.slab_cutoff_hz,
            "theory": trk.theory,
            "method": trk.method,
            "stable_time_step": stability.largest_stable_step,
            "limiting_component": stability.component,
            "static_wheel_load": vehicle.static_wheel_load,
            "x_front_start": x_front,
            "observe_slab": observe_slab,
        },
        timing={
            "simulated_s": duration,
            "wall_s": wall,
            "setup_s": t_setup,
            "steps": n_steps,
            "real_time_factor": duration / max(wall - t_setup, 1e-9),
            "peak_python_memory_mb": peak / 2**20,
        },
    )


def _windowed(irr: TrackIrregularity | None, x_start: float, ramp: float, x_end: float) -> TrackIrregularity:
    if irr is None:
        return TrackIrregularity.none()
    x = irr.x
    w = fade_in_window(x - x_start, 0.0, ramp) * (x >= x_start)
    return profile_irregularity(x, irr.z_left * w, irr.z_right * w, irr.y_left * w, irr.y_right * w)


class _Recorder:
    """Streams the output signals into preallocated arrays (called by the integrator)."""

    def __init__(
        self, system: CoupledSystem, k_obs: int, slab_points: np.ndarray, rail_points: np.ndarray, n_out: int
    ) -> None:
        self.s, self.k = system, k_obs
        tm = system.track
        nm = tm.n_slab_modes
        self.phi_obs = tm.modes.shapes_at(slab_points, tm.slab_modes)  # (n_p, n_m)
        self.rail_sine = tm.rail_sine(rail_points) * tm.rail_scale[0]  # (n_r, N)
        self.slab_slice = slice(
            system.slices["slab"].start + k_obs * nm, system.slices["slab"].start + (k_obs + 1) * nm
        )
        nf = len(tm.track.fastener_x_on_slab)
        self.f_rows = slice(k_obs * nf, (k_obs + 1) * nf)
        ns = len(tm.spring_points)
        n_p, n_r = len(slab_points), len(rail_points)
        self.p0 = system.vehicle.static_wheel_load
        rails = [f"{side}@{x:.3f}m" for x in rail_points for side in ("L", "R")]
        self.spec = {
            "wheel_rail_vertical_force": ("N", WHEELS),
            "wheel_rail_lateral_force": ("N", WHEELS),
            "rail_displacement": ("m", rails),
            "rail_acceleration": ("m/s^2", rails),
            "fastener_force": ("N", [f"{side}{i + 1}" for side in ("L", "R") for i in range(nf)]),
            "spring_force": ("N", [f"s{i + 1}" for i in range(ns)]),
            "slab_displacement": ("m", [f"p{i + 1}({x:.3f},{y:.3f})" for i, (x, y) in enumerate(slab_points)]),
            "slab_acceleration": ("m/s^2", [f"p{i + 1}({x:.3f},{y:.3f})" for i, (x, y) in enumerate(slab_points)]),
            "foundation_force_total": ("N", ["total"]),
            "car_body_acceleration": ("m/s^2", ["vertical", "lateral"]),
            "wheel_unloading_ratio": ("-", WHEELS),
            "derailment_quotient": ("-", WHEELS),
        }
        self.data = {name: np.zeros((n_out, len(ch))) for name, (_, ch) in self.spec.items()}
        self.i = 0
        self.n_r, self.n_p = n_r, n_p
        veh = system.vehicle
        self.car = (veh.dof("carbody", "Z"), veh.dof("carbody", "Y"))

    def __call__(self, k: int, X: np.ndarray, V: np.ndarray, A: np.ndarray, st: ContactState) -> None:
        s, d, i = self.s, self.data, self.i
        S = s.slices
        P, Q = st.vertical.ravel(), st.lateral.ravel()
        d["wheel_rail_vertical_force"][i] = P
        d["wheel_rail_lateral_force"][i] = Q
        qv = X[S["rail_v"]].reshape(2, -1)
        av = A[S["rail_v"]].reshape(2, -1)
        d["rail_displacement"][i] = (self.rail_sine @ qv.T).ravel()
        d["rail_acceleration"][i] = (self.rail_sine @ av.T).ravel()
        d["fastener_force"][i] = st.pad_vertical[self.f_rows].T.ravel()
        d["spring_force"][i] = st.spring_vertical[self.k]
        d["slab_displacement"][i] = self.phi_obs @ X[self.slab_slice]
        d["slab_acceleration"][i] = self.phi_obs @ A[self.slab_slice]
        d["foundation_force_total"][i] = st.spring_vertical.sum()
        d["car_body_acceleration"][i] = A[list(self.car)]
        d["wheel_unloading_ratio"][i] = (self.p0 - P) / self.p0
        d["derailment_quotient"][i] = np.abs(Q) / np.maximum(P, 1.0)
        self.i += 1

    def signals(self) -> dict[str, Signal]:
        return {name: Signal(name, unit, ch, self.data[name][: self.i]) for name, (unit, ch) in self.spec.items()}
