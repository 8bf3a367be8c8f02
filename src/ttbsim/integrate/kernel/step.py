"""The compiled time loop (numba): ``advance`` integrates a chunk of steps of the coupled system.

The equations, the condensation onto the contact forces and the order of operations are those of
the reference engine (ttbsim.integrate.reference, numpy, kept for tests and for reading). What
differs is where the time goes: one call advances a chunk of steps; the geometry of the whole
chunk (shape functions, irregularity, rail-compliance slots) is computed beforehand in numpy
(ttbsim.integrate.compiled); the rest runs compiled:

- the track–bridge state lives in the banded solver's (RCM) ordering, so the product M p + C q
  (one pass over the union of the two patterns, rows padded to one length), the banded
  substitutions (ttbsim.integrate.kernel.substitution) and the Newmark update run over contiguous
  memory;
- a batch runs in lane groups of LANES columns, its contact Newton side by side in the lanes too
  (ttbsim.integrate.kernel.newton);
- the arrays are (n, B), batch columns innermost. No reduction runs across columns, and no
  floating-point contraction or reassociation is allowed (numba's default), so each column gets
  the same arithmetic whatever B: a batch column is bitwise the run alone.

Results agree with the reference to rounding, not bitwise (another factorisation order, sums in
another order: M p + C q row by row in the permuted order, M and C entry by entry, the
flexibility's upper triangle mirrored; a multiplication by 1/U[j, j] where LAPACK divides; the
Newton update through a Cholesky factor of our own). tests/integration/test_kernel.py says how far
that goes and why. The arguments are named tuples (below); what was measured, and why each choice
was made: docs/explanation/kernel.md.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ttbsim.integrate.banded import TwoEndedFactor
from ttbsim.integrate.kernel.common import LANES, batch_width, jit, minus8, put8, row8
from ttbsim.integrate.kernel.newton import contact_forces, jacobian_bounds, newton_scratch
from ttbsim.integrate.kernel.status import OK, STATE_NOT_FINITE
from ttbsim.integrate.kernel.stops import Stops, stops_column  # noqa: F401 - Stops: the stops argument
from ttbsim.integrate.kernel.substitution import two_ended_solve
from ttbsim.integrate.state import State  # noqa: F401 - the kernel's state argument

#: Where a recorded column is read (Picks.source): the order of ttbsim.channels.SOURCES.
U_B, V_B, A_B, U_V, V_V, A_V, FORCE, COMPRESSION = range(8)


class Coefficients(NamedTuple):
    """Newmark's constants (ttbsim.integrate.newmark.NewmarkCoefficients)."""

    dt: float
    gamma: float
    a0: float
    a1: float
    a2: float
    a3: float
    a4: float
    a5: float


class TrackBridge(NamedTuple):
    """M and C in the solver's ordering (ELL on the union of their patterns, see
    mass_damping_times), M iota, and the factor of the effective matrix."""

    ell_j: np.ndarray
    ell_m: np.ndarray
    ell_c: np.ndarray
    m_iota: np.ndarray
    factor: TwoEndedFactor


class Train(NamedTuple):
    """The train's condensed matrices (all transposed where a product needs rows contiguous)."""

    sprung: bool
    mc_t: np.ndarray          # [M C].T, (2 n_v, n_v)
    kinv_t: np.ndarray        # Kv_eff^-1 .T
    kinv_w_t: np.ndarray      # Kv_eff^-1 [:, wheelsets] .T
    mc_span: np.ndarray       # where each row of mc_t is not zero (see nonzero_spans)
    kinv_span: np.ndarray
    kinv_w_span: np.ndarray
    u_static_w: np.ndarray    # static wheelset displacements (n_w, B): each column's irregularity
    static_load: np.ndarray   # B^T P0
    m_iota: np.ndarray
    h: np.ndarray             # B Kv_eff^-1 B^T
    wheel_dofs: np.ndarray


class Law(NamedTuple):
    """The contact law (its position in ttbsim.contact.laws.LAWS) and the Newton's settings: the
    bounds of its Jacobian's blocks (2, n_w) and the couplings they may leave out
    (newton.jacobian_bounds; CoupledSystem.jacobian_blocks)."""

    code: int
    g_coeff: np.ndarray
    k_lin: np.ndarray
    tolerance_n: float
    max_iterations: int
    blocks: np.ndarray
    coupling_limit: float


class Geometry(NamedTuple):
    """Per step of the chunk (k, n_w, ...): shape functions, rail DOFs (permuted), compliance
    slots and rail positions, on-bridge mask, irregularity (k, n_w, B: each column's profile),
    local flexibility; the cached columns."""

    shape: np.ndarray
    dofs: np.ndarray
    slots: np.ndarray
    pos: np.ndarray
    on: np.ndarray
    r: np.ndarray
    local: np.ndarray
    columns: np.ndarray


class Picks(NamedTuple):
    """What is recorded: column c of ``out`` (k, B, n_picks) is source[c] at index[c] (track–bridge
    indices in the solver's ordering), plus the ground acceleration where absolute[c]; ``compression``:
    whether a column reads the contact compression (formed only then)."""

    source: np.ndarray
    index: np.ndarray
    absolute: np.ndarray
    out: np.ndarray
    compression: bool


class Stats(NamedTuple):
    """status = [OK or the failure, failing step, failing column]; Newton iterations per column
    (total and most in one step), added to in place."""

    status: np.ndarray
    iterations: np.ndarray
    most: np.ndarray


@jit
def mass_damping_times(ell_j, ell_m, ell_c, pq, m_iota, ground, out, off):
    """out[off + i] = (M p + C q)[i] - m_iota[i] ground, p = pq[:n] and q = pq[n:], pq (2n, width),
    ground (width,): one column, or whole lane groups (see ttbsim.integrate.kernel.substitution),
    the lanes summed in locals, two rows side by side (each row's sum a chain of dependent
    additions: two chains fill each other's waits; 46–51 -> 38 µs for a lane group on the AVX2 host,
    docs/explanation/kernel.md). Every lane gets the one-column path's operations in its order.

    M and C are stored row by row on the union of their patterns, padded to the longest row (ELL:
    ell_j[i, k] the column, ell_m and ell_c the values; padding entries point at row i with zero
    values, which add exactly nothing): every row has the same trip count, so no branch at a
    row's end is mispredicted (faster than CSR here, where rows
    hold 4 to 7 entries: docs/explanation/kernel.md).
    """
    n, length = ell_j.shape
    width = pq.shape[1]
    if width == 1:
        p, q = pq[:n].reshape(n), pq[n:].reshape(n)
        for i in range(n):
            acc = 0.0
            for k in range(length):
                j = ell_j[i, k]
                acc += ell_m[i, k] * p[j] + ell_c[i, k] * q[j]
            out[off + i, 0] = acc - m_iota[i] * ground[0]
        return
    for group in range(width // LANES):  # two rows at a time: two independent chains of sums
        g = np.uint64(group * LANES)
        gr = row8(ground.reshape(1, width), 0, g)
        i = 0
        while i + 1 < n:
            s, t = ZERO8, ZERO8
            for k in range(length):
                j, j2 = ell_j[i, k], ell_j[i + 1, k]
                s = _plus_products(s, ell_m[i, k], row8(pq, j, g), ell_c[i, k], row8(pq, n + j, g))
                t = _plus_products(t, ell_m[i + 1, k], row8(pq, j2, g), ell_c[i + 1, k], row8(pq, n + j2, g))
            put8(out, off + i, g, minus8(s, m_iota[i], gr))
            put8(out, off + i + 1, g, minus8(t, m_iota[i + 1], gr))
            i += 2
        if i < n:
            s = ZERO8
            for k in range(length):
                j = ell_j[i, k]
                s = _plus_products(s, ell_m[i, k], row8(pq, j, g), ell_c[i, k], row8(pq, n + j, g))
            put8(out, off + i, g, minus8(s, m_iota[i], gr))


ZERO8 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@numba.njit(inline="always")
def _plus_products(s, m, x, c, y):
    """s + (m x + c y), lane by lane (m and c numbers): a row's term of M p + C q."""
    return (s[0] + (m * x[0] + c * y[0]), s[1] + (m * x[1] + c * y[1]), s[2] + (m * x[2] + c * y[2]),
            s[3] + (m * x[3] + c * y[3]), s[4] + (m * x[4] + c * y[4]), s[5] + (m * x[5] + c * y[5]),
            s[6] + (m * x[6] + c * y[6]), s[7] + (m * x[7] + c * y[7]))


def nonzero_spans(a_t: np.ndarray) -> np.ndarray:
    """For each row j of a_t, the columns lo <= i < hi outside which it is zero ((rows, 2) int64;
    lo = hi = 0 for a zero row): the train's matrices are block diagonal, a car a block, so a row of
    them is a few entries wide (mc_t: 352 entries not zero of 12 800 for the 8-car train)."""
    spans = np.zeros((a_t.shape[0], 2), dtype=np.int64)
    for j, row in enumerate(a_t):
        nz = np.flatnonzero(row)
        if nz.size:
            spans[j] = nz[0], nz[-1] + 1
    return spans


@jit
def dense_times(a_t, span, x, out):
    """out = A @ x with A given transposed (a_t = A.T, C-contiguous) and the span of each row of
    a_t that is not zero (nonzero_spans), in axpy form, every column at once: out[i, b] summed over
    j ascending, a product left out where x[j, b] is zero, lane by lane (a select, not a branch) —
    so each column gets the sums it gets alone, whatever the batch. Leaving out the products of
    zero entries changes no sum (a finite x times zero adds a zero)."""
    n, nb = out.shape
    for i in range(n):
        for b in range(nb):
            out[i, b] = 0.0
    for j in range(a_t.shape[0]):
        xj = x[j]
        for i in range(span[j, 0], span[j, 1]):
            aji = a_t[j, i]
            oi = out[i]
            for b in range(nb):
                oi[b] = oi[b] + aji * xj[b] if xj[b] != 0.0 else oi[b]


@jit
def _update_track(coef, u0, load, off, u, v, a, pq):
    """u = u0 + load (rows off.. of the padded u0 and load; load left zero), the Newmark update of
    v and a, and p, q of the new state for the next step's right-hand side; False if any new
    displacement is not finite. All arrays have the same width, so one flat loop does it."""
    dt, gamma, a0, a2, a3, a1, a4, a5 = coef.dt, coef.gamma, coef.a0, coef.a2, coef.a3, coef.a1, coef.a4, coef.a5
    n, width = u.shape
    size = n * width
    u0_ = u0.reshape(u0.shape[0] * width)[off * width:off * width + size]
    load_ = load.reshape(load.shape[0] * width)[off * width:off * width + size]
    u_, v_, a_, pq_ = u.reshape(size), v.reshape(size), a.reshape(size), pq.reshape(2 * size)
    finite = True
    for i in range(size):
        u_new = u0_[i] + load_[i]
        finite &= u_new - u_new == 0.0
        a_new = a0 * (u_new - u_[i]) - a2 * v_[i] - a3 * a_[i]
        v_new = v_[i] + dt * ((1.0 - gamma) * a_[i] + gamma * a_new)
        a_[i] = a_new
        v_[i] = v_new
        u_[i] = u_new
        load_[i] = 0.0
        pq_[i] = a0 * u_new + a2 * v_new + a3 * a_new
        pq_[size + i] = a1 * u_new + a4 * v_new + a5 * a_new
    return finite



@jit
def _compression(delta0, flex, force, out):
    """out = delta0 - D F, column by column: the contact compression the Newton's forces leave (the
    law's argument at its root; negative where the wheels are off the rail, by the gap)."""
    n_w, nb = out.shape
    for w in range(n_w):
        for b in range(nb):
            out[w, b] = delta0[w, b]
        for k in range(n_w):
            d = flex[w, k]
            for b in range(nb):
                out[w, b] = out[w, b] - d * force[k, b]


@jit
def _record(s, picks, ground, u_b, v_b, a_b, u_v, v_v, a_v, force, compression):
    """Column c of picks.out[s] for every batch column (absolute = relative + ground)."""
    out = picks.out
    nb = out.shape[1]
    for b in range(nb):
        for c in range(picks.source.shape[0]):
            i = picks.index[c]
            src = picks.source[c]
            if src == U_B:
                value = u_b[i, b]
            elif src == V_B:
                value = v_b[i, b]
            elif src == A_B:
                value = a_b[i, b]
            elif src == U_V:
                value = u_v[i, b]
            elif src == V_V:
                value = v_v[i, b]
            elif src == A_V:
                value = a_v[i, b]
            elif src == FORCE:
                value = force[i, b]
            else:
                value = compression[i, b]
            if picks.absolute[c]:
                value = value + ground[s, b]
            out[s, b, c] = value


@jit
def advance(n0, k_steps, coef, tb, train, law, stops, geometry, ground, state, picks, stats):
    """Advance every column from step n0 by k_steps (Coefficients, TrackBridge, Train, Law, Stops, Geometry,
    ground (k_steps, B), State (ttbsim.integrate.state; the track–bridge part (n, batch_width(B)) in
    the solver's ordering, columns past B zero), Picks, Stats: see their docstrings); returns the number of steps
    done. A failure stops the chunk: stats.status says which, at which step, in which column; the
    steps before it are recorded, the state is left mid-step."""
    dt, gamma, a0, a2, a3, a1, a4, a5 = coef.dt, coef.gamma, coef.a0, coef.a2, coef.a3, coef.a1, coef.a4, coef.a5
    ell_j, ell_m, ell_c, m_iota, factor = tb.ell_j, tb.ell_m, tb.ell_c, tb.m_iota, tb.factor
    sprung, mc_v_t, kinv_t, kinv_w_t = train.sprung, train.mc_t, train.kinv_t, train.kinv_w_t
    mc_span, kinv_span, kinv_w_span = train.mc_span, train.kinv_span, train.kinv_w_span
    u_vs_w, static_load, m_iota_v, h, wheel_dofs = (train.u_static_w, train.static_load, train.m_iota, train.h,
                                                    train.wheel_dofs)
    shape, dofs, slots, pos, on, r, local, columns = (geometry.shape, geometry.dofs, geometry.slots, geometry.pos,
                                                      geometry.on, geometry.r, geometry.local, geometry.columns)
    u_b, v_b, a_b = state.u_b, state.v_b, state.a_b
    u_v, v_v, a_v, force = state.u_v, state.v_v, state.a_v, state.force_n
    n, width = u_b.shape  # track–bridge: batch_width(nb) columns, those past nb zero (and kept so)
    n_v = u_v.shape[0]
    n_w, nb = force.shape
    if width != batch_width(nb):
        raise ValueError("advance: the track–bridge state must have batch_width(B) columns")
    pq = np.empty((2 * n, width))
    # the track–bridge solves run on padded vectors: u rows each side
    u = factor.u
    u0 = np.zeros((n + 2 * u, width))
    load = np.zeros((n + 2 * u, width))
    work = np.zeros((4, width))  # the closure's sums (two_ended_solve)
    ground_row = np.zeros(width)  # the step's ground accelerations, zero past nb
    pqv = np.empty((2 * n_v, nb))
    rv = np.empty((n_v, nb))
    u_v0 = np.empty((n_v, nb))
    delta0 = np.empty((n_w, nb))
    compression = np.zeros((n_w, nb))  # delta0 - D F at the Newton's forces: < 0 is the wheel's lift
    flex = np.empty((n_w, n_w))
    newton = newton_scratch(n_w, LANES)
    newton_1 = newton_scratch(n_w, 1)
    whole = np.empty((2, n_w), dtype=np.int64)  # the Jacobian in one block
    whole[0, :] = 0
    whole[1, :] = n_w
    scale = np.empty(n_w)
    tmp = np.empty((n_v, nb))
    u_next = np.empty((n_v, nb))
    stop_cars = np.zeros(max(len(stops.car), 1), dtype=np.bool_)
    stop_idx = np.zeros(len(stops.car), dtype=np.int64)
    # p = a0 u + a2 v + a3 a and q = a1 u + a4 v + a5 a of the state: formed here for the first
    # step, then by the Newmark update of each step for the next
    for i in range(n):
        for b in range(width):
            pq[i, b] = a0 * u_b[i, b] + a2 * v_b[i, b] + a3 * a_b[i, b]
            pq[n + i, b] = a1 * u_b[i, b] + a4 * v_b[i, b] + a5 * a_b[i, b]
    for s in range(k_steps):
        step = n0 + s
        # -- track–bridge predictor: Kb u0 = M p + C q - M iota a_g
        for b in range(nb):
            ground_row[b] = ground[s, b]
        mass_damping_times(ell_j, ell_m, ell_c, pq, m_iota, ground_row, u0, u)
        two_ended_solve(factor, u0, 0, n - 1, work)
        any_on = False
        for w in range(n_w):
            any_on = any_on or on[s, w]
        if sprung:
            # -- train predictor: Kv u_v0 = M p + C q + B^T P0 - M iota a_g
            for i in range(n_v):
                for b in range(nb):
                    pqv[i, b] = a0 * u_v[i, b] + a2 * v_v[i, b] + a3 * a_v[i, b]
                    pqv[n_v + i, b] = a1 * u_v[i, b] + a4 * v_v[i, b] + a5 * a_v[i, b]
            dense_times(mc_v_t, mc_span, pqv, rv)
            for i in range(n_v):
                for b in range(nb):
                    rv[i, b] = rv[i, b] + static_load[i] - m_iota_v[i] * ground[s, b]
            dense_times(kinv_t, kinv_span, rv, u_v0)
            for w in range(n_w):
                for b in range(nb):
                    rail = 0.0
                    for a in range(4):
                        rail += shape[s, w, a] * u0[u + dofs[s, w, a], b]
                    delta0[w, b] = (u_vs_w[w, b] + u_v0[wheel_dofs[w], b]) - rail - r[s, w, b]
            # -- condensed flexibility D = B Kv^-1 B^T + N Kb^-1 N^T + L (shared by the columns)
            for j in range(n_w):
                for k in range(n_w):
                    flex[j, k] = h[j, k]
                flex[j, j] += local[s, j]
            for j in range(n_w):  # N G N^T is symmetric: the upper triangle, mirrored
                if not on[s, j]:
                    continue
                for k in range(j, n_w):
                    if not on[s, k]:
                        continue
                    acc = 0.0
                    for a in range(4):
                        inner = 0.0
                        for c in range(4):
                            inner += columns[pos[s, j, a], slots[s, k, c]] * shape[s, k, c]
                        acc += shape[s, j, a] * inner
                    flex[j, k] += acc
                    if k != j:
                        flex[k, j] += acc
            # -- Newton on F = f(delta0 - D F), the columns side by side
            bounds = jacobian_bounds(flex, law.blocks, law.coupling_limit, whole, scale)
            status = contact_forces(law, flex, delta0, force, newton, newton_1, stats, bounds, whole)
            if status != OK:
                stats.status[0] = status
                stats.status[1] = step + 1
                return s
            if picks.compression:
                _compression(delta0, flex, force, compression)
            # -- train corrector u_v = u_v0 - Kv^-1 B^T F; where a suspension went past a stop, the
            # column's step again with its stops (ttbsim.integrate.kernel.stops); Newmark update
            dense_times(kinv_w_t, kinv_w_span, force, tmp)
            for i in range(n_v):
                for b in range(nb):
                    u_next[i, b] = u_v0[i, b] - tmp[i, b]
            if stops.on:
                for b in range(nb):
                    status = stops_column(b, law, stops, flex, delta0, u_v0, u_next, force, compression, kinv_w_t,
                                          stats, stop_cars, stop_idx)
                    if status != OK:
                        stats.status[0] = status
                        stats.status[1] = step + 1
                        return s
            for i in range(n_v):
                for b in range(nb):
                    u_new = u_next[i, b]
                    a_new = a0 * (u_new - u_v[i, b]) - a2 * v_v[i, b] - a3 * a_v[i, b]
                    v_v[i, b] = v_v[i, b] + dt * ((1.0 - gamma) * a_v[i, b] + gamma * a_new)
                    a_v[i, b] = a_new
                    u_v[i, b] = u_new
        # -- track–bridge corrector u = u0 + Kb^-1 N^T F, Newmark update
        first, last = n, 0
        if any_on:
            for w in range(n_w):
                for a in range(4):
                    d = dofs[s, w, a]
                    first = min(first, d)
                    last = max(last, d)
                    for b in range(nb):
                        load[u + d, b] += shape[s, w, a] * force[w, b]
            two_ended_solve(factor, load, first, last, work)
        finite = _update_track(coef, u0, load, u, u_b, v_b, a_b, pq)
        for i in range(n_v):
            for b in range(nb):
                finite &= u_v[i, b] - u_v[i, b] == 0.0
        if not finite:
            stats.status[0] = STATE_NOT_FINITE
            stats.status[1] = step + 1
            return s
        _record(s, picks, ground, u_b, v_b, a_b, u_v, v_v, a_v, force, compression)
    return k_steps
