"""The compiled engine: :func:`ttbsim.integrate.kernel.advance` fed a chunk of steps at a time.

:class:`CompiledEngine` moves the system's matrices and state into the kernel's layout (the
track–bridge in the solver's ordering, padded to whole lane groups) and, per chunk, computes in
numpy what depends only on time — wheel positions, shape functions, irregularity (each
column's own profile), the
rail-compliance slots — before the kernel integrates the chunk. Positions and times are computed
with the very expressions of ``CoupledSystem.contact_geometry``.
"""

from __future__ import annotations

import hashlib
import pickle
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np
import scipy.sparse as sp

from ttbsim.integrate import kernel
from ttbsim.integrate.engine import Chunk, Engine
from ttbsim.integrate.failures import force_not_finite, not_converged, state_not_finite
from ttbsim.integrate.kernel import step as ks
from ttbsim.integrate.kernel import stops as kstops
from ttbsim.integrate.state import State
from ttbsim.integrate.system import CoupledSystem, PickTable
from ttbsim.io.atomic import write_text


def _ell(union: sp.csr_array) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M + iC (CSR, sorted) row by row, padded to its longest row: columns, M values, C values.

    Padding entries point at the row itself with zero values (see kernel.step.mass_damping_times); the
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
    vectoriser packs those into vector operations (about 3.5 times faster: docs/explanation/kernel.md). numba
    reads the setting each time it builds an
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


def _cache_folders() -> list[Path]:
    """Where numba keeps the compiled loop's cache: the folder its locator chose for the kernel's
    functions (all of them live in ttbsim.integrate.kernel) — beside the package, under
    NUMBA_CACHE_DIR, or numba's user-wide fallback for a read-only package — read from the
    dispatcher (a numba internal; the package's folders where it is missing)."""
    here = Path(__file__).resolve().parent
    folder = getattr(getattr(kernel.advance, "_cache", None), "_cache_path", None)
    return [Path(folder)] if folder else [here / "__pycache__", here / "kernel" / "__pycache__"]


def _remove_cache() -> int:
    """Remove the compiled loop's numba cache files; returns how many there were."""
    removed = 0
    for folder in _cache_folders():
        for path in list(folder.glob("*.nbi")) + list(folder.glob("*.nbc")):
            path.unlink(missing_ok=True)
            removed += 1
    return removed


_purged = False


def purge_stale_cache(exc: BaseException) -> bool:
    """Remove the compiled loop's numba cache files after ``exc`` arose loading them (an internal
    cache: the kernel is compiled again, nothing else changes); False if this process already did
    (the error is then not the cache's) or there was nothing to remove."""
    global _purged
    if _purged:
        return False
    _purged = True
    return _remove_cache() > 0


def kernel_sources_digest(package: Path | None = None) -> str:
    """SHA-256 of the sources the compiled loop is built from: the kernel's modules and the laws it
    compiles (ttbsim.contact.laws, ttbsim.model.stops), in ``package`` (a ttbsim folder; None: this one)."""
    here = (package or Path(__file__).resolve().parents[1]) / "integrate"
    digest = hashlib.sha256()
    for path in [*sorted((here / "kernel").glob("*.py")), here.parent / "contact" / "laws.py",
                 here.parent / "model" / "stops.py"]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


_checked = False


def drop_cache_of_other_sources() -> bool:
    """Remove the compiled loop's numba cache when it was built from other sources than this
    ttbsim's (once per process); True if it removed files.

    numba keys a cached function on its own file only: ``advance`` on kernel/step.py, not on the
    modules of the functions it calls (kernel/newton.py, kernel/substitution.py, the laws). A change
    in those alone — an edit, or an upgrade in place, which leaves numba's files behind — would load
    a loop compiled from the old code. So the cache folder keeps the digest of the sources it was
    built from (``kernel_sources_digest``), and files built from others are removed before the first
    call. Where the folder cannot be written, nothing is removed or stamped (numba's locator picks a
    writable folder for its own cache, so that is a folder numba does not use).
    """
    global _checked
    if _checked:
        return False
    _checked = True
    stamp = _cache_folders()[-1] / "ttbsim-kernel-sources.sha256"
    digest = kernel_sources_digest()
    try:
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        removed = _remove_cache()
        stamp.parent.mkdir(parents=True, exist_ok=True)
        write_text(stamp, digest + "\n")
    except OSError:
        return False
    return removed > 0


class CompiledEngine(Engine):
    """The state of a run (or batch) in the kernel's layout, advanced a chunk per :meth:`advance`.

    ``warm_up()`` compiles the kernel (or loads it from numba's cache) without stepping, so that a
    caller can time it apart from the loop; ``advance`` does it too on its first call.
    """

    name = "compiled"

    def __init__(self, system: CoupledSystem, ground_m_s2: np.ndarray, table: PickTable,
                 state: State | None = None) -> None:
        super().__init__(system, ground_m_s2, table)
        sy = system
        tb, train, c = sy.tb, sy.train, sy.c
        factor, perm = sy.two_ended
        self.inv = np.empty_like(perm)
        self.inv[perm] = np.arange(len(perm))
        # M and C in the solver's ordering, on the union of their patterns: M + iC holds both
        union = sp.csr_array(sp.csr_array(tb.mass, dtype=complex) + 1j * sp.csr_array(tb.damping))[perm][:, perm]
        union = sp.csr_array(union)
        union.sort_indices()
        self.coef = ks.Coefficients(c.dt, c.gamma, c.a0, c.a1, c.a2, c.a3, c.a4, c.a5)
        self.tb_args = ks.TrackBridge(*_ell(union), np.ascontiguousarray(sy.m_iota_b[perm]), factor)
        n_w = train.n_wheelsets
        if sy.sprung:
            w = train.wheelset_dofs
            mc_t, kinv_t, kinv_w_t = (np.ascontiguousarray(a.T) for a in (sy.mc_v, sy.kinv_v, sy.kinv_v_w))
            self.train_args = ks.Train(True, mc_t, kinv_t, kinv_w_t, ks.nonzero_spans(mc_t), ks.nonzero_spans(kinv_t),
                                       ks.nonzero_spans(kinv_w_t),
                                       sy.static_columns(sy.u_static_v[w], self.batch_size),
                                       sy.static_load_v.copy(), sy.m_iota_v.copy(), np.ascontiguousarray(sy.h),
                                       np.asarray(w, dtype=np.int64))
            ct = sy.contact
            self.law_args = ks.Law(ct.law.code, np.asarray(ct.g_coeff, dtype=float),
                                   np.asarray(ct.stiffness_n_per_m, dtype=float), float(sy.tolerance_n),
                                   int(sy.max_iterations), sy.jacobian_blocks, sy.jacobian_coupling_limit)
        else:  # moving forces: no train state, no contact law
            z1, z2 = np.zeros(1), np.zeros((1, 1))
            span = np.zeros((1, 2), dtype=np.int64)
            self.train_args = ks.Train(False, z2, z2, np.zeros((n_w, 1)), span, span, span, np.zeros((n_w, 1)), z1, z1,
                                       np.zeros((n_w, n_w)), np.zeros(n_w, dtype=np.int64))
            self.law_args = ks.Law(0, np.ones(n_w), np.ones(n_w), 1.0, 1, np.zeros((2, n_w), dtype=np.int64), 0.0)
        st = sy.stops
        if st is not None:
            i64 = [np.ascontiguousarray(a, dtype=np.int64) for a in (st.strokes.upper_z, st.strokes.upper_pitch)]
            self.stops_args = kstops.Stops(True, i64[0], i64[1], np.ascontiguousarray(st.strokes.lever_m, dtype=float),
                                           np.ascontiguousarray(st.strokes.lower_z, dtype=np.int64),
                                           np.ascontiguousarray(st.car, dtype=np.int64),
                                           *(np.ascontiguousarray(a, dtype=float) for a in (
                                               st.compression_clearance_m, st.extension_clearance_m,
                                               st.stiffness_n_per_m, st.hardening_deflection_m)),
                                           sy.stop_e, sy.stop_g, sy.stop_w)
        else:  # no stops: placeholders of the same types
            zi, zf, z2 = np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((1, 1))
            self.stops_args = kstops.Stops(False, zi, zi, zf, zi, zi, zf, zf, zf, zf, z2, z2, z2)
        # recorded columns: track–bridge indices into the solver's ordering
        track = table.source <= ks.A_B
        self.pick_index = np.where(track, self.inv[np.where(track, table.index, 0)], table.index).astype(np.int64)
        self.dofs_perm = self.inv[sy.element_dofs]
        nb = self.batch_size
        width = kernel.batch_width(nb)
        state = sy.initial_state(self.ground[0]) if state is None else state

        def padded(x: np.ndarray) -> np.ndarray:  # the track–bridge columns to whole lane groups
            out = np.zeros((x.shape[0], width))
            out[:, :nb] = x[perm]
            return out

        self.state = State(padded(state.u_b), padded(state.v_b), padded(state.a_b),
                              np.ascontiguousarray(state.u_v), np.ascontiguousarray(state.v_v),
                              np.ascontiguousarray(state.a_v), np.ascontiguousarray(state.force_n))

    @property
    def half_bandwidth(self) -> int:
        """The chain's, the ring cut open at its closure (ttbsim.integrate.banded.TwoEndedFactor)."""
        return self.tb_args.factor.u

    def geometry(self, n0: int, k: int) -> ks.Geometry:
        sy = self.system
        t = (np.arange(n0, n0 + k) + 1) * sy.c.dt
        x = sy.train.wheelset_x0_m[None, :] + sy.speed * t[:, None]
        element, xi, on = sy.tb.layout.locate(x)
        shape = np.ascontiguousarray(sy.tb.shape(xi) * on[:, :, None])
        pos = sy.element_rail_pos[element]
        slots = sy.compliance.slots_on(pos, on, n0)
        r = sy.static_columns(sy.irregularity(x), self.batch_size)  # (k, n_w, B)
        local = np.ascontiguousarray(sy.tb.local_flexibility(xi) * on)
        return ks.Geometry(shape, self.dofs_perm[element], slots, pos, on, r, local, sy.compliance.columns)

    def _call(self, n0: int, k: int) -> tuple[int, ks.Picks, ks.Stats]:
        nb = self.batch_size
        ground = np.ascontiguousarray(self.ground[n0 + 1:n0 + k + 1])
        picks = ks.Picks(self.table.source, self.pick_index, self.table.absolute,
                         np.empty((k, nb, self.table.width)), bool(np.any(self.table.source == ks.COMPRESSION)))
        stats = ks.Stats(np.zeros(3, dtype=np.int64), np.zeros(nb, dtype=np.int64), np.zeros(nb, dtype=np.int64))
        geometry = self.geometry(n0, max(k, 1))
        args = (n0, k, self.coef, self.tb_args, self.train_args, self.law_args, self.stops_args, geometry, ground,
                self.state, picks, stats)
        drop_cache_of_other_sources()
        with vectorising():
            try:
                done = kernel.advance(*args)
            except (AttributeError, ImportError, EOFError, pickle.UnpicklingError) as exc:
                # numba unpickles a cache index before it checks the index's source stamp: an index
                # left by another ttbsim (an upgrade in place leaves numba's files behind) that names
                # a type this version no longer has fails to load instead of being ignored. Such
                # files are stale by definition: remove them and compile afresh, once.
                if not purge_stale_cache(exc):
                    raise
                done = kernel.advance(*args)
        return done, picks, stats

    @property
    def first_in_process(self) -> bool:
        return len(kernel.advance.signatures) == 0

    def warm_up(self) -> float:
        """Compile the kernel for this engine's argument types (or load it from numba's cache) by a
        call of zero steps (its geometry that of one step: the same types); returns its wall time in
        seconds."""
        start = time.perf_counter()
        self._call(0, 0)
        return time.perf_counter() - start

    def _advance(self, n0: int, k: int) -> Chunk:
        done, picks, stats = self._call(n0, k)
        self.iterations += stats.iterations
        self.most = np.maximum(self.most, stats.most)
        status, failing = int(stats.status[0]), int(stats.status[1])
        failure = None
        if status != kernel.OK:
            t = failing * self.system.c.dt
            nb = self.batch_size
            if status == kernel.STATE_NOT_FINITE:
                s = self.state
                bad = ~(np.isfinite(s.u_b[:, :nb]).all(axis=0) & np.isfinite(s.u_v).all(axis=0))
                failure = state_not_finite(failing, t, tuple(int(j) for j in np.flatnonzero(bad)))
            elif status == kernel.FORCE_NOT_FINITE:
                failure = force_not_finite(failing, t, (int(stats.status[2]),))
            else:
                failure = not_converged(failing, t, self.system.max_iterations, (int(stats.status[2]),))
        return Chunk(picks.out[:done], failure)

    def load_state(self, state: State) -> None:
        perm, nb = self.system.two_ended[1], self.batch_size
        for mine, given in zip(self.state[:3], state[:3]):  # the track–bridge in the solver's ordering
            mine[:, :nb] = given[perm]
        for mine, given in zip(self.state[3:], state[3:]):
            mine[...] = given

    def current_state(self) -> State:
        u_b, v_b, a_b, u_v, v_v, a_v, force = self.state
        inv, nb = self.inv, force.shape[1]
        return State(u_b[inv, :nb], v_b[inv, :nb], a_b[inv, :nb], u_v.copy(), v_v.copy(), a_v.copy(), force.copy())
