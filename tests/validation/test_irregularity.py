"""Track irregularity: the German low-interference spectrum, its sampled variance, and the
properties of a profile that both bridge models rely on (MODEL.md §5, PARAMETERS.md §4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from ttbsim.errors import TtbsimError
from ttbsim.excitation.irregularity import band_variance_m2, build_profile, german_spectrum, random_components
from ttbsim.scenario.schema import Irregularity

# PARAMETERS.md §4.1, German high-speed vertical profile, low interference (Guo et al. 2012)
A_V, W_C, W_R = 4.032e-7, 0.8246, 0.0206


def s_german(w):
    """S(W) = A_v W_c^2 / ((W^2 + W_r^2)(W^2 + W_c^2)), m^2/(rad/m), one-sided."""
    return A_V * W_C**2 / ((w**2 + W_R**2) * (w**2 + W_C**2))


def test_spectrum_and_band_variance():
    w = np.array([0.01, 0.1, 0.8246, 3.0])
    np.testing.assert_allclose(german_spectrum(w), s_german(w), rtol=1e-14)
    lo, hi = 2 * np.pi / 80, 2 * np.pi / 1
    integral, _ = quad(s_german, lo, hi, epsabs=0, epsrel=1e-12, limit=200)
    assert band_variance_m2(1, 80) == pytest.approx(integral, rel=1e-9)
    # PARAMETERS.md §4.1 table (3 significant digits): 2.07 mm (1-80 m), 2.57 mm (2-120 m)
    assert np.sqrt(band_variance_m2(1, 80)) == pytest.approx(2.07e-3, rel=2.5e-3)
    assert np.sqrt(band_variance_m2(2, 120)) == pytest.approx(2.57e-3, rel=2.5e-3)
    # high interference scales with A_v: 3.39 mm
    assert np.sqrt(band_variance_m2(1, 80, a_v=1.080e-6)) == pytest.approx(3.39e-3, rel=2.5e-3)


def test_spectral_components_discretise_the_band():
    spec = Irregularity()
    amplitudes, omegas, phases = random_components(spec)
    n = spec.n_frequencies
    lo, hi = 2 * np.pi / 80, 2 * np.pi / 1
    dw = (hi - lo) / n
    np.testing.assert_allclose(omegas, lo + (np.arange(n) + 0.5) * dw, rtol=1e-14)
    np.testing.assert_allclose(amplitudes, np.sqrt(2 * s_german(omegas) * dw), rtol=1e-12)
    assert np.all((phases >= 0) & (phases < 2 * np.pi))
    # the midpoint sum of a^2/2 is the variance of an infinitely long sample: 2048 lines, 0.2 %
    assert np.sum(amplitudes**2) / 2 == pytest.approx(band_variance_m2(1, 80), rel=2e-3)


def test_sample_variance_of_a_long_profile():
    """10 km of seed 0: the line spacing dW = 3e-3 rad/m beats over 2.1 km, so 10 km holds five
    beats and the cross terms average down to below 1 % of the variance (measured 0.7 %; 1.2 % at
    20 km, which costs twice the time); 5 % leaves room for that sampling error."""
    profile = build_profile(Irregularity(seed=0), 0.0, 10_000.0)
    r = profile.values_m
    assert len(r) > 990_000  # the grid is 0.01 m
    assert abs(r.mean()) < 0.05 * r.std()
    assert r.var() == pytest.approx(band_variance_m2(1, 80), rel=0.05)
    assert r.std() == pytest.approx(2.07e-3, rel=0.05)  # PARAMETERS.md §4.1


def test_profile_does_not_depend_on_the_stretch_sampled():
    """Frequencies and phases depend on the seed and band only (MODEL.md §5): a long closed-loop
    run and a short conventional run see the same rail."""
    spec = Irregularity(seed=3)
    a = build_profile(spec, -250.0, 400.0)
    b = build_profile(spec, 150.0, 900.0)  # grids aligned: 400 m = 40 000 steps of 0.01 m
    x = np.linspace(150.0, 400.0, 5_001)
    assert np.abs(a(x)).max() > 1e-4  # a real profile, not zeros
    np.testing.assert_allclose(a(x), b(x), rtol=0, atol=1e-12)
    # also at the grid points themselves
    na = int(round((400.0 - 150.0) / a.dx_m))
    i0 = int(round((150.0 - a.x0_m) / a.dx_m))
    np.testing.assert_allclose(a.values_m[i0:i0 + na], b.values_m[:na], rtol=0, atol=1e-12)


def test_different_seeds_give_different_profiles():
    x = np.linspace(0.0, 200.0, 2_001)
    r0 = build_profile(Irregularity(seed=0), 0.0, 200.0)(x)
    r1 = build_profile(Irregularity(seed=1), 0.0, 200.0)(x)
    again = build_profile(Irregularity(seed=0), 0.0, 200.0)(x)
    np.testing.assert_array_equal(r0, again)  # reproducible
    # independent samples: the difference is as large as the profiles themselves
    assert np.std(r0 - r1) > 0.5 * np.std(r0)
    assert abs(np.corrcoef(r0, r1)[0, 1]) < 0.9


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
    must not read a silently extrapolated rail (MODEL.md §5: covering every x is required)."""
    p = build_profile(Irregularity(seed=0), 0.0, 100.0)
    with pytest.raises((TtbsimError, ValueError, IndexError)):
        p(np.array([p.x_end_m + 5.0]))
    with pytest.raises((TtbsimError, ValueError, IndexError)):
        p(np.array([p.x0_m - 5.0]))
