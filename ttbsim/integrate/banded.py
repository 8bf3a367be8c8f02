"""Banded Cholesky of a sparse SPD matrix after a bandwidth-reducing ordering.

The ordering is reverse Cuthill–McKee (scipy.sparse.csgraph). On the closed loop it folds the ring
(0, n-1, 1, n-2, …), so the pseudo-element does not destroy the band (MODEL.md §3.2). The factor is
computed once with LAPACK dpbtrf; each solve is one dpbtrs call on permuted vectors.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ttbsim.errors import SimulationError


def bandwidth_ordering(pattern: sp.sparray) -> np.ndarray:
    """Permutation (new -> old) that reduces the half-bandwidth of a symmetric pattern."""
    return np.asarray(reverse_cuthill_mckee(sp.csr_matrix(pattern), symmetric_mode=True), dtype=np.int64)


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
        factor, info = lapack.dpbtrf(ab, lower=0)
        if info != 0:
            raise SimulationError(
                f"the effective matrix is not positive definite (LAPACK dpbtrf info={info}); "
                "check that every stiffness, mass and damping value is positive"
            )
        self._factor = factor
        self.n = n

    def factor_rows_and_columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The factor A = U^T U in the permuted ordering, by rows and by columns of U.

        rows[j, k] = U[j, j + k] and cols[j, k] = U[j - k, j] for k = 0..u (zero outside the
        matrix), diag = U[j, j]: the forward and back substitutions in axpy form read them
        contiguously (ttbsim.integrate.kernel.band_solve scales them by 1 / diag).
        """
        u, n, ab = self.bandwidth, self.n, self._factor
        rows = np.zeros((n, u + 1))
        cols = np.zeros((n, u + 1))
        for k in range(u + 1):
            rows[: n - k, k] = ab[u - k, k:]
            cols[k:, k] = ab[u - k, k:]
        return rows, cols, ab[u].copy()

    def solve(self, b: np.ndarray) -> np.ndarray:
        x, info = lapack.dpbtrs(self._factor, b[self.perm], lower=0)
        if info != 0:  # pragma: no cover - LAPACK argument error
            raise SimulationError(f"banded solve failed (LAPACK dpbtrs info={info})")
        return x[self.inverse_perm]
