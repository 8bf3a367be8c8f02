"""Shared fixtures of the integration tests: a small real sweep case."""

from __future__ import annotations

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


@pytest.fixture()
def case(tmp_path: Path) -> Path:
    (tmp_path / "base.toml").write_text(BASE)
    records = tmp_path / "rec"
    records.mkdir()
    write_at2(records / "A.AT2", 1)
    write_at2(records / "B.AT2", 2)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scenario = "base.toml"\nrecords = ["rec"]\namplitudes = "0.2:0.6:0.2"\nhistories = "full"\n')
    return sweep


