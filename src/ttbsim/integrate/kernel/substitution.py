"""The banded substitutions of the compiled loop on the two-ended factor
(ttbsim.integrate.banded.TwoEndedFactor): ``two_ended_solve`` replaces z by A^-1 z in place.

The ring cut open at its closure is a chain, factored from both ends, so each substitution is two
independent chains of n/2 rows (a row's update waits for the row before; two chains fill each
other's waits), in axpy form on the factor scaled by 1/U[j, j] for one column, in dot form four or
eight rows (and two lane groups) at a time for a batch. The closure's rows (station 0's rail and
slab, which the pseudo-element joins to the last station) are a dense border of four columns, solved
between the chain's forward and backward passes (``_closure``). Why each choice was made, with its
measurements: docs/explanation/kernel.md.
"""

from __future__ import annotations

import numba
import numpy as np

from ttbsim.integrate.kernel.common import (
    BLOCK_ROWS,
    LANES,
    U0,
    U1,
    U2,
    U3,
    U4,
    U5,
    U6,
    U7,
    U8,
    UP,
    jit,
    minus8,
    minus16,
    put8,
    put16,
    row8,
    row16,
)

# -- the banded substitutions on the two-ended factor (ttbsim.integrate.banded.TwoEndedFactor) ----
#
# A system vector lives in z (n + 2u, width): row i at z[u + i], u rows of padding at each end. The
# closure's n0 rows come first (z[u .. u + n0)); the chain is the view zc = z[n0:], its row j at
# zc[u + j], so that the band updates of the rows next to either end of the chain need no bound on
# k (the one-column path subtracts zero-weighted terms there: from the padding, from the closure's
# rows, which sit in the chain's top padding, and from the separator S next to T's last and B's
# first rows; x - 0 y is x, y finite). For one column a substitution is T's chain and B's chain
# advanced a row each in turn: the two are independent, so one fills the other's wait (a lane group
# is work enough on its own and runs T's chain, then B's). Indices are unsigned: numba then emits no negative-index
# wraparound, which would keep LLVM from vectorising the band updates.
#
# One column runs on the flat view (the band update vectorises along k). A batch runs in groups of
# LANES columns (width is padded to a multiple of LANES with zero columns, which stay zero): a row
# takes all lanes of its group with one vector operation per k, the lanes held in registers (8- or
# 16-tuples: row8, minus8) so that LLVM's SLP vectoriser can pack them (see
# compiled.vectorising); past a chain's first u rows, BLOCK_ROWS rows at a time (_lanes_block: 8,
# _lanes_block4: 4, by the host's vector width), and two lane groups together when there are two.
# Each lane gets exactly the operations of the one-column path, in the same order: a batch column
# is bitwise the run alone.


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


@jit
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


# A lane group's values of one row are an 8-tuple in registers: row8 loads them, put8 stores them
# (all loads of a row update before its stores: LLVM packs the lanes without proving the rows apart).


@jit
def _lanes_row(coef, z, u, j, g, kmax, below):
    """Row j of a band pass for the LANES columns g.. of z, in dot form: z[j] -= coef[i, k] z[i] over
    the kmax rows i = j -/+ k it depends on (below: i = j - k; else i = j + k; the weight is
    coef[i, k] either way), nearest last — the order in which the axpy form's updates reach row j.
    z holds the rows unscaled until the pass ends (_scale_rows)."""
    o = u + j
    s = row8(z, o, g)
    for step in range(kmax):
        k = kmax - np.uint64(step)
        r = j - k if below else j + k
        s = minus8(s, coef[r, k], row8(z, u + r, g))
    put8(z, o, g, s)


@numba.njit(inline="always")
def _lanes_block(coef, z, u, j, g, e, row, put, minus):
    """Rows j, j + e, ..., j + 7e of a band pass (e = U1 down the chain, UP up), each exactly as
    _lanes_row with kmax = u: a row of the block gathers from the rows j - e, ..., j - u e that row
    j gathers from, but for the block's own rows before it;
    each of those is loaded once for all eight (an eighth of the loads a row), and the eight sums
    are eight independent chains (one row's u subtractions in order are a chain of their latency:
    docs/explanation/kernel.md has the measurements). The block's own rows, its nearest terms, come last, in order. row,
    put and minus: the helpers of one lane group or two (row8 or row16, ...)."""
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


@numba.njit(inline="always")
def _lanes_block4(coef, z, u, j, g, e, row, put, minus):
    """Rows j, j + e, j + 2e, j + 3e of a band pass, each exactly as _lanes_row with kmax = u (as
    _lanes_block, four rows a block): the first three sources feed fewer rows (row q takes source
    j - m e from m = u - q down), so they are written out and the rest of the loop has no branch."""
    o = u + j
    s0 = row(z, o, g)
    s1 = row(z, o + e, g)
    s2 = row(z, o + U2 * e, g)
    s3 = row(z, o + U3 * e, g)
    r = j - u * e
    s0 = minus(s0, coef[r, u], row(z, u + r, g))
    r = r + e
    x = row(z, u + r, g)
    s0 = minus(s0, coef[r, u - U1], x)
    s1 = minus(s1, coef[r, u], x)
    r = r + e
    x = row(z, u + r, g)
    s0 = minus(s0, coef[r, u - U2], x)
    s1 = minus(s1, coef[r, u - U1], x)
    s2 = minus(s2, coef[r, u], x)
    for step in range(U3, u):  # the source r = j - m e is row q's term k = m + q
        m = u - np.uint64(step)
        r = j - m * e
        x = row(z, u + r, g)
        s0 = minus(s0, coef[r, m], x)
        s1 = minus(s1, coef[r, m + U1], x)
        s2 = minus(s2, coef[r, m + U2], x)
        s3 = minus(s3, coef[r, m + U3], x)
    j1 = j + e
    s1 = minus(s1, coef[j, U1], s0)
    s2 = minus(minus(s2, coef[j, U2], s0), coef[j1, U1], s1)
    s3 = minus(minus(minus(s3, coef[j, U3], s0), coef[j1, U2], s1), coef[j1 + e, U1], s2)
    put(z, o, g, s0)
    put(z, o + e, g, s1)
    put(z, o + U2 * e, g, s2)
    put(z, o + U3 * e, g, s3)


@jit
def _lanes_rows4(coef, z, u, j, g, e):
    """_lanes_block4 for one lane group."""
    _lanes_block4(coef, z, u, j, g, e, row8, put8, minus8)


@jit
def _lanes_rows4w(coef, z, u, j, g, e):
    """_lanes_block4 for two lane groups together."""
    _lanes_block4(coef, z, u, j, g, e, row16, put16, minus16)


@jit
def _lanes_rows8(coef, z, u, j, g, e):
    """_lanes_block for one lane group (a function of its own, compiled once for both directions)."""
    _lanes_block(coef, z, u, j, g, e, row8, put8, minus8)


@jit
def _lanes_rows16(coef, z, u, j, g, e):
    """_lanes_block for two lane groups together."""
    _lanes_block(coef, z, u, j, g, e, row16, put16, minus16)


@jit
def _scale_rows(inv_diag, z, u, lo, hi):
    """z[j] *= inv_diag[j] for the rows lo <= j < hi, every column."""
    for t in range(lo, hi):
        j = np.uint64(t)
        d = inv_diag[j]
        for b in range(z.shape[1]):
            z[u + j, b] *= d


@jit
def _lanes_chain(coef, z, u, start, count, g, below, wide, block):
    """count rows of a band pass for the lane group g.. (and g + LANES.. if wide), from row start
    down (below) or up: the t-th gathers from the min(u, t) rows before it in the chain; past the
    first u, ``block`` (8 or 4) at a time. (The row functions are called, not inlined: inlined at
    every call site they compile far longer and cost no less at run time; docs/explanation/kernel.md.)"""
    t = U0
    while t < count:
        j = start + t if below else start - t
        if block == 8 and t >= u and u >= U7 and t + U7 < count:
            e = U1 if below else UP
            if wide:
                _lanes_rows16(coef, z, u, j, g, e)
            else:
                _lanes_rows8(coef, z, u, j, g, e)
            t += U8
        elif block == 4 and t >= u and u >= U3 and t + U3 < count:
            e = U1 if below else UP
            if wide:
                _lanes_rows4w(coef, z, u, j, g, e)
            else:
                _lanes_rows4(coef, z, u, j, g, e)
            t += U4
        else:
            _lanes_row(coef, z, u, j, g, min(u, t), below)
            if wide:
                _lanes_row(coef, z, u, j, g + U8, min(u, t), below)
            t += U1


@jit
def _chains_lanes(rows, cols, inv_diag, z, u, m, first, last, forward, block):
    """The band passes of a batch: two lane groups at a time (a last one left over alone), T's
    chain then B's.

    The operations of _chains_1, each lane's in the same order, but gathered by the row that
    receives them (dot form) rather than scattered by the row that gives them (axpy form): a row's
    lanes are summed in registers and stored once, instead of u rows loaded and stored per row.
    Rows that are zero on entry (before first, after last) give nothing, so they are left out as
    the axpy form skips them. The row blocks give the vector units enough independent work, so T
    and B are not interleaved here (interleaving was slower, with eight-row blocks on AVX-512 and
    four-row blocks on AVX2: docs/explanation/kernel.md).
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
            _lanes_chain(rows, z, u, t_first, len_t, g, True, wide, block)  # T down: a row gathers from those above
            _lanes_chain(rows, z, u, b_last, len_b, g, False, wide, block)  # B up: from those below
        _scale_rows(inv_diag, z, u, t_first, m)
        _scale_rows(inv_diag, z, u, b0, b_last + one)
    else:
        len_b = n - b0
        for group in range(0, groups, 2):
            g, wide = np.uint64(group * LANES), group + 1 < groups
            _lanes_chain(cols, z, u, m - one, m, g, False, wide, block)  # T up
            _lanes_chain(cols, z, u, b0, len_b, g, True, wide, block)  # B down
        _scale_rows(inv_diag, z, u, np.uint64(0), m)
        _scale_rows(inv_diag, z, u, b0, n)


@jit
def _separator_forward(border_t, border_b, sep, z, u, m):
    """After the forward passes: y_S = L_ss^-1 (z_S - L_st y_T - L_sb y_B), in place of z_S."""
    width = z.shape[1]
    b0 = m + u
    for s in range(u):
        for b in range(width):
            acc = z[u + m + s, b]
            for c in range(u):
                acc -= border_t[s, c] * z[m + c, b]
            for c in range(u):
                acc -= border_b[s, c] * z[u + b0 + c, b]
            for c in range(s):
                acc -= sep[s, c] * z[u + m + c, b]
            z[u + m + s, b] = acc / sep[s, s]


@jit
def _separator_backward(border_t, border_b, sep, z, u, m):
    """Before the backward passes: x_S = L_ss^-T y_S in place, then T's last and B's first u rows
    lose the border's share, y -= L_st^T x_S and L_sb^T x_S."""
    width = z.shape[1]
    b0 = m + u
    one = np.uint64(1)
    for r in range(u):
        s = u - one - np.uint64(r)
        for b in range(width):
            acc = z[u + m + s, b]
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


@numba.njit(inline="always")
def _closure_sums(x, zc, u, lo, hi, g, a0, a1, a2, a3, row, minus):
    """a_s - sum over the chain rows j = lo .. hi of x[j, s] zc[u + j] (lanes g.. by row, minus), for
    the four columns of the closure's border, in the order of j: four independent chains."""
    for t in range(lo, hi + U1):
        j = np.uint64(t)
        y = row(zc, u + j, g)
        a0 = minus(a0, x[j, 0], y)
        a1 = minus(a1, x[j, 1], y)
        a2 = minus(a2, x[j, 2], y)
        a3 = minus(a3, x[j, 3], y)
    return a0, a1, a2, a3


@numba.njit(inline="always")
def _closure_update(x, zc, u, g, c0, c1, c2, c3, row, put, minus):
    """zc[u + j] -= x[j, 0] c0 + ... + x[j, 3] c3 (lanes g..), in that order, for every chain row."""
    for t in range(x.shape[0]):
        j = np.uint64(t)
        y = row(zc, u + j, g)
        y = minus(y, x[j, 0], c0)
        y = minus(y, x[j, 1], c1)
        y = minus(y, x[j, 2], c2)
        y = minus(y, x[j, 3], c3)
        put(zc, u + j, g, y)


@numba.njit(inline="always")
def _row1(z, o, g):
    return z[o, g]


@numba.njit(inline="always")
def _put1(z, o, g, s):
    z[o, g] = s


@numba.njit(inline="always")
def _minus1(s, w, x):
    return s - w * x


@jit
def _closure(closure, closure_sep, n0, z, zc, u, lo, hi, work):
    """Between the chain's forward and backward substitutions, the closure rows C (rows u .. u + n0
    of z; the chain is zc = z[n0:]): x_C = L_00^-T L_00^-1 (z_C - X^T y), X = ``closure`` the dense
    border over the chain's rows (padded to four columns with zeros), then y -= X x_C. After the
    forward passes the chain is zero outside its rows lo .. hi (T's before the first loaded row, B's
    after the last: see _chains_lanes), so X^T y leaves them out. One column and a lane group take
    the same operations in the same order (a batch column is bitwise the run alone); ``work`` holds
    the sums, (4, width)."""
    width = z.shape[1]
    one = np.uint64(1)
    if width == 1:
        a = _closure_sums(closure, zc, u, lo, hi, U0, z[u, 0] if n0 > 0 else 0.0, z[u + one, 0] if n0 > 1 else 0.0,
                          z[u + U2, 0] if n0 > 2 else 0.0, z[u + U3, 0] if n0 > 3 else 0.0, _row1, _minus1)
        for s in range(4):
            work[s, 0] = a[s]
    else:
        zero = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for group in range(width // LANES):
            g = np.uint64(group * LANES)
            a = _closure_sums(closure, zc, u, lo, hi, g, row8(z, u, g) if n0 > 0 else zero,
                              row8(z, u + one, g) if n0 > 1 else zero, row8(z, u + U2, g) if n0 > 2 else zero,
                              row8(z, u + U3, g) if n0 > 3 else zero, row8, minus8)
            for s in range(4):
                put8(work, np.uint64(s), g, a[s])
    for s in range(n0):  # y_C = L_00^-1 (the sums), then x_C = L_00^-T y_C, in place of z_C
        for b in range(width):
            acc = work[s, b]
            for c in range(s):
                acc -= closure_sep[s, c] * z[u + c, b]
            z[u + s, b] = acc / closure_sep[s, s]
    for r in range(n0):
        s = np.uint64(n0) - one - np.uint64(r)
        for b in range(width):
            acc = z[u + s, b]
            for c in range(s + one, n0):
                acc -= closure_sep[c, s] * z[u + c, b]
            z[u + s, b] = acc / closure_sep[s, s]
    for s in range(n0, 4):
        for b in range(width):
            work[s, b] = 0.0
    for s in range(n0):
        for b in range(width):
            work[s, b] = z[u + s, b]
    if width == 1:
        _closure_update(closure, zc, u, U0, work[0, 0], work[1, 0], work[2, 0], work[3, 0], _row1, _put1, _minus1)
    else:
        for group in range(width // LANES):
            g = np.uint64(group * LANES)
            _closure_update(closure, zc, u, g, row8(work, U0, g), row8(work, U1, g), row8(work, U2, g),
                            row8(work, U3, g), row8, put8, minus8)


@jit
def solve_in_blocks(factor, z, first, last, work, block):
    """two_ended_solve with the lane substitutions' block height given (8 or 4; another number: a
    row at a time). Every block height gives each row the same operations in the same order, so
    the same result bitwise; only the speed differs (docs/explanation/kernel.md)."""
    m_, rows, cols, inv_diag = factor.m, factor.rows, factor.cols, factor.inv_diag
    border_t, border_b, sep = factor.border_t, factor.border_b, factor.sep
    if z.shape[1] != 1 and z.shape[1] % LANES != 0:
        raise ValueError("two_ended_solve: the width must be 1 or whole lane groups (batch_width)")
    u = np.uint64(rows.shape[1] - 1)
    m = np.uint64(m_)
    n0 = factor.n0
    # the chain: the rows after the closure's n0 (zc[u + j] is the chain's row j; the closure's rows
    # lie in its top padding: see the layout above)
    zc = z[n0:]
    lo = np.uint64(first - n0 if first >= n0 else 0)
    hi = np.uint64(last - n0 if last >= n0 else 0)
    if z.shape[1] == 1:
        flat = zc.reshape(zc.shape[0])
        _chains_1(rows, cols, inv_diag, flat, u, m, lo, hi, True)
    else:
        _chains_lanes(rows, cols, inv_diag, zc, u, m, lo, hi, True, block)
    _separator_forward(border_t, border_b, sep, zc, u, m)
    if n0 > 0:
        _closure(factor.closure, factor.closure_sep, n0, z, zc, u, min(lo, m), max(hi, m + u - np.uint64(1)), work)
    _separator_backward(border_t, border_b, sep, zc, u, m)
    if z.shape[1] == 1:
        _chains_1(rows, cols, inv_diag, flat, u, m, lo, hi, False)
    else:
        _chains_lanes(rows, cols, inv_diag, zc, u, m, lo, hi, False, block)


@jit
def two_ended_solve(factor, z, first, last, work):
    """z <- A^-1 z in place (layout above); rows outside first..last are zero on entry (the
    forward passes skip them). factor: a ttbsim.integrate.banded.TwoEndedFactor; work is (4, width)
    scratch (the closure's sums). The lane blocks are BLOCK_ROWS high, the height chosen for this host."""
    solve_in_blocks(factor, z, first, last, work, BLOCK_ROWS)
