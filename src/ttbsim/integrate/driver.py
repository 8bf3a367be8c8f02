"""The time loop: an engine advanced a chunk at a time, its chunks handed to a recorder.

The driver owns neither the equations (the engines) nor the outputs (the recorder); it feeds one to
the other, reports progress, and stops at the first failure, which it returns rather than raises:
the recorder then holds every step before it.
"""

from __future__ import annotations

from collections.abc import Callable

from ttbsim.errors import SimulationError
from ttbsim.integrate.engine import Engine
from ttbsim.integrate.recorder import Recorder
from ttbsim.integrate.system import CHUNK_STEPS


def simulate(engine: Engine, recorder: Recorder, n_steps: int,
             progress: Callable[[int, int], None] | None = None, progress_every: int = 2000,
             first_step: int = 0, last_step: int | None = None,
             until: Callable[[int], bool] | None = None) -> SimulationError | None:
    """Integrate the steps first_step + 1 .. last_step (default: 1 .. n_steps, from the static state);
    returns None, or the failure that stopped it. A run that goes on from a step (``first_step``,
    the engine and recorder holding that step) must start at a whole number of chunks, so that its
    chunks are those of the run from the start.

    ``until(step)``, asked after each chunk is recorded with the chunk's last step, ends the run there
    when it says True (the recorder then holds the steps up to it, as a run that ended there would:
    its chunks are the same).

    ``progress(done, total)`` is called about every ``progress_every`` steps (the CLI draws a bar).
    """
    last = n_steps if last_step is None else last_step
    if first_step % CHUNK_STEPS:
        raise ValueError(f"simulate: first_step {first_step} is not a multiple of CHUNK_STEPS ({CHUNK_STEPS})")
    if first_step == 0:
        recorder.add(0, engine.initial_values()[None], engine.ground[:1])
    for n0 in range(first_step, last, CHUNK_STEPS):
        k = min(CHUNK_STEPS, last - n0)
        chunk = engine.advance(n0, k)
        for piece in chunk.pieces(n0, engine.ground):
            recorder.add(piece.first_step, piece.values, piece.ground, piece.refine)
        if chunk.failure is not None:
            return chunk.failure
        if until is not None and n0 + k < last and until(n0 + k):
            if progress is not None:
                progress(n_steps, n_steps)
            return None
        if progress is not None and (n0 + k) // progress_every > n0 // progress_every:
            progress(n0 + k, n_steps)
    if progress is not None and last == n_steps:
        progress(n_steps, n_steps)
    return None
