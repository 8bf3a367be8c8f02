"""Uniform vertical support excitation in relative coordinates (docs/explanation/model.md §6), on the bridge alone.

A slow ground motion (0.5 Hz against the girder's 5.5 Hz) is quasi-static: the relative
displacement is u(t) = -K^-1 M iota a_g(t) (the bridge "weighs" a_g/g of its own weight more or
less), and the absolute midspan acceleration is a_g(t). The dynamic amplification of the girder
mode at r = f/f1 is 1/(1 - r^2) = 1.008, so 1.5 % tolerances hold; a sign error in the ground
force, a diagonal instead of M·iota, or relative instead of absolute accelerations fail by 100 %.
The record goes through the package's own reader and scaling (an up-positive two-column file).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from tests.conftest import reference_engine
from tests.validation.test_fryba import one_moving_force, single
from ttbsim.excitation.ground_motion import read_record, scaled_acceleration
from ttbsim.excitation.irregularity import build_profile
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.model.track_bridge import build_track_bridge
from ttbsim.scenario.load import scenario_from_dict

F_HZ = 0.5
DT = 1e-3  # s: 2000 steps per period of the input; the bridge responds quasi-statically


def test_slow_ground_motion_is_quasi_static(tmp_path: Path) -> None:
    t_rec = np.arange(0.0, 4.0001, 0.01)
    up = 1.0 - np.cos(2 * np.pi * F_HZ * t_rec)  # starts at rest, up-positive, peak 2 at t = 1 s
    (tmp_path / "slow.txt").write_text("\n".join(f"{t:.3f} {a:.10f}" for t, a in zip(t_rec, up)))
    record = read_record(tmp_path / "slow.txt", fmt="two-column", unit="g")
    sc = scenario_from_dict({"bridge": {"n_spans": 3}, "irregularity": {"spectrum": "none"}})
    tb = build_track_bridge(sc)
    n = int(2.0 / DT)
    times = np.arange(n + 1) * DT
    a_g = scaled_acceleration(record, 0.2, 0.0, times)  # down-positive, peak 0.2 g at t = 1 s
    assert a_g[np.argmin(np.abs(times - 1.0))] == pytest.approx(-0.2 * 9.81, rel=1e-3)  # up is negative
    force = one_moving_force(0.0)  # a weightless "train" far away: the bridge alone
    force = type(force)(**{**force.__dict__, "wheelset_x0_m": np.array([-1.0e4])})
    profile = build_profile(sc.irregularity, -1.0e4 - 1.0, 1.0)
    stepper = reference_engine(tb, force, None, profile, a_g, 0.0, NewmarkCoefficients(DT, 0.5, 0.25))
    mid = tb.midspan_dofs()[1]
    state = stepper.state
    u, acc = [0.0], [single(state.a_b)[mid] + a_g[0]]
    for k in range(n):
        state = stepper.step(state, k)
        u.append(single(state.u_b)[mid])
        acc.append(single(state.a_b)[mid] + a_g[k + 1])
    u, acc = np.array(u), np.array(acc)
    # quasi-static relative displacement per unit (down-positive) ground acceleration
    per_unit = -spla.spsolve(tb.stiffness.tocsc(), tb.mass @ tb.iota)[mid]
    assert per_unit < 0  # the ground accelerating down unloads the bridge: it rises (z down-positive)
    expected = per_unit * a_g
    peak = np.max(np.abs(expected))
    assert np.max(np.abs(u - expected)) < 0.015 * peak
    assert np.max(np.abs(acc - a_g)) < 0.015 * np.max(np.abs(a_g))
