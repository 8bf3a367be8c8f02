"""Worker processes that die with the process that started them (loky's workers of a sweep or a proof).

loky keeps its workers for reuse and gives an idle one 300 s before it exits; a worker in the middle
of a 45-s job does not notice that its sweep was killed. :func:`die_with`, called at the start of
the work a worker is handed, starts a daemon thread that ends the worker within a second of its
parent's death (SIGKILL, SIGTERM, a crash), so that a resumed sweep does not share the cores with
work nobody will read.
"""

from __future__ import annotations

import os
import threading
import time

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
