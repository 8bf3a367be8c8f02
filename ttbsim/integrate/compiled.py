"""The compiled time loop: :func:`ttbsim.integrate.kernel.advance` fed a chunk at a time.

:class:`CompiledLoop` takes a :class:`~ttbsim.integrate.stepper.CoupledStepper` (its matrices,
factor, contact law and rail-compliance cache) and its initial state, moves the track–bridge into
the solver's ordering, and per chunk computes in numpy what depends only on time — wheel positions,
shape functions, irregularity, the rail-compliance slots — before the kernel integrates the chunk.
Positions and times are computed with the very expressions of ``CoupledStepper.contact_geometry``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from ttbsim.integrate import kernel
from ttbsim.integrate.stepper import (
    CoupledStepper,
    State,
    force_not_finite,
    not_converged,
    state_not_finite,
)


def _ell(union: sp.csr_array) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M + iC (CSR, sorted) row by row, padded to its longest row: columns, M values, C values.

    Padding entries point at the row itself with zero values (see kernel.mass_damping_times); the
    entries of a row keep their CSR order, so the sums are the CSR sums to the bit.
    """
    n = union.shape[0]
    counts = np.diff(union.indptr)
    length = int(counts.max()) if n else 0
    cols = np.repeat(np.arange(n, dtype=np.int64)[:, None], length, axis=1)
    m = np.zeros((n, length))
    c = np.zeros((n, length))
    slot = np.arange(union.nnz) - np.repeat(union.indptr[:-1], counts)
    row = np.repeat(np.arange(n), counts)
    cols[row, slot] = union.indices
    m[row, slot] = union.data.real
    c[row, slot] = union.data.imag
    return cols, m, c


@contextmanager
def vectorising() -> Iterator[None]:
    """LLVM's SLP vectoriser on while the kernel compiles (numba leaves it off by default).

    The kernel's batch substitutions hold a group of columns in locals (kernel.LANES); only the SLP
    vectoriser packs those into vector operations (a micro-benchmark of a forward pass over
    half the rows, 8 columns: 53 µs without, 15 µs with). numba reads the setting each time it builds an
    optimisation pipeline, so switching it on around the call scopes it to what compiles inside —
    the kernel, on its first call — and leaves the rest of the process's numba code as it was. It
    changes no result: SLP packs independent lanes, it does not reorder a lane's arithmetic, and
    tests/integration/test_kernel.py holds the kernel to the numpy reference and a batch column
    bitwise to its run alone. What it cannot guard, and what would cost speed only: a kernel
    compiled outside this context (numba's cache does not key on the setting), numba reloading its
    configuration from changed NUMBA_* environment variables mid-compile, or threads compiling
    other numba code at the same moment (the setting is process-wide).
    """
    before = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = before


@dataclass(frozen=True)
class Chunk:
    """Recorded channels of the steps n0 + 1 .. n0 + k: (k, B) ground and (k, B, width) others."""

    ground: np.ndarray
    carbody: np.ndarray | None
    force: np.ndarray
    mid_u: np.ndarray
    mid_a: np.ndarray


class CompiledLoop:
    """The state of a run (or batch) in the kernel's layout, advanced a chunk per :meth:`advance`."""

    def __init__(self, stepper: CoupledStepper, state: State) -> None:
        self.stepper = st = stepper
        tb, train, c = st.tb, st.train, st.c
        solver = st.solver_b
        perm, self.inv = solver.perm, solver.inverse_perm
        # M and C in the solver's ordering, on the union of their patterns: M + iC holds both
        union = sp.csr_array(sp.csr_array(tb.mass, dtype=complex) + 1j * sp.csr_array(tb.damping))[perm][:, perm]
        union = sp.csr_array(union)
        union.sort_indices()
        f = solver.two_ended()
        factor = (f.m, f.rows, f.cols, f.inv_diag, f.border_t, f.border_b, f.sep)
        self.coef = np.array([c.dt, c.gamma, c.a0, c.a2, c.a3, c.a1, c.a4, c.a5])
        self.tb_args = (*_ell(union), np.ascontiguousarray(st.m_iota_b[perm]), factor)
        n_w = train.n_wheelsets
        if st.sprung:
            w = train.wheelset_dofs
            self.train_args = (True, np.ascontiguousarray(st.mc_v.T), np.ascontiguousarray(st.kinv_v.T),
                               np.ascontiguousarray(st.kinv_v_w.T), np.ascontiguousarray(st.u_vs[w]),
                               st.static_load_v.copy(), st.m_iota_v.copy(), np.ascontiguousarray(st.h),
                               np.asarray(w, dtype=np.int64))
            ct = st.contact
            model = kernel.HERTZ if ct.model == "hertz" else kernel.LINEARIZED
            self.law_args = (model, bool(ct.separation), np.asarray(ct.g_coeff, dtype=float),
                             np.asarray(ct.stiffness_n_per_m, dtype=float), float(st.tolerance_n),
                             int(st.max_iterations))
            body = np.asarray(train.carbody_dofs, dtype=np.int64)
        else:  # moving forces: no train state, no contact law
            z1, z2 = np.zeros(1), np.zeros((1, 1))
            self.train_args = (False, z2, z2, np.zeros((n_w, 1)), np.zeros(n_w), z1, z1,
                               np.zeros((n_w, n_w)), np.zeros(n_w, dtype=np.int64))
            self.law_args = (kernel.HERTZ, False, np.ones(n_w), np.ones(n_w), 1.0, 1)
            body = np.zeros(0, dtype=np.int64)
        self.body = body
        self.mid = np.ascontiguousarray(self.inv[tb.midspan_dofs()], dtype=np.int64)
        self.dofs_perm = self.inv[st.element_dofs]
        nb = st.batch_size
        width = kernel.batch_width(nb)

        def padded(x: np.ndarray) -> np.ndarray:  # the track–bridge columns to whole lane groups
            out = np.zeros((x.shape[0], width))
            out[:, :nb] = x[perm]
            return out

        self.state = (padded(state.u_b), padded(state.v_b), padded(state.a_b), np.ascontiguousarray(state.u_v),
                      np.ascontiguousarray(state.v_v), np.ascontiguousarray(state.a_v),
                      np.ascontiguousarray(state.force_n))
        self.stats = np.zeros(4, dtype=np.int64)

    def geometry(self, n0: int, k: int) -> tuple:
        st = self.stepper
        t = (np.arange(n0, n0 + k) + 1) * st.c.dt
        x = st.train.wheelset_x0_m[None, :] + st.speed * t[:, None]
        element, xi, on = st.tb.layout.locate(x)
        shape = np.ascontiguousarray(st.tb.shape(xi) * on[:, :, None])
        pos = st.element_rail_pos[element]
        slots = np.zeros(pos.shape, dtype=np.int64)
        if np.any(on):
            slots[on] = st.compliance.ensure(pos[on], n0)
        r = np.ascontiguousarray(st.profile(x))
        local = np.ascontiguousarray(st.tb.local_flexibility(xi) * on)
        return (shape, self.dofs_perm[element], slots, pos, on, r, local, st.compliance.columns)

    def advance(self, n0: int, k: int) -> Chunk:
        """Integrate the steps n0 + 1 .. n0 + k; raises SimulationError naming the failing step."""
        st = self.stepper
        nb = st.batch_size
        ground = np.ascontiguousarray(st.ground[n0 + 1:n0 + k + 1])
        n_w = st.train.n_wheelsets
        n_mid = len(self.mid)
        record = (self.mid, self.body, np.empty((k, nb, n_w)), np.empty((k, nb, len(self.body))),
                  np.empty((k, nb, n_mid)), np.empty((k, nb, n_mid)))
        self.stats[:] = 0
        with vectorising():
            kernel.advance(n0, k, self.coef, self.tb_args, self.train_args, self.law_args, self.geometry(n0, k),
                           ground, self.state, record, self.stats)
        status, failing = int(self.stats[0]), int(self.stats[1])
        st.newton_iterations += int(self.stats[2])
        st.max_newton_iterations = max(st.max_newton_iterations, int(self.stats[3]))
        if status != kernel.OK:
            t = failing * st.c.dt
            if status == kernel.STATE_NOT_FINITE:
                raise state_not_finite(failing, t)
            if status == kernel.FORCE_NOT_FINITE:
                raise force_not_finite(failing, t)
            raise not_converged(failing, t, st.max_iterations)
        _, _, force, body, mid_u, mid_a = record
        return Chunk(ground, body if st.sprung else None, force, mid_u, mid_a)

    def current_state(self) -> State:
        u_b, v_b, a_b, u_v, v_v, a_v, force = self.state
        inv, nb = self.inv, force.shape[1]
        return State(u_b[inv, :nb], v_b[inv, :nb], a_b[inv, :nb], u_v.copy(), v_v.copy(), a_v.copy(), force.copy())
