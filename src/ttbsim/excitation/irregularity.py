"""Vertical track irregularity r(x), m, positive = rail top lower (docs/explanation/model.md §5).

x is the line coordinate of a wheel (x = 0 at the bridge start; on the closed loop the unwrapped
travelled distance, never reduced modulo the ring), so both bridge models see the same profile.

A random profile is the spectral representation of its one-sided spectrum S (ttbsim.excitation.spectra)
    r(x) = sum_k sqrt(2 S(W_k) dW) cos(W_k x + phi_k),   W_k = k dW inside the band,
phi_k uniform on [0, 2 pi) from the seed (Shinozuka & Deodatis, Appl. Mech. Rev. 44(4), 1991). With
W_k on the grid k dW, dW = 2 pi / P, the sum is periodic with period P exactly, and on the points
x_n = n dx (P = M dx) it is one inverse FFT of M points (docs/explanation/parameters.md §4.2's IFFT form, the same
sum to rounding). The period is what keeps a sample from repeating within a run: P is at least
PERIOD_M (20 km; a power of two of grid steps, 20 972 m on the 1 cm grid: 250 s at 300 km/h) and at
least the stretch the wheels cover, so no wheel
meets the same stretch of profile twice; a run longer than PERIOD_M gets a longer period. The
frequencies and phases depend on the seed, the band and the period only, never on where the run
starts or how long it lasts (within PERIOD_M), so two models see the same rail. Between grid
points (dx <= min wavelength / 64, and <= 1 cm) the profile is interpolated linearly.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ttbsim.errors import TtbsimError
from ttbsim.excitation.spectra import SPECTRA, Spectrum
from ttbsim.scenario.schema import Irregularity

#: The shortest period of a random profile, m (the actual one: a power of two of grid steps).
PERIOD_M = 20_000.0


@dataclass(frozen=True)
class Profile:
    """r(x) on a uniform grid; ``__call__`` interpolates linearly. Outside the grid: an error."""

    x0_m: float
    dx_m: float
    values_m: np.ndarray
    description: str

    @property
    def x_end_m(self) -> float:
        return self.x0_m + self.dx_m * (len(self.values_m) - 1)

    def __call__(self, x_m: np.ndarray) -> np.ndarray:
        i, f, g = self._weights(x_m)
        return self.values_m[i] * g + self.values_m[i + 1] * f

    @property
    def grid(self) -> tuple[float, float, int]:
        """(x0, dx, points): profiles with one grid interpolate with the same indices and weights."""
        return self.x0_m, self.dx_m, len(self.values_m)

    def _weights(self, x_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The interpolation at x_m: the grid index i below each x, its weight f of point i + 1 and
        1 - f of point i; an error where x is off the grid."""
        s = (np.asarray(x_m) - self.x0_m) / self.dx_m
        last = len(self.values_m) - 1
        if np.min(s) < -1e-6 or np.max(s) > last + 1e-6:
            raise TtbsimError(f"the irregularity profile covers x = {self.x0_m:.2f} to {self.x_end_m:.2f} m but a "
                              f"wheel is at x = {float(np.min(x_m) if np.min(s) < 0 else np.max(x_m)):.2f} m; "
                              "build the profile over every x the wheels reach")
        i = np.clip(s.astype(np.int64), 0, last - 1)
        f = s - i
        return i, f, 1.0 - f

    def slope(self, x_m: np.ndarray) -> np.ndarray:
        """dr/dx of the interpolated profile (1), for the wheels' initial velocity v dr/dx."""
        s = (np.asarray(x_m) - self.x0_m) / self.dx_m
        i = np.clip(s.astype(np.int64), 0, len(self.values_m) - 2)
        return (self.values_m[i + 1] - self.values_m[i]) / self.dx_m


def sample(profiles: tuple[Profile, ...], x_m: np.ndarray) -> np.ndarray:
    """r at ``x_m`` (any shape) for every profile: shape x_m.shape + (P,), each column what the
    profile's own call gives, to the bit. Profiles on one grid (the seeds of a batch) share the
    interpolation's indices and weights; a profile given twice (the same object) is evaluated once."""
    x = np.asarray(x_m)
    out = np.empty(x.shape + (len(profiles),))
    weights: dict[tuple[float, float, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    seen: dict[int, int] = {}
    for j, p in enumerate(profiles):
        if id(p) in seen:
            out[..., j] = out[..., seen[id(p)]]
            continue
        if p.grid not in weights:
            weights[p.grid] = p._weights(x)
        i, f, g = weights[p.grid]
        out[..., j] = p.values_m[i] * g + p.values_m[i + 1] * f
        seen[id(p)] = j
    return out


def grid_step_m(min_wavelength_m: float) -> float:
    """The profile's grid step: 64 points to the shortest wavelength, 1 cm at most."""
    return min(0.01, min_wavelength_m / 64.0)


def period_points(dx_m: float, span_m: float = 0.0) -> int:
    """Grid points of one period: a power of two, the period >= PERIOD_M and >= ``span_m``."""
    need = max(PERIOD_M, span_m) / dx_m
    return 1 << int(np.ceil(np.log2(need)))


def random_components(spectrum: Spectrum, min_wavelength_m: float, max_wavelength_m: float, seed: int,
                      points: int, dx_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bins k (W_k = k dW), amplitudes sqrt(2 S dW) (m) and phases of a period of ``points`` steps."""
    dw = 2 * np.pi / (points * dx_m)
    lo, hi = 2 * np.pi / max_wavelength_m, 2 * np.pi / min_wavelength_m
    k = np.arange(int(np.ceil(lo / dw)), int(np.floor(hi / dw)) + 1)
    phases = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, len(k))
    return k, np.sqrt(2.0 * spectrum.psd(k * dw) * dw), phases


def random_period(spectrum: Spectrum, min_wavelength_m: float, max_wavelength_m: float, seed: int,
                  span_m: float = 0.0) -> tuple[float, np.ndarray]:
    """One period of the random profile on its grid: (dx, values at x_n = n dx, n = 0 .. M - 1)."""
    dx = grid_step_m(min_wavelength_m)
    m = period_points(dx, span_m)
    k, amplitudes, phases = random_components(spectrum, min_wavelength_m, max_wavelength_m, seed, m, dx)
    c = np.zeros(m, dtype=complex)
    c[k] = amplitudes * np.exp(1j * phases)
    return dx, (np.fft.ifft(c) * m).real  # sum_k c_k exp(i 2 pi k n / M) = sum_k c_k exp(i W_k x_n)


def build_profile(spec: Irregularity, x_min_m: float, x_max_m: float) -> Profile:
    """The profile of ``spec`` covering every x in [x_min_m, x_max_m]."""
    if spec.spectrum == "file":
        return _profile_from_file(Path(spec.file), x_min_m, x_max_m)
    if spec.spectrum in ("none", "harmonic"):
        dx = 0.01 if spec.spectrum == "none" else grid_step_m(spec.wavelength_m)  # 64 points a wavelength
        n = int(np.ceil((x_max_m - x_min_m) / dx)) + 2
        x = x_min_m + dx * np.arange(n)
        if spec.spectrum == "none":
            return Profile(x_min_m, dx, np.zeros(n), "none")
        values = spec.amplitude_m * np.cos(2 * np.pi * x / spec.wavelength_m)
        return Profile(x_min_m, dx, values, f"harmonic {spec.amplitude_m} m, {spec.wavelength_m} m")
    if spec.spectrum not in SPECTRA:
        raise TtbsimError(f"irregularity.spectrum {spec.spectrum!r} is not resolved to a spectrum; load the "
                          "scenario through ttbsim.scenario (the track's preset names its spectrum)")
    return _random_profile(spec.spectrum, spec.min_wavelength_m, spec.max_wavelength_m, spec.seed, x_min_m, x_max_m)


@functools.lru_cache(maxsize=8)
def _period(name: str, lmin: float, lmax: float, seed: int, points: int) -> tuple[float, np.ndarray]:
    """:func:`random_period` of ``points`` points, kept for the process's next batches: one inverse FFT of
    2^21 points (0.1-0.2 s), which every batch of a sweep would otherwise repeat for its seed, whatever
    its runs' length up to PERIOD_M of track (8 kept, 16 MB each; read-only, as the profiles share it)."""
    dx = grid_step_m(lmin)
    dx, period = random_period(SPECTRA[name], lmin, lmax, seed, points * dx * (1 - 1e-12))
    period.flags.writeable = False
    return dx, period


@functools.lru_cache(maxsize=16)
def _random_profile(name: str, lmin: float, lmax: float, seed: int, x_min_m: float, x_max_m: float) -> Profile:
    """A random profile, kept for the process's next batches (its period: :func:`_period`); the values
    are read-only, as the runs share them (16 kept, about 3 MB each for a 45-s run at 300 km/h)."""
    dx, period = _period(name, lmin, lmax, seed, period_points(grid_step_m(lmin), x_max_m - x_min_m))
    first = int(np.floor(x_min_m / dx))
    n = int(np.ceil(x_max_m / dx)) - first + 2
    values = period[np.mod(first + np.arange(n), len(period))]
    values.flags.writeable = False
    desc = (f"{name}, {lmin:g}-{lmax:g} m, seed {seed}, period {len(period) * dx:.0f} m")
    return Profile(first * dx, dx, values, desc)


def _profile_from_file(path: Path, x_min_m: float, x_max_m: float) -> Profile:
    where = f"irregularity.file '{path}'"
    if not path.is_file():
        there = "is a folder" if path.is_dir() else "does not exist"
        raise TtbsimError(f"{where} {there}; give a two-column file (distance m, irregularity m)")
    try:
        data = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as exc:
        raise TtbsimError(f"{where} is not two numeric columns ({exc}); write 'distance_m irregularity_m' "
                          "per line") from None
    if data.shape[1] != 2 or data.shape[0] < 2:
        raise TtbsimError(f"{where} needs at least two rows of two columns (distance m, irregularity m)")
    if not np.all(np.isfinite(data)):
        row = int(np.where(~np.all(np.isfinite(data), axis=1))[0][0]) + 1
        raise TtbsimError(f"{where} has a value that is not finite in data row {row}; fix or remove it")
    x, r = data[:, 0], data[:, 1]
    if np.any(np.diff(x) <= 0):
        row = int(np.where(np.diff(x) <= 0)[0][0]) + 2
        raise TtbsimError(f"{where}: distance does not increase at data row {row}; sort the file by distance")
    if x[0] > x_min_m or x[-1] < x_max_m:
        raise TtbsimError(
            f"{where} covers x = {x[0]:.2f} to {x[-1]:.2f} m but the wheels run from {x_min_m:.2f} to "
            f"{x_max_m:.2f} m; extend the profile (x = 0 is the bridge start)"
        )
    dx = 0.01
    grid = x_min_m + dx * np.arange(int(np.ceil((x_max_m - x_min_m) / dx)) + 2)
    grid = np.minimum(grid, x[-1])
    return Profile(x_min_m, dx, np.interp(grid, x, r), f"file {path.name}")


@dataclass(frozen=True)
class ProfileStatistics:
    """RMS values of a profile (m) over its band and over EN 13848-1's D1 band, beside the spectrum's."""

    band_m: tuple[float, float] | None
    rms_m: float                      # the sample, as generated
    rms_spectrum_m: float | None      # sqrt of the integral of S over the band
    d1_rms_m: float                   # the sample band-passed to 3-25 m (zero-phase Butterworth)
    d1_rms_spectrum_m: float | None   # sqrt of the integral of S over the band's part within 3-25 m


def profile_statistics(profile: Profile, spec: Irregularity) -> ProfileStatistics:
    """RMS of the sample and of its spectrum, over the band and over D1 (3 m < lambda <= 25 m).

    The sample's D1 part is the profile band-passed between 1/25 and 1/3 cycles/m with a zero-phase
    4th-order Butterworth filter (scipy.signal.sosfiltfilt), the usual way of extracting a
    wavelength band from a measured profile (EN 13848-1's own filter is not reproduced here:
    background knowledge, to be checked).
    """
    from scipy import signal

    from ttbsim.excitation.spectra import D1_BAND_M

    r = profile.values_m
    spectrum = SPECTRA.get(spec.spectrum or "")
    band = None if spectrum is None else (spec.min_wavelength_m, spec.max_wavelength_m)
    fs = 1.0 / profile.dx_m
    sos = signal.butter(4, [1.0 / D1_BAND_M[1], 1.0 / D1_BAND_M[0]], btype="bandpass", fs=fs, output="sos")
    d1 = signal.sosfiltfilt(sos, r) if len(r) > 3 * 4 * 2 * 3 else np.zeros_like(r)
    rms_spec = d1_spec = None
    if spectrum is not None:
        rms_spec = spectrum.rms_m(*band)
        lo, hi = max(band[0], D1_BAND_M[0]), min(band[1], D1_BAND_M[1])
        d1_spec = spectrum.rms_m(lo, hi) if lo < hi else 0.0
    return ProfileStatistics(band, float(np.sqrt(np.mean(r**2))), rms_spec, float(np.sqrt(np.mean(d1**2))), d1_spec)


def welch_psd(profile: Profile, segment_m: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """Welch estimate of the one-sided PSD of a profile (scipy.signal.welch, Hann, half overlap):
    wavenumbers W (rad/m) and S(W) (m^2/(rad/m)), comparable with the spectrum's formula."""
    from scipy import signal

    n = len(profile.values_m)
    nperseg = min(n, int(round(segment_m / profile.dx_m)))
    f, p = signal.welch(profile.values_m, fs=1.0 / profile.dx_m, window="hann", nperseg=nperseg)
    return 2 * np.pi * f[1:], p[1:] / (2 * np.pi)
