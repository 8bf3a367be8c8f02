"""Track irregularity spectra of the vertical profile: one-sided PSDs S(W), m^2/(rad/m), W in rad/m.

Each :class:`Spectrum` carries the band of wavelengths in which it is defined (its default band)
and its source. The library (:data:`SPECTRA`):

``china-ballastless``  TB/T 3352-2014, the Chinese spectrum of high-speed ballastless track (CRTS
    I/II slab track), vertical profile (高低): four power-law segments S(f) = A / f^n, f in 1/m, S
    in mm^2/(1/m), one-sided, switching at f = 0.0187, 0.0474, 0.1533 1/m; defined for
    f = 0.005-0.5 1/m (wavelengths 2-200 m). Constants as docs/explanation/parameters.md §4.3 records them
    from two public codes (zzh158shallow-tech/JBG_SDITT ``CHINA_BALLASTLESS_SPECTRA``, and a MATLAB
    ``PowerSpectrum_ChineseHighSpeed`` with identical constants); the standard's text itself was
    not available to this project.
``german-low`` / ``german-high``  the German high-speed spectrum, S(W) = A_v W_c^2 /
    ((W^2 + W_r^2)(W^2 + W_c^2)), W_c = 0.8246 rad/m, W_r = 0.0206 rad/m, A_v = 4.032e-7 (low
    interference) or 1.080e-6 m rad (high) (Guo, Xia, De Roeck & Liu, Comput. Struct. 112-113,
    2012, 205-216; docs/explanation/parameters.md §4.1). Its band, 1-80 m, is the one commonly used with it in the
    Chinese literature (docs/explanation/parameters.md §4.1), not one a standard fixes.

The US FRA track classes are not in the library: their constants (A_v per class, W_c, k) were not
found in two independent sources this project could read (see docs/explanation/irregularity.md).

Conversions: S(W) dW = S(f) df with W = 2 pi f, so S_W(W) = S_f(W / 2 pi) / (2 pi); mm^2 = 1e-6 m^2.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad

TWO_PI = 2.0 * np.pi

# -- TB/T 3352-2014, vertical profile (docs/explanation/parameters.md §4.3) ------------------------------------------
CHINA_SWITCH_PER_M = (0.0187, 0.0474, 0.1533)                     # 1/m
CHINA_A = (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4)            # mm^2/(1/m) * (1/m)^n
CHINA_N = (3.3891, 1.9271, 1.3643, 3.4516)

# -- German high-speed spectrum (docs/explanation/parameters.md §4.1) ------------------------------------------------
GERMAN_LOW_A_V = 4.032e-7   # m rad
GERMAN_HIGH_A_V = 1.080e-6
GERMAN_W_C = 0.8246         # rad/m
GERMAN_W_R = 0.0206


def china_ballastless_per_f(f_per_m: np.ndarray) -> np.ndarray:
    """TB/T 3352-2014 vertical profile as the standard writes it: S(f), mm^2/(1/m), f in 1/m."""
    f = np.asarray(f_per_m, dtype=float)
    segment = np.searchsorted(np.asarray(CHINA_SWITCH_PER_M), f, side="right")
    a = np.asarray(CHINA_A)[segment]
    n = np.asarray(CHINA_N)[segment]
    return a / f**n


def china_ballastless(omega_rad_per_m: np.ndarray) -> np.ndarray:
    """TB/T 3352-2014 vertical profile, m^2/(rad/m)."""
    w = np.asarray(omega_rad_per_m, dtype=float)
    return china_ballastless_per_f(w / TWO_PI) * 1e-6 / TWO_PI


def german(omega_rad_per_m: np.ndarray, a_v: float = GERMAN_LOW_A_V) -> np.ndarray:
    """The German vertical profile, m^2/(rad/m)."""
    w2 = np.asarray(omega_rad_per_m, dtype=float) ** 2
    return a_v * GERMAN_W_C**2 / ((w2 + GERMAN_W_R**2) * (w2 + GERMAN_W_C**2))


def german_band_variance_m2(min_wavelength_m: float, max_wavelength_m: float, a_v: float = GERMAN_LOW_A_V) -> float:
    """Exact integral of the German spectrum over a band, m^2 (partial fractions:
    A W_c^2 / (b^2 - a^2) [atan(W/a)/a - atan(W/b)/b], a = W_r, b = W_c)."""
    lo, hi = TWO_PI / max_wavelength_m, TWO_PI / min_wavelength_m
    a, b = GERMAN_W_R, GERMAN_W_C

    def antiderivative(w: float) -> float:
        return (np.arctan(w / a) / a - np.arctan(w / b) / b) / (b * b - a * a)

    return float(a_v * GERMAN_W_C**2 * (antiderivative(hi) - antiderivative(lo)))


@dataclass(frozen=True)
class Spectrum:
    name: str
    label: str
    psd: Callable[[np.ndarray], np.ndarray]   # S(W), m^2/(rad/m)
    band_m: tuple[float, float]               # (shortest, longest) wavelength where it is defined, m
    formula: str
    source: str
    #: Wavenumbers (rad/m) where the formula switches segments: integrals split there.
    breaks_rad_per_m: tuple[float, ...] = ()

    def variance_m2(self, min_wavelength_m: float, max_wavelength_m: float) -> float:
        """The integral of S over a band of wavelengths, m^2 (the variance of a profile of that band)."""
        lo, hi = TWO_PI / max_wavelength_m, TWO_PI / min_wavelength_m
        if lo >= hi:
            return 0.0
        edges = [lo, *sorted(b for b in self.breaks_rad_per_m if lo < b < hi), hi]
        total = 0.0
        for a, b in zip(edges[:-1], edges[1:]):  # smooth pieces between the formula's switch points
            value, _ = quad(lambda w: float(self.psd(np.array(w))), a, b, epsabs=0.0, epsrel=1e-10, limit=200)
            total += value
        return total

    def rms_m(self, min_wavelength_m: float, max_wavelength_m: float) -> float:
        return float(np.sqrt(self.variance_m2(min_wavelength_m, max_wavelength_m)))

    def covers(self, min_wavelength_m: float, max_wavelength_m: float) -> bool:
        """True if the band lies within the spectrum's own (to 1e-9 relative)."""
        lo, hi = self.band_m
        return min_wavelength_m >= lo * (1 - 1e-9) and max_wavelength_m <= hi * (1 + 1e-9)


SPECTRA: dict[str, Spectrum] = {
    "china-ballastless": Spectrum(
        "china-ballastless", "TB/T 3352-2014 ballastless track, vertical profile", china_ballastless, (2.0, 200.0),
        "S(f) = A_i / f^n_i, f in 1/m, S in mm^2/(1/m); switches at f = 0.0187, 0.0474, 0.1533 1/m; "
        "A = 1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4; n = 3.3891, 1.9271, 1.3643, 3.4516",
        "TB/T 3352-2014 (constants via docs/explanation/parameters.md §4.3: zzh158shallow-tech/JBG_SDITT and a public "
        "MATLAB PowerSpectrum_ChineseHighSpeed agree; the standard's text not read)",
        tuple(TWO_PI * f for f in CHINA_SWITCH_PER_M)),
    "german-low": Spectrum(
        "german-low", "German high-speed spectrum, low interference", german, (1.0, 80.0),
        "S(W) = A_v W_c^2 / ((W^2 + W_r^2)(W^2 + W_c^2)), A_v = 4.032e-7 m rad, W_c = 0.8246, W_r = 0.0206 rad/m",
        "Guo, Xia, De Roeck & Liu, Comput. Struct. 112-113 (2012) 205-216 (docs/explanation/parameters.md §4.1); "
        "band 1-80 m "
        "as commonly used with it"),
    "german-high": Spectrum(
        "german-high", "German high-speed spectrum, high interference", lambda w: german(w, GERMAN_HIGH_A_V),
        (1.0, 80.0),
        "S(W) = A_v W_c^2 / ((W^2 + W_r^2)(W^2 + W_c^2)), A_v = 1.080e-6 m rad, W_c = 0.8246, W_r = 0.0206 rad/m",
        "Guo, Xia, De Roeck & Liu, Comput. Struct. 112-113 (2012) 205-216 (docs/explanation/parameters.md §4.1); "
        "band 1-80 m "
        "as commonly used with it"),
}

#: EN 13848-1 wavelength band D1 (3 m < lambda <= 25 m) of track geometry quality (background
#: knowledge, to be checked): the band in which track geometry is usually assessed.
D1_BAND_M = (3.0, 25.0)
