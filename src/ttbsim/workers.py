"""Worker processes that die with the process that started them (loky's workers of a sweep, a time-step
proof or a span calibration).

The rule, for every pool ttbsim starts: a worker lives while its parent does and while it has work.

- loky keeps its workers for reuse and by default gives an idle one 300 s before it exits, whether
  its parent lives or not; ttbsim's pools give it :data:`IDLE_WORKER_TIMEOUT_S`, long enough that a
  sweep keeps its workers from its time-step proof to its last round (their compiled loop, records,
  profiles and shared first steps loaded once), short enough that a notebook's idle pool goes.
- A worker in the middle of a 45-s job does not notice that its sweep was killed. :func:`die_with`,
  called at the start of the work a worker is handed, starts a daemon thread that ends the worker
  within a second of its parent's death (SIGKILL, SIGTERM, a crash), so that a resumed sweep does not
  share the cores with work nobody will read.
"""

from __future__ import annotations

import os
import threading
import time

#: Seconds an idle worker of ttbsim's pools waits for more work before it exits (loky's default: 300).
#: A sweep's worker waits for the other at the end of each round and of each phase of the proof: up to
#: a long batch, about a minute on the far-field sweep. A new worker costs several seconds of its first
#: batch (an interpreter, the cached loop, the records, its seeds' profiles and shared first steps: 6-12 s
#: on the far-field sweep when this was 10 s and seven workers served one sweep; docs/explanation/durations.md).
#: A worker whose sweep died exits within a second regardless (:func:`die_with`).
IDLE_WORKER_TIMEOUT_S = 120

_WATCHING: list[int] = []  # the sweep process this worker process watches (at most one)


def die_with(parent_pid: int) -> None:
    """In a loky worker: exit as soon as the sweep that started it is gone (SIGKILL, SIGTERM, a crash),
    instead of finishing a job nobody will read and competing with a resumed sweep. The worker is the
    sweep's child; when the sweep dies the worker is re-parented, which a daemon thread sees within a
    second."""
    if _WATCHING or os.getpid() == parent_pid or os.getppid() != parent_pid:
        return  # already watching, in the sweep's own process (-j 1), or not the sweep's child (dask)
    _WATCHING.append(parent_pid)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="ttbsim-die-with-sweep", daemon=True).start()
