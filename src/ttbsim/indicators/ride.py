"""Ride comfort: the vertical Sperling index (GB 5599 form) of a car-body acceleration history.

A single harmonic of amplitude a (cm/s^2) at f (Hz) has
    W = 0.896 (a^3 F(f) / f)^(1/10),
with the vertical weighting F(f) = 0.325 f^2 (0.5-5.9 Hz), 400/f^2 (5.9-20 Hz), 1 (above 20 Hz),
and harmonics combine as W = (sum W_i^10)^(1/10) (docs/explanation/parameters.md §5; grades: < 2.5 excellent,
2.5-2.75 good, 2.75-3.0 acceptable).

A random signal is not a set of harmonics, and applying the line formula to every FFT line makes
the index depend on the record's length: a line's amplitude falls as 1/sqrt(T) while the number
of lines grows as T, so (sum a_i^3)^(1/10) falls as T^(-1/20) (the test's stationary signal: 2.38
over 2-s windows against 2.09 over 40-s ones; issue 15 reported 2.41 against 2.05). ttbsim therefore
evaluates the spectrum in fixed frequency bands, as ride-index practice does for random vibration
(background knowledge, to be checked against GB 5599): the one-third-octave bands with centres f_c =
10^(n/10) Hz from 0.5 to 31.6 Hz; each band's mean square is the sum of the FFT's one-sided line
powers inside it (Parseval: the signal's power in the band, whatever the length); its equivalent
harmonic, amplitude sqrt(2 mean square) at f_c, gives W_band by the line formula; the bands combine
as (sum W_band^10)^(1/10). A band's mean square estimates a fixed quantity for a stationary signal,
so the index no longer drifts with the length, and a harmonic at a band centre gets exactly its line
value.
"""

from __future__ import annotations

import numpy as np

#: Centres of the one-third-octave bands used (base-10 series f_c = 10^(n/10)): 0.50 ... 31.6 Hz.
BAND_CENTRES_HZ = 10.0 ** (np.arange(-3, 16) / 10.0)
BAND_EDGES_HZ = np.stack([BAND_CENTRES_HZ * 10 ** -0.05, BAND_CENTRES_HZ * 10 ** 0.05], axis=1)


def sperling_weighting_vertical(f_hz: np.ndarray) -> np.ndarray:
    f = np.asarray(f_hz, dtype=float)
    return np.where(f < 5.9, 0.325 * f**2, np.where(f < 20.0, 400.0 / np.maximum(f, 1e-12) ** 2, 1.0))


def sperling_line(amplitude_m_s2: np.ndarray, f_hz: np.ndarray) -> np.ndarray:
    """W of single harmonic lines of amplitude a (m/s^2) at f (Hz)."""
    a_cm = 100.0 * np.asarray(amplitude_m_s2, dtype=float)
    f = np.asarray(f_hz, dtype=float)
    return 0.896 * (a_cm**3 * sperling_weighting_vertical(f) / f) ** 0.1


def band_amplitudes(acceleration_m_s2: np.ndarray, time_step_s: float) -> np.ndarray:
    """The equivalent harmonic amplitude sqrt(2 mean square) of each band (rows) and column, m/s^2."""
    acc = np.asarray(acceleration_m_s2, dtype=float)
    acc = acc.reshape(len(acc), -1)
    n = len(acc)
    spectrum = np.fft.rfft(acc - acc.mean(axis=0), axis=0)
    line_amplitude = 2.0 * np.abs(spectrum) / n  # one-sided amplitude of each line
    f = np.fft.rfftfreq(n, time_step_s)
    out = np.empty((len(BAND_CENTRES_HZ), acc.shape[1]))
    for i, (lo, hi) in enumerate(BAND_EDGES_HZ):
        inside = (f >= lo) & (f < hi)
        out[i] = np.sqrt(np.sum(line_amplitude[inside] ** 2, axis=0))  # sqrt(2 * sum of A_k^2 / 2)
    return out


def sperling_index(acceleration_m_s2: np.ndarray, time_step_s: float) -> np.ndarray:
    """Sperling index of each column of ``acceleration_m_s2`` (shape (n,) or (n, k)), by bands."""
    acc = np.asarray(acceleration_m_s2, dtype=float)
    if len(acc) < 2:  # a window shorter than two stored samples has no spectrum
        return np.full(acc.shape[1:], np.nan) if acc.ndim > 1 else np.nan
    a = band_amplitudes(acc, time_step_s)
    w = sperling_line(a, BAND_CENTRES_HZ[:, None])
    out = np.sum(w**10, axis=0) ** 0.1
    return out.reshape(acc.shape[1:]) if acc.ndim > 1 else out[0]


# -- ISO 2631-1 for transients: the Wk weighting, the running RMS (MTVV) and the VDV -------------------
# ISO 2631-1:1997 weights vertical whole-body vibration (seated, z) with Wk, the product of a band
# limit (2nd-order Butterworth high-pass at 0.4 Hz and low-pass at 100 Hz), an acceleration-velocity
# transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and an upward step (f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz,
# Q6 = 0.91); where the crest factor is large or the signal a transient (§6.3), the running RMS with
# 1 s integration (its maximum: the MTVV) and the fourth-power vibration dose value VDV are given
# beside the basic RMS. The parameters are background knowledge, to be checked against the standard;
# the unit tests hold the filter to the tabulated Wk weights of its one-third-octave bands.
WK_BAND_LIMIT_HZ = (0.4, 100.0)
WK_TRANSITION = (12.5, 12.5, 0.63)              # f3, f4, Q4
WK_STEP = (2.37, 0.91, 3.35, 0.91)              # f5, Q5, f6, Q6
RUNNING_RMS_S = 1.0                            # ISO 2631-1 §6.3.1: integration time 1 s


def wk_analog_sections() -> list[tuple[np.ndarray, np.ndarray]]:
    """The Wk weighting's analog transfer function as 2nd-order sections (b, a), s in rad/s."""
    w1, w2 = (2 * np.pi * f for f in WK_BAND_LIMIT_HZ)
    q1 = 1.0 / np.sqrt(2.0)
    w3, w4, q4 = 2 * np.pi * WK_TRANSITION[0], 2 * np.pi * WK_TRANSITION[1], WK_TRANSITION[2]
    w5, q5, w6, q6 = 2 * np.pi * WK_STEP[0], WK_STEP[1], 2 * np.pi * WK_STEP[2], WK_STEP[3]
    return [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / q1, w1**2])),             # high-pass
        (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / q1, w2**2])),           # low-pass
        (np.array([0.0, w4**2 / w3, w4**2]), np.array([1.0, w4 / q4, w4**2])),    # a-v transition
        (np.array([1.0, w5 / q5, w5**2]), np.array([1.0, w6 / q6, w6**2])),      # upward step, (f5/f6)^2 -> 1
    ]


def wk_weighted(acceleration_m_s2: np.ndarray, time_step_s: float) -> np.ndarray:
    """The Wk-weighted acceleration (columns along axis 0), the analog sections mapped by the bilinear
    transform, each pre-warped at its own corner frequency (scipy.signal)."""
    from scipy import signal

    return signal.sosfilt(wk_sos(1.0 / time_step_s), np.asarray(acceleration_m_s2, dtype=float), axis=0)


def wk_sos(fs_hz: float) -> np.ndarray:
    """The digital Wk filter at sampling rate ``fs_hz`` (second-order sections of scipy.signal)."""
    from scipy import signal

    rows = []
    for b, a in wk_analog_sections():
        w0 = np.sqrt(a[2])  # the section's corner, rad/s
        bz, az = _prewarped(b, a, fs_hz, w0) if w0 < np.pi * fs_hz else signal.bilinear(b, a, fs_hz)
        rows.append(np.concatenate([bz, az]))
    return np.array(rows)


def _prewarped(b: np.ndarray, a: np.ndarray, fs: float, w0: float) -> tuple[np.ndarray, np.ndarray]:
    """The bilinear map of b(s)/a(s) matched at w0 (s = k (z - 1)/(z + 1), k = w0 / tan(w0 / 2 fs))."""
    from scipy import signal

    k = w0 / np.tan(w0 / (2.0 * fs))
    return signal.bilinear(b, a, fs=k / 2.0)


def mtvv(acceleration_m_s2: np.ndarray, time_step_s: float) -> np.ndarray:
    """The maximum transient vibration value: the largest running RMS (1 s, linear integration) of the
    Wk-weighted acceleration, per column, m/s^2."""
    acc = np.asarray(acceleration_m_s2, dtype=float)
    n = int(round(RUNNING_RMS_S / time_step_s))
    if len(acc) < max(n, 2):
        return np.full(acc.shape[1:], np.nan) if acc.ndim > 1 else np.nan
    sq = np.cumsum(np.concatenate([np.zeros((1, *acc.shape[1:])), wk_weighted(acc, time_step_s) ** 2]), axis=0)
    return np.sqrt(np.max(sq[n:] - sq[:-n], axis=0) / n)


def vdv(acceleration_m_s2: np.ndarray, time_step_s: float) -> np.ndarray:
    """The fourth-power vibration dose value (integral of a_w^4 dt)^(1/4) over the history, m/s^1.75."""
    acc = np.asarray(acceleration_m_s2, dtype=float)
    if len(acc) < 2:
        return np.full(acc.shape[1:], np.nan) if acc.ndim > 1 else np.nan
    return (np.sum(wk_weighted(acc, time_step_s) ** 4, axis=0) * time_step_s) ** 0.25
