"""Newmark's method with a pair other than (1/2, 1/4), through both engines, on a system whose every
translation is one damped oscillator under a harmonic ground acceleration.

The "track–bridge" is built by hand: every vertical translation has mass m, stiffness k and damping
c to the ground; the translations are also tied to their neighbours by springs kappa (a chain, so
the matrix is banded like the real one), which carry no force while all translations move alike —
and under uniform support excitation from rest they do. Rotations have their own mass and spring
and no excitation (iota = 0). So every translation obeys
    u'' + 2 zeta w u' + w^2 u = -A sin(W t),   u(0) = u'(0) = 0,
whose solution is in closed form (below). gamma = 0.6, beta = 0.3025 = (gamma + 1/2)^2 / 4 is the
Newmark pair with numerical damping that is still unconditionally stable.

Three checks, each able to fail:
1. the two engines agree to 1e-9 of the peak (they differ by rounding only);
2. both equal an independent scalar Newmark recurrence written here from Newmark's own update
   equations in acceleration form (not through NewmarkCoefficients) to 1e-9 of the peak: a wrong
   a0..a5, or gamma and beta swapped or ignored, misses it by far more (measured: the engines
   5e-12 and 7e-12 apart; gamma = 1/2, beta = 1/4 instead moves the response by 2.5e-3 of its
   peak, gamma and beta swapped by 7e-3);
3. both approach the exact solution as the method's first-order error allows: with gamma > 1/2
   the method damps numerically, xi_num ~ (gamma - 1/2) w dt / 2 = 6.3e-4 at w dt = 0.0126, so
   its error is O((gamma - 1/2) w dt) of the response: measured 2.5e-3 of the peak, held to 5e-3;
   and it is that error, not a smaller one: the average-acceleration rule, second-order and
   undamped, is 20 times closer (4.8e-5), so an engine that ignored gamma would fail the lower
   bound of 1e-3.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from tests.validation.test_fryba import one_moving_force
from ttbsim.channels import channels_for
from ttbsim.excitation.irregularity import build_profile
from ttbsim.integrate.compiled import CompiledEngine
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.integrate.reference import ReferenceEngine
from ttbsim.integrate.system import CoupledSystem
from ttbsim.model.track_bridge import Layout, TrackBridge
from ttbsim.scenario.load import scenario_from_dict

GAMMA, BETA = 0.6, 0.3025
DT = 1e-3             # s
STEPS = 3000
MASS = 1.0e3          # kg, each translation
OMEGA = 2 * np.pi * 2.0  # rad/s
ZETA = 0.05
STIFF = MASS * OMEGA**2
DAMP = 2 * ZETA * OMEGA * MASS
KAPPA = 0.3 * STIFF   # N/m between neighbouring translations
AMPLITUDE = 1.0       # m/s^2, down-positive ground acceleration
FORCING = 2 * np.pi * 1.3  # rad/s


def oscillators() -> TrackBridge:
    layout = Layout(n_spans=1, elements_per_span=2, element_length_m=0.64, closed=False)
    n = layout.n_dofs
    trans = np.arange(0, n, 2)
    mass = np.where(np.arange(n) % 2 == 0, MASS, 10.0)
    stiff = np.where(np.arange(n) % 2 == 0, STIFF, 10.0 * (2 * np.pi * 5.0) ** 2)
    damp = np.where(np.arange(n) % 2 == 0, DAMP, 0.0)
    chain = sp.lil_array((n, n))
    for a, b in zip(trans[:-1], trans[1:]):
        chain[a, a] += KAPPA
        chain[b, b] += KAPPA
        chain[a, b] -= KAPPA
        chain[b, a] -= KAPPA
    iota = (np.arange(n) % 2 == 0).astype(float)
    return TrackBridge(layout, sp.csr_array(sp.diags_array(mass)), sp.csr_array(sp.diags_array(damp)),
                       sp.csr_array(sp.diags_array(stiff) + chain.tocsr()), iota, 1.0)


def exact(t: np.ndarray) -> np.ndarray:
    """u(t) of u'' + 2 zeta w u' + w^2 u = -A sin(W t) from rest (Clough & Penzien, ch. 3)."""
    w, z, W = OMEGA, ZETA, FORCING
    det = (w**2 - W**2) ** 2 + (2 * z * w * W) ** 2
    x = -AMPLITUDE * (w**2 - W**2) / det  # u_p = x sin(W t) + y cos(W t)
    y = AMPLITUDE * 2 * z * w * W / det
    wd = w * np.sqrt(1 - z**2)
    c1 = -y
    c2 = (z * w * c1 - x * W) / wd
    return x * np.sin(W * t) + y * np.cos(W * t) + np.exp(-z * w * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))


def newmark_recurrence(gamma: float, beta: float) -> np.ndarray:
    """The scalar oscillator stepped by Newmark's equations (Newmark 1959), acceleration form:
    u1 = u + dt v + dt^2 ((1/2 - beta) a + beta a1), v1 = v + dt ((1 - gamma) a + gamma a1),
    m a1 + c v1 + k u1 = -m A sin(W t1)."""
    u, v, a = 0.0, 0.0, 0.0
    out = [u]
    for n in range(STEPS):
        t1 = (n + 1) * DT
        u_pred = u + DT * v + DT**2 * (0.5 - beta) * a
        v_pred = v + DT * (1 - gamma) * a
        a1 = (-MASS * AMPLITUDE * np.sin(FORCING * t1) - DAMP * v_pred - STIFF * u_pred) / (
            MASS + gamma * DT * DAMP + beta * DT**2 * STIFF)
        u, v, a = u_pred + beta * DT**2 * a1, v_pred + gamma * DT * a1, a1
        out.append(u)
    return np.array(out)


def midspan_history(engine_class) -> np.ndarray:
    tb = oscillators()
    sc = scenario_from_dict({"irregularity": {"spectrum": "none"}})
    force = one_moving_force(0.0)
    force = type(force)(**{**force.__dict__, "wheelset_x0_m": np.array([-1.0e4])})  # never on the bridge
    profile = build_profile(sc.irregularity, -1.0e4 - 1.0, 1.0)
    system = CoupledSystem(tb, force, None, profile, 0.0, NewmarkCoefficients(DT, GAMMA, BETA))
    table = system.pick_table(channels_for(False))
    ground = AMPLITUDE * np.sin(FORCING * np.arange(STEPS + 1) * DT)
    engine = engine_class(system, ground, table)
    column = table.slices["bridge/midspan_displacement"].start
    start = engine.initial_values()[0, column]
    chunk = engine.advance(0, STEPS)
    assert chunk.failure is None
    return np.concatenate([[start], chunk.values[:, 0, column]])


@pytest.fixture(scope="module")
def histories() -> dict[str, np.ndarray]:
    return {"reference": midspan_history(ReferenceEngine), "compiled": midspan_history(CompiledEngine)}


def test_both_engines_agree_and_follow_newmarks_recurrence(histories) -> None:
    expected = newmark_recurrence(GAMMA, BETA)
    peak = np.max(np.abs(expected))
    assert np.max(np.abs(histories["compiled"] - histories["reference"])) <= 1e-9 * peak
    for name, u in histories.items():
        assert np.max(np.abs(u - expected)) <= 1e-9 * peak, name
    # the check has teeth: the average-acceleration rule's response is far outside that tolerance
    assert np.max(np.abs(newmark_recurrence(0.5, 0.25) - expected)) > 1e-3 * peak


def test_the_engines_approach_the_exact_damped_response(histories) -> None:
    t = np.arange(STEPS + 1) * DT
    u_exact = exact(t)
    peak = np.max(np.abs(u_exact))
    assert peak == pytest.approx(AMPLITUDE / np.sqrt((OMEGA**2 - FORCING**2) ** 2 + (2 * ZETA * OMEGA * FORCING) ** 2),
                                 rel=0.6)  # the transient adds to the steady amplitude; a sanity bound
    for name, u in histories.items():
        assert 1e-3 * peak < np.max(np.abs(u - u_exact)) <= 5e-3 * peak, name
