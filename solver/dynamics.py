"""The coupled vehicle - floating slab track system in the time domain (SPEC §2-5).

One flat state vector holds every degree of freedom::

    [ vehicle (35) | rail vertical (2, N) | rail lateral (2, N) | rail torsion (2, N)
      | slab modes (n_slabs, n_m) | slab lateral rigid motion (n_slabs, 2: Y, yaw) ]

The mass matrix is diagonal (rigid bodies, mass-normalised modes), so Zhai's explicit method needs no
solve: ``A = F(X, V, t) / m``.  :meth:`CoupledSystem.forces` evaluates every force with a handful of
matrix products over all fasteners, springs and wheels at once (no per-element Python loop).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .contact import ContactParameters, creep_coefficients, hertz_force, saturate
from .irregularity import TrackIrregularity
from .track import TrackModel
from .vehicle import Vehicle

__all__ = [
    "ContactState",
    "CoupledSystem",
    "StabilityReport",
    "parked_system",
    "static_equilibrium",
    "track_static_response",
    "track_stiffness",
    "zhai_integrate",
]

SIDES = np.array([-1.0, 1.0])  # left, right


@dataclass
class ContactState:
    """Internal forces of one evaluation, kept for the outputs.

    Wheel-rail arrays are (4 wheelsets, 2 sides: left, right); pads (n_fasteners, 2 rails); springs
    (n_slabs, n_springs_per_slab).
    """

    vertical: np.ndarray = field(default_factory=lambda: np.zeros((4, 2)))  # P, N (compression +)
    lateral: np.ndarray = field(default_factory=lambda: np.zeros((4, 2)))  # Q of the rail on the wheel, N (+ right)
    approach: np.ndarray = field(default_factory=lambda: np.zeros((4, 2)))  # δZ, m
    pad_vertical: np.ndarray | None = None  # rail-pad vertical force, N (compression +)
    pad_lateral: np.ndarray | None = None
    spring_vertical: np.ndarray | None = None  # steel-spring vertical force (vehicle-induced), N


@dataclass
class StabilityReport:
    omega_max: float  # rad/s, highest circular frequency of the linearised system
    component: str
    largest_stable_step: float  # s

    def check(self, dt: float) -> None:
        if dt > self.largest_stable_step:
            raise ValueError(
                f"time_step {dt:g} s is unstable for Zhai's method: the {self.component} "
                f"(ω = {self.omega_max:.4g} rad/s) needs Δt ≤ {self.largest_stable_step:.3g} s"
            )


@dataclass
class CoupledSystem:
    """Vehicle + track + contact + excitation, ready to evaluate forces.

    ``x_front`` is the position (m, track coordinates) of the leading wheelset at ``t = 0``.
    """

    vehicle: Vehicle
    track: TrackModel
    contact: ContactParameters
    irregularity: TrackIrregularity
    speed: float
    x_front: float
    slices: dict[str, slice] = field(init=False)
    mass: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        tm, t = self.track, self.track.track
        N, ns, nm = tm.n, t.n_slabs, tm.n_slab_modes
        sizes = {"vehicle": 35, "rail_v": 2 * N, "rail_l": 2 * N, "rail_t": 2 * N, "slab": ns * nm, "slab_lat": 2 * ns}
        self.slices, start = {}, 0
        for name, n in sizes.items():
            self.slices[name] = slice(start, start + n)
            start += n
        self.n_dof = start
        self.mass = np.ones(self.n_dof)
        self.mass[self.slices["vehicle"]] = self.vehicle.mass
        lat = np.tile([tm.slab_mass, tm.slab_yaw_inertia], ns)
        self.mass[self.slices["slab_lat"]] = lat
        # Wheel contact points of the vehicle: (8, 3, 35) maps vehicle q to (ux, uy, uz) of each wheel.
        pts = self.vehicle.contact_points  # (4, 2, 3)
        self._wheel_map = np.stack(
            [self.vehicle.point_map(3 + j, pts[j, s]) for j in range(4) for s in range(2)]
        ).reshape(8 * 3, 35)
        self._dof_w = {
            name: np.array([self.vehicle.dof(f"wheelset{j + 1}", name) for j in range(4)])
            for name in ("Y", "Z", "roll", "yaw", "pitch")
        }
        # Slab mode shapes as matrices for batched products over all slabs.
        self._phi_pad = tm.phi_pads.transpose(2, 0, 1, 3).reshape(-1, nm)  # (n_fx·2·2, n_m), order (i, r, h)
        self._phi_spring = tm.phi_springs  # (n_s, n_m)
        self._zeta_omega2 = 2 * tm.damping_ratio * tm.slab_omega
        r = t.rail
        self._rail_zeta2w = 2 * r.damping_ratio * np.sqrt(tm.rail_omega2)  # (3, N)
        self._x_rel_f = tm.fastener_x_local - t.slab.length / 2  # fastener x about the slab centre
        sp = tm.spring_points - [t.slab.length / 2, t.slab.width / 2]
        self._spring_rel = sp
        self.G = self.contact.hertz_constant
        self.wheel_offsets = self.vehicle.wheelset_offsets - self.vehicle.wheelset_offsets[0]

    # ------------------------------------------------------------------ geometry in time
    def wheelset_x(self, t: float) -> np.ndarray:
        """Track position of each wheelset (4,), m."""
        return self.x_front + self.speed * t + self.wheel_offsets

    # ------------------------------------------------------------------ forces
    def forces(self, X: np.ndarray, V: np.ndarray, t: float, state: ContactState | None = None) -> np.ndarray:
        """Generalised forces (n_dof,) at state (X, V) and time t; fills ``state`` if given."""
        tm, trk = self.track, self.track.track
        N, ns, nm = tm.n, trk.n_slabs, tm.n_slab_modes
        S = self.slices
        F = np.zeros(self.n_dof)
        r, fp, sp = trk.rail, trk.fasteners, trk.springs

        # Rail modal coordinates: rows (v, l, t) × (left, right) for displacement then velocity.
        q = np.concatenate([X[S["rail_v"]], X[S["rail_l"]], X[S["rail_t"]]]).reshape(6, N)
        qd = np.concatenate([V[S["rail_v"]], V[S["rail_l"]], V[S["rail_t"]]]).reshape(6, N)
        scale = np.repeat(tm.rail_scale, 2)[:, None]  # (6, 1)
        at_f = tm.fastener_sine @ np.vstack([q, qd]).T * np.tile(scale[:, 0], 2)  # (n_f, 12)
        z_r, y_r, th_r = at_f[:, 0:2], at_f[:, 2:4], at_f[:, 4:6]
        dz_r, dy_r, dth_r = at_f[:, 6:8], at_f[:, 8:10], at_f[:, 10:12]

        T = X[S["slab"]].reshape(ns, nm)
        Td = V[S["slab"]].reshape(ns, nm)
        nsf = tm.n_slab_fasteners  # the rest stand on the rigid approaches: no slab motion under them
        w_pad = np.zeros((tm.n_fasteners, 2, 2))
        wd_pad = np.zeros((tm.n_fasteners, 2, 2))
        w_pad[:nsf] = (T @ self._phi_pad.T).reshape(-1, 2, 2)  # (n_f, rail, half)
        wd_pad[:nsf] = (Td @ self._phi_pad.T).reshape(-1, 2, 2)
        lat = X[S["slab_lat"]].reshape(ns, 2)
        latd = V[S["slab_lat"]].reshape(ns, 2)
        k_of_f = tm.fastener_slab
        y_s = np.zeros(tm.n_fasteners)
        yd_s = np.zeros(tm.n_fasteners)
        y_s[:nsf] = lat[k_of_f, 0] + lat[k_of_f, 1] * self._x_rel_f  # slab lateral under each fastener
        yd_s[:nsf] = latd[k_of_f, 0] + latd[k_of_f, 1] * self._x_rel_f

        # Pads: two vertical halves at ±b_p under the rail foot, lateral spring at the foot (depth a_p).
        half = SIDES[None, None, :] * r.half_foot_width
        stretch = z_r[:, :, None] + th_r[:, :, None] * half - w_pad
        rate = dz_r[:, :, None] + dth_r[:, :, None] * half - wd_pad
        P_half = 0.5 * (fp.vertical_stiffness * stretch + fp.vertical_damping * rate)  # (n_f, 2, 2)
        P_lat = fp.lateral_stiffness * (y_r - r.centre_to_foot * th_r - y_s[:, None]) + fp.lateral_damping * (
            dy_r - r.centre_to_foot * dth_r - yd_s[:, None]
        )  # (n_f, 2)
        # Point forces on the rails at the fasteners: vertical, lateral, torque (n_f, 2) each.
        g_f = np.hstack([-P_half.sum(axis=2), -P_lat, -(P_half * half).sum(axis=2) + r.centre_to_foot * P_lat])

        # Slab: pad reactions and springs.
        F_slab = P_half[:nsf].reshape(ns, -1) @ self._phi_pad
        w_s, wd_s = T @ self._phi_spring.T, Td @ self._phi_spring.T  # (ns, n_s)
        F_spring = sp.vertical_stiffness * w_s + sp.vertical_damping * wd_s
        F_slab -= F_spring @ self._phi_spring
        F_slab -= tm.slab_omega**2 * T + self._zeta_omega2 * Td
        F[S["slab"]] = F_slab.ravel()
        rx, ry = self._spring_rel[:, 0], self._spring_rel[:, 1]
        kh, ch = sp.horizontal_stiffness, sp.horizontal_damping
        n_sp = len(rx)
        F_lat = np.empty((ns, 2))
        F_lat[:, 0] = (
            P_lat[:nsf].sum(axis=1).reshape(ns, -1).sum(axis=1)
            - n_sp * (kh * lat[:, 0] + ch * latd[:, 0])
            - rx.sum() * (kh * lat[:, 1] + ch * latd[:, 1])
        )
        F_lat[:, 1] = (
            (P_lat[:nsf].sum(axis=1) * self._x_rel_f).reshape(ns, -1).sum(axis=1)
            - rx.sum() * (kh * lat[:, 0] + ch * latd[:, 0])
            - (rx @ rx + ry @ ry) * (kh * lat[:, 1] + ch * latd[:, 1])
        )
        F[S["slab_lat"]] = F_lat.ravel()

        # Wheels: rail head under each wheel (4 wheelsets × 2 rails).
        xw = self.wheelset_x(t)
        s_w = np.sin(np.outer(xw, tm.wavenumber))
        s_w[(xw < 0) | (xw > trk.rail_length)] = 0.0
        at_w = s_w @ np.vstack([q, qd]).T * np.tile(scale[:, 0], 2)  # (4, 12)
        h_r = r.centre_to_head
        z_head, y_head = at_w[:, 0:2], at_w[:, 2:4] + h_r * at_w[:, 4:6]
        dy_head = at_w[:, 8:10] + h_r * at_w[:, 10:12]
        irr = self.irregularity.at(xw)
        slope = self.irregularity.slope_at(xw)
        z_irr = np.column_stack([irr.z_left, irr.z_right])
        y_irr = np.column_stack([irr.y_left, irr.y_right])
        dy_irr = self.speed * np.column_stack([slope.y_left, slope.y_right])

        qv, qvd = X[S["vehicle"]], V[S["vehicle"]]
        u = (self._wheel_map @ qv).reshape(4, 2, 3)
        ud = (self._wheel_map @ qvd).reshape(4, 2, 3)
        c = self.contact
        Yw = qv[self._dof_w["Y"]][:, None]
        dy = Yw - (y_head + y_irr)  # Δy_s, (4, 2)
        dz = u[:, :, 2] - (z_head + z_irr) + SIDES * c.conicity * dy
        P = hertz_force(dz, self.G)
        # Creepages (SPEC §4): longitudinal, lateral, spin.
        v = self.speed
        R0 = c.wheel_radius
        a0 = self.vehicle.params.a0
        yaw, yawd = qv[self._dof_w["yaw"]][:, None], qvd[self._dof_w["yaw"]][:, None]
        pitchd = qvd[self._dof_w["pitch"]][:, None]
        xi_x = (-SIDES * c.conicity * dy + R0 * pitchd / v) - SIDES * a0 * yawd / v
        rail_rate = dy_head + dy_irr if c.creep_rail_velocity else dy_irr
        xi_y = (ud[:, :, 1] - rail_rate) / v - yaw
        xi_sp = yawd / v - SIDES * c.contact_angle / R0
        N = P / np.cos(c.contact_angle)
        f11, f22, f23, f33 = creep_coefficients(N, c)
        Fx, Fy, Mz = saturate(-f11 * xi_x, -f22 * xi_y - f23 * xi_sp, f23 * xi_y - f33 * xi_sp, N, c.friction)
        flange = np.where(SIDES * dy > c.flange_clearance, -c.flange_stiffness * (dy - SIDES * c.flange_clearance), 0.0)
        Q = Fy - SIDES * P * np.tan(c.contact_angle) + flange  # lateral force of the rail on the wheel
        f_wheel = np.stack([Fx, Q, -P], axis=2)  # (4, 2, 3) on the wheels, track axes
        F_v = -self.vehicle.K @ qv - self.vehicle.C @ qvd + self.vehicle.gravity + self._wheel_map.T @ f_wheel.ravel()
        F_v[self._dof_w["yaw"]] += Mz.sum(axis=1)
        F[S["vehicle"]] = F_v

        # Reactions on the rails at the wheels: vertical +P (down), lateral −Q, torque −Q h_r.
        g_w = np.hstack([P, -Q, -Q * h_r])  # (4, 6)
        G_rail = tm.fastener_sine.T @ g_f + s_w.T @ g_w  # (N, 6): columns (v L, v R, l L, l R, t L, t R)
        modal = G_rail.T * scale - tm.rail_omega2.repeat(2, axis=0) * q - self._rail_zeta2w.repeat(2, axis=0) * qd
        F[S["rail_v"]] = modal[0:2].ravel()
        F[S["rail_l"]] = modal[2:4].ravel()
        F[S["rail_t"]] = modal[4:6].ravel()
        if state is not None:
            state.vertical, state.lateral, state.approach = P, Q, dz
            state.pad_vertical, state.pad_lateral, state.spring_vertical = P_half.sum(axis=2), P_lat, F_spring
        return F

    # ------------------------------------------------------------------ linearisation
    def jacobian(self, X: np.ndarray, t: float = 0.0) -> np.ndarray:
        """``−∂F/∂X`` at (X, V = 0) by forward differences (the stiffness of the linearised system)."""
        V = np.zeros_like(X)
        J = np.empty((self.n_dof, self.n_dof))
        h = np.full_like(X, 1e-9)  # m or modal units: far below the Hertz approach (~1e-4 m)
        f0 = self.forces(X, V, t)
        for j in range(self.n_dof):
            e = np.zeros_like(X)
            e[j] = h[j]
            J[:, j] = -(self.forces(X + e, V, t) - f0) / h[j]
        return J


def static_equilibrium(system: CoupledSystem, t: float = 0.0, tol: float = 1e-9, max_iter: int = 60) -> np.ndarray:
    """State X with ``F(X, 0, t) = 0``: the whole system at rest under gravity (Newton, FD Jacobian)."""
    X = np.zeros(system.n_dof)
    veh = system.vehicle
    S = system.slices
    # Start from the car on a rigid track, wheels pressed by the static wheel load and resting on the
    # irregularity under them (so that every wheel starts in contact: the Jacobian is then regular).
    X[S["vehicle"]] = veh.static_deflection() + system.G * veh.static_wheel_load ** (2 / 3) * veh.vertical_unit()
    irr = system.irregularity.at(system.wheelset_x(t))
    for j in range(4):
        X[veh.dof(f"wheelset{j + 1}", "Z")] += 0.5 * (irr.z_left[j] + irr.z_right[j])
        X[veh.dof(f"wheelset{j + 1}", "roll")] += (irr.z_right[j] - irr.z_left[j]) / (2 * veh.params.a0)
    scale = np.abs(system.vehicle.gravity).max()
    J = system.jacobian(X, t)
    # DOFs without static stiffness (the wheelsets' spin perturbation, held only by creep, a velocity
    # effect) stay at zero; their small creep torque is balanced within the first steps of a run.
    active = np.abs(np.diag(J)) > 0
    # Chord iterations (one factorised Jacobian): the only nonlinearity is the contact, mild near the
    # Hertz deflection of the start guess; refresh the Jacobian if convergence stalls.
    lu = scipy.linalg.lu_factor(J[np.ix_(active, active)])
    previous = np.inf
    for _ in range(max_iter):
        F = system.forces(X, np.zeros_like(X), t)
        residual = np.abs(F[active]).max()
        if residual < tol * scale:
            return X
        if residual > 0.5 * previous:
            lu = scipy.linalg.lu_factor(system.jacobian(X, t)[np.ix_(active, active)])
        previous = residual
        X[active] += scipy.linalg.lu_solve(lu, F[active])
    raise RuntimeError(f"static equilibrium did not converge: residual {np.abs(F).max():.3g} N")


def zhai_integrate(
    system: CoupledSystem,
    X0: np.ndarray,
    dt: float,
    n_steps: int,
    record: Callable[[int, np.ndarray, np.ndarray, np.ndarray, ContactState], None],
    record_every: int = 1,
    progress: Callable[[float, str], None] | None = None,
    progress_every: int = 500,
    psi: float = 0.5,
    phi: float = 0.5,
) -> tuple[np.ndarray, np.ndarray]:
    """Zhai's explicit two-step method (SPEC §5); first step with ψ = φ = 0.

    ``record(k, X, V, A, contact)`` is called every ``record_every`` steps (k = step index, 0 = start).
    Returns the final (X, V).
    """
    m = system.mass
    X, V = X0.copy(), np.zeros_like(X0)
    state = ContactState()
    A = system.forces(X, V, 0.0, state) / m
    A_prev = A
    record(0, X, V, A, state)
    for k in range(1, n_steps + 1):
        p, f = (0.0, 0.0) if k == 1 else (psi, phi)
        X = X + V * dt + (0.5 + p) * A * dt**2 - p * A_prev * dt**2
        V = V + (1 + f) * A * dt - f * A_prev * dt
        A_prev = A
        A = system.forces(X, V, k * dt, state) / m
        if k % record_every == 0:
            record(k, X, V, A, state)
        if progress is not None and k % progress_every == 0:
            progress(k / n_steps, f"step {k} of {n_steps}")
    return X, V


def track_stiffness(system: CoupledSystem) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness matrix of the track DOFs (the car parked off the rails) and their indices.

    The track is linear, so unit steps of the force function give its exact columns.
    """
    S = system.slices
    tr = np.arange(S["rail_v"].start, system.n_dof)
    X = np.zeros(system.n_dof)
    V = np.zeros_like(X)
    f0 = system.forces(X, V, 0.0)
    K = np.empty((len(tr), len(tr)))
    for col, j in enumerate(tr):
        X[j] = 1.0
        K[:, col] = -(system.forces(X, V, 0.0) - f0)[tr]
        X[j] = 0.0
    return K, tr


def parked_system(track: TrackModel, contact: ContactParameters | None = None) -> CoupledSystem:
    """The track with the default car parked off the rails (x < 0): the track alone, as a CoupledSystem."""
    from .vehicle import Vehicle

    return CoupledSystem(Vehicle(), track, contact or ContactParameters(), TrackIrregularity.none(), 1.0, -100.0)


def track_static_response(track: TrackModel, loads: list[tuple[int, float, float]]) -> tuple[np.ndarray, ContactState]:
    """Static response of the track alone to vertical point loads ``(rail 0 left / 1 right, x m, F N down)``.

    Uses the same force function as the dynamics, so it checks the assembled track model against an
    independent static solution.  Returns the state vector and the internal forces.
    """
    system = parked_system(track)
    K, tr = track_stiffness(system)
    S, N = system.slices, track.n
    rhs = np.zeros(system.n_dof)
    for rail, x, F in loads:
        start = S["rail_v"].start + rail * N
        rhs[start : start + N] += F * track.rail_scale[0] * track.rail_sine([x])[0]
    X = np.zeros(system.n_dof)
    X[tr] = np.linalg.solve(K, rhs[tr])
    state = ContactState()
    system.forces(X, np.zeros_like(X), 0.0, state)
    return X, state
