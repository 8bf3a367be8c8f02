"""Two time steps in one run: a window of steps integrated again at a finer step where the contact
needs it (``simulation.fine_time_step_s``; docs/explanation/adaptive-step.md).

The step a run needs is set by its hardest moments: a wheel landing on the rail after a lift-off,
on the stiff Hertz contact. Most of a run has none. :class:`AdaptiveEngine` holds two engines
of one model, at the step dt and at the fine step dt / r, and advances a window of
:data:`WINDOW_STEPS` steps at a time:

1. it keeps the state at the window's start and integrates the window at dt;
2. where that attempt came near an event (:class:`Refinement`: an axle force below the margin's
   fraction of its static load, or a failed step), it
   integrates the same window again from the kept state at dt / r, r steps a step, and goes on from
   the fine run's state.

Newmark's average-acceleration rule is a one-step method whose state (u, v, a) does not depend on
the step, so a change of step between windows needs no start-up; the fine engine's matrices are its
own (the effective stiffness, the train's condensation, the rail's compliance at dt / r). A window
is refined for every column of a batch at once (one factorisation serves the batch).

A refined window hands the recorder r rows a step (:class:`~ttbsim.integrate.engine.Segment`); the
recorder takes its peaks and lift-offs over every fine step, keeps the row at each step's time in
the histories and the mean of each step's r rows in the evaluated blocks (ttbsim.integrate.recorder).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ttbsim.errors import SimulationError
from ttbsim.integrate.engine import Chunk, Engine, Segment
from ttbsim.integrate.state import State
from ttbsim.integrate.system import CoupledSystem, PickTable

#: Steps a window: an eighth of a chunk (ttbsim.integrate.system.CHUNK_STEPS), 64 ms at 5e-4 s. A
#: shorter window refines less of a run around each event but checks (and calls the kernel) more often.
WINDOW_STEPS = 128


@dataclass(frozen=True)
class Refinement:
    """When a window's attempt at the coarse step is integrated again at the fine one: where an axle
    force falls below ``margin`` times its static load P0 (a load reduction ratio above 1 - margin:
    the wheels near lift-off or off the rail).

    The contact alone decides. A wheel landing on the rail meets the stiff Hertz contact (its
    wheelset-on-contact mode is hundreds of hertz), which the coarse step does not resolve; a bump
    stop's law is smooth and soft beside it (ttbsim.model.stops), and the runs that the stops'
    strokes refined as well moved no indicator by more than those refined by the contact alone
    (docs/explanation/adaptive-step.md).
    """

    margin: float
    static_axle_load_n: np.ndarray        # (n_w,)
    force: slice                          # the picks of the axle forces

    def needed(self, values: np.ndarray) -> bool:
        """Whether the picks of an attempt (k, B, n_picks) came near an event in any column."""
        return bool(np.any(values[:, :, self.force] < self.margin * self.static_axle_load_n))


def refinement(system: CoupledSystem, table: PickTable, margin: float) -> Refinement:
    """The :class:`Refinement` of a sprung system's picks (``table``: its axle forces)."""
    return Refinement(margin, np.asarray(system.train.static_axle_load_n, dtype=float),
                      table.slices["train/wheel_rail_force"])


class AdaptiveEngine(Engine):
    """The step dt where it suffices, dt / r where :class:`Refinement` says a window needs it.

    ``coarse`` and ``fine`` are engines of the same model at dt and dt / r (ground accelerations at
    their own steps, the same picks), from the same state. ``refined_steps`` counts the steps (at dt)
    integrated at the fine step, ``rejected_steps`` the attempts at dt they replaced: a refined window
    costs its r fine steps a step plus its attempt.
    """

    def __init__(self, coarse: Engine, fine: Engine, factor: int, refinement: Refinement) -> None:
        super().__init__(coarse.system, coarse.ground, coarse.table)
        if fine.batch_size != coarse.batch_size or len(fine.ground) != factor * (len(coarse.ground) - 1) + 1:
            raise ValueError("AdaptiveEngine: the fine engine's ground must be the coarse one's at dt / factor")
        self.coarse, self.fine, self.factor, self.refinement = coarse, fine, factor, refinement
        self.name = coarse.name
        self.refined_steps = 0
        self.rejected_steps = 0

    @property
    def half_bandwidth(self) -> int:
        return self.coarse.half_bandwidth

    @property
    def first_in_process(self) -> bool:
        return self.coarse.first_in_process

    def warm_up(self) -> float:
        return self.coarse.warm_up() + self.fine.warm_up()

    def current_state(self) -> State:
        return self.coarse.current_state()

    def _advance(self, n0: int, k: int) -> Chunk:
        segments: list[Segment] = []
        r = self.factor
        for s in range(n0, n0 + k, WINDOW_STEPS):
            w = min(WINDOW_STEPS, n0 + k - s)
            start = _copy(self.coarse.current_state())
            counts = self.coarse.iterations.copy(), self.coarse.most.copy()
            attempt = self.coarse.advance(s, w)
            if attempt.failure is None and not self.refinement.needed(attempt.values):
                segments.append(Segment(s + 1, attempt.values, self.coarse.ground[s + 1:s + 1 + w]))
                continue
            self.coarse.failure = None  # the attempt is discarded: the window is integrated at dt / r
            self.coarse.iterations[:], self.coarse.most[:] = counts
            self.rejected_steps += len(attempt.values) + (attempt.failure is not None)
            self.fine.load_state(start)
            self.fine.iterations[:], self.fine.most[:] = 0, 0
            chunk = self.fine.advance(s * r, w * r)
            self.coarse.iterations += self.fine.iterations
            self.coarse.most[:] = np.maximum(self.coarse.most, self.fine.most)
            self.fine.failure = None
            whole = len(chunk.values) // r  # the steps at dt the fine run completed
            self.refined_steps += whole
            segments.append(Segment(s + 1, chunk.values[:whole * r], self.fine.ground[s * r + 1:(s + whole) * r + 1],
                                    r))
            if chunk.failure is not None:
                failure = chunk.failure
                self.iterations[:], self.most[:] = self.coarse.iterations, self.coarse.most
                return Chunk(np.empty((0,)), SimulationError(f"{failure} (at the fine step "
                                                             f"{self.fine.system.c.dt:g} s)", s + whole + 1,
                                                             failure.columns), tuple(segments))
            self.coarse.load_state(self.fine.current_state())
        self.iterations[:], self.most[:] = self.coarse.iterations, self.coarse.most
        return Chunk(np.empty((0,)), None, tuple(segments))


def _copy(state: State) -> State:
    return State(*(np.array(a, copy=True) for a in state))
