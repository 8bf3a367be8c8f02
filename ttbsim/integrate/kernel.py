"""Compiled time loop (numba): the step of :class:`~ttbsim.integrate.stepper.CoupledStepper`, a chunk of
steps per call.

The equations, the condensation onto the contact forces and the order of operations are those of
``CoupledStepper.step``, the numpy reference (kept for tests and for reading). What differs is where
the time goes: the reference spends a step in ~40 numpy calls and two LAPACK banded solves; here
one call advances a chunk of steps, the geometry of the whole chunk (shape functions, irregularity,
rail-compliance slots) is computed beforehand in numpy, and the rest runs compiled:

- the track–bridge state lives in the banded solver's (RCM) ordering, so the product M p + C q
  (one pass over the union of the two patterns), the banded forward/back substitution and the
  Newmark update run over contiguous memory;
- the banded substitutions are written in axpy form on the LAPACK factor scaled by 1/U[j, j] (no
  reductions), so they vectorise along the band for one run and across the batch columns for a batch;
- the arrays are (n, B), batch columns innermost. No reduction runs across columns, and no
  floating-point contraction or reassociation is allowed (numba's default), so each column gets
  the same arithmetic whatever B: a batch column is bitwise the run alone.

Results agree with the reference to rounding, not bitwise (sums in another order: the CSR rows in
the permuted order, M and C entry by entry, the flexibility's upper triangle mirrored; a
multiplication by 1/U[j, j] where LAPACK divides). tests/integration/test_kernel.py holds forces
and displacements to 1e-9 of their peak and accelerations to 1e-7 (why: see that module).

Measured (scripts/bench.py, 9-span ring, one column): ≈ 140 µs a step against ≈ 580 µs for the
reference; of it the two substitutions ≈ 80 µs (latency-bound: each row waits for the one before),
Newton ≈ 24 µs, M p + C q ≈ 20 µs, the flexibility ≈ 10 µs, the updates ≈ 10 µs.
"""

from __future__ import annotations

import numba
import numpy as np

from ttbsim.contact.hertz import WHEELS_PER_AXLE

OK, STATE_NOT_FINITE, FORCE_NOT_FINITE, NOT_CONVERGED = 0, 1, 2, 3
HERTZ, LINEARIZED = 0, 1

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def mass_damping_times(indptr, indices, m_data, c_data, pq, out):
    """out = M p + C q for M and C in CSR on the union of their patterns (one index, two values per
    entry), p = pq[:n] and q = pq[n:], all (., B)."""
    n, nb = out.shape
    if nb == 1:  # the same sums, without the batch loop
        p, q = pq[:n].reshape(n), pq[n:].reshape(n)
        for i in range(n):
            acc = 0.0
            for jj in range(indptr[i], indptr[i + 1]):
                j = indices[jj]
                acc += m_data[jj] * p[j] + c_data[jj] * q[j]
            out[i, 0] = acc
        return
    for i in range(n):
        for b in range(nb):
            out[i, b] = 0.0
        for jj in range(indptr[i], indptr[i + 1]):
            j = indices[jj]
            m, c = m_data[jj], c_data[jj]
            for b in range(nb):
                out[i, b] += m * pq[j, b] + c * pq[n + j, b]


@_jit
def dense_times(a_t, x, out):
    """out = A @ x with A given transposed (a_t = A.T, C-contiguous), in axpy form."""
    n, nb = out.shape
    for i in range(n):
        for b in range(nb):
            out[i, b] = 0.0
    for j in range(a_t.shape[0]):
        for b in range(nb):
            xj = x[j, b]
            if xj != 0.0:
                for i in range(n):
                    out[i, b] += a_t[j, i] * xj


@_jit
def band_solve(rows, cols, inv_diag, x, first):
    """x <- A^-1 x in place, A = U^T U banded (half-bandwidth u), x (n, B).

    rows[j, k] = U[j, j + k] / U[j, j] and cols[j, k] = U[j - k, j] / U[j, j] (k = 1..u), inv_diag =
    1 / diag(U): scaled so that a row's band update uses its value before the division, which
    keeps the multiplication by 1 / U[j, j] off the chain of dependent operations between rows.
    Rows of x before ``first`` are zero on entry (the forward pass leaves them zero and skips them).
    """
    n, nb = x.shape
    u = rows.shape[1] - 1
    if nb == 1:  # the same operations, without the batch loop (the band update vectorises)
        y = x.reshape(n)
        for j in range(first, n):
            yj = y[j]
            for k in range(1, min(u, n - 1 - j) + 1):
                y[j + k] -= rows[j, k] * yj
            y[j] = yj * inv_diag[j]
        for j in range(n - 1, -1, -1):
            xj = y[j]
            for k in range(1, min(u, j) + 1):
                y[j - k] -= cols[j, k] * xj
            y[j] = xj * inv_diag[j]
        return
    for j in range(first, n):
        for k in range(1, min(u, n - 1 - j) + 1):
            c = rows[j, k]
            for b in range(nb):
                x[j + k, b] -= c * x[j, b]
        d = inv_diag[j]
        for b in range(nb):
            x[j, b] *= d
    for j in range(n - 1, -1, -1):
        for k in range(1, min(u, j) + 1):
            c = cols[j, k]
            for b in range(nb):
                x[j - k, b] -= c * x[j, b]
        d = inv_diag[j]
        for b in range(nb):
            x[j, b] *= d


@_jit
def _update_track(coef, u0, load, u, v, a, pq):
    """u = u0 + load (load left zero), the Newmark update of v and a, and p, q of the new state for
    the next step's right-hand side; False if any new displacement is not finite."""
    dt, gamma, a0, a2, a3, a1, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7]
    n, nb = u.shape
    finite = True
    if nb == 1:  # the same operations on flat views: the loop vectorises
        u0_, load_, u_, v_, a_, pq_ = u0.reshape(n), load.reshape(n), u.reshape(n), v.reshape(n), a.reshape(n), pq.reshape(2 * n)
        for i in range(n):
            u_new = u0_[i] + load_[i]
            finite &= u_new - u_new == 0.0
            a_new = a0 * (u_new - u_[i]) - a2 * v_[i] - a3 * a_[i]
            v_new = v_[i] + dt * ((1.0 - gamma) * a_[i] + gamma * a_new)
            a_[i] = a_new
            v_[i] = v_new
            u_[i] = u_new
            load_[i] = 0.0
            pq_[i] = a0 * u_new + a2 * v_new + a3 * a_new
            pq_[n + i] = a1 * u_new + a4 * v_new + a5 * a_new
        return finite
    for i in range(n):
        for b in range(nb):
            u_new = u0[i, b] + load[i, b]
            finite &= u_new - u_new == 0.0
            a_new = a0 * (u_new - u[i, b]) - a2 * v[i, b] - a3 * a[i, b]
            v_new = v[i, b] + dt * ((1.0 - gamma) * a[i, b] + gamma * a_new)
            a[i, b] = a_new
            v[i, b] = v_new
            u[i, b] = u_new
            load[i, b] = 0.0
            pq[i, b] = a0 * u_new + a2 * v_new + a3 * a_new
            pq[n + i, b] = a1 * u_new + a4 * v_new + a5 * a_new
    return finite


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
def advance(n0, k_steps, coef, tb, train, law, geometry, ground, state, record, stats):
    """Advance every column from step n0 by k_steps; returns the number of steps done.

    coef = (dt, gamma, a0, a2, a3, a1, a4, a5) as an array.
    tb = (indptr, indices, m_data, c_data, m_iota, rows, cols, inv_diag): M and C (permuted, CSR on
    the union of their patterns) and the factor.
    train = (sprung, mc_v_t, kinv_t, kinv_w_t, u_vs_w, static_load, m_iota_v, h, wheel_dofs).
    law = (model, separation, g_coeff, k_lin, tolerance_n, max_iterations).
    geometry = (shape, dofs, slots, pos, on, r, local, columns), per chunk step (k_steps, n_w, ...).
    state = (u_b, v_b, a_b, u_v, v_v, a_v, force), updated in place.
    record = (mid_dofs, body_dofs, force, body, mid_u, mid_a), outputs (k_steps, B, .).
    stats = [status, failing step, Newton iterations total, max] (int64), updated in place.
    """
    dt, gamma, a0, a2, a3, a1, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6], coef[7]
    indptr, indices, m_data, c_data, m_iota, rows, cols, inv_diag = tb
    sprung, mc_v_t, kinv_t, kinv_w_t, u_vs_w, static_load, m_iota_v, h, wheel_dofs = train
    model, separation, g_coeff, k_lin, tolerance, max_it = law
    shape, dofs, slots, pos, on, r, local, columns = geometry
    u_b, v_b, a_b, u_v, v_v, a_v, force = state
    mid_dofs, body_dofs, out_force, out_body, out_mid_u, out_mid_a = record
    n, nb = u_b.shape
    n_v = u_v.shape[0]
    n_w = force.shape[0]
    pq = np.empty((2 * n, nb))
    u0 = np.empty((n, nb))
    load = np.zeros((n, nb))
    pqv = np.empty((2 * n_v, nb))
    rv = np.empty((n_v, nb))
    u_v0 = np.empty((n_v, nb))
    delta0 = np.empty((n_w, nb))
    flex = np.empty((n_w, n_w))
    jac = np.empty((n_w, n_w))
    comp = np.empty(n_w)
    f = np.empty(n_w)
    kk = np.empty(n_w)
    res = np.empty(n_w)
    fw = np.empty(n_w)
    tmp = np.empty((n_v, nb))
    # p = a0 u + a2 v + a3 a and q = a1 u + a4 v + a5 a of the state: formed here for the first
    # step, then by the Newmark update of each step for the next
    for i in range(n):
        for b in range(nb):
            pq[i, b] = a0 * u_b[i, b] + a2 * v_b[i, b] + a3 * a_b[i, b]
            pq[n + i, b] = a1 * u_b[i, b] + a4 * v_b[i, b] + a5 * a_b[i, b]
    for s in range(k_steps):
        step = n0 + s
        # -- track–bridge predictor: Kb u0 = M p + C q - M iota a_g
        mass_damping_times(indptr, indices, m_data, c_data, pq, u0)
        for i in range(n):
            for b in range(nb):
                u0[i, b] -= m_iota[i] * ground[s, b]
        band_solve(rows, cols, inv_diag, u0, 0)
        any_on = False
        for w in range(n_w):
            any_on = any_on or on[s, w]
        if sprung:
            # -- train predictor: Kv u_v0 = M p + C q + B^T P0 - M iota a_g
            for i in range(n_v):
                for b in range(nb):
                    pqv[i, b] = a0 * u_v[i, b] + a2 * v_v[i, b] + a3 * a_v[i, b]
                    pqv[n_v + i, b] = a1 * u_v[i, b] + a4 * v_v[i, b] + a5 * a_v[i, b]
            dense_times(mc_v_t, pqv, rv)
            for i in range(n_v):
                for b in range(nb):
                    rv[i, b] = rv[i, b] + static_load[i] - m_iota_v[i] * ground[s, b]
            dense_times(kinv_t, rv, u_v0)
            for w in range(n_w):
                for b in range(nb):
                    rail = 0.0
                    for a in range(4):
                        rail += shape[s, w, a] * u0[dofs[s, w, a], b]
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
                        for k in range(n_w):
                            jac[i, k] = kk[i] * flex[i, k]
                        jac[i, i] += 1.0
                        res[i] = fw[i] - f[i]
                    delta = np.linalg.solve(jac, res)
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
                    all_finite = True
                    for w in range(n_w):
                        all_finite = all_finite and np.isfinite(fw[w])
                    stats[0] = NOT_CONVERGED if all_finite else FORCE_NOT_FINITE
                    stats[1] = step + 1
                    return s
                for w in range(n_w):
                    force[w, b] = fw[w]
            # -- train corrector u_v = u_v0 - Kv^-1 B^T F, Newmark update
            dense_times(kinv_w_t, force, tmp)
            for i in range(n_v):
                for b in range(nb):
                    u_new = u_v0[i, b] - tmp[i, b]
                    a_new = a0 * (u_new - u_v[i, b]) - a2 * v_v[i, b] - a3 * a_v[i, b]
                    v_v[i, b] = v_v[i, b] + dt * ((1.0 - gamma) * a_v[i, b] + gamma * a_new)
                    a_v[i, b] = a_new
                    u_v[i, b] = u_new
        # -- track–bridge corrector u = u0 + Kb^-1 N^T F, Newmark update
        first = n
        if any_on:
            for w in range(n_w):
                for a in range(4):
                    d = dofs[s, w, a]
                    first = min(first, d)
                    for b in range(nb):
                        load[d, b] += shape[s, w, a] * force[w, b]
        if any_on:
            band_solve(rows, cols, inv_diag, load, first)
        finite = _update_track(coef, u0, load, u_b, v_b, a_b, pq)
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
