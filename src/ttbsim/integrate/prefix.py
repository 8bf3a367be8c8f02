"""Shared first steps: what the jobs of a sweep integrate alike before their earthquakes begin.

A sweep's jobs at one speed differ in the record, its amplitude and the irregularity's seed. Until
the ground first moves (the earthquake starts when the train is on the bridge: 4.7 s of a 45-s
run at 300 km/h), a job's run depends only on its seed, so the jobs of one seed integrate those
steps identically — in every batch that holds one of them. The pipeline integrates them once
per seed and process, keeps the result here (a :class:`Prefix`: the state, what the recorder holds,
the Newton counts), and starts every batch column of that seed from it.

Why the results do not move, to the bit: the compiled loop and the reference take their state
from the arrays they are given and form everything else from it at the start of each chunk (the
compiled loop's p and q with the very expressions of its Newmark update); a column's arithmetic
does not depend on the other columns of its batch (tests/integration/test_kernel.py); the shared
steps end on a whole number of chunks, so the run that goes on from them has the chunks of the run
from the start, and the recorder, resumed from the columns' records (ttbsim.integrate.recorder.Recorded),
adds the same chunks to the same sums. tests/integration/test_prefix.py holds a batch that shares
its first steps, and one that takes them from the cache, to the runs that do not share, bitwise.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np

from ttbsim.integrate import driver
from ttbsim.integrate.recorder import Recorded
from ttbsim.integrate.state import State


@dataclass(frozen=True)
class Prefix:
    """One batch column after its first ``steps`` steps: its state (one column, the natural DOF
    order), what its recorder holds, and its contact Newton's counts (total, the most in a step)."""

    steps: int
    state: State
    recorded: Recorded
    iterations: int
    most: int

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.state) + self.recorded.nbytes


def shared_steps(ground_m_s2: np.ndarray) -> int:
    """The steps every column of a batch integrates before any column's ground accelerates (the
    ground (n_steps + 1, B) zero on rows 0 .. k), down to a whole number of the driver's chunks; 0 when
    that is not one chunk, or when no column has an earthquake (nothing that a seed's other jobs share
    ends there)."""
    moving = np.flatnonzero(np.any(ground_m_s2 != 0.0, axis=1))
    if len(moving) == 0:
        return 0
    chunk = driver.CHUNK_STEPS
    return int((moving[0] - 1) // chunk * chunk) if moving[0] > 0 else 0


def column(state: State, j: int) -> State:
    """Column ``j`` of a state, as a state of one column (copies)."""
    return State(*(np.ascontiguousarray(a[:, j:j + 1]) for a in state))


def stacked(states: Sequence[State]) -> State:
    """States of one column each, side by side as the columns of one batch."""
    return State(*(np.concatenate(arrays, axis=1) for arrays in zip(*states)))


class PrefixCache:
    """Prefixes by key, the least recently used dropped beyond ``max_bytes``. A process's own: a
    sweep's worker keeps its prefixes for the batches it runs next (threads share it under a lock)."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._items: OrderedDict[Hashable, Prefix] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: Hashable) -> Prefix | None:
        with self._lock:
            item = self._items.get(key)
            if item is None:
                self.misses += 1
                return None
            self.hits += 1
            self._items.move_to_end(key)
            return item

    def put(self, key: Hashable, prefix: Prefix) -> None:
        with self._lock:
            self._items[key] = prefix
            self._items.move_to_end(key)
            while len(self._items) > 1 and sum(p.nbytes for p in self._items.values()) > self.max_bytes:
                self._items.popitem(last=False)

    @property
    def nbytes(self) -> int:
        with self._lock:
            return sum(p.nbytes for p in self._items.values())

    def __len__(self) -> int:
        return len(self._items)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self.hits = self.misses = 0


#: The process's prefixes (a sweep of 10 seeds holds 10 of about 5 MB each at 5e-4 s and 45 s).
PREFIXES = PrefixCache(256 * 2**20)
