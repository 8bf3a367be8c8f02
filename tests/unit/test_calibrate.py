"""calibrate-spans logic on made-up results: the equivalent-span mapping and the recommendation."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.calibrate.rules import Comparison, decay_bound, equivalent_history, recommend, span_pitch_m
from ttbsim.result import Result, RunInfo
from ttbsim.scenario.load import scenario_from_dict


def _reference(n_spans: int, n_steps: int) -> Result:
    sc = scenario_from_dict({"bridge": {"model": "conventional", "n_spans": n_spans}})
    # span j's midspan "history" is the constant j + 1: the mapping is read off the values
    mid = np.tile(np.arange(1, n_spans + 1, dtype=float), (n_steps, 1))
    return Result(sc, 0, np.arange(n_steps) * 0.01, {"bridge/midspan_displacement": mid}, {}, 0.0, RunInfo(), 0.0,
                  n_steps * 0.01)


def test_loop_span_one_stands_for_spans_1_n_plus_1_2n_plus_1() -> None:
    ref = _reference(30, 5)
    pitch = span_pitch_m(ref.scenario)
    ring = 9 * pitch
    # front wheelset on the approach, on lap 0, just into lap 1, deep in lap 2, start of lap 3
    x_front = np.array([-50.0, 0.5 * ring, ring + 0.1, 2.7 * ring, 3 * ring])
    eq, lap = equivalent_history(ref, 9, x_front)
    assert lap.tolist() == [0, 0, 1, 2, 3]
    assert eq.tolist() == [1.0, 1.0, 10.0, 19.0, 28.0]  # spans 1, 1, 10, 19, 28 (1-based)
    with pytest.raises(ValueError):
        equivalent_history(ref, 9, np.array([4 * ring]))  # span 37 does not exist


def _comparison(n: int, peak: float, force: float = 0.0, short: bool = False) -> Comparison:
    z = np.zeros(1)
    return Comparison(n, 0, 0.0, 0.0, 0.0, peak, 0.0, force, 0.0, [0], z, z, short)


def test_recommendation_is_the_smallest_valid_loop() -> None:
    cs = [_comparison(5, 0.0, short=True), _comparison(7, 0.03), _comparison(9, -0.004),
          _comparison(11, 0.001), _comparison(13, 0.0, force=0.02)]
    assert recommend(cs, 0.01).n_spans == 9  # 5 is shorter than the train, 7 is off by 3 %
    assert recommend(cs, 0.0005) is None
    assert recommend(cs, 0.05).n_spans == 7


def test_decay_bound() -> None:
    sc = scenario_from_dict({})
    b = decay_bound(sc, 194.2, 0.01)
    f1 = sc.damping.frequencies_hz[0]
    expected = (300 / 3.6) * np.log(100) / (0.05 * 2 * np.pi * f1)
    assert b.decay_distance_m == pytest.approx(expected)
    assert b.min_spans_train == 6  # 194.2 m / 32.64 m = 5.95
    assert b.min_spans_decay == int(np.ceil((194.2 + expected) / 32.64))
