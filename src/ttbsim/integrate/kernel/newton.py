"""The contact Newton of the compiled loop: F = f(delta0 - D F) for every batch column, a lane group
of columns at a time (``contact_forces``).

The law f is ttbsim.contact.laws' own definition (its ``axle`` functions, compiled here for
scalars); the compiled loop branches on the law's position in ``LAWS`` and refuses to import if a
law was added there without a branch here. Each step of the Newton solves (I + K Dj) delta = res
through a Cholesky factor of I + S Dj S, S = K^(1/2), Dj the diagonal blocks of D that hold the
couplings within a car (D itself when the couplings between them are not negligible:
jacobian_bounds): it needs every slope k >= 0 (the contract of ttbsim.contact.laws), and reports a
negative or non-finite slope as contact forces that are not finite instead of taking its square
root. The residual is always F - f(delta0 - D F) with the whole D.
"""

from __future__ import annotations

import numba
import numpy as np

from ttbsim.contact.laws import LAWS
from ttbsim.integrate.kernel.common import (
    GROUP,
    LANES,
    ONE,
    U0,
    jit,
    minus8_lanes,
    put8,
    row8,
)
from ttbsim.integrate.kernel.status import FORCE_NOT_FINITE, NOT_CONVERGED, OK

#: The laws of ttbsim.contact.laws.LAWS, in their order, compiled for scalars.
_AXLES = tuple(numba.njit(inline="always")(law.axle) for law in LAWS)
if len(_AXLES) != 3:  # pragma: no cover - a guard for whoever adds a law
    raise ImportError(f"ttbsim.contact.laws.LAWS has {len(_AXLES)} laws; the compiled Newton's _law "
                      "branches on 3: add the new law's branch there")
_AXLE_0, _AXLE_1, _AXLE_2 = _AXLES


@jit
def _law(code, g_coeff, k_lin, comp, f, k, tag):
    """Axle force and slope of every wheelset and lane under the law LAWS[code]; NaN for a code
    that names no law (the Newton then reports forces that are not finite)."""
    for w in range(comp.shape[0]):
        g = g_coeff[w]
        kl = k_lin[w]
        for b in range(len(tag)):
            d = comp[w, b]
            if code == 0:
                fw, kw = _AXLE_0(d, g, kl)
            elif code == 1:
                fw, kw = _AXLE_1(d, g, kl)
            elif code == 2:
                fw, kw = _AXLE_2(d, g, kl)
            else:
                fw, kw = np.nan, np.nan
            f[w, b] = fw
            k[w, b] = kw


# The lane helpers: x, y, dst are a lane group's values (1-d views of len(tag)); each loads all its
# lanes into locals before it stores any, so that LLVM need not prove dst apart from x and y (it
# cannot, for views of one array) before it packs the lanes into vector operations.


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


@jit
def _times(a, x, out, tag, bounds):
    """out = A x for every lane, A (n, n) taken on its diagonal blocks ``bounds`` (row i's block
    is columns bounds[0, i] .. bounds[1, i] - 1; one block of all n: the whole A): each out[i, b]
    summed over j in order, j outermost (the sums advance side by side, none waits on its own last
    term)."""
    n = a.shape[0]
    for i in range(n):
        for b in range(len(tag)):
            out[i, b] = 0.0
    for j in range(n):
        for i in range(bounds[0, j], bounds[1, j]):
            _add_scaled(out[i], a[i, j], x[j], tag)


@jit
def _factor_lanes(a, ok, bounds):
    """_factor for a lane group (a (n, n, LANES)): left-looking too, four entries of a row at a time,
    each lane vector summed in registers (faster than right-looking: docs/explanation/kernel.md)."""
    z = U0
    for r in range(a.shape[0]):
        lo, n = bounds[0, r], bounds[1, r]
        j = r
        while j + 3 < n:
            s0, s1, s2, s3 = row8(a[r], j, z), row8(a[r], j + 1, z), row8(a[r], j + 2, z), row8(a[r], j + 3, z)
            for i in range(lo, r):
                w = row8(a[i], r, z)
                s0 = minus8_lanes(s0, w, row8(a[i], j, z))
                s1 = minus8_lanes(s1, w, row8(a[i], j + 1, z))
                s2 = minus8_lanes(s2, w, row8(a[i], j + 2, z))
                s3 = minus8_lanes(s3, w, row8(a[i], j + 3, z))
            put8(a[r], j, z, s0)
            put8(a[r], j + 1, z, s1)
            put8(a[r], j + 2, z, s2)
            put8(a[r], j + 3, z, s3)
            j += 4
        while j < n:
            s = row8(a[r], j, z)
            for i in range(lo, r):
                s = minus8_lanes(s, row8(a[i], r, z), row8(a[i], j, z))
            put8(a[r], j, z, s)
            j += 1
        for b in range(LANES):
            d = a[r, r, b]
            ok[b] &= d > 0.0
            a[r, r, b] = 1.0 / np.sqrt(d)
        for j in range(r + 1, n):
            _scale(a[r, j], a[r, r], GROUP)


@jit
def _factor(a, ok, tag, bounds):
    """a = U^T U in place on the upper triangle of each diagonal block ``bounds`` (as in _times: a
    block diagonal matrix's factor is the blocks' factors), a[i, i] = 1 / U[i, i]; ok[b] &= every
    pivot > 0. Entries outside the blocks are neither read nor written.

    Every entry gets a[r, j] - sum over i < r (in r's block) of U[i, r] U[i, j], i ascending, then
    the scaling by 1 / U[r, r]; the loops differ by width, the arithmetic not. Both widths are
    left-looking, four entries of a row at a time, each summed in registers (right-looking, whose
    row updates are too short to vectorise, and LAPACK's dpotrf were slower: docs/explanation/kernel.md; a lane
    group: _factor_lanes).
    """
    if len(tag) == 1:
        a1 = a.reshape(a.shape[0], a.shape[0])
        for r in range(a.shape[0]):
            lo, n = bounds[0, r], bounds[1, r]
            j = r
            while j + 3 < n:
                s0, s1, s2, s3 = a1[r, j], a1[r, j + 1], a1[r, j + 2], a1[r, j + 3]
                for i in range(lo, r):
                    w = a1[i, r]
                    s0 -= w * a1[i, j]
                    s1 -= w * a1[i, j + 1]
                    s2 -= w * a1[i, j + 2]
                    s3 -= w * a1[i, j + 3]
                a1[r, j], a1[r, j + 1], a1[r, j + 2], a1[r, j + 3] = s0, s1, s2, s3
                j += 4
            while j < n:
                s = a1[r, j]
                for i in range(lo, r):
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
    _factor_lanes(a, ok, bounds)


@jit
def _newton_step(flex, k, res, root, t, a, delta, ok, tag, bounds):
    """delta = (I + K Dj)^-1 res for every lane, the Newton update of F = f(delta0 - D F), K = diag(k) >= 0,
    Dj the diagonal blocks ``bounds`` of D (as in _times; one block of all n: Dj = D, Newton's own step).

    By the Woodbury identity, with S = K^(1/2): (I + K Dj)^-1 = I - S (I + S Dj S)^-1 S Dj, and
    I + S Dj S is symmetric positive definite (D, the condensed flexibility, is, and so are its
    diagonal blocks; S Dj S >= 0), so a Cholesky factor does where (I + K Dj) would need LU with
    pivoting — half the arithmetic, and the same iterate (the factor: _factor). Why the blocks may
    stand for D: jacobian_bounds.

    ok[b] is False where k is negative, k, res or Dj is not finite, or a pivot is not positive (the
    caller reports the step as one whose contact forces are not finite, as the reference does).
    """
    n = flex.shape[0]
    _times(flex, res, t, tag, bounds)  # t = S Dj res (not finite if any entry of Dj is not)
    for b in range(len(tag)):
        ok[b] = True
    for i in range(n):
        for b in range(len(tag)):
            ok[b] &= ((k[i, b] >= 0.0) & (k[i, b] - k[i, b] == 0.0) & (res[i, b] - res[i, b] == 0.0)
                      & (t[i, b] - t[i, b] == 0.0))
            root[i, b] = np.sqrt(k[i, b])
            t[i, b] = root[i, b] * t[i, b]
    for i in range(n):  # the upper triangle of I + S Dj S
        for j in range(i, bounds[1, i]):
            _scaled_product(a[i, j], root[i], flex[i, j], root[j], tag)
        for b in range(len(tag)):
            a[i, i, b] += 1.0
    _factor(a, ok, tag, bounds)
    for i in range(n):  # U^T y = t
        _scale(t[i], a[i, i], tag)
        for j in range(i + 1, bounds[1, i]):
            _sub_product(t[j], a[i, j], t[i], tag)
    for r in range(n):  # U x = y
        i = n - 1 - r
        _scale(t[i], a[i, i], tag)
        for j in range(bounds[0, i], i):
            _sub_product(t[j], a[j, i], t[i], tag)
    for i in range(n):
        for b in range(len(tag)):
            delta[i, b] = res[i, b] - root[i, b] * t[i, b]


@jit
def jacobian_bounds(flex, blocks, limit, whole, scale):
    """The Jacobian blocks of this step's Newton: ``blocks`` (2, n_w), the bounds of D's diagonal
    blocks (as in _times), when in every row of D the couplings outside its block, taken relative
    to the diagonal (sum over j of |D_ij| / sqrt(D_ii D_jj)), add up to at most ``limit``; else
    ``whole`` (one block of all n_w: Newton's own Jacobian). ``scale`` is work space (n_w).

    Why this holds the root where it was: the residual keeps the whole D (_newton_group), so the
    forces converge to the same root, F = f(delta0 - D F); only the step's matrix drops the
    couplings, and an iteration then contracts its error by a factor of the order of ``limit``
    besides Newton's own square (in the diagonal's scale the dropped part of I + S D S has no row
    sum above ``limit``, and the blocks' own couplings are weak: docs/explanation/kernel.md). A non-finite or
    non-positive diagonal gives ``whole``, and the Newton reports it.
    """
    n = flex.shape[0]
    if not limit > 0.0:
        return whole
    for i in range(n):
        d = flex[i, i]
        if not (d > 0.0 and d - d == 0.0):
            return whole
        scale[i] = 1.0 / np.sqrt(d)
    for i in range(n):
        total = 0.0
        for j in range(blocks[0, i]):
            total += abs(flex[i, j]) * scale[j]
        for j in range(blocks[1, i], n):
            total += abs(flex[i, j]) * scale[j]
        if not total * scale[i] <= limit:
            return whole
    return blocks


@jit
def newton_scratch(n_w, width):
    """The Newton's work arrays for a lane group of width columns (see _newton_group)."""
    lanes = np.empty((9, n_w, width))
    return (lanes[0], lanes[1], lanes[2], lanes[3], lanes[4], lanes[5], lanes[6], lanes[7], lanes[8],
            np.empty((n_w, n_w, width)), np.empty(width, dtype=np.bool_), np.empty(width, dtype=np.bool_),
            np.empty(width, dtype=np.int64))


@jit
def contact_forces(law, flex, delta0, force, scratch, scratch_1, stats, bounds, whole):
    """Newton on F = f(delta0 - D F) for every column: force (n_w, B) holds the guess on entry and
    the axle forces on return, delta0 (n_w, B) the compressions of the predictor; its steps solve
    with D's diagonal blocks ``bounds`` (jacobian_bounds; ``whole``: one block of all n_w).

    The columns iterate a lane group of LANES at a time, side by side (scratch); one or two left
    over iterate a column at a time (scratch_1: a lane group costs about as much for two columns
    as for eight). A column stops as soon as its own update is below the tolerance and is then
    left as it is while the others go on, so it takes exactly the iterations, and the values, it
    would take alone. Adds each column's iterations to stats.iterations[c] and keeps their
    maximum in stats.most[c]; returns OK, or the failure of the first column that failed
    (FORCE_NOT_FINITE, or NOT_CONVERGED after max_iterations), its column in stats.status[2].
    """
    nb = force.shape[1]
    for g in range(0, nb, LANES):
        if nb - g <= 2:
            for c in range(g, nb):
                status = _newton_group(law, flex, delta0, force, scratch_1, stats, c, ONE, bounds, whole)
                if status != OK:
                    return status
        else:
            status = _newton_group(law, flex, delta0, force, scratch, stats, g, GROUP, bounds, whole)
            if status != OK:
                return status
    return OK


@jit
def _newton_group(law, flex, delta0, force, scratch, stats, g, tag, bounds, whole):
    """_contact_forces for the columns g .. g + len(tag) - 1 (lanes past the last column start
    converged, at zero)."""
    code, g_coeff, k_lin, tolerance, max_it = law.code, law.g_coeff, law.k_lin, law.tolerance_n, law.max_iterations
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
        _times(flex, fw, comp, tag, whole)  # the residual's D is whole
        for w in range(n_w):
            for b in range(width):
                comp[w, b] = d0[w, b] - comp[w, b]
        _law(code, g_coeff, k_lin, comp, f, kk, tag)
        for w in range(n_w):
            for b in range(width):
                res[w, b] = fw[w, b] - f[w, b]
        _newton_step(flex, kk, res, root, t, jac, delta, ok, tag, bounds)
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
                stats.iterations[g + b] += it
                stats.most[g + b] = max(stats.most[g + b], it)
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
            stats.status[2] = g + b
            return outcome[b]
    for w in range(n_w):
        for b in range(min(width, nb - g)):
            force[w, g + b] = fw[w, b]
    return OK
