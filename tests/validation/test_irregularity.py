"""Track irregularity: the spectra of the library, their sampled variance and PSD, and the
properties of a profile that both bridge models rely on (docs/explanation/model.md §5,
docs/explanation/parameters.md §4).

Every random spectrum is checked on one period of its sample (about 21 km on a 1 cm grid): its
variance is the sum of a_k^2 / 2 over the period's lines exactly, and that sum is the midpoint rule
of the band integral with lines 3e-4 rad/m apart, so the 5 % the issue allows is far more than the
0.8 % the discretisation leaves (half a line at each band edge, where TB/T 3352 is steep). The Welch
estimate (Hann, 2^17 points = 1.3 km segments, half overlap: about 30 averages) has a standard error
of about 0.8 dB a line; averaged over the lines of an octave it is a few tenths of a dB, so +-1.5 dB
a octave holds unless the sample's spectrum is off.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import quad

from ttbsim.errors import TtbsimError
from ttbsim.excitation import irregularity
from ttbsim.excitation.irregularity import PERIOD_M, build_profile, random_components, random_period
from ttbsim.excitation.spectra import (
    CHINA_A,
    CHINA_N,
    CHINA_SWITCH_PER_M,
    SPECTRA,
    china_ballastless_per_f,
    german_band_variance_m2,
)
from ttbsim.scenario.schema import Irregularity

# docs/explanation/parameters.md §4.1, German high-speed vertical profile (Guo et al. 2012)
A_V, W_C, W_R = 4.032e-7, 0.8246, 0.0206
RANDOM = sorted(SPECTRA)


def s_german(w, a_v=A_V):
    """S(W) = A_v W_c^2 / ((W^2 + W_r^2)(W^2 + W_c^2)), m^2/(rad/m), one-sided."""
    return a_v * W_C**2 / ((w**2 + W_R**2) * (w**2 + W_C**2))


def s_china(w):
    """TB/T 3352-2014 vertical: S(f) = A / f^n mm^2/(1/m) per segment, f = W / 2 pi; S(W) = S(f) / 2 pi."""
    f = w / (2 * np.pi)
    if f < 0.0187:
        a, n = 1.0544e-5, 3.3891
    elif f < 0.0474:
        a, n = 3.5588e-3, 1.9271
    elif f < 0.1533:
        a, n = 1.9784e-2, 1.3643
    else:
        a, n = 3.9488e-4, 3.4516
    return a / f**n * 1e-6 / (2 * np.pi)


def test_the_formulas_are_the_sources():
    w = np.array([0.01, 0.05, 0.1, 0.8246, 3.0])
    np.testing.assert_allclose(SPECTRA["german-low"].psd(w), s_german(w), rtol=1e-14)
    np.testing.assert_allclose(SPECTRA["german-high"].psd(w), s_german(w, 1.080e-6), rtol=1e-14)
    w = np.array([0.04, 0.1, 0.2, 0.5, 1.0, 3.0])
    np.testing.assert_allclose(SPECTRA["china-ballastless"].psd(w), [s_china(x) for x in w], rtol=1e-14)


def test_band_integrals_are_the_tables():
    lo, hi = 2 * np.pi / 80, 2 * np.pi / 1
    integral, _ = quad(s_german, lo, hi, epsabs=0, epsrel=1e-12, limit=200)
    assert german_band_variance_m2(1, 80) == pytest.approx(integral, rel=1e-9)
    assert SPECTRA["german-low"].variance_m2(1, 80) == pytest.approx(integral, rel=1e-8)
    # docs/explanation/parameters.md §4.1 table (3 significant digits): 2.07 mm (1-80 m), 2.57 mm (2-120 m); high
    # 3.39 mm
    assert SPECTRA["german-low"].rms_m(1, 80) == pytest.approx(2.07e-3, rel=2.5e-3)
    assert SPECTRA["german-low"].rms_m(2, 120) == pytest.approx(2.57e-3, rel=2.5e-3)
    assert SPECTRA["german-high"].rms_m(1, 80) == pytest.approx(3.39e-3, rel=2.5e-3)
    # TB/T 3352-2014 (docs/explanation/parameters.md §4.3): sigma = 1.22 mm over 2-200 m, within 2 %; 0.72 mm over
    # 2-120 m
    assert SPECTRA["china-ballastless"].rms_m(2, 200) == pytest.approx(1.22e-3, rel=0.02)
    assert SPECTRA["china-ballastless"].rms_m(2, 120) == pytest.approx(0.72e-3, rel=0.02)


def test_china_segments_join_at_their_switch_frequencies():
    for i, f in enumerate(CHINA_SWITCH_PER_M):
        left = CHINA_A[i] / f ** CHINA_N[i]
        right = CHINA_A[i + 1] / f ** CHINA_N[i + 1]
        assert right / left == pytest.approx(1.0, abs=0.01), f  # docs/explanation/parameters.md §4.3: 0.996, 1.001,
                                                                # 1.000
        assert china_ballastless_per_f(f) == pytest.approx(right, rel=1e-14)  # from f on, the next segment


def test_every_spectrum_carries_its_band():
    assert SPECTRA["china-ballastless"].band_m == (2.0, 200.0)  # TB/T 3352: f = 0.005-0.5 1/m
    for name in RANDOM:
        lo, hi = SPECTRA[name].band_m
        spec = Irregularity(spectrum=name)
        assert (spec.min_wavelength_m, spec.max_wavelength_m) == (lo, hi)  # the default band is the spectrum's
        assert SPECTRA[name].covers(lo, hi) and not SPECTRA[name].covers(lo / 2, hi)


@pytest.fixture(scope="module", params=RANDOM)
def period(request):
    name = request.param
    spectrum = SPECTRA[name]
    lo, hi = spectrum.band_m
    dx, values = random_period(spectrum, lo, hi, seed=4)
    return name, dx, values


def test_a_long_sample_has_the_variance_of_its_band(period):
    name, dx, values = period
    spectrum = SPECTRA[name]
    assert len(values) * dx >= PERIOD_M
    assert abs(values.mean()) < 1e-12
    assert values.var() == pytest.approx(spectrum.variance_m2(*spectrum.band_m), rel=0.05)


def test_the_welch_psd_of_a_long_sample_follows_the_formula_in_every_octave(period):
    name, dx, values = period
    spectrum = SPECTRA[name]
    f, p = signal.welch(values, fs=1 / dx, window="hann", nperseg=2**17)
    w, s_sample = 2 * np.pi * f, p / (2 * np.pi)
    lo, hi = 2 * np.pi / spectrum.band_m[1], 2 * np.pi / spectrum.band_m[0]
    edges = lo * 2.0 ** np.arange(0, np.log2(hi / lo) + 1e-9)
    edges = np.append(edges[edges < hi], hi)
    checked = 0
    for a, b in zip(edges[:-1], edges[1:]):
        # the octave's lines, a Hann main lobe (2 lines) clear of the band edges, where leakage from
        # the empty outside pulls the estimate down
        step = w[1] - w[0]
        inside = (w >= a + 2 * step) & (w <= b - 2 * step) & (w >= lo + 2 * step) & (w <= hi - 2 * step)
        if inside.sum() < 3:
            continue
        mean_db = np.mean(10 * np.log10(s_sample[inside] / spectrum.psd(w[inside])))
        assert abs(mean_db) <= 1.5, (name, a, b, mean_db)
        checked += 1
    assert checked >= 5


def lag_correlation(a2: np.ndarray, w: np.ndarray, lags: np.ndarray) -> np.ndarray:
    """R(d) / R(0) of a harmonic sum with line variances a2 at wavenumbers w: how alike a sample is
    to itself d further on (its autocorrelation over the phases)."""
    return np.array([np.sum(a2 * np.cos(w * d)) for d in lags]) / np.sum(a2)


def test_a_sample_does_not_repeat_within_the_run():
    """A spectral sum repeats where all its lines come back into phase. With lines W_k = k dW the
    profile is periodic with P = 2 pi / dW, and P is >= PERIOD_M (about 21 km) and >= the stretch
    the wheels cover; between 5 longest wavelengths and the stretch of the 45-s El Centro run
    (4 km) the sample is alike itself by at most 0.07 (measured). The former generator (2048 lines
    at (k - 1/2) dW over 1-80 m) came back to 0.94 at 2075 m, within every 45-s run."""
    spec = Irregularity(spectrum="china-ballastless", seed=0)
    x_lo, x_hi = -400.0, 3560.0  # the El Centro case: 45 s at 300 km/h from a 200 m approach
    p = build_profile(spec, x_lo, x_hi)
    period_m = float(p.description.split("period ")[1].split(" m")[0])
    assert period_m >= max(PERIOD_M, x_hi - x_lo)
    lags = np.arange(5 * spec.max_wavelength_m, x_hi - x_lo, 0.5)
    spectrum = SPECTRA["china-ballastless"]
    k, a, _ = random_components(spectrum, 2.0, 200.0, 0, int(round(period_m / p.dx_m)), p.dx_m)
    w = k * 2 * np.pi / period_m
    assert np.max(np.abs(lag_correlation(a**2 / 2, w, lags))) < 0.1
    # the check can fail: the former generator's lines repeat within the run
    lo, hi, n = 2 * np.pi / 80, 2 * np.pi / 1, 2048
    w_old = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    old = lag_correlation(SPECTRA["german-low"].psd(w_old), w_old, np.arange(400.0, 3960.0, 0.5))
    assert np.max(np.abs(old)) > 0.9
    # a longer run gets a longer period, never a repeated profile
    long = build_profile(spec, 0.0, 30_000.0)
    assert float(long.description.split("period ")[1].split(" m")[0]) >= 30_000.0


def test_spectral_components_discretise_the_band():
    spectrum = SPECTRA["german-low"]
    dx, m = 0.01, 2**21
    k, amplitudes, phases = random_components(spectrum, 1.0, 80.0, 0, m, dx)
    dw = 2 * np.pi / (m * dx)
    assert k[0] * dw >= 2 * np.pi / 80 and (k[0] - 1) * dw < 2 * np.pi / 80
    assert k[-1] * dw <= 2 * np.pi and (k[-1] + 1) * dw > 2 * np.pi
    np.testing.assert_allclose(amplitudes, np.sqrt(2 * s_german(k * dw) * dw), rtol=1e-12)
    assert np.all((phases >= 0) & (phases < 2 * np.pi))
    # the lines' variance is the rectangle rule of the band integral; its error is the half line at
    # each band edge, S(W_l) dW / 2 / sigma^2 = 0.2 % here (measured -0.15 %)
    assert np.sum(amplitudes**2) / 2 == pytest.approx(german_band_variance_m2(1, 80), rel=5e-3)


def test_the_fft_is_the_harmonic_sum():
    """The inverse FFT evaluates sum_k a_k cos(W_k x + phi_k) at the grid points (docs/explanation/parameters.md
    §4.2)."""
    spectrum = SPECTRA["china-ballastless"]
    dx, values = random_period(spectrum, 2.0, 200.0, seed=2)
    k, a, phi = random_components(spectrum, 2.0, 200.0, 2, len(values), dx)
    x = np.array([0.0, 1.23, 777.77, 15_000.0])
    n = np.round(x / dx).astype(int)
    direct = np.array([np.sum(a * np.cos(k * 2 * np.pi / (len(values) * dx) * (i * dx) + phi)) for i in n])
    np.testing.assert_allclose(values[n], direct, rtol=0, atol=1e-12 * np.abs(values).max())


def test_profile_does_not_depend_on_the_stretch_sampled():
    """Frequencies and phases depend on the seed and band only (docs/explanation/model.md §5): a long closed-loop
    run and a short conventional run see the same rail."""
    spec = Irregularity(spectrum="china-ballastless", seed=3)
    a = build_profile(spec, -250.0, 400.0)
    b = build_profile(spec, 150.0, 900.0)
    x = np.linspace(150.0, 400.0, 5_001)
    assert np.abs(a(x)).max() > 1e-4  # a real profile, not zeros
    np.testing.assert_allclose(a(x), b(x), rtol=0, atol=1e-12)
    i0 = int(round((150.0 - a.x0_m) / a.dx_m))
    j0 = int(round((150.0 - b.x0_m) / b.dx_m))
    na = int(round((400.0 - 150.0) / a.dx_m))
    np.testing.assert_array_equal(a.values_m[i0:i0 + na], b.values_m[j0:j0 + na])


def test_different_seeds_give_different_profiles():
    x = np.linspace(0.0, 200.0, 2_001)
    spec = {"spectrum": "china-ballastless"}
    r0 = build_profile(Irregularity(seed=0, **spec), 0.0, 200.0)(x)
    r1 = build_profile(Irregularity(seed=1, **spec), 0.0, 200.0)(x)
    irregularity._random_profile.cache_clear()  # built anew, not the process's kept profile
    again = build_profile(Irregularity(seed=0, **spec), 0.0, 200.0)(x)
    np.testing.assert_array_equal(r0, again)  # reproducible
    assert np.std(r0 - r1) > 0.5 * np.std(r0)
    assert abs(np.corrcoef(r0, r1)[0, 1]) < 0.9


def test_a_random_profile_is_kept_for_the_process_read_only():
    """Every job of a sweep's seed asks for the same profile: it is built once (one FFT of 2^21
    points) and shared, so nobody may write into it."""
    irregularity._random_profile.cache_clear()
    spec = Irregularity(spectrum="china-ballastless", seed=4)
    a = build_profile(spec, -10.0, 300.0)
    assert build_profile(Irregularity(spectrum="china-ballastless", seed=4), -10.0, 300.0) is a
    assert build_profile(spec, -10.0, 301.0) is not a  # another stretch: another profile
    assert build_profile(Irregularity(spectrum="china-ballastless", seed=5), -10.0, 300.0) is not a
    with pytest.raises(ValueError, match="read-only"):
        a.values_m[0] = 1.0
    irregularity._random_profile.cache_clear()
    np.testing.assert_array_equal(build_profile(spec, -10.0, 300.0).values_m, a.values_m)


def test_a_spectrum_left_to_the_track_must_be_resolved_first():
    with pytest.raises(TtbsimError, match="irregularity.spectrum"):
        build_profile(Irregularity(), 0.0, 10.0)


def test_harmonic_profile_is_exact():
    amplitude, wavelength = 1.5e-3, 24.0
    spec = Irregularity(spectrum="harmonic", amplitude_m=amplitude, wavelength_m=wavelength)
    p = build_profile(spec, -30.0, 120.0)
    grid = p.x0_m + p.dx_m * np.arange(len(p.values_m))
    np.testing.assert_allclose(p.values_m, amplitude * np.cos(2 * np.pi * grid / wavelength), rtol=0, atol=1e-15)
    # between grid points linear interpolation errs by at most A (2 pi/lambda)^2 dx^2 / 8
    x = np.linspace(-29.0, 119.0, 7_777)
    bound = amplitude * (2 * np.pi / wavelength) ** 2 * p.dx_m**2 / 8
    np.testing.assert_allclose(p(x), amplitude * np.cos(2 * np.pi * x / wavelength), rtol=0, atol=1.01 * bound)


def test_no_irregularity_is_zero():
    p = build_profile(Irregularity(spectrum="none"), -10.0, 10.0)
    np.testing.assert_array_equal(p(np.linspace(-10, 10, 101)), 0.0)


def test_profile_file_is_interpolated_and_must_cover_the_run(tmp_path):
    path = tmp_path / "profile.txt"
    x = np.linspace(-50.0, 150.0, 401)
    np.savetxt(path, np.column_stack([x, 1e-3 * np.sin(x / 7.0)]), header="distance_m irregularity_m")
    spec = Irregularity(spectrum="file", file=str(path))
    p = build_profile(spec, -40.0, 140.0)
    xs = np.linspace(-40.0, 140.0, 999)
    # the file's own linear interpolation, resampled at 0.01 m: error <= max|r''| h^2/8 with h = 0.5 m
    np.testing.assert_allclose(p(xs), 1e-3 * np.sin(xs / 7.0), rtol=0, atol=1e-3 / 49 * 0.25 / 8 * 1.5)
    with pytest.raises(TtbsimError, match="extend the profile"):
        build_profile(spec, -40.0, 200.0)


def test_profile_outside_its_grid_is_an_error():
    """``Profile``'s docstring: 'Outside the grid: an error.' A wheel beyond the sampled stretch
    must not read a silently extrapolated rail (docs/explanation/model.md §5: covering every x is required)."""
    p = build_profile(Irregularity(spectrum="china-ballastless", seed=0), 0.0, 100.0)
    with pytest.raises(TtbsimError, match="build the profile over every x the wheels reach"):
        p(np.array([p.x_end_m + 5.0]))
    with pytest.raises(TtbsimError, match="build the profile over every x the wheels reach"):
        p(np.array([p.x0_m - 5.0]))


def test_profiles_sampled_together_are_each_profile_alone_to_the_bit():
    """The seeds of a batch share their grid, so they share the interpolation's weights
    (irregularity.sample); each column is still its profile's own call, bit for bit, with a profile
    given twice and one on another grid among them."""
    spec = Irregularity(spectrum="china-ballastless", seed=1)
    profiles = [build_profile(spec.model_copy(update={"seed": s}), 0.0, 400.0) for s in (1, 2, 3)]
    other = irregularity.Profile(-1.0, 0.02, profiles[0].values_m[::2].copy(), "coarser")
    batch = (profiles[0], profiles[1], profiles[0], other, profiles[2])
    x = np.random.default_rng(5).uniform(0.0, 390.0, (64, 7))
    got = irregularity.sample(batch, x)
    assert got.shape == (64, 7, 5)
    for j, p in enumerate(batch):
        assert np.array_equal(got[..., j], p(x)), j
