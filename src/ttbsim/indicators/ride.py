"""Ride comfort: the vertical Sperling index (GB 5599 form) of a car-body acceleration history.

A single harmonic of amplitude a (cm/s^2) at f (Hz) has
    W = 0.896 (a^3 F(f) / f)^(1/10),
with the vertical weighting F(f) = 0.325 f^2 (0.5-5.9 Hz), 400/f^2 (5.9-20 Hz), 1 (above 20 Hz),
and harmonics combine as W = (sum W_i^10)^(1/10) (PARAMETERS.md §5; grades: < 2.5 excellent,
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
