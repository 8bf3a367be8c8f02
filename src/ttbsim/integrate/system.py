"""The coupled train–track–bridge system (docs/explanation/model.md §7): matrices, effective factors, the layout of the
contact, and the static state every run starts from. No time stepping here: the engines
(ttbsim.integrate.reference, ttbsim.integrate.compiled) integrate it.

Equations, relative coordinates, z positive downward:
    M_b a_b + C_b v_b + K_b u_b = N(x)^T F - M_b iota a_g          (track–bridge)
    M_v a_v + C_v v_v + K_v u_v = g_v - B^T F - M_v iota a_g         (train)
    F = contact(Zw - N(x) u_b - r(x))                                (axle forces, N)
N(x) holds the Hermite shape functions of the rail element under each wheel (zero off the bridge),
B picks the wheelset DOFs, g_v is the vehicles' weight.

The effective matrices K + a0 M + a1 C are constant: factored once (banded Cholesky for the
track–bridge, a dense inverse for the block-diagonal train). Per step the contact forces are the
only coupling, so a step condenses onto them: with predictors u_b0 = Kb^-1 R_b, u_v0 = Kv^-1 R_v,
    u_b = u_b0 + Kb^-1 N^T F,   u_v = u_v0 - Kv^-1 B^T F,
    F = f(delta0 - D F),  delta0 = B u_v0 - N u_b0 - r,  D = B Kv^-1 B^T + N Kb^-1 N^T + L,
a small dense Newton problem per step; L is the rail's own bending inside the element under each
wheel (``TrackBridge.local_flexibility``). N Kb^-1 N^T needs Kb^-1 only at rail DOFs: those columns
are cached (:class:`RailCompliance`). The train is integrated about its static state
(see ttbsim.integrate.state.State).

A system is usable once constructed: the static state is solved in the constructor.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ttbsim.channels import SOURCES, Channel
from ttbsim.constants import GRAVITY_M_S2
from ttbsim.contact.laws import AxleContact
from ttbsim.errors import SimulationError
from ttbsim.excitation.irregularity import Profile, sample
from ttbsim.integrate.banded import BandedCholesky, TwoEndedFactor, two_ended_factor
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.integrate.state import State
from ttbsim.model.track_bridge import RAIL, TrackBridge, dof
from ttbsim.model.vehicle import Train

#: Steps an engine advances per call (the compiled loop's chunk; the rail-compliance cache is sized
#: for the rail the train reaches in one).
CHUNK_STEPS = 1024

#: The couplings of D the contact Newton's Jacobian may leave out in a step: in every row, the sum
#: over the wheelsets outside the row's block (its car) of |D_ij| / sqrt(D_ii D_jj), at most this;
#: otherwise that step's Newton takes the whole D. The residual keeps the whole D, so the forces
#: converge to the same root; an iteration contracts the error by a factor of the order of this
#: limit besides Newton's own square, so the last update still bounds the error as it does with
#: the whole Jacobian (docs/explanation/kernel.md: the couplings measured, ~2e-6 at 5e-4 s, and the runs compared).
JACOBIAN_COUPLING_LIMIT = 1e-3


def jacobian_blocks(h: np.ndarray) -> np.ndarray:
    """(2, n_w) int64: the first and one past the last wheelset of each wheelset's block, the
    smallest runs of consecutive wheelsets outside which ``h`` = B Kv_eff^-1 B^T is zero (a car's
    wheelsets: the cars of the train model are not coupled to each other)."""
    n = h.shape[0]
    blocks = np.empty((2, n), dtype=np.int64)
    start, end = 0, 0
    for i in range(n):
        nonzero = np.flatnonzero(h[i])
        end = max(end, i + 1, int(nonzero[-1]) + 1 if nonzero.size else 0)
        if end == i + 1:  # no wheelset up to i couples past i: a block ends here
            blocks[0, start:end], blocks[1, start:end] = start, end
            start = end
    return blocks


def jacobian_mask(flex: np.ndarray, blocks: np.ndarray, limit: float) -> np.ndarray | None:
    """The entries of D (``flex``) the Newton's Jacobian keeps this step: the diagonal blocks
    ``blocks`` when the couplings outside them are at most ``limit`` (JACOBIAN_COUPLING_LIMIT), else
    None (the whole D). numpy's statement of ttbsim.integrate.kernel.newton.jacobian_bounds."""
    n = flex.shape[0]
    d = np.diag(flex)
    if not (limit > 0 and np.all(d > 0) and np.all(np.isfinite(d))):
        return None
    cols = np.arange(n)
    inside = (cols[None, :] >= blocks[0][:, None]) & (cols[None, :] < blocks[1][:, None])
    scale = 1.0 / np.sqrt(d)
    outside = np.where(inside, 0.0, np.abs(flex)) * scale[None, :]
    if not np.all(outside.sum(axis=1) * scale <= limit):
        return None
    return inside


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

    @property
    def complete(self) -> bool:
        """Every rail DOF's column is present (they all fit): nothing is ever computed or evicted
        again, so the slots are ``slot_of`` as it stands and the use times are not needed."""
        return bool(np.all(self.slot_of >= 0))

    def slots_on(self, positions: np.ndarray, on: np.ndarray, step: int) -> np.ndarray:
        """The slots of rail positions ``positions`` (..., 4) where ``on`` (...) holds, zero elsewhere,
        their columns made present (``ensure``). A complete cache reads them off ``slot_of``, without
        the use times' bookkeeping and the boolean gathers over every wheel of a chunk (221 -> 34 ms
        a 45-s batch of 8)."""
        if self.complete:
            return self.slot_of[positions] * on[..., None]
        slots = np.zeros(positions.shape, dtype=np.int64)
        if np.any(on):
            slots[on] = self.ensure(positions[on], step)
        return slots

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


@dataclass(frozen=True)
class PickTable:
    """The picked channels' columns in an engine's output (n_picks wide): for each column its source
    (index into ttbsim.channels.SOURCES), its index in that state array (natural DOF order), whether
    a_g is added; ``slices`` maps a channel to its columns."""

    names: tuple[str, ...]
    slices: dict[str, slice]
    source: np.ndarray
    index: np.ndarray
    absolute: np.ndarray

    @property
    def width(self) -> int:
        return len(self.source)


class CoupledSystem:
    """The coupled system of one train on one track–bridge at one speed and time step.

    ``contact=None`` is the moving-force train (no vehicle DOFs: the axle loads ride on the rail).
    Shared by every column of a batch: jobs that share train, speed, track and time step see the same
    contact positions, so they share every matrix and the condensed flexibility; the ground motion
    (an engine's argument) and the irregularity differ. ``profile`` is one profile for every column,
    or one per column (``profiles``, P of them): the static state and r(x) then have P columns, and
    an engine's batch has P columns too (or any number if P = 1).
    """

    def __init__(self, tb: TrackBridge, train: Train, contact: AxleContact | None,
                 profile: Profile | Sequence[Profile], speed_m_s: float, coeffs: NewmarkCoefficients,
                 tolerance_n: float = 1e-3, max_iterations: int = 50, compliance_memory_bytes: float = 512e6) -> None:
        self.tb, self.train, self.contact = tb, train, contact
        self.profiles: tuple[Profile, ...] = (profile,) if isinstance(profile, Profile) else tuple(profile)
        if not self.profiles:
            raise ValueError("a coupled system needs at least one irregularity profile")
        self.speed = speed_m_s
        self.c = c = coeffs
        self.sprung = contact is not None
        self.tolerance_n, self.max_iterations = tolerance_n, max_iterations
        # the Newton's Jacobian on the cars' blocks where allowed (read here, so a test may set it to 0: the whole D)
        self.jacobian_coupling_limit = JACOBIAN_COUPLING_LIMIT
        keff_b = (tb.stiffness + c.a0 * tb.mass + c.a1 * tb.damping).tocsr()
        self.keff_b = keff_b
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
        self.eye = np.eye(train.n_wheelsets)
        self.stops = None
        if self.sprung:
            keff_v = train.stiffness + c.a0 * train.mass + c.a1 * train.damping
            kinv = np.linalg.inv(keff_v)
            w = train.wheelset_dofs
            self.kinv_v = kinv
            self.kinv_v_w = np.ascontiguousarray(kinv[:, w])
            self.h = kinv[np.ix_(w, w)]
            self.jacobian_blocks = jacobian_blocks(self.h)
            self.mc_v = np.hstack([train.mass, train.damping])
            self.gravity_v = train.mass @ train.iota * GRAVITY_M_S2
            # the train is integrated about its static state u_static_v (the car body alone sags
            # ~0.4 m on its springs): K_v u_vs = g_v - B^T P0, so the perturbation sees +B^T P0
            # instead of g_v, and accelerations do not lose digits to the large static displacement.
            self.static_load_v = np.zeros(train.n_dofs)
            self.static_load_v[w] = train.static_axle_load_n
            self.m_iota_v = train.mass @ train.iota
            # the bump stops: strokes T u_v, and what their forces S do: u_v -= Kv^-1 T^T S (stop_w),
            # the contact compressions -= B Kv^-1 T^T S (stop_e), the strokes -= T Kv^-1 T^T S (stop_g)
            self.stops = train.stops
            if self.stops is not None:
                rows = self.stops.rows(train.n_dofs)
                self.stop_rows = rows
                self.stop_w = np.ascontiguousarray(kinv @ rows.T)
                self.stop_e = np.ascontiguousarray(self.stop_w[w])
                self.stop_g = np.ascontiguousarray(rows @ self.stop_w)
        self._static()

    # -- geometry -------------------------------------------------------------------------------
    def irregularity(self, x_m: np.ndarray) -> np.ndarray:
        """r at wheel positions ``x_m`` (any shape) for every profile: shape x_m.shape + (P,).

        A profile shared by several columns (the same object) is evaluated once, and profiles on
        one grid share the interpolation's weights (ttbsim.excitation.irregularity.sample)."""
        return sample(self.profiles, x_m)

    def contact_geometry(self, t: float):
        """Shape functions (n_w, 4, zero off the bridge), DOFs, rail positions, on-bridge mask, r (n_w, P), xi."""
        x = self.train.wheelset_x0_m + self.speed * t
        element, xi, on = self.tb.layout.locate(x)
        shape = self.tb.shape(xi) * on[:, None]
        return shape, self.element_dofs[element], self.element_rail_pos[element], on, self.irregularity(x), xi

    def rail_load(self, shape: np.ndarray, dofs: np.ndarray, force: np.ndarray) -> np.ndarray:
        """N^T F: nodal forces (n_dofs, B) of axle forces ``force`` (n_w, B)."""
        out = np.zeros((self.tb.n_dofs, force.shape[1]))
        np.add.at(out, dofs.ravel(), (shape[:, :, None] * force[:, None, :]).reshape(-1, force.shape[1]))
        return out

    # -- recorded channels ----------------------------------------------------------------------
    def indices(self, at: str) -> np.ndarray:
        """The entries of an index set of ttbsim.channels (natural DOF order for the track–bridge)."""
        if at == "carbody":
            return np.asarray(self.train.carbody_dofs, dtype=np.int64)
        if at == "wheelset":
            return np.arange(self.train.n_wheelsets, dtype=np.int64)
        if at == "midspan":
            return np.asarray(self.tb.midspan_dofs(), dtype=np.int64)
        if at == "vehicle":
            return np.arange(self.train.n_dofs, dtype=np.int64)
        raise ValueError(f"unknown index set '{at}'")

    def pick_table(self, channels: tuple[Channel, ...]) -> PickTable:
        """The columns an engine records for the picked ``channels``, in their order."""
        names, slices, source, index, absolute = [], {}, [], [], []
        for ch in channels:
            if ch.pick is None:
                continue
            idx = self.indices(ch.pick.at)
            slices[ch.name] = slice(len(index), len(index) + len(idx))
            names.append(ch.name)
            source += [SOURCES.index(ch.pick.source)] * len(idx)
            index += idx.tolist()
            absolute += [ch.pick.absolute] * len(idx)
        return PickTable(tuple(names), slices, np.asarray(source, dtype=np.int64),
                         np.asarray(index, dtype=np.int64), np.asarray(absolute, dtype=np.bool_))

    # -- the static state -----------------------------------------------------------------------
    def _static(self) -> None:
        """Static equilibrium at t = 0 under the train's weight (track–bridge dead load excluded).

        The 10-DOF cars are statically determinate on their wheelsets, so the axle loads are the
        cars' own static reactions whatever the rail does; the rail deflects under them, the
        wheels sit on the deflected, irregular rail with the contact compression of that load.
        The track–bridge's static state is the same for every profile; the train's (``u_static_v``,
        ``v_static_v``: (n_v, P)) is each profile's own, computed column by column with the
        operations of a single profile, so that a batch column is bitwise its run alone.
        """
        tb, train = self.tb, self.train
        loads = train.static_axle_load_n.copy()
        shape, dofs, _, on, r, xi = self.contact_geometry(0.0)
        u_b = np.zeros(tb.n_dofs)
        if np.any(on):  # the track–bridge starts at rest in its static deflection
            static = BandedCholesky(tb.stiffness.tocsr(), perm=self.solver_b.perm)
            u_b = static.solve(self.rail_load(shape, dofs, loads[:, None]))[:, 0]
        n_p = len(self.profiles)
        u_v, v_v = np.zeros((train.n_dofs, n_p)), np.zeros((train.n_dofs, n_p))
        if self.sprung:
            w = train.wheelset_dofs
            local = self.tb.local_flexibility(xi) * on
            free = np.setdiff1d(np.arange(train.n_dofs), w)
            k = train.stiffness
            k_ff = k[np.ix_(free, free)]
            rail_slope = np.sum(self.tb.shape_slope(xi) * on[:, None] * u_b[dofs], axis=1)
            for j, profile in enumerate(self.profiles):
                u_w = np.sum(shape * u_b[dofs], axis=1) + local * loads + r[:, j] + \
                    self.contact.static_compression_m(loads)
                u_v[w, j] = u_w
                u_v[free, j] = np.linalg.solve(k_ff, self.gravity_v[free] - k[np.ix_(free, w)] @ u_w)
                # the wheels move along the deflected, irregular rail at v: their vertical velocity is
                # v d(u_r + r)/dx; the sprung bodies follow them quasi-statically. Without this the run
                # starts with a velocity jump at every contact (a transient of tens of kN).
                v_w = self.speed * (rail_slope + profile.slope(train.wheelset_x0_m))
                v_v[w, j] = v_w
                v_v[free, j] = -np.linalg.solve(k_ff, k[np.ix_(free, w)] @ v_w)
        self.u_static_b = u_b
        self.u_static_v = u_v
        self.v_static_v = v_v
        self.static_axle_load_n = loads

    def static_columns(self, x: np.ndarray, nb: int) -> np.ndarray:
        """A per-profile array (..., P) as ``nb`` batch columns: P = 1 is repeated, P = nb kept."""
        n_p = len(self.profiles)
        if n_p == nb:
            return np.ascontiguousarray(x)
        if n_p == 1:
            return np.ascontiguousarray(np.repeat(x, nb, axis=-1))
        raise ValueError(f"a system of {n_p} irregularity profiles cannot run a batch of {nb} columns")

    @functools.cached_property
    def two_ended(self) -> tuple[TwoEndedFactor, np.ndarray]:
        """The compiled loop's factor of Kb_eff and its ordering (new -> old): the closure's DOFs first
        as a dense border, the ring cut open after them (ttbsim.integrate.banded.two_ended_factor)."""
        return two_ended_factor(self.keff_b, self.tb.closure_dofs())

    def initial_state(self, ground0_m_s2: np.ndarray) -> State:
        """The static state with the ground accelerating at ``ground0_m_s2`` (B,): one column a job.

        M a = -C v - M iota a_g at t = 0 (the springs balance the weight and the static loads); the
        train's mass matrix is diagonal. The train's displacements are measured from u_static_v.
        """
        tb, train = self.tb, self.train
        a_g = np.asarray(ground0_m_s2, dtype=float)[None, :]
        nb = a_g.shape[1]

        def cols(v: np.ndarray) -> np.ndarray:
            return np.repeat(v[:, None], nb, axis=1)

        # C v / diag M column by column (a matrix-vector product per profile, as a single run has)
        damped = np.stack([train.damping @ self.v_static_v[:, j] / np.diag(train.mass)
                           for j in range(len(self.profiles))], axis=1)
        a_v = -train.iota[:, None] * a_g - self.static_columns(damped, nb)
        return State(cols(self.u_static_b), np.zeros((tb.n_dofs, nb)), -tb.iota[:, None] * a_g,
                     np.zeros((train.n_dofs, nb)), self.static_columns(self.v_static_v, nb), a_v,
                     cols(self.static_axle_load_n))

    def record(self, table: PickTable, state: State, ground_m_s2: np.ndarray,
               compression_m: np.ndarray | None = None) -> np.ndarray:
        """The picked columns of ``state`` (B, n_picks), as the engines record them each step;
        ``compression_m`` (n_w, B) is the step's contact compression, by default that which carries
        the state's forces statically (the state at rest, step 0)."""
        if compression_m is None and self.sprung:
            compression_m = self.contact.static_compression_m(state.force_n.T).T
        arrays = (state.u_b, state.v_b, state.a_b, state.u_v, state.v_v, state.a_v, state.force_n, compression_m)
        out = np.empty((state.force_n.shape[1], table.width))
        for source in np.unique(table.source):
            for absolute in (False, True):
                cols = np.flatnonzero((table.source == source) & (table.absolute == absolute))
                if len(cols):
                    value = arrays[source][table.index[cols]].T
                    out[:, cols] = value + ground_m_s2[:, None] if absolute else value
        return out

