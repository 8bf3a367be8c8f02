"""The process's cache of shared first steps (ttbsim.integrate.prefix.PrefixCache): least recently
used out first, beyond its size in bytes; what it keeps is counted in bytes as it is held."""

from __future__ import annotations

import numpy as np

from ttbsim.integrate.prefix import Prefix, PrefixCache, column, stacked
from ttbsim.integrate.recorder import Recorded
from ttbsim.integrate.state import State


def prefix(n: int, fill: float = 0.0) -> Prefix:
    """A prefix of one column whose arrays hold 8 n bytes of state and 8 n of history."""
    state = State(*(np.full((n // 7 + (i < n % 7), 1), fill) for i in range(7)))
    recorded = Recorded(10, {"train/wheel_rail_force": np.full(n, fill)}, {}, np.zeros(0, dtype=np.int64), {}, {})
    return Prefix(10, state, recorded, 3, 1)


def test_a_prefix_counts_the_bytes_of_its_state_and_its_records() -> None:
    assert prefix(100).nbytes == 8 * 100 + 8 * 100


def test_the_least_recently_used_goes_first_beyond_the_size() -> None:
    cache = PrefixCache(max_bytes=3 * 1600)
    for key in "abc":
        cache.put(key, prefix(100))
    assert len(cache) == 3 and cache.nbytes == 3 * 1600
    assert cache.get("a") is not None  # a is now the most recently used
    cache.put("d", prefix(100))  # one too many: b, the least recently used, goes
    assert cache.get("b") is None
    assert [cache.get(k) is not None for k in "acd"] == [True, True, True]
    assert (cache.hits, cache.misses) == (4, 1)


def test_one_prefix_larger_than_the_cache_is_still_kept_alone() -> None:
    cache = PrefixCache(max_bytes=1000)
    cache.put("a", prefix(50))
    cache.put("big", prefix(1000))  # more than the cache: it stays (the batch that made it needs it), a goes
    assert len(cache) == 1 and cache.get("big") is not None
    cache.clear()
    assert len(cache) == 0 and (cache.hits, cache.misses) == (0, 0)


def test_columns_come_out_and_go_back_side_by_side() -> None:
    state = State(*(np.arange(6.0).reshape(2, 3) + 10 * i for i in range(7)))
    parts = [column(state, j) for j in (2, 0, 2)]
    again = stacked(parts)
    for a, b in zip(again, state):
        assert np.array_equal(a, b[:, [2, 0, 2]])
    parts[0].u_b[0, 0] = -1.0  # copies: the state it came from is untouched
    assert state.u_b[0, 2] == 2.0
