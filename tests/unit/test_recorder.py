"""The recorder's chunk arithmetic: block sums by slices for blocks of one or two steps, the window
as a slice, and the sampled peak's first extreme (unit tier: made-up arrays, no model)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.indicators.peaks import reduce_sampled
from ttbsim.integrate.recorder import _add_short_blocks


@pytest.mark.parametrize("every", [1, 2])
def test_short_blocks_add_what_reduceat_adds_to_the_bit(every) -> None:
    """Chunks that begin and end inside a block or on its boundary, values over sixteen decades:
    the sums are those of np.add.reduceat on the chunk's blocks added to the running sums."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        first, k = int(rng.integers(0, 60)), int(rng.integers(1, 45))
        x = rng.standard_normal((k, 3, 2)) * 10.0 ** rng.uniform(-8, 8, (k, 3, 2))
        expected = rng.standard_normal(((first + k) // every + 2, 3, 2))
        got = expected.copy()
        blocks = (first + np.arange(k)) // every
        first_of_block = np.flatnonzero(np.r_[True, blocks[1:] != blocks[:-1]])
        expected[blocks[first_of_block]] += np.add.reduceat(x, first_of_block, axis=0)
        _add_short_blocks(got, x, first, every)
        assert np.array_equal(got, expected), (first, k)


def test_the_sampled_peak_refines_the_first_of_equal_extremes() -> None:
    """Two samples share the maximum: the vertex is the first one's, 1 + 0.5^2 / (8 * 1.5), not the
    second's, 1 + 0.9^2 / (8 * 1.1)."""
    y = np.array([0.0, 1.0, 0.5, 0.0, 1.0, 0.9, 0.0])
    assert reduce_sampled(y, "max") == pytest.approx(1.0 + 0.25 / 12.0, rel=1e-14)
    columns = np.stack([y, y[::-1]], axis=1)  # reversed, the other one comes first
    assert reduce_sampled(columns, "max") == pytest.approx([1.0 + 0.25 / 12.0, 1.0 + 0.81 / 8.8], rel=1e-14)
