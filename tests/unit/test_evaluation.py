"""The evaluated indicators' filters (ttbsim.indicators.evaluation): what they pass and what they stop."""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.indicators.evaluation import Evaluation, deck_lowpass_hz, evaluations
from ttbsim.scenario.load import scenario_from_dict


def test_a_20_hz_low_pass_recovers_the_peak_of_the_signal_below_it() -> None:
    """5 Hz (amplitude 1) plus 80 Hz (amplitude 1) sampled at 1 kHz: a 4th-order Butterworth at
    20 Hz, forward and backward, passes 5 Hz with gain |H|^2 = 1 / (1 + (5/20)^8) = 0.99998 and
    stops 80 Hz to |H|^2 = (20/80)^8 = 1.5e-5: the filtered peak is the 5-Hz amplitude, within 1 %
    (where the raw peak is 2)."""
    fs = 1000.0
    t = np.arange(0.0, 4.0, 1 / fs)
    x = np.sin(2 * np.pi * 5.0 * t) + np.sin(2 * np.pi * 80.0 * t + 0.3)
    ev = Evaluation("force", "lowpass", (20.0,), 4, "test")
    y = ev.apply(x, fs)
    core = slice(500, -500)  # away from the ends, where forward-backward filtering pads
    assert np.max(np.abs(x[core])) > 1.9
    assert np.max(np.abs(y[core])) == pytest.approx(1.0, rel=0.01)
    # zero phase: the 5-Hz wave is not shifted
    assert np.max(np.abs(y[core] - np.sin(2 * np.pi * 5.0 * t[core]))) < 0.01


def test_a_band_pass_keeps_its_band_and_stops_both_sides() -> None:
    fs = 200.0
    t = np.arange(0.0, 60.0, 1 / fs)
    inside = np.sin(2 * np.pi * 2.0 * t)
    x = inside + 2.0 * np.sin(2 * np.pi * 0.05 * t) + np.sin(2 * np.pi * 40.0 * t)
    y = Evaluation("carbody", "bandpass", (0.4, 10.0), 4, "test").apply(x, fs)
    core = slice(int(10 * fs), -int(10 * fs))
    assert np.max(np.abs(y[core] - inside[core])) < 0.02


def test_the_scenario_chooses_the_rules_and_zero_means_raw() -> None:
    rules = evaluations(scenario_from_dict({}))
    assert rules["force"].kind == "lowpass" and rules["force"].cutoffs_hz == (20.0,)
    assert rules["carbody"].kind == "bandpass" and rules["carbody"].cutoffs_hz == (0.4, 10.0)
    # EN 1990 A2: max(30 Hz, 1.5 f1, f3); the bare 32 m girder's f3 = 9 f1 = 53.1 Hz (docs/explanation/parameters.md
    # §6b)
    assert rules["deck"].cutoffs_hz[0] == pytest.approx(53.10, rel=1e-3)
    assert deck_lowpass_hz(scenario_from_dict({"indicators": {"deck_lowpass_hz": 40.0}})) == 40.0
    raw = evaluations(scenario_from_dict({"indicators": {"force_lowpass_hz": 0.0, "carbody_highpass_hz": 0.0,
                                                         "carbody_lowpass_hz": 0.0}}))
    assert raw["force"].kind is None and raw["carbody"].kind is None
    x = np.arange(10.0)
    assert raw["force"].apply(x, 1.0) is x
    assert evaluations(scenario_from_dict({"indicators": {"carbody_highpass_hz": 0.4, "carbody_lowpass_hz": 0.0}}
                                          ))["carbody"].kind == "highpass"


@pytest.mark.parametrize("phase", [0.0, 0.37, 1.0, 2.2])
def test_the_peak_of_a_sampled_band_limited_series_does_not_depend_on_the_samples_phase(phase: float) -> None:
    """A 53 Hz sine of amplitude 1 sampled at 1 kHz: its samples miss the crest by up to
    1 - cos(pi 53 / 1000) = 1.4 %; the quadratic vertex errs by O((f / f_s)^4), below 1e-3 here (the
    parabola's error on a cosine, (2 pi f / f_s)^4 / 96 relative at worst)."""
    from ttbsim.indicators.peaks import reduce_chunk, reduce_sampled

    f, fs = 53.1, 1000.0
    t = np.arange(0.0, 0.05, 1 / fs)
    x = np.stack([np.sin(2 * np.pi * f * t + phase), 150e3 - 20e3 * np.cos(2 * np.pi * f * t + phase)], axis=1)
    bound = (2 * np.pi * f / fs) ** 4 / 96
    assert bound < 1e-3
    assert reduce_sampled(x[:, :1], "max_abs")[0] == pytest.approx(1.0, rel=bound)
    assert reduce_sampled(x[:, :1], "max")[0] == pytest.approx(1.0, rel=bound)
    assert reduce_sampled(x[:, 1:], "min")[0] == pytest.approx(130e3, rel=bound)
    assert reduce_sampled(x[:, 1:], "max")[0] == pytest.approx(170e3, rel=bound)
    # never below what the samples show; an extreme at the end is left as sampled
    assert reduce_sampled(x, "max")[0] >= reduce_chunk(x, "max")[0]
    ramp = np.linspace(0.0, 1.0, 11)[:, None]
    assert reduce_sampled(ramp, "max")[0] == 1.0 and reduce_sampled(ramp, "min")[0] == 0.0
