"""Wheel lift-off events and time (ttbsim.indicators.peaks.lift_off_chunk, the recorder's peaks)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.channels import CHANNELS, PEAKS, Context
from ttbsim.integrate.recorder import Recorder
from ttbsim.integrate.system import PickTable

DT = 1e-4


def force_with_events(n: int, events: list[tuple[int, int]], width: int = 2) -> np.ndarray:
    """(n, 1, width) axle forces of 150 kN, zero on [start, stop) of each event in column 0; column 1
    stays loaded."""
    force = np.full((n, 1, width), 150e3)
    for start, stop in events:
        force[start:stop, 0, 0] = 0.0
    return force


def record(force: np.ndarray, cuts: list[int], window: tuple[int, int]) -> dict[str, np.ndarray]:
    """The recorder's lift-off peaks of a force history handed over in chunks cut at ``cuts``."""
    n, _, width = force.shape
    table = PickTable(("train/wheel_rail_force",), {"train/wheel_rail_force": slice(0, width)},
                      np.zeros(width, dtype=np.int64), np.arange(width), np.zeros(width, dtype=bool))
    channels = tuple(c for c in CHANNELS if c.name in ("train/wheel_rail_force", "train/load_reduction_ratio"))
    peaks = tuple(p for p in PEAKS if p.reduction in ("lift_off_count", "lift_off_time"))
    rec = Recorder(channels, peaks, table, Context(np.full(width, 150e3)), n - 1, 10, window,
                   (window[0] * DT, window[1] * DT), DT)
    edges = [0, *cuts, n]
    for a, b in zip(edges[:-1], edges[1:]):
        rec.add(a, force[a:b], np.zeros((b - a, 1)))
    return rec.finish()[0][1]


EVENTS = [(100, 130), (400, 401), (700, 760)]  # 30, 1 and 60 steps off the rail


@pytest.mark.parametrize("cuts", [[], [115], [400, 401], [50, 129, 130, 701], list(range(7, 1000, 7))])
def test_events_and_time_do_not_depend_on_how_the_steps_are_chunked(cuts) -> None:
    peaks = record(force_with_events(1000, EVENTS), cuts, (0, 999))
    assert peaks["wheel_lift_off_count"].tolist() == [3, 0]
    # time off the rail = steps off x dt
    assert peaks["wheel_lift_off_time"] == pytest.approx([(30 + 1 + 60) * DT, 0.0], abs=1e-12)


def test_only_the_window_counts_and_an_event_under_way_at_its_start_counts_once() -> None:
    # the window starts inside the first event (step 110) and ends inside the last (step 729)
    peaks = record(force_with_events(1000, EVENTS), [105, 112, 400], (110, 729))
    assert peaks["wheel_lift_off_count"].tolist() == [3, 0]
    assert peaks["wheel_lift_off_time"][0] == pytest.approx((20 + 1 + 30) * DT, abs=1e-12)


def test_a_tension_counts_as_off_the_rail() -> None:
    # the linearised law without separation gives a negative force where the wheel would lift off
    force = force_with_events(200, [])
    force[50:60, 0, 0] = -5e3
    peaks = record(force, [55], (0, 199))
    assert peaks["wheel_lift_off_count"].tolist() == [1, 0]
    assert peaks["wheel_lift_off_time"][0] == pytest.approx(10 * DT, abs=1e-12)
