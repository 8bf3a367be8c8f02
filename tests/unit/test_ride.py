"""Sperling index against the values of docs/explanation/parameters.md §5 (computed from the GB 5599 formula)."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.indicators.ride import sperling_index, sperling_line


@pytest.mark.parametrize("a, f, expected", [(0.5, 1.0, 2.589), (0.3, 2.0, 2.381), (0.2, 10.0, 2.008),
                                            (1.0, 1.0, 3.188)])
def test_single_line(a: float, f: float, expected: float) -> None:
    # the table gives three decimals
    assert sperling_line(a, f) == pytest.approx(expected, abs=6e-4)


@pytest.mark.parametrize("a, f", [(0.5, 1.0), (0.3, 2.0), (0.2, 10.0), (0.4, 25.0)])
def test_the_g_form_agrees(a: float, f: float) -> None:
    # GB 5599's equivalent form W = 7.08 (A^3 F / f)^(1/10) with A in g (docs/explanation/parameters.md §5: 0.001)
    weight = 0.325 * f**2 if f < 5.9 else (400.0 / f**2 if f < 20.0 else 1.0)
    assert sperling_line(a, f) == pytest.approx(7.08 * ((a / 9.81) ** 3 * weight / f) ** 0.1, abs=2e-3)


def test_index_of_a_sampled_sine_is_its_line_value() -> None:
    dt = 1e-3
    t = np.arange(0.0, 20.0, dt)  # an integer number of periods: the sine falls on one FFT line
    acc = np.column_stack([0.5 * np.sin(2 * np.pi * 1.0 * t), 0.2 * np.sin(2 * np.pi * 10.0 * t)])
    np.testing.assert_allclose(sperling_index(acc, dt), [2.589, 2.008], atol=1e-3)


def old_line_index(acc: np.ndarray, dt: float) -> float:
    """The former evaluation: the line formula on every FFT line of 0.5-30 Hz (kept here to show
    the drift the band evaluation removes)."""
    n = len(acc)
    a = 2 * np.abs(np.fft.rfft(acc - acc.mean())) / n
    f = np.fft.rfftfreq(n, dt)
    band = (f >= 0.5) & (f <= 30)
    return float(np.sum(sperling_line(a[band], f[band]) ** 10) ** 0.1)


def test_the_index_of_a_stationary_random_signal_does_not_drift_with_the_window() -> None:
    """A car-body-like stationary signal (white noise through a 1.2 Hz, 20 % damped oscillator, plus
    a little broadband noise), cut into windows of 2, 5, 10 and 40 s. The mean index of the
    windows of each length must agree within their statistical scatter (3 standard errors of the
    two means; measured: 2.34 at 2 s against 2.31 at 5-40 s, the 2-s windows a little high
    because a band's power from a 2-s record has few degrees of freedom and W is convex in it); the
    former line evaluation drifts by more than 10 % between 2 and 40 s (here 2.38 against 2.09;
    2.41 against 2.05 in the issue's case)."""
    from scipy import signal

    dt = 0.01
    rng = np.random.default_rng(11)
    n = int(1600 / dt)
    w0, zeta = 2 * np.pi * 1.2, 0.2
    b, a = signal.bilinear([w0**2], [1, 2 * zeta * w0, w0**2], fs=1 / dt)
    acc = signal.lfilter(b, a, rng.standard_normal(n)) * 1.0 + 0.2 * rng.standard_normal(n)  # m/s^2
    means, errors, old = {}, {}, {}
    for window_s in (2.0, 5.0, 10.0, 40.0):
        m = int(window_s / dt)
        pieces = acc[: (n // m) * m].reshape(-1, m)
        values = np.array([sperling_index(p, dt) for p in pieces])
        means[window_s] = values.mean()
        errors[window_s] = values.std(ddof=1) / np.sqrt(len(values))
        old[window_s] = np.mean([old_line_index(p, dt) for p in pieces[:40]])
    for window_s in (5.0, 10.0, 40.0):
        assert abs(means[window_s] - means[2.0]) <= 3 * (errors[2.0] + errors[window_s]), window_s
        assert abs(means[window_s] / means[2.0] - 1) < 0.02, window_s
    assert old[2.0] / old[40.0] > 1.1  # the test has teeth: the line evaluation drifts


#: ISO 2631-1:1997 Table 3, Wk at the one-third-octave band centres 0.5-80 Hz (x 1000; background
#: knowledge, to be checked against the standard): an oracle independent of the filter's parameters.
WK_TABLE = {0.5: 418, 0.63: 459, 0.8: 477, 1.0: 482, 1.25: 484, 1.6: 494, 2.0: 531, 2.5: 631, 3.15: 804,
            4.0: 967, 5.0: 1039, 6.3: 1054, 8.0: 1036, 10.0: 988, 12.5: 902, 16.0: 768, 20.0: 636, 25.0: 513,
            31.5: 405, 40.0: 314, 50.0: 246, 63.0: 186, 80.0: 132}


def test_the_wk_filter_has_the_tabulated_weights() -> None:
    """The analog sections and the digital filter at 2 kHz (a run at 5e-4 s) give ISO 2631-1's Wk
    within 1 % from 0.5 to 80 Hz (the table rounds to 3 digits, 0.4 % at 132; the bilinear map, pre-warped
    at each corner, moves the response by 0.5 % at most up to 80 Hz at 2 kHz)."""
    from scipy import signal

    from ttbsim.indicators.ride import wk_analog_sections, wk_sos

    f = np.array(list(WK_TABLE))
    table = np.array(list(WK_TABLE.values())) / 1000.0
    analog = np.ones(len(f), dtype=complex)
    for b, a in wk_analog_sections():
        analog *= signal.freqs(b, a, worN=2 * np.pi * f)[1]
    np.testing.assert_allclose(np.abs(analog), table, rtol=0.01)
    _, digital = signal.sosfreqz(wk_sos(2000.0), worN=f, fs=2000.0)
    np.testing.assert_allclose(np.abs(digital), table, rtol=0.01)


def test_mtvv_and_vdv_of_a_harmonic_and_of_a_shock() -> None:
    """An 8 Hz harmonic of amplitude A (Wk(8 Hz) = 1.036; whole periods in each 1-s window) for 20 s:
    MTVV = Wk A / sqrt 2 and
    VDV = Wk A (3 T / 8)^(1/4) (the mean of sin^4 is 3/8), within 1 % (the filter's start-up transient);
    a 0.2-s burst in 10 s of rest gives an MTVV the 20-s RMS understates by far (a transient)."""
    from ttbsim.indicators.ride import mtvv, vdv

    dt = 5e-4
    t = np.arange(0, 20.0, dt)
    a = 1.5 * np.sin(2 * np.pi * 8.0 * t)
    wk = 1.036
    assert mtvv(a, dt) == pytest.approx(wk * 1.5 / np.sqrt(2), rel=0.01)
    assert vdv(a, dt) == pytest.approx(wk * 1.5 * (3 * 20.0 / 8) ** 0.25, rel=0.01)
    burst = np.where((t > 5.0) & (t < 5.2), 3.0 * np.sin(2 * np.pi * 4.0 * t), 0.0)[: int(10 / dt)]
    rms = np.sqrt(np.mean(burst**2))
    assert mtvv(burst, dt) > 2.5 * rms
