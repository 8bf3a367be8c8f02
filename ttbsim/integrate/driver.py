"""The time loop: steps the coupled system and hands each state to the recorder."""

from __future__ import annotations

from collections.abc import Callable


from ttbsim.integrate.recorder import Recorder
from ttbsim.integrate.stepper import CoupledStepper, State


def simulate(stepper: CoupledStepper, recorder: Recorder, n_steps: int,
             progress: Callable[[int, int], None] | None = None, progress_every: int = 2000) -> State:
    """Integrate ``n_steps`` from the static state; returns the final state.

    ``progress(done, total)`` is called every ``progress_every`` steps (the CLI draws a bar).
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

    state = stepper.static_state()
    keep(0, state)
    for n in range(n_steps):
        state = stepper.step(state, n)
        keep(n + 1, state)
        if progress is not None and (n + 1) % progress_every == 0:
            progress(n + 1, n_steps)
    if progress is not None:
        progress(n_steps, n_steps)
    return state
