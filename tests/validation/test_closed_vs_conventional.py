"""Closed loop against a conventional bridge on the first passage (docs/explanation/model.md §3.2).

Two ICE3 motor cars (wheelset span 44.15 m) at 300 km/h, 10 m of rigid approach, no irregularity
(so the approach start is an exact static equilibrium), 6 spans in both models: the ring is
6 x 32.64 = 195.84 m, longer than the train plus span 1's decay. Timeline (front wheelset):
enters span 1 at 0.12 s; the last wheelset enters at 0.65 s and leaves span 1 at 1.04 s; span 1
then rings down (5.5 Hz, 5 % damping) until the front reaches span 6 at 2.08 s, which on the
ring is span 1's neighbour through the pseudo-element. The runs stop at 2.0 s, so until then
the two models differ only at the bridge start: the ring's rail continues into span 6 and
has no ground spring, the conventional rail ends on the abutment spring.

dt = 2e-4 s: the stiffest mode that matters, the wheelset on its contact spring (179 Hz), gets
28 steps per period (ttbsim warns below 10); a run at 1e-4 s changes span 1's midspan history
by 2.4e-7 m (0.02 % of its peak) and the entry force peak by 0.02 %.
(The far abutment of the conventional model is irrelevant here: 6 and 8 spans give span 1
histories equal to 1e-13 m.)
"""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.pipeline import run
from ttbsim.scenario.load import scenario_from_dict

SPEED = 300.0 / 3.6  # m/s
APPROACH = 10.0  # m
#: car 1's first axle to car 2's last: one car length (centre to centre) + 2 (lc + lt) = 44.15 m
WHEEL_SPAN = 24.275 + 2 * (8.6875 + 1.25)
SPAN_PITCH = 51 * 0.64  # m
DURATION = 2.0  # s, before the front reaches span 6 (see the module docstring)


def scenario(model: str):
    return scenario_from_dict({
        "simulation": {"duration_s": DURATION, "time_step_s": 2e-4, "output_every": 1,
                       "discard_initial_s": 0.0, "settle_after_entry_s": 0.0},
        "train": {"cars": ["ICE3-motor", "ICE3-motor"], "approach_length_m": APPROACH},
        "bridge": {"model": model, "n_spans": 6},
        "irregularity": {"spectrum": "none"},
    })


@pytest.fixture(scope="module")
def runs():
    return {model: run(scenario(model)) for model in ("closed-loop", "conventional")}


def test_timeline_assumptions(runs):
    ring = runs["closed-loop"]
    assert ring.dofs == 6 * 306 + 20
    assert WHEEL_SPAN == pytest.approx(44.15)
    t_front_at_span6 = (APPROACH + 5 * SPAN_PITCH) / SPEED
    t_last_leaves_span1 = (APPROACH + WHEEL_SPAN + 50 * 0.64) / SPEED
    assert t_last_leaves_span1 < 1.1 < DURATION < t_front_at_span6
    np.testing.assert_array_equal(ring.time_s, runs["conventional"].time_s)


def test_first_span_midspan_response_agrees(runs):
    a = runs["closed-loop"].histories["bridge/midspan_displacement"][:, 0]
    b = runs["conventional"].histories["bridge/midspan_displacement"][:, 0]
    peak = np.abs(b).max()
    assert 0.8e-3 < peak < 1.2e-3  # a 2-car train on a 32 m span: about 1 mm
    # peaks: docs/explanation/model.md §3.2 expects a first-passage bias of a few tenths of a per cent
    assert np.abs(a).max() == pytest.approx(peak, rel=5e-3)
    # the whole history, through the passage and the free decay after it: 2.5 % of the peak.
    # The difference (measured 1.8 %) is the entry impact: on the ring's free first node the
    # front wheelset unloads to 0 and hits 256 kN, on the abutment-held rail end it stays within
    # 96-205 kN, and that blow sets span 1 ringing with a slightly different phase and amplitude.
    np.testing.assert_allclose(a, b, rtol=0, atol=0.025 * peak)
    # after the train has left span 1 (t > 1.1 s) only the free decay of span 1 remains; it
    # carries the same small entry-made difference, 2.8e-6 m: 0.4 % of the peak
    late = runs["conventional"].time_s > 1.1
    np.testing.assert_allclose(a[late], b[late], rtol=0, atol=0.005 * peak)


def test_first_wheelset_force_agrees_once_every_wheelset_has_entered(runs):
    t = runs["conventional"].time_s
    fa = runs["closed-loop"].histories["train/wheel_rail_force"][:, 0]
    fb = runs["conventional"].histories["train/wheel_rail_force"][:, 0]
    p0 = (48_000 / 4 + 3_200 / 2 + 2_400) * 9.81  # static axle load of the motor car
    before = t < APPROACH / SPEED - 1e-3
    # on the rigid approach, in exact static equilibrium, both stand at the static load
    np.testing.assert_allclose(fa[before], p0, rtol=1e-9)
    np.testing.assert_allclose(fb[before], p0, rtol=1e-9)
    # the last wheelset enters at 0.65 s and shakes the car; 0.1 s later the entry is over and
    # the first wheelset's force agrees to 0.5 % of the static load (measured 0.14 %)
    settled = t > (APPROACH + WHEEL_SPAN) / SPEED + 0.1
    np.testing.assert_allclose(fa[settled], fb[settled], rtol=0, atol=0.005 * p0)
    # and it is the static load plus the bridge's dynamic part, not something else
    np.testing.assert_allclose(fb[settled], p0, rtol=0.05)


def test_entry_impact_on_the_ring_free_first_node(runs):
    """docs/explanation/model.md §8: on the ring's free first node the ICE-3 at 300 km/h sees 0-256 kN at entry
    (an independent model; the paper's 'mutation value (250 kN)'). 2 %: the other model ran at
    dt = 1e-4 s with its own solver; a 1e-4 s run of this one moves the peak by 0.02 %."""
    t = runs["closed-loop"].time_s
    entry = (t > APPROACH / SPEED) & (t < APPROACH / SPEED + 0.05)
    f_ring = runs["closed-loop"].histories["train/wheel_rail_force"][entry, 0]
    f_conv = runs["conventional"].histories["train/wheel_rail_force"][entry, 0]
    assert f_ring.max() == pytest.approx(256e3, rel=0.02)
    assert f_ring.min() == 0.0  # momentary lift-off
    # the abutment spring holds the conventional rail end: a milder entry
    assert f_conv.min() > 0.5 * 156.96e3 and f_conv.max() < f_ring.max()
