"""Banded Cholesky of a sparse SPD matrix after a bandwidth-reducing ordering.

The ordering is reverse Cuthill–McKee (scipy.sparse.csgraph). On the closed loop it folds the ring
(0, n-1, 1, n-2, …), so the pseudo-element does not destroy the band (docs/explanation/model.md §3.2). The factor is
computed once with LAPACK dpbtrf; each solve is one dpbtrs call on permuted vectors.

The compiled loop factors the same matrix otherwise (:meth:`TwoEndedFactor.of_matrix`): the
closure's DOFs (the rail and slab of station 0, which the pseudo-element joins to the last station)
first, as a dense border, and the rest — the ring cut open, a chain — in its own order, factored
from both ends so that a substitution is two chains of n/2 rows that run side by side. A folded
ring interleaves two stations per level (half-bandwidth 16 on the 9-span loop); the open chain has
one (7), and the border adds 4 dense columns: 11 multiply–adds a row instead of 16.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.linalg import cholesky, lapack, solve_triangular
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ttbsim.errors import SimulationError


def bandwidth_ordering(pattern: sp.sparray) -> np.ndarray:
    """Permutation (new -> old) that reduces the half-bandwidth of a symmetric pattern."""
    return np.asarray(reverse_cuthill_mckee(sp.csr_matrix(pattern), symmetric_mode=True), dtype=np.int64)


def closure_ordering(matrix: sp.sparray, closure: np.ndarray) -> np.ndarray:
    """Permutation (new -> old): the ``closure`` DOFs first, then the others in the narrower of their
    own order and reverse Cuthill–McKee (on the ring cut open, the model's positional numbering is:
    half-bandwidth 7 against 12 on the 9-span loop)."""
    n = matrix.shape[0]
    closure = np.asarray(closure, dtype=np.int64)
    rest = np.setdiff1d(np.arange(n), closure)
    sub = sp.csr_matrix(matrix)[rest][:, rest]
    rcm = bandwidth_ordering(sub)
    order = np.arange(len(rest)) if half_bandwidth(sub) <= half_bandwidth(sub, rcm) else rcm
    return np.concatenate([closure, rest[order]])


def two_ended_factor(matrix: sp.sparray, closure: np.ndarray) -> tuple[TwoEndedFactor, np.ndarray]:
    """The compiled loop's factor of ``matrix`` and its ordering (new -> old): :func:`closure_ordering`,
    then :meth:`TwoEndedFactor.of_matrix` on the matrix in that order (no closure: the chain alone)."""
    perm = closure_ordering(matrix, closure)
    ordered = sp.csr_array(sp.csr_matrix(matrix)[perm][:, perm])
    return TwoEndedFactor.of_matrix(ordered, len(closure)), perm


def half_bandwidth(matrix: sp.sparray, perm: np.ndarray | None = None) -> int:
    coo = sp.coo_array(matrix)
    if perm is None:
        return int(np.max(np.abs(coo.row - coo.col))) if coo.nnz else 0
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    return int(np.max(np.abs(inv[coo.row] - inv[coo.col]))) if coo.nnz else 0


class BandedCholesky:
    """Factor of an SPD sparse matrix A (n, n); ``solve(b)`` returns A^-1 b for b (n,) or (n, k)."""

    def __init__(self, matrix: sp.sparray, perm: np.ndarray | None = None) -> None:
        n = matrix.shape[0]
        self.perm = bandwidth_ordering(matrix) if perm is None else perm
        inv = np.empty_like(self.perm)
        inv[self.perm] = np.arange(n)
        self.inverse_perm = inv
        coo = sp.coo_array(matrix)
        r, c = inv[coo.row], inv[coo.col]
        upper = r <= c
        r, c, v = r[upper], c[upper], coo.data[upper]
        self.bandwidth = int(np.max(c - r)) if len(r) else 0
        u = self.bandwidth
        ab = np.zeros((u + 1, n))
        np.add.at(ab, (u + r - c, c), v)
        self._band = ab
        self._factor = _dpbtrf(ab)
        self.n = n

    def solve(self, b: np.ndarray) -> np.ndarray:
        x, info = lapack.dpbtrs(self._factor, b[self.perm], lower=0)
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise SimulationError(f"banded solve failed (LAPACK dpbtrs info={info})")
        return x[self.inverse_perm]


def _dpbtrf(ab: np.ndarray) -> np.ndarray:
    """LAPACK's Cholesky factor U of an upper band (u + 1, n), or one sentence on why there is none."""
    factor, info = lapack.dpbtrf(ab, lower=0)
    if info != 0:
        raise SimulationError(
            f"the effective matrix is not positive definite (LAPACK dpbtrf info={info}); "
            "check that every stiffness, mass and damping value is positive"
        )
    return factor


def _band_factor(ab: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """dpbtrf of an upper band (u + 1, n); rows[j, k] = U[j, j + k], cols[j, k] = U[j - k, j], diag."""
    factor = _dpbtrf(ab)
    u, n = ab.shape[0] - 1, ab.shape[1]
    rows = np.zeros((n, u + 1))
    cols = np.zeros((n, u + 1))
    for k in range(u + 1):
        rows[: n - k, k] = factor[u - k, k:]
        cols[k:, k] = factor[u - k, k:]
    return rows, cols, factor[u].copy()


def _dense_from_band(ab: np.ndarray, lo: int, hi: int, clo: int, chi: int) -> np.ndarray:
    """A[lo:hi, clo:chi] of the symmetric matrix whose upper band is ab (u + 1, n)."""
    u = ab.shape[0] - 1
    out = np.zeros((hi - lo, chi - clo))
    for i in range(lo, hi):
        for j in range(clo, chi):
            r, c = min(i, j), max(i, j)
            if c - r <= u:
                out[i - lo, j - clo] = ab[u + r - c, c]
    return out


class TwoEndedFactor(NamedTuple):
    """A = L L^T of a banded SPD matrix (half-bandwidth u, rows 0..n-1) in the order top, bottom, middle.

    The rows split into a top block T = [0, m), a separator S = [m, m + u) and a bottom block
    B = [m + u, n), with m = (n - u) // 2 so that T and B have (nearly) the same length. T and B do
    not touch (their rows are more than u apart), so in the order (T, B reversed, S) the Cholesky
    factor is two independent band factors, T's from the top and B's from the bottom, plus a dense
    u-row border for S: ``L_st = A_st U_T^-1`` lives on T's last u columns only (A_st does, and
    U_T^-1 is upper triangular), likewise ``L_sb`` on B's u rows next to S, and
    ``L_ss = chol(A_ss - L_st L_st^T - L_sb L_sb^T)``. No fill, no approximation: the same matrix,
    factored in another order. Its point is that a substitution is two chains of n/2 dependent rows
    that run side by side instead of one of n (ttbsim.integrate.kernel.substitution.two_ended_solve).

    Storage, by row of the banded ordering, scaled as the substitutions use them:
    rows[j, k] = U[j, j ± k] / U[j, j] and cols[j, k] = U[j ∓ k, j] / U[j, j] (k = 1..u; + for T,
    − for B, whose factor runs upwards), inv_diag = 1 / U[j, j] (S rows zero); border_t = L_st on
    T's rows m - u .. m - 1, border_b = L_sb on B's rows m + u .. m + 2u - 1, both (u, u); sep =
    L_ss, lower triangular (u, u). A named tuple: the compiled loop takes it as it is.

    With a closure (:meth:`of_matrix`, n0 > 0) the rows above are those of the chain, the matrix
    without its first n0 rows and columns, and the n0 closure rows C come last in the elimination:
    ``closure`` (n - n0, 4) = L_cc^-1 A_c0, the dense border over the chain's rows in the order
    above (T, S, B), zero-padded to 4 columns (n0 <= 4), and ``closure_sep`` = chol(A_00 -
    closure^T closure), lower (n0, n0). Without one, n0 = 0 and both are empty.
    """

    m: int
    u: int
    rows: np.ndarray
    cols: np.ndarray
    inv_diag: np.ndarray
    border_t: np.ndarray
    border_b: np.ndarray
    sep: np.ndarray
    n0: int
    closure: np.ndarray
    closure_sep: np.ndarray

    @classmethod
    def of_band(cls, ab: np.ndarray) -> TwoEndedFactor:
        u, n = ab.shape[0] - 1, ab.shape[1]
        m = (n - u) // 2
        if m < u or n - m - u < u:
            raise SimulationError(f"the track–bridge matrix has {n} unknowns for a half-bandwidth of {u}: too few "
                                  f"to factor from both ends (at least {3 * u + 1}); model more spans")
        s0, b0 = m, m + u
        # T: the leading block, factored from the top
        rows_t, cols_t, diag_t = _band_factor(np.ascontiguousarray(ab[:, :m]))
        # B reversed: the band of the reversed block is the mirrored band
        nb = n - b0
        ab_b = np.zeros((u + 1, nb))
        for k in range(u + 1):  # A[i, i + k] for i, i + k in B -> reversed rows r = n-1-(i+k), r + k
            vals = ab[u - k, b0 + k:]  # A[i, i + k], i = b0 .. n-1-k
            ab_b[u - k, k:] = vals[::-1]
        rows_r, cols_r, diag_r = _band_factor(ab_b)
        rows = np.zeros((n, u + 1))
        cols = np.zeros((n, u + 1))
        diag = np.ones(n)
        rows[:m], cols[:m], diag[:m] = rows_t, cols_t, diag_t
        rows[b0:], cols[b0:], diag[b0:] = rows_r[::-1], cols_r[::-1], diag_r[::-1]
        inv_diag = 1.0 / diag
        inv_diag[s0:b0] = 0.0
        # border: L_st U_T[last u] = A_st[:, last u]; U_T's trailing u x u block from its band
        ut = np.zeros((u, u))
        for i in range(u):
            for k in range(u - i):
                ut[i, i + k] = rows_t[m - u + i, k]
        border_t = solve_triangular(ut, _dense_from_band(ab, s0, b0, m - u, m).T, trans="T", lower=False).T
        ub = np.zeros((u, u))  # reversed order: B's rows next to S are the last u of the reversed block
        for i in range(u):
            for k in range(u - i):
                ub[i, i + k] = rows_r[nb - u + i, k]
        # reversed position nb - u + i is row n - 1 - (nb - u + i) = b0 + u - 1 - i
        a_sb = _dense_from_band(ab, s0, b0, b0, b0 + u)[:, ::-1]
        border_b_rev = solve_triangular(ub, a_sb.T, trans="T", lower=False).T
        schur = (_dense_from_band(ab, s0, b0, s0, b0) - border_t @ border_t.T
                 - border_b_rev @ border_b_rev.T)
        try:
            sep = cholesky(schur, lower=True)
        except np.linalg.LinAlgError as exc:
            raise SimulationError("the effective matrix is not positive definite (separator block); "
                                  "check that every stiffness, mass and damping value is positive") from exc
        return cls(m, u, rows / diag[:, None], cols / diag[:, None], inv_diag,
                   np.ascontiguousarray(border_t), np.ascontiguousarray(border_b_rev[:, ::-1]), sep,
                   0, np.zeros((n, 0)), np.zeros((0, 0)))

    @classmethod
    def of_matrix(cls, matrix: sp.sparray, n0: int = 0) -> TwoEndedFactor:
        """The factor of ``matrix`` (already ordered: the closure's n0 rows first, the chain after them
        narrow, e.g. by :func:`closure_ordering`): the chain from both ends, the closure a dense border."""
        if n0 > 4:
            raise SimulationError(f"the closure couples {n0} DOFs; the compiled loop's border takes at most 4")
        coo = sp.coo_array(matrix)
        keep = coo.row <= coo.col
        r, c, v = coo.row[keep], coo.col[keep], coo.data[keep]
        chain = r >= n0
        u = int(np.max(c[chain] - r[chain]))
        n = matrix.shape[0]
        nc = n - n0
        ab = np.zeros((u + 1, nc))
        np.add.at(ab, (u + r[chain] - c[chain], c[chain] - n0), v[chain])
        base = cls.of_band(ab)
        if n0 == 0:
            return base
        csr = sp.csr_array(matrix)
        a_c0 = csr[:, :n0].toarray()[n0:]          # (nc, n0)
        a_00 = csr[:n0, :n0].toarray()
        m, b0 = base.m, base.m + u
        x = np.zeros((nc, n0))
        # T: U_T^T x_T = A_T0; B (reversed, factored from the bottom): the same on the reversed rows
        x[:m] = _triangular_band_solve(ab[:, :m], a_c0[:m])
        x[b0:] = _triangular_band_solve(_reversed_band(ab[:, b0:]), a_c0[b0:][::-1])[::-1]
        # S: L_ss x_S = A_S0 - L_st x_T - L_sb x_B (the borders on T's last and B's first u rows)
        rhs = a_c0[m:b0] - base.border_t @ x[m - u:m] - base.border_b @ x[b0:b0 + u]
        x[m:b0] = solve_triangular(base.sep, rhs, lower=True)
        try:
            closure_sep = cholesky(a_00 - x.T @ x, lower=True)
        except np.linalg.LinAlgError as exc:
            raise SimulationError("the effective matrix is not positive definite (closure block); "
                                  "check that every stiffness, mass and damping value is positive") from exc
        padded = np.zeros((nc, 4))  # the kernel's sums run over four columns (kernel.substitution._closure)
        padded[:, :n0] = x
        return base._replace(n0=n0, closure=padded, closure_sep=closure_sep)


def _reversed_band(ab: np.ndarray) -> np.ndarray:
    """The upper band (u + 1, n) of the matrix with its rows and columns in reverse order."""
    u = ab.shape[0] - 1
    out = np.zeros_like(ab)
    for k in range(u + 1):  # A[i, i + k] -> reversed rows n-1-(i+k), n-1-i: the same diagonal k
        out[u - k, k:] = ab[u - k, k:][::-1]
    return out


def _triangular_band_solve(ab: np.ndarray, b: np.ndarray) -> np.ndarray:
    """U^-T b with U the Cholesky factor of the upper band ab (u + 1, n), by LAPACK dtbtrs."""
    x, info = lapack.dtbtrs(_dpbtrf(ab), b, uplo="U", trans="T")
    if info != 0:  # pragma: no cover - LAPACK argument error
        raise SimulationError(f"banded triangular solve failed (LAPACK dtbtrs info={info})")
    return x
