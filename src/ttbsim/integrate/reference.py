"""The reference engine: one Newmark step of the coupled system in numpy (docs/explanation/model.md §7), a step per
call.

The equations and the condensation are those of ttbsim.integrate.system. This engine is written
for reading and for holding the compiled loop (ttbsim.integrate.compiled) to account in the tests:
tests/integration/test_kernel.py compares the two. Runs use the compiled loop.
"""

from __future__ import annotations

import numpy as np

from ttbsim.errors import SimulationError
from ttbsim.integrate.engine import Chunk, Engine
from ttbsim.integrate.failures import force_not_finite, not_converged, state_not_finite
from ttbsim.integrate.state import State
from ttbsim.integrate.system import CoupledSystem, PickTable, jacobian_mask
from ttbsim.model.stops import subset


def _columns(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """a @ x one column at a time: a batch column gets the very arithmetic of a single run
    (a matrix-matrix product would sum in another order and break bitwise equality)."""
    if x.shape[1] == 1:
        return (a @ x[:, 0])[:, None]
    return np.stack([a @ x[:, j] for j in range(x.shape[1])], axis=1)


def _first_bad(*arrays: np.ndarray) -> tuple[int, ...]:
    """The batch columns in which any of ``arrays`` (n, B) is not finite."""
    bad = np.zeros(arrays[0].shape[1], dtype=bool)
    for a in arrays:
        bad |= ~np.isfinite(a).all(axis=0)
    return tuple(int(j) for j in np.flatnonzero(bad))


class ReferenceEngine(Engine):
    name = "reference"

    def __init__(self, system: CoupledSystem, ground_m_s2: np.ndarray, table: PickTable,
                 state: State | None = None) -> None:
        super().__init__(system, ground_m_s2, table)
        self.state = system.initial_state(self.ground[0]) if state is None else state
        self.compression: np.ndarray | None = None  # the last step's contact compression (n_w, B)

    def current_state(self) -> State:
        return self.state

    def load_state(self, state: State) -> None:
        self.state = State(*(np.array(a, copy=True) for a in state))

    def _advance(self, n0: int, k: int) -> Chunk:
        values = np.empty((k, self.batch_size, self.table.width))
        for s in range(k):
            try:
                self.state = self.step(self.state, n0 + s)
            except SimulationError as exc:
                return Chunk(values[:s], exc)
            values[s] = self.system.record(self.table, self.state, self.ground[n0 + s + 1], self.compression)
        return Chunk(values)

    def step(self, s: State, n: int) -> State:
        """Advance every column from step n to n + 1 (t = (n + 1) dt); returns the new state."""
        sy = self.system
        c = sy.c
        t = (n + 1) * c.dt
        a_g = self.ground[n + 1][None, :]
        p = c.a0 * s.u_b + c.a2 * s.v_b + c.a3 * s.a_b
        q = c.a1 * s.u_b + c.a4 * s.v_b + c.a5 * s.a_b
        u_b0 = sy.solver_b.solve(sy.mc_b @ np.vstack([p, q]) - sy.m_iota_b[:, None] * a_g)
        shape, dofs, pos, on, r, xi = sy.contact_geometry(t)
        if sy.sprung:
            pv = c.a0 * s.u_v + c.a2 * s.v_v + c.a3 * s.a_v
            qv = c.a1 * s.u_v + c.a4 * s.v_v + c.a5 * s.a_v
            u_v0 = _columns(sy.kinv_v, _columns(sy.mc_v, np.vstack([pv, qv])) + sy.static_load_v[:, None]
                            - sy.m_iota_v[:, None] * a_g)
            rail = np.sum(shape[:, :, None] * u_b0[dofs], axis=1)
            w = sy.train.wheelset_dofs
            delta0 = (sy.u_static_v[w] + u_v0[w]) - rail - r  # (n_w, P) broadcast on (n_w, B)
            flex = sy.h + np.diag(sy.tb.local_flexibility(xi) * on)
            if np.any(on):
                idx = np.flatnonzero(on)
                g = sy.compliance.block(pos[idx], n)
                sh = shape[idx]
                flex[np.ix_(idx, idx)] += np.einsum("ja,jak->jk", sh, np.einsum("jakb,kb->jak", g, sh))
            force = self._solve_contact(delta0, flex, s.force_n, n, t)
            self.compression = delta0 - _columns(flex, force)
            u_v = u_v0 - _columns(sy.kinv_v_w, force)
            if sy.stops is not None:  # the columns whose suspensions went past a stop solve again, with it
                beyond = sy.stops.beyond(sy.stops.strokes.of(u_v.T).T)
                for b in np.flatnonzero(beyond.any(axis=0)):
                    force[:, b], u_v[:, b], self.compression[:, b] = self._solve_stops(
                        b, delta0[:, b], flex, u_v0[:, b], force[:, b], beyond[:, b], n, t)
        else:
            force = s.force_n
            u_v = s.u_v
        u_b = u_b0 + sy.solver_b.solve(sy.rail_load(shape, dofs, force)) if np.any(on) else u_b0
        if not (np.isfinite(u_b).all() and np.isfinite(u_v).all()):  # element-wise: a sum could overflow
            raise state_not_finite(n + 1, t, _first_bad(u_b, u_v))
        a_b = c.a0 * (u_b - s.u_b) - c.a2 * s.v_b - c.a3 * s.a_b
        v_b = s.v_b + c.dt * ((1.0 - c.gamma) * s.a_b + c.gamma * a_b)
        if sy.sprung:
            a_v = c.a0 * (u_v - s.u_v) - c.a2 * s.v_v - c.a3 * s.a_v
            v_v = s.v_v + c.dt * ((1.0 - c.gamma) * s.a_v + c.gamma * a_v)
        else:
            a_v, v_v = s.a_v, s.v_v
        return State(u_b, v_b, a_b, u_v, v_v, a_v, force)

    def _solve_stops(self, b: int, delta0: np.ndarray, flex: np.ndarray, u_v0: np.ndarray, guess: np.ndarray,
                     beyond: np.ndarray, n: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Column b's step with its bump stops: axle forces, train displacements and compressions.

        The unknowns are the axle forces F and the stop forces S of every suspension of the cars
        with a stroke past a clearance (``beyond``): Newton on X = f(X0 - Dx X), X = [F; S],
        X0 = [delta0; T u_v0], Dx = [[D, B Kv^-1 T^T], [T Kv^-1 B^T, T Kv^-1 T^T]] (symmetric, the
        same form as the contact alone), f the contact law and the stops' law. A car whose strokes
        then go past a clearance joins, and the step is solved again (the stops couple within a car;
        the cars couple through the track).
        """
        sy = self.system
        st = sy.stops
        n_w = len(guess)
        cars = np.zeros(sy.train.n_cars, dtype=bool)
        cars[st.car[beyond]] = True
        while True:
            idx = np.flatnonzero(cars[st.car])
            e, g = sy.stop_e[:, idx], sy.stop_g[np.ix_(idx, idx)]
            dx = np.block([[flex, e], [e.T, g]])
            x0 = np.concatenate([delta0, sy.stop_rows[idx] @ u_v0])
            x = np.concatenate([guess, np.zeros(len(idx))])
            law = subset(st, idx)
            for it in range(1, sy.max_iterations + 1):
                arg = x0 - dx @ x
                fc, kc = sy.contact.force_and_slope(arg[:n_w])
                fs, kss = law.force_and_slope(arg[n_w:])
                k = np.concatenate([kc, kss])
                step = np.linalg.solve(np.eye(len(x)) + k[:, None] * dx, x - np.concatenate([fc, fs]))
                x = x - step
                if not np.isfinite(step).all():
                    raise force_not_finite(n + 1, t, (int(b),))
                if np.max(np.abs(step)) < sy.tolerance_n:
                    self.iterations[b] += it
                    self.most[b] = max(self.most[b], it)
                    break
            else:
                raise not_converged(n + 1, t, sy.max_iterations, (int(b),))
            force, stop = x[:n_w], x[n_w:]
            u_v = u_v0 - sy.kinv_v_w @ force - sy.stop_w[:, idx] @ stop
            more = st.beyond(st.strokes.of(u_v)) & ~cars[st.car]
            if not more.any():
                return force, u_v, delta0 - flex @ force - e @ stop
            cars[st.car[more]] = True

    def _solve_contact(self, delta0: np.ndarray, flex: np.ndarray, guess: np.ndarray, n: int, t: float) -> np.ndarray:
        """Newton on F = f(delta0 - D F) for every column (axle forces, N, shape (n_w, B)), its
        steps solved with D's blocks where the couplings between them are negligible
        (ttbsim.integrate.system.jacobian_mask).

        A column stops iterating as soon as its own update is below the tolerance, so a batch
        column takes exactly the iterations it would take alone.
        """
        sy = self.system
        force = guess.copy()
        active = np.arange(force.shape[1])
        mask = jacobian_mask(flex, sy.jacobian_blocks, sy.jacobian_coupling_limit)
        flex_j = flex if mask is None else np.where(mask, flex, 0.0)  # the Jacobian's D (the residual's is whole)
        for it in range(1, sy.max_iterations + 1):
            f, k = sy.contact.force_and_slope(delta0[:, active] - _columns(flex, force[:, active]))
            jac = sy.eye[None, :, :] + k.T[:, :, None] * flex_j[None, :, :]
            step = np.linalg.solve(jac, (force[:, active] - f).T[:, :, None])[:, :, 0].T
            force[:, active] -= step
            finite = np.isfinite(step).all(axis=0)
            if not finite.all():
                raise force_not_finite(n + 1, t, tuple(int(j) for j in active[~finite]))
            done = np.max(np.abs(step), axis=0) < sy.tolerance_n
            self.iterations[active[done]] += it
            self.most[active[done]] = np.maximum(self.most[active[done]], it)
            active = active[~done]
            if active.size == 0:
                return force
        bad = ~np.isfinite(force[:, active]).all(axis=0)
        if bad.any():
            raise force_not_finite(n + 1, t, tuple(int(j) for j in active[bad]))
        raise not_converged(n + 1, t, sy.max_iterations, tuple(int(j) for j in active))
