"""Shared fixtures of the integration tests: a small real sweep case."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from ttbsim.excitation.ground_motion import synthetic_record

#: A small base case: 9-span loop, two cars started on the bridge, 1.2 s at 2e-4 s. The earthquake
#: starts at t = 0, so the records' first second drives the response.
BASE = """
[simulation]
duration_s = 1.2
time_step_s = 2.0e-4
output_every = 5
[train]
start = "on-bridge"
cars = ["ICE3-motor", "ICE3-trailer"]
[earthquake]
start_s = 0.0
"""


def write_at2(path: Path, seed: int) -> Path:
    gm = synthetic_record(seed=seed, duration_s=4.0, time_step_s=0.01)
    values = gm.acceleration_m_s2 / 9.81
    values = np.roll(values, -150)  # bring the strong phase to the start of the record
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", f"Synthetic {seed}, 1/1/2000, Station {seed}, UP",
             "ACCELERATION TIME SERIES IN UNITS OF G", f"NPTS= {len(values):6d}, DT=   .0100 SEC,"]
    lines += ["  ".join(f"{v: .7E}" for v in values[i:i + 5]) for i in range(0, len(values), 5)]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_case(folder: Path, base: str = BASE, extra: str = "") -> Path:
    """A sweep file in ``folder``: the base scenario, records A and B (rec/), 0.2-0.6 g, full histories,
    and ``extra`` lines."""
    (folder / "base.toml").write_text(base)
    records = folder / "rec"
    records.mkdir()
    write_at2(records / "A.AT2", 1)
    write_at2(records / "B.AT2", 2)
    sweep = folder / "sweep.toml"
    sweep.write_text('scenario = "base.toml"\nrecords = ["rec"]\namplitudes = "0.2:0.6:0.2"\nhistories = "full"\n'
                     + extra)
    return sweep


def kill_mid_sweep(cmd: list[str], jobs_dir: Path, at_least: int, timeout_s: float = 180.0) -> int:
    """Start the sweep command ``cmd`` in its own session, SIGKILL it and its workers as soon as
    ``at_least`` jobs are written to ``jobs_dir``; returns how many were."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not (jobs_dir.is_dir() and len(list(jobs_dir.glob("*.h5"))) >= at_least):
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and any worker, at an arbitrary moment
    proc.wait()
    return len(list(jobs_dir.glob("*.h5")))


@pytest.fixture()
def case(tmp_path: Path) -> Path:
    return write_case(tmp_path)


