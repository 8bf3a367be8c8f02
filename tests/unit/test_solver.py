"""The linear-algebra core: banded Cholesky after RCM, the ring's bandwidth, the rail compliance cache."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ttbsim.integrate.banded import BandedCholesky, half_bandwidth
from ttbsim.integrate.stepper import NewmarkCoefficients, RailCompliance
from ttbsim.model.track_bridge import RAIL, build_track_bridge, dof
from ttbsim.scenario.load import scenario_from_dict


def _keff(model: str, n_spans: int):
    sc = scenario_from_dict({"bridge": {"model": model, "n_spans": n_spans}})
    tb = build_track_bridge(sc)
    c = NewmarkCoefficients(1e-4, 0.5, 0.25)
    return tb, (tb.stiffness + c.a0 * tb.mass + c.a1 * tb.damping).tocsr()


def test_banded_solve_equals_sparse_direct_solve() -> None:
    _, k = _keff("closed-loop", 3)
    rng = np.random.default_rng(1)
    b = rng.standard_normal((k.shape[0], 3))
    x = BandedCholesky(k).solve(b)
    np.testing.assert_allclose(x, spla.spsolve(sp.csc_matrix(k), b), rtol=1e-10, atol=1e-18)


def test_the_ordering_folds_the_ring() -> None:
    # In natural order the pseudo-element couples the last station to the first: the half-bandwidth
    # is the whole matrix. After reordering the ring must be as narrow as the open chain
    # (6 DOFs per station; a folded ring interleaves two stations per level).
    _, ring = _keff("closed-loop", 9)
    _, chain = _keff("conventional", 9)
    assert half_bandwidth(ring) > ring.shape[0] // 2
    ring_bw = BandedCholesky(ring).bandwidth
    chain_bw = BandedCholesky(chain).bandwidth
    assert ring_bw <= 3 * 6 - 1
    assert ring_bw <= chain_bw + 6


def test_lazy_rail_compliance_equals_the_full_one() -> None:
    tb, k = _keff("conventional", 2)
    solver = BandedCholesky(k)
    n_st = tb.layout.n_stations
    rail = np.stack([dof(np.arange(n_st), RAIL), dof(np.arange(n_st), RAIL, True)], axis=1).ravel()
    full = RailCompliance(solver, rail, capacity=0)
    lazy = RailCompliance(solver, rail, capacity=24, memory_bytes=0)
    assert lazy.capacity == 24 and full.capacity == len(rail)
    rng = np.random.default_rng(3)
    for step in range(40):  # random sets of 4 elements: forces evictions
        first = rng.integers(0, n_st - 2, size=4)
        pos = np.stack([2 * first, 2 * first + 1, 2 * first + 2, 2 * first + 3], axis=1)
        np.testing.assert_allclose(lazy.block(pos, step), full.block(pos, step), rtol=1e-12)
    assert lazy.computed > lazy.capacity  # columns were evicted and computed again
    inverse = np.linalg.inv(k.toarray())
    np.testing.assert_allclose(full.columns, inverse[np.ix_(rail, rail)], rtol=1e-8, atol=1e-20)
