"""Intensity measures of a ground-motion record (numpy and scipy only).

Conventions (stated once, here): the record's acceleration a(t) in m/s², sampled at k·dt and taken
as **piecewise linear** between its samples (what PEER and CSMIP deliver is a sampled signal; linear
interpolation is the convention of the exact recurrences of earthquake engineering, Nigam &
Jennings 1969, background knowledge, to be checked). Every measure is of the record as given, not
scaled: a measure of the record scaled by s is s times it (PGA, PGV, Sa, SI, CAV), s² times it
(Arias intensity).

- PGA = max |a|; PGV = max |v|, v the trapezoidal integral of a from rest (exact for the linear
  interpolant), no baseline correction: the files are processed records.
- Sa(T, ζ): the pseudo-spectral acceleration ω² max |u| of the linear oscillator
  ü + 2ζω u̇ + ω² u = −a(t), ω = 2π/T, from rest. It is computed exactly for the piecewise-linear
  input: the oscillator's state-space model discretised with a first-order hold
  (``scipy.signal.cont2discrete(method="foh")``) and run as a second-order recursive filter
  (``scipy.signal.lfilter``); ``tests/unit/test_intensity.py`` holds it to the closed form under a
  harmonic base acceleration and to ``scipy.signal.lsim`` on a real record, within 1e-3.
- Housner's spectrum intensity SI(ζ) = ∫ PSV(T, ζ) dT over 0.1–2.5 s, PSV = ω max |u| (Housner
  1952 used 20 % damping; 5 % is common today: background knowledge, to be checked; the damping is
  an argument, 5 % by default), by the trapezoidal rule on 241 periods (0.01 s apart).
- Arias intensity I_a = π / (2 g) ∫ a² dt (m/s), and the cumulative absolute velocity
  CAV = ∫ |a| dt (m/s), both by the trapezoidal rule on the samples.
- The end of the significant duration: the time by which 95 % of the Arias intensity has arrived (the
  D5–95 duration's end, Trifunac & Brady 1975: background knowledge, to be checked), of a series as
  given (:func:`significant_end_s`, a run's ground acceleration over the run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate, signal

from ttbsim.constants import GRAVITY_M_S2
from ttbsim.excitation.ground_motion import GroundMotion

#: Housner's band of periods, s, and the default damping ratio of the spectral measures.
SI_PERIODS_S = (0.1, 2.5)
DAMPING_RATIO = 0.05
#: The share of the Arias intensity by which the significant duration (D5-95) has ended.
SIGNIFICANT_FRACTION = 0.95


def oscillator_displacement_m(acceleration_m_s2: np.ndarray, time_step_s: float, period_s: float,
                              damping_ratio: float = DAMPING_RATIO) -> np.ndarray:
    """The relative displacement u(t_k) of the oscillator of period ``period_s`` under the base
    acceleration ``acceleration_m_s2`` (piecewise linear between samples), from rest."""
    if not (period_s > 0 and math.isfinite(period_s)):
        raise ValueError(f"period_s must be positive and finite, not {period_s}")
    if not 0 <= damping_ratio < 1:
        raise ValueError(f"damping_ratio must lie in [0, 1), not {damping_ratio}")
    w = 2 * math.pi / period_s
    a = np.array([[0.0, 1.0], [-w * w, -2 * damping_ratio * w]])
    b = np.array([[0.0], [-1.0]])
    c = np.array([[1.0, 0.0]])
    d = np.zeros((1, 1))
    ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), time_step_s, method="foh")
    num, den = signal.ss2tf(ad, bd, cd, dd)
    return signal.lfilter(num[0], den, np.asarray(acceleration_m_s2, dtype=float))


def spectral_acceleration_m_s2(acceleration_m_s2: np.ndarray, time_step_s: float, period_s: float,
                               damping_ratio: float = DAMPING_RATIO) -> float:
    """Sa(T, ζ) = ω² max |u|, m/s² (see the module docstring)."""
    u = oscillator_displacement_m(acceleration_m_s2, time_step_s, period_s, damping_ratio)
    return float((2 * math.pi / period_s) ** 2 * np.max(np.abs(u)))


def significant_end_s(acceleration_m_s2: np.ndarray, time_step_s: float,
                      fraction: float = SIGNIFICANT_FRACTION) -> float | None:
    """The time, from the series' first sample, by which ``fraction`` of its Arias intensity (the
    trapezoidal integral of a²) has arrived; None for a series without motion."""
    cumulative = integrate.cumulative_trapezoid(np.square(acceleration_m_s2), dx=time_step_s, initial=0.0)
    if len(cumulative) == 0 or cumulative[-1] <= 0.0:
        return None
    return float(np.argmax(cumulative >= fraction * cumulative[-1]) * time_step_s)


def spectrum_intensity_m(acceleration_m_s2: np.ndarray, time_step_s: float,
                         damping_ratio: float = DAMPING_RATIO) -> float:
    """Housner's SI: ∫ PSV(T, ζ) dT over 0.1–2.5 s, m (see the module docstring)."""
    periods = np.linspace(*SI_PERIODS_S, 241)
    psv = [2 * math.pi / t * np.max(np.abs(oscillator_displacement_m(acceleration_m_s2, time_step_s, t,
                                                                      damping_ratio)))
           for t in periods]
    return float(integrate.trapezoid(psv, periods))


@dataclass(frozen=True)
class IntensityMeasures:
    """The intensity measures of one record, as given (not scaled); SI units."""

    pga_m_s2: float
    pgv_m_s: float
    arias_intensity_m_s: float
    cav_m_s: float
    spectrum_intensity_m: float
    damping_ratio: float


def intensity_measures(record: GroundMotion, damping_ratio: float = DAMPING_RATIO) -> IntensityMeasures:
    """PGA, PGV, Arias intensity, CAV and Housner's SI of ``record`` (see the module docstring)."""
    a, dt = record.acceleration_m_s2, record.time_step_s
    v = integrate.cumulative_trapezoid(a, dx=dt, initial=0.0)
    return IntensityMeasures(
        pga_m_s2=float(np.max(np.abs(a))),
        pgv_m_s=float(np.max(np.abs(v))),
        arias_intensity_m_s=float(math.pi / (2 * GRAVITY_M_S2) * integrate.trapezoid(a * a, dx=dt)),
        cav_m_s=float(integrate.trapezoid(np.abs(a), dx=dt)),
        spectrum_intensity_m=spectrum_intensity_m(a, dt, damping_ratio),
        damping_ratio=damping_ratio,
    )


# ------------------------------------------------------------------------------- the IDA's measures
@dataclass(frozen=True)
class Measure:
    """An intensity measure as the fragility uses it: ``exponent`` says how it scales with the record's
    scale factor s (s for PGA, PGV, Sa, SI and CAV; s² for the Arias intensity)."""

    name: str
    label: str
    unit: str
    exponent: int


#: The measures of a sweep's records, in the order of the report's tables. The spectral ones are read
#: at the model's own periods (ttbsim.modes.model_periods_s): the car body's bounce and the girder's
#: first vertical mode.
MEASURES: dict[str, Measure] = {m.name: m for m in (
    Measure("pga", "PGA", "g", 1),
    Measure("pgv", "PGV", "m/s", 1),
    Measure("sa_carbody", "Sa(T car body, 5 %)", "g", 1),
    Measure("sa_girder", "Sa(T girder, 5 %)", "g", 1),
    Measure("si", "Housner SI (5 %)", "m", 1),
    Measure("arias", "Arias intensity", "m/s", 2),
    Measure("cav", "CAV", "m/s", 1),
)}


def record_measures(record: GroundMotion, periods_s: dict[str, float]) -> dict[str, float]:
    """The :data:`MEASURES` of ``record`` as given (not scaled), each in its unit; ``periods_s`` holds the
    periods of the spectral ones (keys ``carbody`` and ``girder``, s)."""
    im = intensity_measures(record)
    a, dt = record.acceleration_m_s2, record.time_step_s
    return {"pga": im.pga_m_s2 / GRAVITY_M_S2, "pgv": im.pgv_m_s,
            "sa_carbody": spectral_acceleration_m_s2(a, dt, periods_s["carbody"]) / GRAVITY_M_S2,
            "sa_girder": spectral_acceleration_m_s2(a, dt, periods_s["girder"]) / GRAVITY_M_S2,
            "si": im.spectrum_intensity_m, "arias": im.arias_intensity_m_s, "cav": im.cav_m_s}
