"""``converge`` recommends what the closed form says: the period elongation of the average-acceleration
rule on a single-DOF oscillator.

For u'' + w^2 u = 0 the trapezoidal (gamma = 1/2, beta = 1/4) rule turns the period T into
T (w dt / 2) / atan(w dt / 2) = T (1 + (w dt)^2 / 12 + O(dt^4)) (Bathe, Finite Element Procedures,
§9.4.4). The time of the N-th upward zero crossing of u = sin(w t) is then N T (1 + (w dt)^2 / 12):
its change from the finest step is (w dt)^2 / 12 - (w dt_min)^2 / 12, so with tolerance tau the
formula allows dt* = sqrt(12 tau) / w, and ``recommend`` must pick the largest candidate below dt*.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttbsim.convergence.rules import elongation_step_s, recommend
from ttbsim.integrate.newmark import NewmarkCoefficients

OMEGA = 2 * math.pi * 150.0   # rad/s: about the wheelset-on-contact mode of the train (~180 Hz)
N_PERIODS = 20


def crossing_time_s(dt: float) -> float:
    """The N-th upward zero crossing of the Newmark solution of u'' + w^2 u = 0, u(0) = 0, u'(0) = w."""
    c = NewmarkCoefficients(dt, 0.5, 0.25)
    m, k = 1.0, OMEGA**2
    u, v, a = 0.0, OMEGA, 0.0
    k_eff = k + c.a0 * m
    t, crossings = 0.0, 0
    while True:
        u_new = m * (c.a0 * u + c.a2 * v + c.a3 * a) / k_eff
        a_new = c.a0 * (u_new - u) - c.a2 * v - c.a3 * a
        v = v + dt * (0.5 * a + 0.5 * a_new)
        if u < 0.0 <= u_new:
            crossings += 1
            if crossings == N_PERIODS:
                # near a crossing the sine is straight (u'' = -w^2 u = 0): linear interpolation is O(dt^3)
                return t + dt * (-u) / (u_new - u)
        u, a, t = u_new, a_new, t + dt


def interpolation_error(dt: float) -> float:
    """A bound on the relative error of the interpolated crossing time: the sine's chord between two
    steps misplaces its zero by at most (w dt)^3 / (24 w) s (Taylor, the cubic term), over N T."""
    return (OMEGA * dt) ** 3 / (24 * 2 * math.pi * N_PERIODS)


def test_the_newmark_oscillator_elongates_its_period_by_the_closed_form() -> None:
    # the oracle itself: N T (w dt / 2) / atan(w dt / 2), to the interpolation's error (below), which is
    # 2e-6 of N T at 2e-4 s while the elongations checked are 1.9e-4 to 3.0e-3: neither another rule nor
    # an exact integrator could pass
    period = 2 * math.pi / OMEGA
    for dt in (5e-5, 1e-4, 2e-4):
        x = OMEGA * dt / 2
        exact = N_PERIODS * period * x / math.atan(x)
        assert crossing_time_s(dt) == pytest.approx(exact, rel=interpolation_error(dt))
        assert crossing_time_s(dt) / (N_PERIODS * period) - 1 > 50 * interpolation_error(dt)


@pytest.mark.parametrize("tolerance", [0.002, 0.005, 0.02])
def test_converge_recommends_the_largest_step_the_formula_allows(tolerance: float) -> None:
    dt_star = elongation_step_s(OMEGA, tolerance)
    assert (OMEGA * dt_star) ** 2 / 12 == pytest.approx(tolerance)
    # candidates on both sides of dt*, none within 10 % of it (the formula is first order)
    factors = (0.05, 0.3, 0.6, 0.88, 1.15, 1.5, 2.0)
    steps = [f * dt_star for f in factors]
    values = {"crossing_time_s": [crossing_time_s(dt) for dt in steps]}
    assert recommend(steps, values, tolerance) == pytest.approx(0.88 * dt_star)
    # and the changes are the closed form's, from the finest step, to the interpolation's error
    t = np.array(values["crossing_time_s"])
    x = OMEGA * np.array(steps) / 2
    ratio = x / np.arctan(x)
    bound = np.array([interpolation_error(dt) + interpolation_error(steps[0]) for dt in steps])
    assert np.all(np.abs(t / t[0] - ratio / ratio[0]) <= bound)
