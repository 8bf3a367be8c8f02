"""The contract of a time-integration engine (as scipy's ``OdeSolver``: a small base class, the public
method owning the status, one private method per implementation).

1. An engine is built from a :class:`~ttbsim.integrate.system.CoupledSystem`, the ground
   acceleration of every batch column at every step (n_steps + 1, B) and the channels to record
   (a :class:`~ttbsim.integrate.system.PickTable`); it starts from the system's static state, or
   from a given state (tests compare the engines one step from the same state).
2. :meth:`Engine.advance` integrates the steps n0 + 1 .. n0 + k and returns a :class:`Chunk`: the
   recorded columns of every step it completed and, if it stopped, the failure (a
   SimulationError naming the step, the time and the batch columns). After a failure it refuses
   to go on.
3. ``iterations`` and ``most`` count the contact Newton's iterations of each batch column (total,
   and the most in one step): a column's own, whatever the batch.

The engine knows nothing of HDF5, peaks or windows: ttbsim.integrate.driver hands its chunks to a
recorder. Implementations: ttbsim.integrate.reference (numpy, one step at a time, the reference)
and ttbsim.integrate.compiled (numba, a chunk per call, what runs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ttbsim.errors import SimulationError
from ttbsim.integrate.state import State
from ttbsim.integrate.system import CoupledSystem, PickTable


@dataclass(frozen=True)
class Segment:
    """Recorded columns of consecutive steps from ``first_step``: (k * refine, B, n_picks), ``refine``
    rows a step (the fine steps of ttbsim.integrate.adaptive, the last of each at the step's time),
    with the ground accelerations of those rows (k * refine, B)."""

    first_step: int
    values: np.ndarray
    ground: np.ndarray
    refine: int = 1

    @property
    def steps(self) -> int:
        return len(self.values) // self.refine


@dataclass(frozen=True)
class Chunk:
    """Recorded columns of the steps n0 + 1 .. n0 + len(values): (k, B, n_picks); ``failure`` if the
    engine stopped at step n0 + len(values) + 1. An engine that integrates parts of a chunk at a finer
    step gives them as ``segments`` instead, consecutive from step n0 + 1 (``values`` then empty)."""

    values: np.ndarray
    failure: SimulationError | None = None
    segments: tuple[Segment, ...] | None = None

    def pieces(self, n0: int, ground: np.ndarray) -> tuple[Segment, ...]:
        """The chunk's segments (one at the engine's step if it has none; ``ground`` the engine's)."""
        if self.segments is not None:
            return self.segments
        return (Segment(n0 + 1, self.values, ground[n0 + 1:n0 + 1 + len(self.values)]),)


class Engine:
    name = "engine"

    def __init__(self, system: CoupledSystem, ground_m_s2: np.ndarray, table: PickTable) -> None:
        ground = np.asarray(ground_m_s2, dtype=float)
        self.system = system
        self.ground = ground[:, None] if ground.ndim == 1 else ground  # (n_steps + 1, B)
        self.table = table
        nb = self.ground.shape[1]
        self.iterations = np.zeros(nb, dtype=np.int64)
        self.most = np.zeros(nb, dtype=np.int64)
        self.failure: SimulationError | None = None

    @property
    def batch_size(self) -> int:
        return self.ground.shape[1]

    def initial_values(self) -> np.ndarray:
        """The recorded columns of the state the engine starts from, step 0, (B, n_picks)."""
        return self.system.record(self.table, self.current_state(), self.ground[0])

    @property
    def half_bandwidth(self) -> int:
        """The half-bandwidth of the track–bridge factor the engine solves with (LAPACK's, after RCM)."""
        return self.system.solver_b.bandwidth

    @property
    def first_in_process(self) -> bool:
        """True if :meth:`warm_up` will compile, or load from a cache, code this process has not yet."""
        return False

    def warm_up(self) -> float:
        """Make the engine ready to step (the compiled one compiles); returns the seconds it took."""
        return 0.0

    def advance(self, n0: int, k: int) -> Chunk:
        """Integrate the steps n0 + 1 .. n0 + k (see the module docstring)."""
        if self.failure is not None:
            raise RuntimeError(f"the {self.name} engine stopped at step {self.failure.step}; it cannot go on")
        chunk = self._advance(n0, k)
        self.failure = chunk.failure
        return chunk

    def _advance(self, n0: int, k: int) -> Chunk:  # pragma: no cover - implemented by the engines
        raise NotImplementedError

    def current_state(self) -> State:  # pragma: no cover - implemented by the engines
        """The state after the last completed step, in the natural DOF order."""
        raise NotImplementedError

    def load_state(self, state: State) -> None:  # pragma: no cover - implemented by the engines
        """Go on from ``state`` (natural DOF order, as :meth:`current_state` gives it)."""
        raise NotImplementedError
