"""The time loop: steps the coupled system and hands the recorded channels to the recorder."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from ttbsim.integrate.compiled import CompiledLoop
from ttbsim.integrate.recorder import Recorder
from ttbsim.integrate.stepper import CHUNK_STEPS, CoupledStepper, State


def simulate(stepper: CoupledStepper, recorder: Recorder, n_steps: int,
             progress: Callable[[int, int], None] | None = None, progress_every: int = 2000,
             engine: Literal["compiled", "reference"] = "compiled") -> State:
    """Integrate ``n_steps`` from the static state; returns the final state.

    ``engine="compiled"`` runs the numba kernel a chunk of steps at a time; ``"reference"`` the
    numpy :meth:`CoupledStepper.step` one step at a time (same equations, results equal to rounding).
    ``progress(done, total)`` is called about every ``progress_every`` steps (the CLI draws a bar).
    A :class:`~ttbsim.errors.SimulationError` from the stepper propagates with the step named.
    """
    train, tb = stepper.train, stepper.tb
    mid = tb.midspan_dofs()
    body = train.carbody_dofs if stepper.sprung else None
    ground = stepper.ground

    def keep(step: int, s: State) -> None:
        a_g = ground[step]  # (B,): relative + ground = absolute
        recorder.record(step, a_g, None if body is None else s.a_v[body] + a_g, s.force_n,
                        s.u_b[mid], s.a_b[mid] + a_g)

    def report(before: int, after: int) -> None:
        if progress is not None and after // progress_every > before // progress_every:
            progress(after, n_steps)

    state = stepper.static_state()
    keep(0, state)
    if engine == "reference":
        for n in range(n_steps):
            state = stepper.step(state, n)
            keep(n + 1, state)
            report(n, n + 1)
    else:
        loop = CompiledLoop(stepper, state)
        for n0 in range(0, n_steps, CHUNK_STEPS):
            k = min(CHUNK_STEPS, n_steps - n0)
            chunk = loop.advance(n0, k)
            recorder.record_chunk(chunk.ground, chunk.carbody, chunk.force, chunk.mid_u, chunk.mid_a)
            report(n0, n0 + k)
        state = loop.current_state()
    if progress is not None:
        progress(n_steps, n_steps)
    return state
