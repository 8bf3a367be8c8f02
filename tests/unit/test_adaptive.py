"""The adaptive engine's bookkeeping (ttbsim.integrate.adaptive), on a toy engine: which windows it
refines, that the state runs on through both steps, what a discarded attempt leaves behind, and how
a failure at the fine step is reported (unit tier: no model)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ttbsim.errors import SimulationError
from ttbsim.integrate.adaptive import WINDOW_STEPS, AdaptiveEngine, Refinement
from ttbsim.integrate.engine import Chunk, Engine
from ttbsim.integrate.state import State

P0 = 100e3  # N, the toy's static axle load
R = 5


class Toy(Engine):
    """One axle whose force is P0, and 0.05 P0 within 0.02 s of the times ``dips``, stepped at ``dt``:
    its state holds the time it has integrated (u_b) and the steps taken (u_v); a step counts one
    Newton iteration; it fails at the steps in ``fail_at``."""

    name = "toy"

    def __init__(self, dt: float, n_steps: int, dips: list[float], fail_at: set[int] = frozenset()) -> None:
        ground = np.zeros((n_steps + 1, 1))
        super().__init__(SimpleNamespace(c=SimpleNamespace(dt=dt)), ground, None)
        self.dt, self.dips, self.fail_at = dt, dips, set(fail_at)
        z = np.zeros((1, 1))
        self.state = State(z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy())

    def force(self, t: np.ndarray) -> np.ndarray:
        dips = np.asarray(self.dips + [np.inf])
        near = np.min(np.abs(t[:, None] - dips[None, :]), axis=1) < 0.02
        return np.where(near, 0.05 * P0, P0)

    def current_state(self) -> State:
        return State(*(a.copy() for a in self.state))

    def load_state(self, state: State) -> None:
        self.state = State(*(np.array(a, copy=True) for a in state))

    def _advance(self, n0: int, k: int) -> Chunk:
        rows = []
        for n in range(n0, n0 + k):
            if n + 1 in self.fail_at:
                return Chunk(np.array(rows).reshape(-1, 1, 1), SimulationError("toy failed", n + 1, (0,)))
            self.state.u_b[0, 0] += self.dt
            self.state.u_v[0, 0] += 1.0
            self.iterations += 1
            rows.append(self.force(np.array([(n + 1) * self.dt]))[0])
        return Chunk(np.array(rows).reshape(k, 1, 1))


def engines(n_steps: int, dips: list[float], fine_fails: set[int] = frozenset(),
            coarse_fails: set[int] = frozenset()) -> AdaptiveEngine:
    dt = 5e-4
    coarse = Toy(dt, n_steps, dips, coarse_fails)
    fine = Toy(dt / R, n_steps * R, dips, fine_fails)
    return AdaptiveEngine(coarse, fine, R, Refinement(0.25, np.array([P0]), slice(0, 1)))


def test_only_the_windows_near_a_dip_are_integrated_at_the_fine_step() -> None:
    """Dips at 0.1 s (window 1: steps 129-256 cover 0.0645-0.128 s) and 0.5 s (with its 0.02-s reach,
    windows 7 and 8, the last of 64 steps): those are refined; the time integrated and the steps
    taken are the run's."""
    n = 8 * WINDOW_STEPS + 64
    eng = engines(n, [0.1, 0.5])
    chunks = [eng.advance(n0, min(1024, n - n0)) for n0 in range(0, n, 1024)]
    segments = [s for c in chunks for s in c.segments]
    assert [s.first_step for s in segments] == [1 + WINDOW_STEPS * i for i in range(len(segments))]
    refined = [s.first_step // WINDOW_STEPS for s in segments if s.refine == R]
    windows_with_dip = sorted({int(((t + d) / 5e-4 - 1) // WINDOW_STEPS) for t in (0.1, 0.5) for d in (-0.02, 0.02)})
    assert refined == windows_with_dip == [1, 7, 8]
    assert sum(s.steps for s in segments) == n
    state = eng.current_state()
    assert state.u_b[0, 0] == pytest.approx(n * 5e-4, rel=1e-12)  # the time, through both steps
    fine_rows = sum(len(s.values) for s in segments if s.refine == R)
    assert state.u_v[0, 0] == (n - fine_rows // R) + fine_rows  # coarse steps kept + fine steps
    assert eng.refined_steps == fine_rows // R == 2 * WINDOW_STEPS + 64
    assert eng.rejected_steps == 2 * WINDOW_STEPS + 64
    assert eng.iterations[0] == state.u_v[0, 0]  # the discarded attempts' iterations are not counted


def test_a_failed_attempt_is_integrated_again_at_the_fine_step() -> None:
    eng = engines(2 * WINDOW_STEPS, [], coarse_fails={WINDOW_STEPS + 7})
    chunk = eng.advance(0, 2 * WINDOW_STEPS)
    assert chunk.failure is None
    assert [s.refine for s in chunk.segments] == [1, R]


def test_a_failure_at_the_fine_step_names_the_step_it_falls_in_and_keeps_the_whole_steps_before() -> None:
    """Fine step 5 (WINDOW_STEPS + 3) + 2 falls in step WINDOW_STEPS + 4: the steps before it are kept
    (their fine rows, whole steps only), and the failure says which fine step it was at."""
    fine_step = R * (WINDOW_STEPS + 3) + 2
    eng = engines(2 * WINDOW_STEPS, [0.07], fine_fails={fine_step})
    chunk = eng.advance(0, 2 * WINDOW_STEPS)
    assert chunk.failure is not None and chunk.failure.step == WINDOW_STEPS + 4
    assert "fine step 0.0001 s" in str(chunk.failure)
    last = chunk.segments[-1]
    assert last.refine == R and last.first_step == WINDOW_STEPS + 1 and last.steps == 3
    assert len(last.values) == 3 * R and len(last.ground) == 3 * R
    with pytest.raises(RuntimeError, match="cannot go on"):
        eng.advance(2 * WINDOW_STEPS, 1)
