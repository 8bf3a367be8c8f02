"""Intensity measures (ttbsim.excitation.intensity) against closed forms and scipy.signal.lsim."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from ttbsim.constants import GRAVITY_M_S2
from ttbsim.excitation.ground_motion import GroundMotion, read_record
from ttbsim.excitation.intensity import (
    intensity_measures,
    oscillator_displacement_m,
    spectral_acceleration_m_s2,
)

RECORDS = Path(__file__).resolve().parents[3] / "shared" / "records"


def harmonic_response_m(t: np.ndarray, amplitude: float, forcing_w: float, w: float, zeta: float) -> np.ndarray:
    """u(t) of u'' + 2 zeta w u' + w^2 u = -A sin(W t) from rest: steady state plus the free vibration
    that makes u(0) = u'(0) = 0 (the textbook closed form)."""
    det = (w * w - forcing_w ** 2) ** 2 + (2 * zeta * w * forcing_w) ** 2
    # particular solution u_p = P sin(W t) + Q cos(W t)
    p = -amplitude * (w * w - forcing_w ** 2) / det
    q = amplitude * 2 * zeta * w * forcing_w / det
    wd = w * math.sqrt(1 - zeta * zeta)
    c1 = -q                                  # u(0) = 0
    c2 = (zeta * w * c1 - p * forcing_w) / wd  # u'(0) = 0
    return (p * np.sin(forcing_w * t) + q * np.cos(forcing_w * t)
            + np.exp(-zeta * w * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t)))


@pytest.mark.parametrize("period_s, forcing_hz", [(1.19, 0.7), (0.2, 4.0), (2.0, 0.5)])
def test_sa_matches_the_closed_form_under_a_harmonic_base_acceleration(period_s: float, forcing_hz: float) -> None:
    # 20 s of A sin(W t) sampled at 0.002 s: the oscillator sees the linear interpolant of the sine,
    # whose error is of order (W dt)^2 / 12 of A (2e-4 at 4 Hz), so the responses agree within 1e-3;
    # at 0.005 s (1.3e-3 at 4 Hz) they do not, which this test was seen to catch
    dt, amplitude, zeta = 0.002, 2.0, 0.05
    t = np.arange(0, 20.0 + dt / 2, dt)
    w, forcing_w = 2 * math.pi / period_s, 2 * math.pi * forcing_hz
    exact = harmonic_response_m(t, amplitude, forcing_w, w, zeta)
    u = oscillator_displacement_m(amplitude * np.sin(forcing_w * t), dt, period_s, zeta)
    assert np.max(np.abs(u - exact)) <= 1e-3 * np.max(np.abs(exact))
    sa = spectral_acceleration_m_s2(amplitude * np.sin(forcing_w * t), dt, period_s, zeta)
    assert sa == pytest.approx(w * w * np.max(np.abs(exact)), rel=1e-3)


@pytest.mark.parametrize("period_s", [0.1, 1.19, 2.5])
def test_sa_matches_lsim_on_a_real_record(period_s: float) -> None:
    gm = read_record(RECORDS / "KOBE1995_KJM-UP.AT2")
    a, dt = gm.acceleration_m_s2, gm.time_step_s
    w, zeta = 2 * math.pi / period_s, 0.05
    t = np.arange(a.size) * dt
    system = signal.StateSpace([[0.0, 1.0], [-w * w, -2 * zeta * w]], [[0.0], [-1.0]], [[1.0, 0.0]], [[0.0]])
    _, reference, _ = signal.lsim(system, a, t)  # the input is a; B carries the minus sign
    u = oscillator_displacement_m(a, dt, period_s, zeta)
    assert np.max(np.abs(u - reference)) <= 1e-3 * np.max(np.abs(reference))


def test_measures_of_a_known_signal_and_their_scaling() -> None:
    # a(t) = A sin(2 pi t / T0) over whole periods: PGV = 2 A / W (from rest, v = A (1 - cos W t) / W),
    # Arias = pi / (2 g) * A^2 * D / 2, CAV = 2 A D / pi
    amplitude, t0, duration, dt = 3.0, 0.5, 10.0, 0.001
    t = np.arange(0, duration + dt / 2, dt)
    gm = GroundMotion(dt, amplitude * np.sin(2 * math.pi * t / t0), "", "", "", "test")
    im = intensity_measures(gm)
    forcing_w = 2 * math.pi / t0
    assert im.pga_m_s2 == pytest.approx(amplitude, rel=1e-4)
    assert im.pgv_m_s == pytest.approx(2 * amplitude / forcing_w, rel=1e-4)
    assert im.arias_intensity_m_s == pytest.approx(math.pi / (2 * GRAVITY_M_S2) * amplitude ** 2 * duration / 2,
                                                   rel=1e-4)
    assert im.cav_m_s == pytest.approx(2 * amplitude * duration / math.pi, rel=1e-4)
    twice = intensity_measures(GroundMotion(dt, 2 * gm.acceleration_m_s2, "", "", "", "test"))
    assert twice.spectrum_intensity_m == pytest.approx(2 * im.spectrum_intensity_m, rel=1e-12)
    assert twice.arias_intensity_m_s == pytest.approx(4 * im.arias_intensity_m_s, rel=1e-12)
    assert im.spectrum_intensity_m > 0


def test_the_model_periods_are_the_same_at_every_call() -> None:
    """The periods the spectral measures are read at come out bitwise equal on every call (ARPACK's random
    start vector moved them in their last digits, and the sweep file's measures with them)."""
    from ttbsim.modes import model_periods_s
    from ttbsim.scenario.load import load_scenario

    sc = load_scenario(None)
    first = model_periods_s(sc)
    assert all(model_periods_s(sc) == first for _ in range(3))


def test_the_significant_duration_ends_when_95_percent_of_the_arias_intensity_has_arrived() -> None:
    from ttbsim.excitation.intensity import significant_end_s

    dt = 0.01
    steady = np.ones(1001)  # a^2 constant over 10 s: the trapezoidal integral grows linearly, 95 % at 9.5 s
    assert significant_end_s(steady, dt) == pytest.approx(9.5, abs=dt)
    burst = np.r_[np.zeros(200), 3.0 * np.ones(101), np.zeros(700)]  # all the motion in 2-3 s
    assert 2.9 <= significant_end_s(burst, dt) <= 3.0
    assert significant_end_s(np.zeros(100), dt) is None
