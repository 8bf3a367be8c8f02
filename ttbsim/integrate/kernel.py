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
- a batch runs its substitutions in groups of LANES columns, one vector operation per band entry
  for the whole group (see the block comment above two_ended_solve);
- the arrays are (n, B), batch columns innermost. No reduction runs across columns, and no
  floating-point contraction or reassociation is allowed (numba's default), so each column gets
  the same arithmetic whatever B: a batch column is bitwise the run alone.

Results agree with the reference to rounding, not bitwise (another factorisation order, sums in
another order: M p + C q row by row in the permuted order, M and C entry by entry, the
flexibility's upper triangle mirrored; a multiplication by 1/U[j, j] where LAPACK divides; the
Newton update through a Cholesky factor). tests/integration/test_kernel.py says how far that goes
and why (forces to 1e-9 of their peak, displacements 1e-8, accelerations 1e-7; one step from the
same state to 1e-12).

Measured (scripts/bench.py, 9-span ring, whole train on the bridge, one core): ≈ 95–105 µs a step
for one column against ≈ 560 µs for the reference. Of a step, by micro-benchmarks of the parts
(best of 7): the two substitutions ≈ 2 × 24 µs (one chain of n rows in axpy form: ≈ 40), the
Newton ≈ 3 × 4.7 µs (a column's iteration, from a batch of 10 made to stop after one; its
Cholesky 1.8 µs where np.linalg.solve took 5.8), M p + C q ≈ 18 µs (CSR: ≈ 26), the flexibility
≈ 10 µs (by ablation, the previous session). A batch of 8 costs ≈ 250–330 µs a step, of 10 (two lane groups)
≈ 390–460 µs (runs minutes apart on this shared host).
"""

from __future__ import annotations

import numba
import numpy as np

from ttbsim.contact.hertz import WHEELS_PER_AXLE

OK, STATE_NOT_FINITE, FORCE_NOT_FINITE, NOT_CONVERGED = 0, 1, 2, 3
HERTZ, LINEARIZED = 0, 1

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def mass_damping_times(ell_j, ell_m, ell_c, pq, out, off):
    """out[off + i] = (M p + C q)[i], p = pq[:n] and q = pq[n:], pq (2n, width): one column, or whole
    lane groups (see the block comment above two_ended_solve), the lanes summed in locals.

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
            out[off + i, 0] = acc
        return
    for i in range(n):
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
            out[off + i, g] = s0
            out[off + i, g + 1] = s1
            out[off + i, g + 2] = s2
            out[off + i, g + 3] = s3
            out[off + i, g + 4] = s4
            out[off + i, g + 5] = s5
            out[off + i, g + 6] = s6
            out[off + i, g + 7] = s7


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
# takes all lanes of its group with one vector operation per k, the lanes held in locals so that
# LLVM's SLP vectoriser can pack them (see compiled.vectorising). Each lane gets exactly the
# operations of the one-column path, in the same order: a batch column is bitwise the run alone.

LANES = 8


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


@numba.njit(inline="always")
def _lanes_row(coef, z, u, j, g, kmax, below):
    """Row j of a band pass for the LANES columns g.. of z, in dot form: z[j] -= coef[i, k] z[i] over
    the kmax rows i = j -/+ k it depends on (below: i = j - k, coef[j - k, k]; else i = j + k,
    coef[j + k, k]), nearest last — the order in which the axpy form's updates reach row j. z holds
    the rows unscaled until the pass ends (_scale_rows)."""
    o = u + j
    s0 = z[o, g]
    s1 = z[o, g + 1]
    s2 = z[o, g + 2]
    s3 = z[o, g + 3]
    s4 = z[o, g + 4]
    s5 = z[o, g + 5]
    s6 = z[o, g + 6]
    s7 = z[o, g + 7]
    for step in range(kmax):
        k = kmax - np.uint64(step)
        if below:
            r = o - k
            w = coef[j - k, k]
        else:
            r = o + k
            w = coef[j + k, k]
        s0 -= w * z[r, g]
        s1 -= w * z[r, g + 1]
        s2 -= w * z[r, g + 2]
        s3 -= w * z[r, g + 3]
        s4 -= w * z[r, g + 4]
        s5 -= w * z[r, g + 5]
        s6 -= w * z[r, g + 6]
        s7 -= w * z[r, g + 7]
    z[o, g] = s0
    z[o, g + 1] = s1
    z[o, g + 2] = s2
    z[o, g + 3] = s3
    z[o, g + 4] = s4
    z[o, g + 5] = s5
    z[o, g + 6] = s6
    z[o, g + 7] = s7


@_jit
def _scale_rows(inv_diag, z, u, lo, hi):
    """z[j] *= inv_diag[j] for the rows lo <= j < hi, every column."""
    for t in range(lo, hi):
        j = np.uint64(t)
        d = inv_diag[j]
        for b in range(z.shape[1]):
            z[u + j, b] *= d


@_jit
def _chains_lanes(rows, cols, inv_diag, z, u, m, first, last, forward):
    """The band passes of a batch, a group of LANES columns after the other, T's chain then B's.

    The operations of _chains_1, each lane's in the same order, but gathered by the row that
    receives them (dot form) rather than scattered by the row that gives them (axpy form): a row's
    lanes are summed in locals and stored once, instead of u rows loaded and stored per row (a
    whole solve of 8 and 16 lanes: ≈ 10 % fewer cycles, measured on the 9-span matrix). Rows that
    are zero on entry (before first, after last) give nothing, so they are left out as the axpy
    form skips them. A lane group's row keeps the vector units busy on its own, so T and B need not
    be interleaved here (measured: no difference).
    """
    n = np.uint64(z.shape[0]) - u - u
    b0 = m + u
    one = np.uint64(1)
    if forward:
        t_first = min(first, m)
        b_last = max(last, b0 - one)
        len_t = m - t_first
        len_b = b_last + one - b0
        for group in range(z.shape[1] // LANES):
            g = np.uint64(group) * np.uint64(LANES)
            for t in range(len_t):  # T row t_first + t gathers from the rows above it in T
                tt = np.uint64(t)
                _lanes_row(rows, z, u, t_first + tt, g, min(u, tt), True)
            for t in range(len_b):  # B row b_last - t gathers from the rows below it in B
                tt = np.uint64(t)
                _lanes_row(rows, z, u, b_last - tt, g, min(u, tt), False)
        _scale_rows(inv_diag, z, u, t_first, m)
        _scale_rows(inv_diag, z, u, b0, b_last + one)
    else:
        len_b = n - b0
        for group in range(z.shape[1] // LANES):
            g = np.uint64(group) * np.uint64(LANES)
            for t in range(m):
                tt = np.uint64(t)
                _lanes_row(cols, z, u, m - one - tt, g, min(u, tt), False)
            for t in range(len_b):
                tt = np.uint64(t)
                _lanes_row(cols, z, u, b0 + tt, g, min(u, tt), True)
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


@_jit
def _law(model, separation, g_coeff, k_lin, comp, f, k):
    """Axle force and slope of every wheelset (see ttbsim.contact.hertz.AxleContact.force_and_slope)."""
    for w in range(comp.shape[0]):
        d = comp[w]
        if model == HERTZ:
            root = np.sqrt(max(d, 0.0) / g_coeff[w])
            f[w] = WHEELS_PER_AXLE * root**3
            k[w] = WHEELS_PER_AXLE * 1.5 * root / g_coeff[w]
        else:
            kk = WHEELS_PER_AXLE * k_lin[w]
            if separation and d <= 0.0:
                f[w] = 0.0
                k[w] = 0.0
            else:
                f[w] = kk * d
                k[w] = kk


@_jit
def _newton_step(flex, k, res, root, t, a, delta):
    """delta = (I + K D)^-1 res, the Newton update of F = f(delta0 - D F), K = diag(k) >= 0.

    By the Woodbury identity, with S = K^(1/2): (I + K D)^-1 = I - S (I + S D S)^-1 S D, and
    I + S D S is symmetric positive definite (D, the condensed flexibility, is; S D S >= 0), so a
    Cholesky factor does where (I + K D) would need LU with pivoting — half the arithmetic, and
    the same Newton iterate. False if k, res or D is not finite, or the factor fails (the caller
    reports the step as one whose contact forces are not finite, as the reference does).
    """
    n = res.shape[0]
    for i in range(n):
        if not (np.isfinite(k[i]) and np.isfinite(res[i])):
            return False
        root[i] = np.sqrt(k[i])
    for i in range(n):  # t = S D res (not finite if any entry of D is not)
        acc = 0.0
        for j in range(n):
            acc += flex[i, j] * res[j]
        if not np.isfinite(acc):
            return False
        t[i] = root[i] * acc
    for i in range(n):  # a = I + S D S
        for j in range(n):
            a[i, j] = root[i] * flex[i, j] * root[j]
        a[i, i] += 1.0
    try:  # positive definite in exact arithmetic; if rounding ever says otherwise, the caller reports it
        low = np.linalg.cholesky(a)
    except Exception:  # noqa: BLE001 - numba catches without the exception object
        return False
    for i in range(n):  # t <- (L L^T)^-1 t
        acc = t[i]
        for j in range(i):
            acc -= low[i, j] * t[j]
        t[i] = acc / low[i, i]
    for i in range(n - 1, -1, -1):
        acc = t[i]
        for j in range(i + 1, n):
            acc -= low[j, i] * t[j]
        t[i] = acc / low[i, i]
    for i in range(n):
        delta[i] = res[i] - root[i] * t[i]
    return True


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
    model, separation, g_coeff, k_lin, tolerance, max_it = law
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
    pqv = np.empty((2 * n_v, nb))
    rv = np.empty((n_v, nb))
    u_v0 = np.empty((n_v, nb))
    delta0 = np.empty((n_w, nb))
    flex = np.empty((n_w, n_w))
    jac = np.empty((n_w, n_w))
    root = np.empty(n_w)
    tmp_w = np.empty(n_w)
    delta = np.empty(n_w)
    comp = np.empty(n_w)
    f = np.empty(n_w)
    kk = np.empty(n_w)
    res = np.empty(n_w)
    fw = np.empty(n_w)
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
        mass_damping_times(ell_j, ell_m, ell_c, pq, u0, u)
        for i in range(n):
            for b in range(nb):
                u0[u + i, b] -= m_iota[i] * ground[s, b]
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
            # -- Newton on F = f(delta0 - D F), each column on its own
            for b in range(nb):
                for w in range(n_w):
                    fw[w] = force[w, b]
                converged = False
                finite = True
                for it in range(1, max_it + 1):
                    for w in range(n_w):
                        acc = 0.0
                        for k in range(n_w):
                            acc += flex[w, k] * fw[k]
                        comp[w] = delta0[w, b] - acc
                    _law(model, separation, g_coeff, k_lin, comp, f, kk)
                    for i in range(n_w):
                        res[i] = fw[i] - f[i]
                    if not _newton_step(flex, kk, res, root, tmp_w, jac, delta):
                        finite = False
                        break
                    biggest = 0.0
                    for w in range(n_w):
                        fw[w] -= delta[w]
                        if not np.isfinite(delta[w]):
                            finite = False
                        biggest = max(biggest, abs(delta[w]))
                    if not finite:
                        break
                    if biggest < tolerance:
                        converged = True
                        stats[2] += it
                        stats[3] = max(stats[3], it)
                        break
                if not converged:
                    all_finite = finite
                    for w in range(n_w):
                        all_finite = all_finite and np.isfinite(fw[w])
                    stats[0] = NOT_CONVERGED if all_finite else FORCE_NOT_FINITE
                    stats[1] = step + 1
                    return s
                for w in range(n_w):
                    force[w, b] = fw[w]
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
