"""The linear-algebra core: banded Cholesky after RCM, the ring's bandwidth, the compiled loop's two-ended
factor with the ring's closure as a border, the rail compliance cache."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ttbsim.integrate.banded import BandedCholesky, TwoEndedFactor, closure_ordering, half_bandwidth, two_ended_factor
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.integrate.system import RailCompliance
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


def test_the_ring_cut_at_its_closure_is_as_narrow_as_the_open_chain() -> None:
    # Without station 0's rail and slab (w, theta), the DOFs the pseudo-element joins to the last
    # station, the ring is an open chain: one station a level, half-bandwidth 6 + 1 = 7 in the
    # positional numbering (a station's w couples to the next one's theta, 7 DOFs on), against the folded
    # ring's two stations a level (16 here). The conventional model has no closure.
    tb, ring = _keff("closed-loop", 9)
    closure = tb.closure_dofs()
    assert closure.tolist() == [0, 1, 2, 3]
    perm = closure_ordering(ring, closure)
    assert sorted(perm.tolist()) == list(range(ring.shape[0])) and perm[:4].tolist() == [0, 1, 2, 3]
    chain = sp.csr_matrix(ring)[perm[4:]][:, perm[4:]]
    assert half_bandwidth(chain) == 7 < BandedCholesky(ring).bandwidth
    tb_open, _ = _keff("conventional", 9)
    assert tb_open.closure_dofs().size == 0


def _factor(model: str, n_spans: int) -> tuple[np.ndarray, TwoEndedFactor, BandedCholesky, np.ndarray]:
    """The compiled loop's factor of Kb_eff (banded.two_ended_factor, as CoupledSystem.two_ended):
    the matrix in its ordering (dense), the factor, LAPACK's solver and the ordering (new -> old)."""
    tb, k = _keff(model, n_spans)
    f, perm = two_ended_factor(k, tb.closure_dofs())
    return k.toarray()[np.ix_(perm, perm)], f, BandedCholesky(k), perm


def _two_ended_solve(f: TwoEndedFactor, b: np.ndarray, first: int, last: int,
                     block: int | None = None) -> np.ndarray:
    """The kernel's substitutions on the two-ended factor, b (n, B) in its ordering; block: the
    lane blocks' height (None: this host's, kernel.BLOCK_ROWS)."""
    from ttbsim.integrate.compiled import vectorising
    from ttbsim.integrate.kernel import common as kernel
    from ttbsim.integrate.kernel.substitution import solve_in_blocks, two_ended_solve

    n, nb = b.shape
    width = kernel.batch_width(nb)
    z = np.zeros((n + 2 * f.u, width))
    z[f.u:f.u + n, :nb] = b
    with vectorising():
        if block is None:
            two_ended_solve(f, z, first, last, np.zeros((4, width)))
        else:
            solve_in_blocks(f, z, first, last, np.zeros((4, width)), block)
    # the padding stays zero: rows (written with zero factor entries by the one-column path) and
    # the columns past nb of the last lane group
    assert not np.any(z[:f.u]) and not np.any(z[f.u + n:]) and not np.any(z[:, nb:])
    return z[f.u:f.u + n, :nb]


@pytest.mark.parametrize("block", [8, 4, 1], ids=["eight-row-blocks", "four-row-blocks", "row-by-row"])
def test_two_ended_factor_solves_the_same_system(block) -> None:
    # ring (its closure a border) and chain, one column and a batch (the two code paths), a full
    # right-hand side and loads confined to the closure's rows, to rows of the top block T, of the
    # separator S and of the bottom block B, and to both ends (the forward passes skip the zero rows
    # before and after). Tolerances: a backward-stable banded solve leaves a residual of a few
    # (2u + 1 + 2 n0) eps |A| |x| per row, so 1e-13 |A| |x| (~5e-15 expected); against LAPACK's solve
    # the forward error is bounded by cond(A) eps ~ 6e6 * 2.2e-16 ~ 1.3e-9 of max |x| (cond measured
    # for these 3-span matrices: 3.1e6 ring, 5.7e6 chain), so 1e-8.
    for model in ("closed-loop", "conventional"):
        a, f, solver, perm = _factor(model, 3)
        n, n0 = a.shape[0], f.n0
        assert n0 == (4 if model == "closed-loop" else 0) and f.u == 7
        assert f.m == (n - n0 - f.u) // 2
        rng = np.random.default_rng(7)
        m = n0 + f.m  # T's end in the ordering
        for nb in (1, 3, 10):  # one column; a lane group, padded; two groups
            for first, last in ((0, n - 1), (0, 2), (5, 40), (m - 3, m + f.u + 2), (m + 2, m + 9), (n - 30, n - 1),
                                (2, n - 1)):
                b = np.zeros((n, nb))
                b[first:last + 1] = rng.standard_normal((last + 1 - first, nb))
                x = _two_ended_solve(f, b, first, last, block)
                assert np.all(np.abs(a @ x - b) <= 1e-13 * (np.abs(a) @ np.abs(x)) + 1e-300), (model, nb, first)
                inverse = np.empty_like(perm)
                inverse[perm] = np.arange(n)
                expected = solver.solve(b[inverse])[perm]
                assert np.max(np.abs(x - expected)) <= 1e-8 * np.abs(expected).max(), (model, nb, first)


@pytest.mark.parametrize("block", [8, 4], ids=["eight-row-blocks", "four-row-blocks"])
@pytest.mark.parametrize("nb", [3, 11, 17], ids=["one-group", "two-groups", "three-groups"])
def test_two_ended_batch_lanes_are_bitwise_one_column(nb, block) -> None:
    # 3: one lane group, padded with zero columns; 11: two lane groups, the second padded, taken
    # together (16 lanes a row block); 17: two together and a third alone. Both block heights (the
    # host chooses one, kernel.BLOCK_ROWS) give each row the one-column path's operations in order,
    # and the closure's border the same sums in the same order; a full right-hand side and one
    # confined to rows of the chain (its zero rows left out of the border's sums).
    a, f, _, _ = _factor("closed-loop", 3)
    n = a.shape[0]
    rng = np.random.default_rng(11)
    for first, last in ((0, n - 1), (40, n - 60)):
        b = np.zeros((n, nb))
        b[first:last + 1] = rng.standard_normal((last + 1 - first, nb))
        batch = _two_ended_solve(f, b, first, last, block)
        for j in sorted({0, 2, 7, 8, 15, 16, nb - 1} & set(range(nb))):
            assert np.array_equal(batch[:, j], _two_ended_solve(f, b[:, j:j + 1], first, last)[:, 0]), (j, first)


def test_the_block_height_follows_the_vector_width() -> None:
    from llvmlite import binding

    from ttbsim.integrate.kernel import common

    wide = bool(binding.get_host_cpu_features().get("avx512f", False))
    assert common.BLOCK_ROWS == (8 if wide else 4) or common.numba.config.CPU_FEATURES


def test_the_sweep_batches_fill_whole_lane_groups() -> None:
    from ttbsim.integrate import kernel
    from ttbsim.sweep.plan import DEFAULT_BATCH_SIZE

    assert DEFAULT_BATCH_SIZE % kernel.LANES == 0
    lanes = kernel.LANES
    widths = [kernel.batch_width(nb) for nb in (1, 2, lanes, lanes + 1, 2 * lanes)]
    assert widths == [1, lanes, lanes, 2 * lanes, 2 * lanes]


@pytest.mark.parametrize("blocked", [False, True], ids=["whole", "car-blocks"])
@pytest.mark.parametrize("n", [12, 32], ids=["three-cars", "eight-cars"])
def test_newton_step_lanes_are_bitwise_one_column_and_solve_the_jacobian(n, blocked) -> None:
    # The contact Newton's linear step delta = (I + K Dj)^-1 res, Dj = D or its diagonal blocks of
    # four wheelsets (a car), for a lane group and for one column (the two factor loops of
    # newton._factor). A wrong factor would hardly show in a run (Newton corrects its own steps;
    # the converged forces do not depend on the Jacobian to the bit), so it is checked here: each
    # lane equals the one-column step to the bit, and both solve the system. Tolerance: I + K Dj is
    # well conditioned here (cond 5.7 for n = 12, 7.5 for 32, whole), so a backward-stable Cholesky
    # solve leaves a few cond n eps ~ 5e-14 of max |delta|: 1e-12.
    from ttbsim.integrate.compiled import vectorising
    from ttbsim.integrate.kernel import common as kernel
    from ttbsim.integrate.kernel import newton

    rng = np.random.default_rng(5)
    a = rng.standard_normal((n, n))
    flex = (a @ a.T / n + np.eye(n)) * 1e-9  # m/N: SPD, dense couplings like D
    lanes = kernel.LANES
    k = rng.uniform(0.0, 2e9, (n, lanes))  # N/m, Hertz slopes
    k[0, 1] = 0.0  # a wheel off the rail in one lane
    res = rng.standard_normal((n, lanes)) * 1e3
    res[3, 5] = np.nan  # one lane not finite: only it is flagged
    car = np.arange(n) // 4 * 4
    bounds = np.stack([car, car + 4]) if blocked else np.stack([np.zeros(n, dtype=np.int64), np.full(n, n)])
    inside = (np.arange(n)[None, :] >= bounds[0][:, None]) & (np.arange(n)[None, :] < bounds[1][:, None])
    flex_j = np.where(inside, flex, 0.0)
    assert blocked == (not inside.all())

    def step(k_, res_, tag):
        w = k_.shape[1]
        out = np.empty((n, w))
        ok = np.empty(w, dtype=np.bool_)
        scratch = np.full((n, n, w), np.nan)  # entries outside the blocks must be neither read nor needed
        with vectorising():
            newton._newton_step(flex, k_, res_, np.empty((n, w)), np.empty((n, w)), scratch, out, ok, tag,
                                bounds.astype(np.int64))
        return out, ok

    batch, ok = step(k, res, kernel.GROUP)
    assert ok.tolist() == [b != 5 for b in range(lanes)]
    for b in range(lanes):
        alone, ok_1 = step(np.ascontiguousarray(k[:, b:b + 1]), np.ascontiguousarray(res[:, b:b + 1]), kernel.ONE)
        assert bool(ok_1[0]) == (b != 5)
        if b == 5:
            continue
        assert np.array_equal(batch[:, b], alone[:, 0]), b
        expected = np.linalg.solve(np.eye(n) + k[:, b:b + 1] * flex_j, res[:, b])
        assert np.max(np.abs(batch[:, b] - expected)) <= 1e-12 * np.max(np.abs(expected)), b


def test_the_newton_drops_the_couplings_between_cars_only_where_they_are_negligible() -> None:
    # The blocks are the cars (h = B Kv^-1 B^T is zero between them), and a step keeps them only
    # when every row's couplings outside its car, relative to the diagonal, sum to at most the
    # limit: the compiled rule (newton.jacobian_bounds) and numpy's (system.jacobian_mask) agree
    # on both sides of it, count both neighbours of a row, and fall back to the whole D for a
    # non-finite diagonal or a limit of 0.
    from ttbsim.integrate.kernel import newton
    from ttbsim.integrate.system import jacobian_blocks, jacobian_mask

    h = np.zeros((12, 12))
    for c in range(3):
        h[4 * c:4 * c + 4, 4 * c:4 * c + 4] = 1.0 + c + np.eye(4)
    h[5, 7] = h[7, 5] = 0.0  # a zero inside a car leaves the car whole
    blocks = jacobian_blocks(h)
    assert blocks.tolist() == [[0] * 4 + [4] * 4 + [8] * 4, [4] * 4 + [8] * 4 + [12] * 4]
    coupled = h.copy()
    coupled[3, 4] = coupled[4, 3] = 0.5  # two cars coupled: one block of them
    assert jacobian_blocks(coupled).tolist() == [[0] * 8 + [8] * 4, [8] * 8 + [12] * 4]

    flex = np.eye(12) * 4e-9  # m/N, each car's own couplings 1e-10
    for c in range(3):
        flex[4 * c:4 * c + 4, 4 * c:4 * c + 4] += 1e-10
    whole = np.stack([np.zeros(12, dtype=np.int64), np.full(12, 12)])
    scale = np.empty(12)
    cases = [({(3, 4): 0.9e-3}, True), ({(3, 4): 1.1e-3}, False),
             ({(3, 4): 0.6e-3, (4, 8): 0.6e-3}, False),  # row 4: 1.2e-3 from its two neighbours
             ({(3, 4): 0.6e-3, (7, 8): 0.6e-3}, True)]   # 0.6e-3 in each row
    for couplings, kept in cases:
        f = flex.copy()
        for (i, j), coupling in couplings.items():
            f[i, j] = f[j, i] = -coupling * np.sqrt(f[i, i] * f[j, j])
        got = newton.jacobian_bounds(f, blocks, 1e-3, whole, scale)
        assert got.tolist() == (blocks if kept else whole).tolist(), couplings
        mask = jacobian_mask(f, blocks, 1e-3)
        assert (mask is not None) == kept, couplings
        if kept:
            assert mask.tolist() == (np.arange(12)[:, None] // 4 == np.arange(12)[None, :] // 4).tolist()
    f = flex.copy()
    f[2, 2] = np.nan
    assert newton.jacobian_bounds(f, blocks, 1e-3, whole, scale).tolist() == whole.tolist()
    assert jacobian_mask(f, blocks, 1e-3) is None
    assert newton.jacobian_bounds(flex, blocks, 0.0, whole, scale).tolist() == whole.tolist()  # limit 0: whole
    assert jacobian_mask(flex, blocks, 0.0) is None


@pytest.mark.parametrize("n", [11, 12], ids=["odd-rows", "even-rows"])
def test_mass_damping_lanes_are_bitwise_one_column(n) -> None:
    # The lane path sums two rows side by side (an odd count leaves one row alone): each lane must
    # still be the one-column path's sum bitwise, and both M p + C q - m_iota a_g to rounding.
    from ttbsim.integrate.compiled import vectorising
    from ttbsim.integrate.kernel.step import mass_damping_times

    rng = np.random.default_rng(5)
    length, width, off = 3, 16, 2
    ell_j = np.stack([np.arange(n), (np.arange(n) + 1) % n, (np.arange(n) + 3) % n], axis=1).astype(np.int64)
    ell_m, ell_c = rng.standard_normal((n, length)), rng.standard_normal((n, length))
    pq, m_iota, ground = rng.standard_normal((2 * n, width)), rng.standard_normal(n), rng.standard_normal(width)
    lanes = np.zeros((n + 2 * off, width))
    with vectorising():
        mass_damping_times(ell_j, ell_m, ell_c, pq, m_iota, ground, lanes, off)
        for b in range(width):
            one = np.zeros((n + 2 * off, 1))
            mass_damping_times(ell_j, ell_m, ell_c, np.ascontiguousarray(pq[:, b:b + 1]), m_iota, ground[b:b + 1],
                               one, off)
            assert np.array_equal(lanes[:, b], one[:, 0]), b
    m, c = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):
        for k in range(length):
            m[i, ell_j[i, k]] += ell_m[i, k]
            c[i, ell_j[i, k]] += ell_c[i, k]
    expected = m @ pq[:n] + c @ pq[n:] - m_iota[:, None] * ground[None, :]
    np.testing.assert_allclose(lanes[off:off + n], expected, rtol=1e-12, atol=1e-12)
    assert not np.any(lanes[:off]) and not np.any(lanes[off + n:])
