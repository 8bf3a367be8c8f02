"""One Newmark step of the coupled train–track–bridge system (MODEL.md §7).

Equations, relative coordinates, z positive downward:
    M_b a_b + C_b v_b + K_b u_b = N(x)^T F - M_b iota a_g          (track–bridge)
    M_v a_v + C_v v_v + K_v u_v = g_v - B^T F - M_v iota a_g         (train)
    F = contact(Zw - N(x) u_b - r(x))                                (axle forces, N)
N(x) holds the Hermite shape functions of the rail element under each wheel (zero off the bridge),
B picks the wheelset DOFs, g_v is the vehicles' weight.

The effective matrices K + a0 M + a1 C are constant: factored once (banded Cholesky for the
track–bridge, a dense inverse for the block-diagonal train). Per step the contact forces are the
only coupling, so the step condenses onto them: with predictors u_b0 = Kb^-1 R_b, u_v0 = Kv^-1 R_v,
    u_b = u_b0 + Kb^-1 N^T F,   u_v = u_v0 - Kv^-1 B^T F,
    F = f(delta0 - D F),  delta0 = B u_v0 - N u_b0 - r,  D = B Kv^-1 B^T + N Kb^-1 N^T + L,
a small dense Newton problem per step; L is the rail's own bending inside the element under each
wheel (``TrackBridge.local_flexibility``). N Kb^-1 N^T needs Kb^-1 only at rail DOFs: those columns
are cached (:class:`RailCompliance`). The train is integrated about its static state (see State).

The stepper knows nothing of outputs: it owns the state and stops with a SimulationError that names
the step and time; a driver records. ``step`` is the numpy reference of the step: runs go through
the compiled loop (ttbsim.integrate.kernel, driven by ttbsim.integrate.compiled), which takes its
matrices, factor and caches from this class and integrates the same equations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ttbsim.constants import GRAVITY_M_S2
from ttbsim.contact.hertz import AxleContact
from ttbsim.errors import SimulationError
from ttbsim.excitation.irregularity import Profile
from ttbsim.integrate.banded import BandedCholesky
from ttbsim.model.track_bridge import RAIL, TrackBridge, dof
from ttbsim.model.vehicle import Train


CHUNK_STEPS = 1024  # steps per call of the compiled loop (ttbsim.integrate.compiled)


def state_not_finite(step: int, t: float) -> SimulationError:
    return SimulationError(f"the state is not finite at step {step} (t = {t:.4f} s); "
                           "reduce simulation.time_step_s or check the parameters")


def force_not_finite(step: int, t: float) -> SimulationError:
    return SimulationError(f"the contact forces are not finite at step {step} (t = {t:.4f} s); "
                           "reduce simulation.time_step_s")


def not_converged(step: int, t: float, max_iterations: int) -> SimulationError:
    return SimulationError(
        f"the wheel–rail contact did not converge in {max_iterations} Newton iterations at step "
        f"{step} (t = {t:.4f} s); raise contact.max_iterations or reduce simulation.time_step_s")


def _columns(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """a @ x one column at a time: a batch column gets the very arithmetic of a single run
    (a matrix-matrix product would sum in another order and break bitwise equality)."""
    if x.shape[1] == 1:
        return (a @ x[:, 0])[:, None]
    return np.stack([a @ x[:, j] for j in range(x.shape[1])], axis=1)


@dataclass(frozen=True)
class NewmarkCoefficients:
    """Newmark integration constants (Bathe, Finite Element Procedures, Table 9.3)."""

    dt: float
    gamma: float
    beta: float

    @property
    def a0(self) -> float:
        return 1.0 / (self.beta * self.dt**2)

    @property
    def a1(self) -> float:
        return self.gamma / (self.beta * self.dt)

    @property
    def a2(self) -> float:
        return 1.0 / (self.beta * self.dt)

    @property
    def a3(self) -> float:
        return 1.0 / (2.0 * self.beta) - 1.0

    @property
    def a4(self) -> float:
        return self.gamma / self.beta - 1.0

    @property
    def a5(self) -> float:
        return 0.5 * self.dt * (self.gamma / self.beta - 2.0)


class RailCompliance:
    """Columns of Kb_eff^-1 at the rail DOFs, restricted to rail rows, computed on demand.

    When all of them fit in ``memory_bytes`` they are computed at once (the closed loop, modest
    conventional models); otherwise they are kept for the rail DOFs in use, least recently used
    evicted, so a long conventional bridge holds only the train's stretch.
    """

    def __init__(self, solver: BandedCholesky, rail_dofs: np.ndarray, capacity: int,
                 memory_bytes: float = 512e6) -> None:
        self.solver = solver
        self.rail_dofs = rail_dofs
        n_rail = len(rail_dofs)
        full = n_rail * n_rail * 8 <= memory_bytes
        self.capacity = n_rail if full else min(n_rail, capacity)
        self.columns = np.zeros((n_rail, self.capacity))
        self.slot_of = np.full(n_rail, -1, dtype=np.int64)
        self.owner = np.full(self.capacity, -1, dtype=np.int64)
        self.last_used = np.full(self.capacity, -1, dtype=np.int64)
        self.computed = 0
        if full:
            self._fill(np.arange(n_rail), np.arange(n_rail))

    def _fill(self, positions: np.ndarray, slots: np.ndarray) -> None:
        n = self.solver.n
        for start in range(0, len(positions), 256):
            pos, sl = positions[start:start + 256], slots[start:start + 256]
            rhs = np.zeros((n, len(pos)))
            rhs[self.rail_dofs[pos], np.arange(len(pos))] = 1.0
            self.columns[:, sl] = self.solver.solve(rhs)[self.rail_dofs]
            self.slot_of[pos] = sl
            self.owner[sl] = pos
        self.computed += len(positions)

    def ensure(self, positions: np.ndarray, step: int) -> np.ndarray:
        """Make the columns of rail positions ``positions`` (any shape) present; their slots."""
        slots = self.slot_of[positions]
        if np.any(slots < 0):
            self._make_room(positions, step)
            slots = self.slot_of[positions]
        self.last_used[slots] = step
        return slots

    def block(self, positions: np.ndarray, step: int) -> np.ndarray:
        """G[p_ja, p_kb] for rail positions ``positions`` (m, 4): shape (m, 4, m, 4)."""
        slots = self.ensure(positions, step)
        return self.columns[positions[:, :, None, None], slots[None, None, :, :]]

    def _make_room(self, positions: np.ndarray, step: int) -> None:
        missing = np.unique(positions[self.slot_of[positions] < 0])
        in_use = set(self.slot_of[positions][self.slot_of[positions] >= 0].tolist())
        order = np.argsort(self.last_used, kind="stable")
        free = [s for s in order.tolist() if s not in in_use][: len(missing)]
        if len(free) < len(missing):  # pragma: no cover - capacity is sized from the train
            raise SimulationError("rail compliance cache is smaller than the rail DOFs under the train")
        free = np.array(free, dtype=np.int64)
        evicted = self.owner[free]
        self.slot_of[evicted[evicted >= 0]] = -1
        self._fill(missing, free)


@dataclass
class State:
    """Displacements, velocities, accelerations (track–bridge b, train v) and axle forces, (n, B) each.

    The train's displacements ``u_v`` are measured from its static state (``CoupledStepper.u_vs``).
    """

    u_b: np.ndarray
    v_b: np.ndarray
    a_b: np.ndarray
    u_v: np.ndarray
    v_v: np.ndarray
    a_v: np.ndarray
    force_n: np.ndarray


class CoupledStepper:
    """Newmark stepper of the coupled system; ``contact=None`` is the moving-force train.

    The state holds B columns, one per job of a batch: jobs that share train, speed, track and time
    step see the same contact positions, so they share every matrix and the condensed flexibility D;
    only the ground motion (``ground_m_s2`` of shape (n_steps + 1, B)) and so the contact forces differ.
    Each column is integrated exactly as it would be alone (a batch of one is a single run).
    """

    def __init__(self, tb: TrackBridge, train: Train, contact: AxleContact | None, profile: Profile,
                 ground_m_s2: np.ndarray, speed_m_s: float, coeffs: NewmarkCoefficients,
                 tolerance_n: float = 1e-3, max_iterations: int = 50,
                 compliance_memory_bytes: float = 512e6) -> None:
        self.tb, self.train, self.contact, self.profile = tb, train, contact, profile
        ground = np.asarray(ground_m_s2, dtype=float)
        self.ground = ground[:, None] if ground.ndim == 1 else ground  # (n_steps + 1, B): one column a job
        self.speed = speed_m_s
        self.c = coeffs
        self.sprung = contact is not None
        self.tolerance_n, self.max_iterations = tolerance_n, max_iterations
        c = coeffs
        keff_b = (tb.stiffness + c.a0 * tb.mass + c.a1 * tb.damping).tocsr()
        self.solver_b = BandedCholesky(keff_b)
        self.mc_b = sp.hstack([tb.mass, tb.damping]).tocsr()
        self.m_iota_b = tb.mass @ tb.iota
        self.element_dofs = tb.rail_element_dofs()
        stations = tb.layout.rail_element_stations()
        self.element_rail_pos = np.stack(
            [2 * stations[:, 0], 2 * stations[:, 0] + 1, 2 * stations[:, 1], 2 * stations[:, 1] + 1], axis=1)
        rail_dofs = np.stack([dof(np.arange(tb.layout.n_stations), RAIL),
                              dof(np.arange(tb.layout.n_stations), RAIL, True)], axis=1).ravel()
        # rail elements under the train, plus those it reaches in one chunk of the compiled loop
        le = tb.layout.element_length_m
        footprint = int(np.ceil((train.wheelset_x0_m[0] - train.wheelset_x0_m[-1]) / le))
        footprint += int(np.ceil(abs(speed_m_s) * coeffs.dt * CHUNK_STEPS / le))
        self.compliance = RailCompliance(self.solver_b, rail_dofs, capacity=2 * (footprint + 8) + 16,
                                         memory_bytes=compliance_memory_bytes)
        self.newton_iterations = 0
        self.max_newton_iterations = 0
        if self.sprung:
            keff_v = train.stiffness + c.a0 * train.mass + c.a1 * train.damping
            kinv = np.linalg.inv(keff_v)
            w = train.wheelset_dofs
            self.kinv_v = kinv
            self.kinv_v_w = np.ascontiguousarray(kinv[:, w])
            self.h = kinv[np.ix_(w, w)]
            self.mc_v = np.hstack([train.mass, train.damping])
            self.gravity_v = train.mass @ train.iota * GRAVITY_M_S2
            # the train is integrated about its static state u_vs (the car body alone sags ~0.4 m on
            # its springs): K_v u_vs = g_v - B^T P0, so the perturbation sees +B^T P0 instead of g_v,
            # and accelerations do not lose digits to the large static displacement.
            self.static_load_v = np.zeros(train.n_dofs)
            self.static_load_v[w] = train.static_axle_load_n
            self.m_iota_v = train.mass @ train.iota
        self.eye = np.eye(train.n_wheelsets)

    # -- geometry -------------------------------------------------------------------------------
    def contact_geometry(self, t: float):
        """Shape functions (n_w, 4, zero off the bridge), DOFs, rail positions, on-bridge mask, r, xi."""
        x = self.train.wheelset_x0_m + self.speed * t
        element, xi, on = self.tb.layout.locate(x)
        shape = self.tb.shape(xi) * on[:, None]
        return shape, self.element_dofs[element], self.element_rail_pos[element], on, self.profile(x), xi

    def rail_load(self, shape: np.ndarray, dofs: np.ndarray, force: np.ndarray) -> np.ndarray:
        """N^T F: nodal forces (n_dofs, B) of axle forces ``force`` (n_w, B)."""
        out = np.zeros((self.tb.n_dofs, force.shape[1]))
        np.add.at(out, dofs.ravel(), (shape[:, :, None] * force[:, None, :]).reshape(-1, force.shape[1]))
        return out

    @property
    def batch_size(self) -> int:
        return self.ground.shape[1]

    # -- initial state --------------------------------------------------------------------------
    def static_state(self) -> State:
        """Static equilibrium at t = 0 under the train's weight (track–bridge dead load excluded).

        The 10-DOF cars are statically determinate on their wheelsets, so the axle loads are the
        cars' own static reactions whatever the rail does; the rail deflects under them, the
        wheels sit on the deflected, irregular rail with the Hertz compression of that load.
        Every column of a batch starts from this state; the accelerations follow the ground's.
        """
        tb, train, nb = self.tb, self.train, self.batch_size
        loads = train.static_axle_load_n.copy()
        shape, dofs, _, on, r, xi = self.contact_geometry(0.0)
        u_b = np.zeros(tb.n_dofs)
        if np.any(on):  # the track–bridge starts at rest in its static deflection
            static = BandedCholesky(tb.stiffness.tocsr(), perm=self.solver_b.perm)
            u_b = static.solve(self.rail_load(shape, dofs, loads[:, None]))[:, 0]
        u_v, v_v = np.zeros(train.n_dofs), np.zeros(train.n_dofs)
        if self.sprung:
            w = train.wheelset_dofs
            local = self.tb.local_flexibility(xi) * on
            u_w = np.sum(shape * u_b[dofs], axis=1) + local * loads + r + self.contact.static_compression_m(loads)
            free = np.setdiff1d(np.arange(train.n_dofs), w)
            k = train.stiffness
            k_ff = k[np.ix_(free, free)]
            u_v[w] = u_w
            u_v[free] = np.linalg.solve(k_ff, self.gravity_v[free] - k[np.ix_(free, w)] @ u_w)
            # the wheels move along the deflected, irregular rail at v: their vertical velocity is
            # v d(u_r + r)/dx; the sprung bodies follow them quasi-statically. Without this the run
            # starts with a velocity jump at every contact (a transient of tens of kN).
            rail_slope = np.sum(self.tb.shape_slope(xi) * on[:, None] * u_b[dofs], axis=1)
            v_v[w] = self.speed * (rail_slope + self.profile.slope(train.wheelset_x0_m))
            v_v[free] = -np.linalg.solve(k_ff, k[np.ix_(free, w)] @ v_v[w])
        self.u_vs = u_v
        a_g = self.ground[0][None, :]

        def cols(v: np.ndarray) -> np.ndarray:
            return np.repeat(v[:, None], nb, axis=1)

        # M a = -C v - M iota a_g at t = 0 (the springs balance the weight and the static loads);
        # the train's mass matrix is diagonal
        a_v = -train.iota[:, None] * a_g - (train.damping @ v_v / np.diag(train.mass))[:, None]
        return State(cols(u_b), np.zeros((tb.n_dofs, nb)), -tb.iota[:, None] * a_g,
                     np.zeros((train.n_dofs, nb)), cols(v_v), a_v, cols(loads))

    # -- one step -------------------------------------------------------------------------------
    def step(self, s: State, n: int) -> State:
        """Advance every column from step n to n + 1 (t = (n + 1) dt); returns the new state."""
        c = self.c
        t = (n + 1) * c.dt
        a_g = self.ground[n + 1][None, :]
        p = c.a0 * s.u_b + c.a2 * s.v_b + c.a3 * s.a_b
        q = c.a1 * s.u_b + c.a4 * s.v_b + c.a5 * s.a_b
        u_b0 = self.solver_b.solve(self.mc_b @ np.vstack([p, q]) - self.m_iota_b[:, None] * a_g)
        shape, dofs, pos, on, r, xi = self.contact_geometry(t)
        if self.sprung:
            pv = c.a0 * s.u_v + c.a2 * s.v_v + c.a3 * s.a_v
            qv = c.a1 * s.u_v + c.a4 * s.v_v + c.a5 * s.a_v
            u_v0 = _columns(self.kinv_v, _columns(self.mc_v, np.vstack([pv, qv])) + self.static_load_v[:, None]
                            - self.m_iota_v[:, None] * a_g)
            rail = np.sum(shape[:, :, None] * u_b0[dofs], axis=1)
            w = self.train.wheelset_dofs
            delta0 = (self.u_vs[w][:, None] + u_v0[w]) - rail - r[:, None]
            flex = self.h + np.diag(self.tb.local_flexibility(xi) * on)
            if np.any(on):
                idx = np.flatnonzero(on)
                g = self.compliance.block(pos[idx], n)
                sh = shape[idx]
                flex[np.ix_(idx, idx)] += np.einsum("ja,jak->jk", sh, np.einsum("jakb,kb->jak", g, sh))
            force = self._solve_contact(delta0, flex, s.force_n, n, t)
            u_v = u_v0 - _columns(self.kinv_v_w, force)
        else:
            force = s.force_n
            u_v = s.u_v
        u_b = u_b0 + self.solver_b.solve(self.rail_load(shape, dofs, force)) if np.any(on) else u_b0
        if not (np.isfinite(u_b.sum()) and np.isfinite(u_v.sum())):
            raise state_not_finite(n + 1, t)
        a_b = c.a0 * (u_b - s.u_b) - c.a2 * s.v_b - c.a3 * s.a_b
        v_b = s.v_b + c.dt * ((1.0 - c.gamma) * s.a_b + c.gamma * a_b)
        if self.sprung:
            a_v = c.a0 * (u_v - s.u_v) - c.a2 * s.v_v - c.a3 * s.a_v
            v_v = s.v_v + c.dt * ((1.0 - c.gamma) * s.a_v + c.gamma * a_v)
        else:
            a_v, v_v = s.a_v, s.v_v
        return State(u_b, v_b, a_b, u_v, v_v, a_v, force)

    def _solve_contact(self, delta0: np.ndarray, flex: np.ndarray, guess: np.ndarray, n: int, t: float) -> np.ndarray:
        """Newton on F = f(delta0 - D F) for every column (axle forces, N, shape (n_w, B)).

        A column stops iterating as soon as its own update is below the tolerance, so a batch
        column takes exactly the iterations it would take alone.
        """
        force = guess.copy()
        active = np.arange(force.shape[1])
        for it in range(1, self.max_iterations + 1):
            f, k = self.contact.force_and_slope(delta0[:, active] - _columns(flex, force[:, active]))
            jac = self.eye[None, :, :] + k.T[:, :, None] * flex[None, :, :]
            step = np.linalg.solve(jac, (force[:, active] - f).T[:, :, None])[:, :, 0].T
            force[:, active] -= step
            if not np.isfinite(step).all():
                break
            active = active[np.max(np.abs(step), axis=0) >= self.tolerance_n]
            if active.size == 0:
                self.newton_iterations += it
                self.max_newton_iterations = max(self.max_newton_iterations, it)
                return force
        if not np.all(np.isfinite(force)):
            raise force_not_finite(n + 1, t)
        raise not_converged(n + 1, t, self.max_iterations)
