"""Compiled time loop (numba): the step of :class:`~ttbsim.integrate.stepper.CoupledStepper`, a chunk of
steps per call.

The equations, the condensation onto the contact forces and the order of operations are those of
``CoupledStepper.step``, the numpy reference (kept for tests and for reading). What differs is where
the time goes: the reference spends a step in ~40 numpy calls and two LAPACK banded solves; here
one call advances a chunk of steps, the geometry of the whole chunk (shape functions, irregularity,
rail-compliance slots) is computed beforehand in numpy, and the rest runs compiled:

- the track–bridge state lives in the banded solver's (RCM) ordering, so the product M p + C q
  (one pass over the union of the two patterns, rows padded to one length), the banded
  substitutions and the Newmark update run over contiguous memory;
- the matrix is factored from both ends (banded.TwoEndedFactor), so each substitution is two
  independent chains of n/2 rows advanced side by side (a row's update waits for the row before;
  two chains fill each other's waits), in axpy form on the factor scaled by 1/U[j, j];
- a batch runs in lane groups of LANES columns: its substitutions eight rows (and two lane groups)
  at a time, one vector operation per band entry for all of them (see the block comment above
  two_ended_solve), its contact Newton side by side in the lanes too (see _contact_forces);
- the arrays are (n, B), batch columns innermost. No reduction runs across columns, and no
  floating-point contraction or reassociation is allowed (numba's default), so each column gets
  the same arithmetic whatever B: a batch column is bitwise the run alone.

Results agree with the reference to rounding, not bitwise (another factorisation order, sums in
another order: M p + C q row by row in the permuted order, M and C entry by entry, the
flexibility's upper triangle mirrored; a multiplication by 1/U[j, j] where LAPACK divides; the
Newton update through a Cholesky factor of our own, multiplied by the inverse pivots).
tests/integration/test_kernel.py says how far that goes and why (forces to 1e-9 of their peak,
displacements 1e-8, accelerations 1e-7; one step from the same state to 1e-12).

Measured (9-span ring, whole train on the bridge, one core, best of many short runs on this
shared host, whose wall times vary by ±20 %): ≈ 80–86 µs a step for one column, ≈ 140 µs for a
batch of 8 and ≈ 225–245 µs for 10 (two lane groups), against ≈ 450 µs for the numpy reference.
The parts, by micro-benchmarks on the same matrices: a substitution ≈ 22 µs for one column (T and
B side by side in axpy form), ≈ 28 µs for a lane group of 8 and ≈ 45–51 µs for two (a row at a
time, the lane group took ≈ 58); the contact Newton ≈ 10 µs a step for one column (three
iterations) and ≈ 30 µs for a lane group (≈ 72 a column at a time); M p + C q ≈ 16 µs for one
column, ≈ 25 for a group, ≈ 45 for two; the Newmark update ≈ 1, 10, 22 µs.
"""

from __future__ import annotations

import numba
import numpy as np

from ttbsim.contact.hertz import WHEELS_PER_AXLE

OK, STATE_NOT_FINITE, FORCE_NOT_FINITE, NOT_CONVERGED = 0, 1, 2, 3
HERTZ, LINEARIZED = 0, 1

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def mass_damping_times(ell_j, ell_m, ell_c, pq, m_iota, ground, out, off):
    """out[off + i] = (M p + C q)[i] - m_iota[i] ground, p = pq[:n] and q = pq[n:], pq (2n, width),
    ground (width,): one column, or whole lane groups (see the block comment above two_ended_solve),
    the lanes summed in locals.

    M and C are stored row by row on the union of their patterns, padded to the longest row (ELL:
    ell_j[i, k] the column, ell_m and ell_c the values; padding entries point at row i with zero
    values, which add exactly nothing): every row has the same trip count, so no branch at a
    row's end is mispredicted (≈ 30 % faster than CSR here, where rows hold 4 to 7 entries).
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
    for i in range(n):
        mi = m_iota[i]
        for group in range(width // LANES):
            g = group * LANES
            s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = 0.0
            for k in range(length):
                j = ell_j[i, k]
                m, c = ell_m[i, k], ell_c[i, k]
                s0 += m * pq[j, g] + c * pq[n + j, g]
                s1 += m * pq[j, g + 1] + c * pq[n + j, g + 1]
                s2 += m * pq[j, g + 2] + c * pq[n + j, g + 2]
                s3 += m * pq[j, g + 3] + c * pq[n + j, g + 3]
                s4 += m * pq[j, g + 4] + c * pq[n + j, g + 4]
                s5 += m * pq[j, g + 5] + c * pq[n + j, g + 5]
                s6 += m * pq[j, g + 6] + c * pq[n + j, g + 6]
                s7 += m * pq[j, g + 7] + c * pq[n + j, g + 7]
            out[off + i, g] = s0 - mi * ground[g]
            out[off + i, g + 1] = s1 - mi * ground[g + 1]
            out[off + i, g + 2] = s2 - mi * ground[g + 2]
            out[off + i, g + 3] = s3 - mi * ground[g + 3]
            out[off + i, g + 4] = s4 - mi * ground[g + 4]
            out[off + i, g + 5] = s5 - mi * ground[g + 5]
            out[off + i, g + 6] = s6 - mi * ground[g + 6]
            out[off + i, g + 7] = s7 - mi * ground[g + 7]


@_jit
def dense_times(a_t, x, out, column):
    """out = A @ x with A given transposed (a_t = A.T, C-contiguous), in axpy form, a column at a
    time through the contiguous scratch ``column`` (n,): the same sums for any number of columns."""
    n, nb = out.shape
    for b in range(nb):
        for i in range(n):
            column[i] = 0.0
        for j in range(a_t.shape[0]):
            xj = x[j, b]
            if xj != 0.0:
                for i in range(n):
                    column[i] += a_t[j, i] * xj
        for i in range(n):
            out[i, b] = column[i]


# -- the banded substitutions on the two-ended factor (ttbsim.integrate.banded.TwoEndedFactor) ----
#
# A system vector lives in z (n + 2u, width): row i at z[u + i], u rows of padding at each end, so
# that the band updates of the rows next to either end need no bound on k (they write zeros into the
# padding: their factor entries are zero there, as they are into the separator S from T's last and
# B's first rows). For one column a substitution is T's chain and B's chain advanced a row each in
# turn: the two are independent, so one fills the other's wait (a lane group is work enough on its
# own and runs T's chain, then B's). Indices are unsigned: numba then emits no negative-index
# wraparound, which would keep LLVM from vectorising the band updates.
#
# One column runs on the flat view (the band update vectorises along k). A batch runs in groups of
# LANES columns (width is padded to a multiple of LANES with zero columns, which stay zero): a row
# takes all lanes of its group with one vector operation per k, the lanes held in registers (8- or
# 16-tuples: _row8, _minus8) so that LLVM's SLP vectoriser can pack them (see
# compiled.vectorising); past a chain's first u rows, eight rows at a time (_lanes_block), and two
# lane groups together when there are two. Each lane gets exactly the operations of the one-column
# path, in the same order: a batch column is bitwise the run alone.

LANES = 8
U0, U1, U2, U3, U4, U5, U6, U7, U8 = (np.uint64(k) for k in range(9))
UP = np.uint64(2**64 - 1)  # -1 as an unsigned step: j + k UP == j - k, modulo 2**64
# Lane groups are named by tuples whose length is their width, constants numba compiles a function
# for each of: every lane loop then has a known trip count (see the Newton below).
ONE = (0,)
GROUP = (0, 0, 0, 0, 0, 0, 0, 0)  # len(GROUP) == LANES


@numba.njit(inline="always")
def _axpy_row(coef, inv_diag, z, u, j, up):
    """Row j of a band pass of one column (z flat, padded), its value final: z[j -/+ k] -=
    coef[j, k] z[j] for k = 1..u (up: the rows before j), then z[j] *= inv_diag[j]."""
    o = u + j
    yj = z[o]
    for k in range(u):
        kk = np.uint64(k) + np.uint64(1)
        if up:
            z[o - kk] -= coef[j, kk] * yj
        else:
            z[o + kk] -= coef[j, kk] * yj
    z[o] = yj * inv_diag[j]


@_jit
def _chains_1(rows, cols, inv_diag, z, u, m, first, last, forward):
    """The band passes of one column (z flat, padded): T and B side by side, a row of each in turn."""
    n = np.uint64(z.shape[0]) - u - u
    b0 = m + u
    one = np.uint64(1)
    if forward:  # U^T y = z: T down from `first`, B up from `last`
        t_first = min(first, m)
        b_last = max(last, b0 - one)  # below b0: B's part of z is zero
        len_t = m - t_first
        len_b = b_last + one - b0
        for t in range(max(len_t, len_b)):
            tt = np.uint64(t)
            if tt < len_t:
                _axpy_row(rows, inv_diag, z, u, t_first + tt, False)
            if tt < len_b:
                _axpy_row(rows, inv_diag, z, u, b_last - tt, True)
    else:  # U x = y: T up from S, B down from S
        len_b = n - b0
        for t in range(max(m, len_b)):
            tt = np.uint64(t)
            if tt < m:
                _axpy_row(cols, inv_diag, z, u, m - one - tt, True)
            if tt < len_b:
                _axpy_row(cols, inv_diag, z, u, b0 + tt, False)


# A lane group's values of one row are an 8-tuple in registers: _row8 loads them, _put8 stores them
# (all loads of a row update before its stores: LLVM packs the lanes without proving the rows apart).


@numba.njit(inline="always")
def _row8(z, o, g):
    """The lanes g .. g + 7 of row o of z, as a tuple."""
    return (z[o, g], z[o, g + U1], z[o, g + U2], z[o, g + U3], z[o, g + U4], z[o, g + U5], z[o, g + U6],
            z[o, g + U7])


@numba.njit(inline="always")
def _put8(z, o, g, s):
    """z[o, g .. g + 7] = s."""
    z[o, g] = s[0]
    z[o, g + U1] = s[1]
    z[o, g + U2] = s[2]
    z[o, g + U3] = s[3]
    z[o, g + U4] = s[4]
    z[o, g + U5] = s[5]
    z[o, g + U6] = s[6]
    z[o, g + U7] = s[7]


@numba.njit(inline="always")
def _minus8(s, w, x):
    """s - w x, lane by lane, w one number."""
    return (s[0] - w * x[0], s[1] - w * x[1], s[2] - w * x[2], s[3] - w * x[3], s[4] - w * x[4],
            s[5] - w * x[5], s[6] - w * x[6], s[7] - w * x[7])


@numba.njit(inline="always")
def _row16(z, o, g):
    """The lanes g .. g + 15 of row o of z (two lane groups), as a tuple."""
    return _row8(z, o, g) + _row8(z, o, g + U8)


@numba.njit(inline="always")
def _put16(z, o, g, s):
    """z[o, g .. g + 15] = s."""
    _put8(z, o, g, s[:8])
    _put8(z, o, g + U8, s[8:])


@numba.njit(inline="always")
def _minus16(s, w, x):
    """s - w x for 16 lanes, w one number."""
    return _minus8(s[:8], w, x[:8]) + _minus8(s[8:], w, x[8:])


@_jit
def _lanes_row(coef, z, u, j, g, kmax, below):
    """Row j of a band pass for the LANES columns g.. of z, in dot form: z[j] -= coef[i, k] z[i] over
    the kmax rows i = j -/+ k it depends on (below: i = j - k; else i = j + k; the weight is
    coef[i, k] either way), nearest last — the order in which the axpy form's updates reach row j.
    z holds the rows unscaled until the pass ends (_scale_rows)."""
    o = u + j
    s = _row8(z, o, g)
    for step in range(kmax):
        k = kmax - np.uint64(step)
        r = j - k if below else j + k
        s = _minus8(s, coef[r, k], _row8(z, u + r, g))
    _put8(z, o, g, s)


@numba.njit(inline="always")
def _lanes_block(coef, z, u, j, g, e, row, put, minus):
    """Rows j, j + e, ..., j + 7e of a band pass (e = U1 down the chain, UP up), each exactly as
    _lanes_row with kmax = u: a row of the block gathers from the rows j - e, ..., j - u e that row
    j gathers from, but for the block's own rows before it;
    each of those is loaded once for all eight (an eighth of the loads a row), and the eight sums
    are eight independent chains (one row's u subtractions in order are a chain of their latency;
    a lane group's solve, measured: ≈ 58 µs a row at a time, ≈ 40 four rows a block, ≈ 28 eight,
    no better with sixteen). The block's own rows, its nearest terms, come last, in order. row,
    put and minus: the helpers of one lane group or two (_row8 or _row16, ...)."""
    o = u + j
    s0 = row(z, o, g)
    s1 = row(z, o + e, g)
    s2 = row(z, o + U2 * e, g)
    s3 = row(z, o + U3 * e, g)
    s4 = row(z, o + U4 * e, g)
    s5 = row(z, o + U5 * e, g)
    s6 = row(z, o + U6 * e, g)
    s7 = row(z, o + U7 * e, g)
    for step in range(u):  # the source r = j - m e is row q's term k = m + q
        m = u - np.uint64(step)
        r = j - m * e
        x = row(z, u + r, g)
        s0 = minus(s0, coef[r, m], x)
        if m + U1 <= u:
            s1 = minus(s1, coef[r, m + U1], x)
        if m + U2 <= u:
            s2 = minus(s2, coef[r, m + U2], x)
        if m + U3 <= u:
            s3 = minus(s3, coef[r, m + U3], x)
        if m + U4 <= u:
            s4 = minus(s4, coef[r, m + U4], x)
        if m + U5 <= u:
            s5 = minus(s5, coef[r, m + U5], x)
        if m + U6 <= u:
            s6 = minus(s6, coef[r, m + U6], x)
        if m + U7 <= u:
            s7 = minus(s7, coef[r, m + U7], x)
    j1, j2, j3, j4, j5, j6 = j + e, j + U2 * e, j + U3 * e, j + U4 * e, j + U5 * e, j + U6 * e
    s1 = minus(s1, coef[j, U1], s0)
    s2 = minus(minus(s2, coef[j, U2], s0), coef[j1, U1], s1)
    s3 = minus(minus(minus(s3, coef[j, U3], s0), coef[j1, U2], s1), coef[j2, U1], s2)
    s4 = minus(minus(minus(minus(s4, coef[j, U4], s0), coef[j1, U3], s1), coef[j2, U2], s2),
                 coef[j3, U1], s3)
    s5 = minus(minus(minus(minus(minus(s5, coef[j, U5], s0), coef[j1, U4], s1), coef[j2, U3], s2),
                         coef[j3, U2], s3), coef[j4, U1], s4)
    s6 = minus(minus(minus(minus(minus(minus(s6, coef[j, U6], s0), coef[j1, U5], s1),
                                         coef[j2, U4], s2), coef[j3, U3], s3), coef[j4, U2], s4),
                 coef[j5, U1], s5)
    s7 = minus(minus(minus(minus(minus(minus(minus(s7, coef[j, U7], s0), coef[j1, U6], s1),
                                                 coef[j2, U5], s2), coef[j3, U4], s3), coef[j4, U3], s4),
                         coef[j5, U2], s5), coef[j6, U1], s6)
    put(z, o, g, s0)
    put(z, o + e, g, s1)
    put(z, o + U2 * e, g, s2)
    put(z, o + U3 * e, g, s3)
    put(z, o + U4 * e, g, s4)
    put(z, o + U5 * e, g, s5)
    put(z, o + U6 * e, g, s6)
    put(z, o + U7 * e, g, s7)


@_jit
def _lanes_rows8(coef, z, u, j, g, e):
    """_lanes_block for one lane group (a function of its own, compiled once for both directions)."""
    _lanes_block(coef, z, u, j, g, e, _row8, _put8, _minus8)


@_jit
def _lanes_rows16(coef, z, u, j, g, e):
    """_lanes_block for two lane groups together."""
    _lanes_block(coef, z, u, j, g, e, _row16, _put16, _minus16)


@_jit
def _scale_rows(inv_diag, z, u, lo, hi):
    """z[j] *= inv_diag[j] for the rows lo <= j < hi, every column."""
    for t in range(lo, hi):
        j = np.uint64(t)
        d = inv_diag[j]
        for b in range(z.shape[1]):
            z[u + j, b] *= d


@_jit
def _lanes_chain(coef, z, u, start, count, g, below, wide):
    """count rows of a band pass for the lane group g.. (and g + LANES.. if wide), from row start
    down (below) or up: the t-th gathers from the min(u, t) rows before it in the chain; past the
    first u, eight at a time. (The row functions are called, not inlined: inlined at every call
    site they had tripled the kernel's compile time, 12 against 31 s for the substitutions, and
    cost no less at run time.)"""
    t = U0
    while t < count:
        j = start + t if below else start - t
        if t >= u and t + U7 < count:
            e = U1 if below else UP
            if wide:
                _lanes_rows16(coef, z, u, j, g, e)
            else:
                _lanes_rows8(coef, z, u, j, g, e)
            t += U8
        else:
            _lanes_row(coef, z, u, j, g, min(u, t), below)
            if wide:
                _lanes_row(coef, z, u, j, g + U8, min(u, t), below)
            t += U1


@_jit
def _chains_lanes(rows, cols, inv_diag, z, u, m, first, last, forward):
    """The band passes of a batch: two lane groups at a time (a last one left over alone), T's
    chain then B's.

    The operations of _chains_1, each lane's in the same order, but gathered by the row that
    receives them (dot form) rather than scattered by the row that gives them (axpy form): a row's
    lanes are summed in registers and stored once, instead of u rows loaded and stored per row.
    Rows that are zero on entry (before first, after last) give nothing, so they are left out as
    the axpy form skips them. The eight-row blocks give the vector units enough independent work,
    so T and B are not interleaved here (measured: interleaved, a lane group's solve took 58 µs
    against 42 with four-row blocks).
    """
    n = np.uint64(z.shape[0]) - u - u
    b0 = m + u
    one = np.uint64(1)
    groups = z.shape[1] // LANES
    if forward:
        t_first = min(first, m)
        b_last = max(last, b0 - one)
        len_t = m - t_first
        len_b = b_last + one - b0
        for group in range(0, groups, 2):
            g, wide = np.uint64(group * LANES), group + 1 < groups
            _lanes_chain(rows, z, u, t_first, len_t, g, True, wide)  # T down: a row gathers from those above
            _lanes_chain(rows, z, u, b_last, len_b, g, False, wide)  # B up: from those below
        _scale_rows(inv_diag, z, u, t_first, m)
        _scale_rows(inv_diag, z, u, b0, b_last + one)
    else:
        len_b = n - b0
        for group in range(0, groups, 2):
            g, wide = np.uint64(group * LANES), group + 1 < groups
            _lanes_chain(cols, z, u, m - one, m, g, False, wide)  # T up
            _lanes_chain(cols, z, u, b0, len_b, g, True, wide)  # B down
        _scale_rows(inv_diag, z, u, np.uint64(0), m)
        _scale_rows(inv_diag, z, u, b0, n)


@_jit
def _separator(border_t, border_b, sep, z, u, m, work):
    """Between the passes: x_S = L_ss^-T L_ss^-1 (z_S - L_st y_T - L_sb y_B), then T's last and
    B's first u rows lose the border's share, y -= L_st^T x_S and L_sb^T x_S."""
    width = z.shape[1]
    b0 = m + u
    one = np.uint64(1)
    for s in range(u):
        for b in range(width):
            acc = z[u + m + s, b]
            for c in range(u):
                acc -= border_t[s, c] * z[m + c, b]
            for c in range(u):
                acc -= border_b[s, c] * z[u + b0 + c, b]
            for c in range(s):
                acc -= sep[s, c] * work[c, b]
            work[s, b] = acc / sep[s, s]
    for r in range(u):
        s = u - one - np.uint64(r)
        for b in range(width):
            acc = work[s, b]
            for c in range(s + one, u):
                acc -= sep[c, s] * z[u + m + c, b]
            z[u + m + s, b] = acc / sep[s, s]
    for c in range(u):
        for b in range(width):
            acc_t = 0.0
            acc_b = 0.0
            for s in range(u):
                xs = z[u + m + s, b]
                acc_t += border_t[s, c] * xs
                acc_b += border_b[s, c] * xs
            z[m + c, b] -= acc_t
            z[u + b0 + c, b] -= acc_b


@_jit
def two_ended_solve(factor, z, first, last, work):
    """z <- A^-1 z in place (layout above); rows outside first..last are zero on entry (the
    forward passes skip them). factor = (m, rows, cols, inv_diag, border_t, border_b, sep) of
    TwoEndedFactor; work is (u, width) scratch."""
    m_, rows, cols, inv_diag, border_t, border_b, sep = factor
    if z.shape[1] != 1 and z.shape[1] % LANES != 0:
        raise ValueError("two_ended_solve: the width must be 1 or whole lane groups (batch_width)")
    u = np.uint64(rows.shape[1] - 1)
    m = np.uint64(m_)
    lo, hi = np.uint64(first), np.uint64(last)
    if z.shape[1] == 1:
        flat = z.reshape(z.shape[0])
        _chains_1(rows, cols, inv_diag, flat, u, m, lo, hi, True)
        _separator(border_t, border_b, sep, z, u, m, work)
        _chains_1(rows, cols, inv_diag, flat, u, m, lo, hi, False)
    else:
        _chains_lanes(rows, cols, inv_diag, z, u, m, lo, hi, True)
        _separator(border_t, border_b, sep, z, u, m, work)
        _chains_lanes(rows, cols, inv_diag, z, u, m, lo, hi, False)


@_jit
def _update_track(coef, u0, load, off, u, v, a, pq):
    """u = u0 + load (rows off.. of the padded u0 and load; load left zero), the Newmark update of
    v and a, and p, q of the new state for the next step's right-hand side; False if any new
    displacement is not finite. All arrays have the same width, so one flat loop does it."""
    dt, gamma, a0, a2, a3, a1, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7]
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


@_jit
def batch_width(nb):
    """Columns of the track–bridge arrays for a batch of nb: 1, or nb rounded up to whole lane groups."""
    return 1 if nb == 1 else LANES * ((nb + LANES - 1) // LANES)


# -- the contact Newton, a lane group of columns at a time ------------------------------------------
#
# The Newton's arrays are (n_w, W) or (n_w, n_w, W): the W columns of a lane group innermost. W is
# the length of the tuple `tag` (ONE or GROUP), a constant numba compiles each function for, so that
# every lane loop has a known trip count (for W = LANES, whole vector operations without remainder
# loops; for W = 1, no loop at all and the entries' own loops vectorise instead). Each entry gets the
# same operations in the same order whatever W: a batch column is bitwise the column alone.

# The lane helpers: x, y, dst are a lane group's values (1-d views of len(tag)); each loads all its
# lanes into locals before it stores any, so that LLVM need not prove dst apart from x and y (it
# cannot, for views of one array) before it packs the lanes into vector operations (measured on the
# factor's update, 8 lanes: 20 µs as a loop over b, 4.3 µs so).


@numba.njit(inline="always")
def _sub_product(dst, x, y, tag):
    """dst -= x y, lane by lane."""
    if len(tag) == 1:
        dst[0] -= x[0] * y[0]
    else:
        x0, x1, x2, x3, x4, x5, x6, x7 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
        y0, y1, y2, y3, y4, y5, y6, y7 = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
        d0, d1, d2, d3, d4, d5, d6, d7 = dst[0], dst[1], dst[2], dst[3], dst[4], dst[5], dst[6], dst[7]
        dst[0] = d0 - x0 * y0
        dst[1] = d1 - x1 * y1
        dst[2] = d2 - x2 * y2
        dst[3] = d3 - x3 * y3
        dst[4] = d4 - x4 * y4
        dst[5] = d5 - x5 * y5
        dst[6] = d6 - x6 * y6
        dst[7] = d7 - x7 * y7


@numba.njit(inline="always")
def _add_scaled(dst, s, y, tag):
    """dst += s y, s one number for every lane."""
    if len(tag) == 1:
        dst[0] += s * y[0]
    else:
        y0, y1, y2, y3, y4, y5, y6, y7 = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
        d0, d1, d2, d3, d4, d5, d6, d7 = dst[0], dst[1], dst[2], dst[3], dst[4], dst[5], dst[6], dst[7]
        dst[0] = d0 + s * y0
        dst[1] = d1 + s * y1
        dst[2] = d2 + s * y2
        dst[3] = d3 + s * y3
        dst[4] = d4 + s * y4
        dst[5] = d5 + s * y5
        dst[6] = d6 + s * y6
        dst[7] = d7 + s * y7


@numba.njit(inline="always")
def _scale(dst, x, tag):
    """dst *= x, lane by lane."""
    if len(tag) == 1:
        dst[0] *= x[0]
    else:
        x0, x1, x2, x3, x4, x5, x6, x7 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
        d0, d1, d2, d3, d4, d5, d6, d7 = dst[0], dst[1], dst[2], dst[3], dst[4], dst[5], dst[6], dst[7]
        dst[0] = d0 * x0
        dst[1] = d1 * x1
        dst[2] = d2 * x2
        dst[3] = d3 * x3
        dst[4] = d4 * x4
        dst[5] = d5 * x5
        dst[6] = d6 * x6
        dst[7] = d7 * x7


@numba.njit(inline="always")
def _scaled_product(dst, x, s, y, tag):
    """dst = x s y (in that order), s one number for every lane."""
    if len(tag) == 1:
        dst[0] = x[0] * s * y[0]
    else:
        x0, x1, x2, x3, x4, x5, x6, x7 = x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
        y0, y1, y2, y3, y4, y5, y6, y7 = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
        dst[0] = x0 * s * y0
        dst[1] = x1 * s * y1
        dst[2] = x2 * s * y2
        dst[3] = x3 * s * y3
        dst[4] = x4 * s * y4
        dst[5] = x5 * s * y5
        dst[6] = x6 * s * y6
        dst[7] = x7 * s * y7


@_jit
def _law(model, separation, g_coeff, k_lin, comp, f, k, tag):
    """Axle force and slope of every wheelset and lane (see ttbsim.contact.hertz.AxleContact.force_and_slope)."""
    for w in range(comp.shape[0]):
        g = g_coeff[w]
        kl = WHEELS_PER_AXLE * k_lin[w]
        for b in range(len(tag)):
            d = comp[w, b]
            if model == HERTZ:
                root = np.sqrt(max(d, 0.0) / g)
                f[w, b] = WHEELS_PER_AXLE * root**3
                k[w, b] = WHEELS_PER_AXLE * 1.5 * root / g
            elif separation and d <= 0.0:
                f[w, b] = 0.0
                k[w, b] = 0.0
            else:
                f[w, b] = kl * d
                k[w, b] = kl


@_jit
def _times(a, x, out, tag):
    """out = A x for every lane, A (n, n): each out[i, b] summed over j in order, j outermost (the
    sums advance side by side, none waits on its own last term)."""
    n = a.shape[0]
    for i in range(n):
        for b in range(len(tag)):
            out[i, b] = 0.0
    for j in range(n):
        for i in range(n):
            _add_scaled(out[i], a[i, j], x[j], tag)


@numba.njit(inline="always")
def _minus8_lanes(s, w, x):
    """s - w x, lane by lane, w a tuple too."""
    return (s[0] - w[0] * x[0], s[1] - w[1] * x[1], s[2] - w[2] * x[2], s[3] - w[3] * x[3],
            s[4] - w[4] * x[4], s[5] - w[5] * x[5], s[6] - w[6] * x[6], s[7] - w[7] * x[7])


@_jit
def _factor_lanes(a, ok):
    """_factor for a lane group (a (n, n, LANES)): left-looking too, four entries of a row at a time,
    each lane vector summed in registers (4.2 µs where right-looking took 6.2, n = 32)."""
    n = a.shape[0]
    z = U0
    for r in range(n):
        j = r
        while j + 3 < n:
            s0, s1, s2, s3 = _row8(a[r], j, z), _row8(a[r], j + 1, z), _row8(a[r], j + 2, z), _row8(a[r], j + 3, z)
            for i in range(r):
                w = _row8(a[i], r, z)
                s0 = _minus8_lanes(s0, w, _row8(a[i], j, z))
                s1 = _minus8_lanes(s1, w, _row8(a[i], j + 1, z))
                s2 = _minus8_lanes(s2, w, _row8(a[i], j + 2, z))
                s3 = _minus8_lanes(s3, w, _row8(a[i], j + 3, z))
            _put8(a[r], j, z, s0)
            _put8(a[r], j + 1, z, s1)
            _put8(a[r], j + 2, z, s2)
            _put8(a[r], j + 3, z, s3)
            j += 4
        while j < n:
            s = _row8(a[r], j, z)
            for i in range(r):
                s = _minus8_lanes(s, _row8(a[i], r, z), _row8(a[i], j, z))
            _put8(a[r], j, z, s)
            j += 1
        for b in range(LANES):
            d = a[r, r, b]
            ok[b] &= d > 0.0
            a[r, r, b] = 1.0 / np.sqrt(d)
        for j in range(r + 1, n):
            _scale(a[r, j], a[r, r], GROUP)


@_jit
def _factor(a, ok, tag):
    """a = U^T U in place on the upper triangle, a[i, i] = 1 / U[i, i]; ok[b] &= every pivot > 0.

    Every entry gets a[r, j] - sum over i < r of U[i, r] U[i, j], i ascending, then the scaling by
    1 / U[r, r]; the loops differ by width, the arithmetic not. Both widths are left-looking, four
    entries of a row at a time, each summed in registers (one column: 1.8 µs for n = 32, where
    right-looking, whose row updates are too short to vectorise, took 4.3 and LAPACK's dpotrf with
    numba's copy 2.7; a lane group: _factor_lanes).
    """
    n = a.shape[0]
    if len(tag) == 1:
        a1 = a.reshape(n, n)
        for r in range(n):
            j = r
            while j + 3 < n:
                s0, s1, s2, s3 = a1[r, j], a1[r, j + 1], a1[r, j + 2], a1[r, j + 3]
                for i in range(r):
                    w = a1[i, r]
                    s0 -= w * a1[i, j]
                    s1 -= w * a1[i, j + 1]
                    s2 -= w * a1[i, j + 2]
                    s3 -= w * a1[i, j + 3]
                a1[r, j], a1[r, j + 1], a1[r, j + 2], a1[r, j + 3] = s0, s1, s2, s3
                j += 4
            while j < n:
                s = a1[r, j]
                for i in range(r):
                    s -= a1[i, r] * a1[i, j]
                a1[r, j] = s
                j += 1
            d = a1[r, r]
            ok[0] &= d > 0.0
            inv = 1.0 / np.sqrt(d)
            a1[r, r] = inv
            for j in range(r + 1, n):
                a1[r, j] *= inv
        return
    _factor_lanes(a, ok)


@_jit
def _newton_step(flex, k, res, root, t, a, delta, ok, tag):
    """delta = (I + K D)^-1 res for every lane, the Newton update of F = f(delta0 - D F), K = diag(k) >= 0.

    By the Woodbury identity, with S = K^(1/2): (I + K D)^-1 = I - S (I + S D S)^-1 S D, and
    I + S D S is symmetric positive definite (D, the condensed flexibility, is; S D S >= 0), so a
    Cholesky factor does where (I + K D) would need LU with pivoting — half the arithmetic, and
    the same Newton iterate (the factor: _factor).

    ok[b] is False where k, res or D is not finite, or a pivot is not positive (the caller reports
    the step as one whose contact forces are not finite, as the reference does).
    """
    n = flex.shape[0]
    _times(flex, res, t, tag)  # t = S D res (not finite if any entry of D is not)
    for b in range(len(tag)):
        ok[b] = True
    for i in range(n):
        for b in range(len(tag)):
            ok[b] &= (k[i, b] - k[i, b] == 0.0) & (res[i, b] - res[i, b] == 0.0) & (t[i, b] - t[i, b] == 0.0)
            root[i, b] = np.sqrt(k[i, b])
            t[i, b] = root[i, b] * t[i, b]
    for i in range(n):  # the upper triangle of I + S D S
        for j in range(i, n):
            _scaled_product(a[i, j], root[i], flex[i, j], root[j], tag)
        for b in range(len(tag)):
            a[i, i, b] += 1.0
    _factor(a, ok, tag)
    for i in range(n):  # U^T y = t
        _scale(t[i], a[i, i], tag)
        for j in range(i + 1, n):
            _sub_product(t[j], a[i, j], t[i], tag)
    for r in range(n):  # U x = y
        i = n - 1 - r
        _scale(t[i], a[i, i], tag)
        for j in range(i):
            _sub_product(t[j], a[j, i], t[i], tag)
    for i in range(n):
        for b in range(len(tag)):
            delta[i, b] = res[i, b] - root[i, b] * t[i, b]


@_jit
def _newton_scratch(n_w, width):
    """The Newton's work arrays for a lane group of width columns (see _newton_group)."""
    lanes = np.empty((9, n_w, width))
    return (lanes[0], lanes[1], lanes[2], lanes[3], lanes[4], lanes[5], lanes[6], lanes[7], lanes[8],
            np.empty((n_w, n_w, width)), np.empty(width, dtype=np.bool_), np.empty(width, dtype=np.bool_),
            np.empty(width, dtype=np.int64))


@_jit
def _contact_forces(law, flex, delta0, force, scratch, scratch_1, stats):
    """Newton on F = f(delta0 - D F) for every column: force (n_w, B) holds the guess on entry and
    the axle forces on return, delta0 (n_w, B) the compressions of the predictor.

    The columns iterate a lane group of LANES at a time, side by side (scratch); one or two left
    over iterate a column at a time (scratch_1: a lane group costs the same for two columns as for
    eight, 31 µs a step, one column 10). A column stops as soon as its own update is below the
    tolerance and is then left as it is while the others go on, so it takes exactly the
    iterations, and the values, it would take alone. Adds each column's iterations to stats[2]
    and their maximum to stats[3]; returns OK, or the failure of the first column that failed
    (FORCE_NOT_FINITE, or NOT_CONVERGED after max_iterations).
    """
    nb = force.shape[1]
    for g in range(0, nb, LANES):
        if nb - g <= 2:
            for c in range(g, nb):
                status = _newton_group(law, flex, delta0, force, scratch_1, stats, c, ONE)
                if status != OK:
                    return status
        else:
            status = _newton_group(law, flex, delta0, force, scratch, stats, g, GROUP)
            if status != OK:
                return status
    return OK


@_jit
def _newton_group(law, flex, delta0, force, scratch, stats, g, tag):
    """_contact_forces for the columns g .. g + len(tag) - 1 (lanes past the last column start
    converged, at zero)."""
    model, separation, g_coeff, k_lin, tolerance, max_it = law
    fw, d0, comp, f, kk, res, root, t, delta, jac, ok, active, outcome = scratch
    n_w, nb = force.shape
    width = len(tag)
    for w in range(n_w):
        for b in range(width):
            c = g + b
            fw[w, b] = force[w, c] if c < nb else 0.0
            d0[w, b] = delta0[w, c] if c < nb else 0.0
    remaining = 0
    for b in range(width):
        active[b] = g + b < nb
        outcome[b] = NOT_CONVERGED if active[b] else OK
        remaining += active[b]
    for it in range(1, max_it + 1):
        _times(flex, fw, comp, tag)
        for w in range(n_w):
            for b in range(width):
                comp[w, b] = d0[w, b] - comp[w, b]
        _law(model, separation, g_coeff, k_lin, comp, f, kk, tag)
        for w in range(n_w):
            for b in range(width):
                res[w, b] = fw[w, b] - f[w, b]
        _newton_step(flex, kk, res, root, t, jac, delta, ok, tag)
        for b in range(width):
            if not active[b]:
                continue
            finite = ok[b]
            biggest = 0.0
            if finite:
                for w in range(n_w):
                    fw[w, b] -= delta[w, b]
                    finite &= delta[w, b] - delta[w, b] == 0.0
                    biggest = max(biggest, abs(delta[w, b]))
            if not finite:
                outcome[b] = FORCE_NOT_FINITE
            elif biggest < tolerance:
                outcome[b] = OK
                stats[2] += it
                stats[3] = max(stats[3], it)
            else:
                continue
            active[b] = False
            remaining -= 1
        if remaining == 0:
            break
    for b in range(width):
        if outcome[b] == NOT_CONVERGED:
            for w in range(n_w):
                if not np.isfinite(fw[w, b]):
                    outcome[b] = FORCE_NOT_FINITE
        if outcome[b] != OK:
            return outcome[b]
    for w in range(n_w):
        for b in range(min(width, nb - g)):
            force[w, g + b] = fw[w, b]
    return OK


@_jit
def advance(n0, k_steps, coef, tb, train, law, geometry, ground, state, record, stats):
    """Advance every column from step n0 by k_steps; returns the number of steps done.

    coef = (dt, gamma, a0, a2, a3, a1, a4, a5) as an array.
    tb = (ell_j, ell_m, ell_c, m_iota, factor): M and C (permuted, ELL on the union of their
    patterns, see mass_damping_times) and the two-ended factor (see two_ended_solve).
    train = (sprung, mc_v_t, kinv_t, kinv_w_t, u_vs_w, static_load, m_iota_v, h, wheel_dofs).
    law = (model, separation, g_coeff, k_lin, tolerance_n, max_iterations).
    geometry = (shape, dofs, slots, pos, on, r, local, columns), per chunk step (k_steps, n_w, ...).
    state = (u_b, v_b, a_b, u_v, v_v, a_v, force), updated in place; u_b, v_b, a_b are
    (n, batch_width(B)), their columns past B zero.
    record = (mid_dofs, body_dofs, force, body, mid_u, mid_a), outputs (k_steps, B, .).
    stats = [status, failing step, Newton iterations total, max] (int64), updated in place.
    """
    dt, gamma, a0, a2, a3, a1, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7]
    ell_j, ell_m, ell_c, m_iota, factor = tb
    sprung, mc_v_t, kinv_t, kinv_w_t, u_vs_w, static_load, m_iota_v, h, wheel_dofs = train
    shape, dofs, slots, pos, on, r, local, columns = geometry
    u_b, v_b, a_b, u_v, v_v, a_v, force = state
    mid_dofs, body_dofs, out_force, out_body, out_mid_u, out_mid_a = record
    n, width = u_b.shape  # track–bridge: batch_width(nb) columns, those past nb zero (and kept so)
    n_v = u_v.shape[0]
    n_w, nb = force.shape
    if width != batch_width(nb):
        raise ValueError("advance: the track–bridge state must have batch_width(B) columns")
    pq = np.empty((2 * n, width))
    # the track–bridge solves run on padded vectors: u rows each side
    u = factor[1].shape[1] - 1
    u0 = np.zeros((n + 2 * u, width))
    load = np.zeros((n + 2 * u, width))
    work = np.zeros((u, width))
    ground_row = np.zeros(width)  # the step's ground accelerations, zero past nb
    pqv = np.empty((2 * n_v, nb))
    rv = np.empty((n_v, nb))
    u_v0 = np.empty((n_v, nb))
    delta0 = np.empty((n_w, nb))
    flex = np.empty((n_w, n_w))
    newton = _newton_scratch(n_w, LANES)
    newton_1 = _newton_scratch(n_w, 1)
    tmp = np.empty((n_v, nb))
    column = np.empty(n_v)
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
            dense_times(mc_v_t, pqv, rv, column)
            for i in range(n_v):
                for b in range(nb):
                    rv[i, b] = rv[i, b] + static_load[i] - m_iota_v[i] * ground[s, b]
            dense_times(kinv_t, rv, u_v0, column)
            for w in range(n_w):
                for b in range(nb):
                    rail = 0.0
                    for a in range(4):
                        rail += shape[s, w, a] * u0[u + dofs[s, w, a], b]
                    delta0[w, b] = (u_vs_w[w] + u_v0[wheel_dofs[w], b]) - rail - r[s, w]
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
            status = _contact_forces(law, flex, delta0, force, newton, newton_1, stats)
            if status != OK:
                stats[0] = status
                stats[1] = step + 1
                return s
            # -- train corrector u_v = u_v0 - Kv^-1 B^T F, Newmark update
            dense_times(kinv_w_t, force, tmp, column)
            for i in range(n_v):
                for b in range(nb):
                    u_new = u_v0[i, b] - tmp[i, b]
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
            stats[0] = STATE_NOT_FINITE
            stats[1] = step + 1
            return s
        # -- what the recorder keeps (absolute accelerations = relative + ground)
        for b in range(nb):
            for w in range(n_w):
                out_force[s, b, w] = force[w, b]
            for c in range(body_dofs.shape[0]):
                out_body[s, b, c] = a_v[body_dofs[c], b] + ground[s, b]
            for m in range(mid_dofs.shape[0]):
                out_mid_u[s, b, m] = u_b[mid_dofs[m], b]
                out_mid_a[s, b, m] = a_b[mid_dofs[m], b] + ground[s, b]
    return k_steps
