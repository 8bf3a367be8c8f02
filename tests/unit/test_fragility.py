"""ttbsim.fragility's cases without a fit, the floor, the counts and the band (the fit itself:
tests/validation/test_fragility.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ttbsim.fragility import describe, fit_fragility, probability

AMPS = [0.2, 0.4, 0.6]


def trials(values_by_amplitude: dict[float, list[float]]) -> dict[str, list]:
    """The records, amplitudes and values of :func:`jobs`, as fit_fragility's keywords."""
    records, amplitudes, values = jobs(values_by_amplitude)
    return {"records": records, "amplitudes_g": amplitudes, "values": values}


def jobs(values_by_amplitude: dict[float, list[float]]):
    records, amplitudes, values = [], [], []
    for a, vs in values_by_amplitude.items():
        for i, v in enumerate(vs):
            records.append(f"r{i}")
            amplitudes.append(a)
            values.append(v)
    return records, amplitudes, values


def test_none_or_all_exceeding_is_said_and_not_fitted() -> None:
    none = fit_fragility(**trials({a: [0.1, 0.2, 0.3] for a in AMPS}), limit=0.6)
    assert none.kind == "none-exceed" and math.isnan(none.theta_g) and none.trials.tolist() == [3, 3, 3]
    assert describe(none) == "no fit: none of the 9 finished jobs exceeds the limit up to 0.6 g"
    every = fit_fragility(**trials({a: [0.7, 0.8, 0.9] for a in AMPS}), limit=0.6)
    assert every.kind == "all-exceed" and describe(every).startswith("no fit: all 9 finished jobs exceed")
    # the irregularity alone exceeding it in every job without earthquake: no earthquake curve to fit
    alone = fit_fragility(**trials({0.2: [0.1, 0.9], 0.4: [0.2, 0.9]}), limit=0.6, baseline=[0.7, 0.8])
    assert alone.kind == "without-earthquake" and alone.floor == 1.0
    nothing = fit_fragility(**trials({0.2: [math.nan], 0.4: [math.nan]}), limit=0.6)
    assert nothing.kind == "no-data" and nothing.trials.sum() == 0


def test_a_value_at_the_limit_does_not_exceed_it_and_failures_are_counted_apart() -> None:
    f = fit_fragility(**trials({0.2: [0.6, 0.5], 0.4: [0.61, 0.5]}), limit=0.6, failed_amplitudes_g=[0.4, 0.4])
    assert f.exceed.tolist() == [0, 1] and f.trials.tolist() == [2, 2] and f.excluded.tolist() == [0, 2]


def test_the_floor_is_the_fraction_of_baselines_exceeding_and_the_curve_starts_there() -> None:
    rng = np.random.default_rng(3)
    a = np.repeat([0.1, 0.2, 0.4, 0.8], 20)
    p = probability(a, 0.3, 0.5, 0.25)
    values = (rng.random(len(a)) < p).astype(float)
    records = [f"r{i % 20}" for i in range(len(a))]
    f = fit_fragility(records, amplitudes_g=a, values=values, limit=0.5, baseline=[1, 0, 0, 0], n_bootstrap=50)
    assert f.kind == "fit" and f.floor == 0.25
    assert f.curve(1e-9) == 0.25  # P(0) = p0
    lo, hi = f.band(np.array([0.1, 0.3, 0.8]))
    fitted = f.curve(np.array([0.1, 0.3, 0.8]))
    assert np.all(lo <= fitted + 1e-12) and np.all(fitted <= hi + 1e-12) and np.all(lo >= 0.25 - 1e-12)
    # the bootstrap is seeded: the same report twice
    again = fit_fragility(records, amplitudes_g=a, values=values, limit=0.5, baseline=[1, 0, 0, 0], n_bootstrap=50)
    assert again.theta_interval_g == f.theta_interval_g


def test_the_bootstrap_resamples_records_not_jobs() -> None:
    # of four records r0 exceeds at every amplitude, r1 at the highest, the others never: a resample has
    # no exceedance when it misses both, (2/4)^4 = 6.25 % of resamples; resampling the 12 jobs instead
    # would miss all 4 exceeding ones in only (8/12)^12 = 0.77 %
    records, amplitudes, values = jobs({0.2: [0.9, 0.1, 0.1, 0.1], 0.4: [0.9, 0.1, 0.1, 0.1],
                                        0.6: [0.9, 0.9, 0.1, 0.1]})
    f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.6, n_bootstrap=400)
    assert f.kind == "fit" and f.exceed.tolist() == [1, 1, 2]
    without = float(np.mean(np.isposinf(f.bootstrap[:, 0])))
    assert 0.03 < without < 0.10, without  # 400 draws: 0.0625 +- 0.012 (1 sd); jobs would give 0.008


def test_a_median_beyond_the_tested_amplitudes_is_called_an_extrapolation() -> None:
    from ttbsim.indicators.limits import LIMITS
    from ttbsim.report.fragility import FragilityResult, sentence

    lim = next(lim for lim in LIMITS if lim.key == "wheel_lift_off_count")
    # 2 of 10 records exceed at 0.8 g, 3 at 1.0 g: P never reaches one half within the tested range
    records = [f"r{i}" for i in range(10)] * 3
    amplitudes = [0.6] * 10 + [0.8] * 10 + [1.0] * 10
    values = [0] * 10 + [1, 1] + [0] * 8 + [1, 1, 1] + [0] * 7
    f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.0, n_bootstrap=50)
    assert f.kind == "fit" and f.theta_g > 1.0
    text = sentence(FragilityResult(lim, 300.0, f, (), (), ()), explicit_at=False)
    assert "beyond the largest amplitude tested (1 g): the fitted curve's extrapolation" in text
    inside = fit_fragility(records, amplitudes_g=amplitudes, values=[0] * 10 + [1] * 6 + [0] * 4 + [1] * 9 + [0],
                           limit=0.0, n_bootstrap=50)
    assert inside.theta_g < 1.0
    assert "extrapolation" not in sentence(FragilityResult(lim, 300.0, inside, (), (), ()), explicit_at=False)


def test_a_probability_below_every_observed_exceedance_is_labelled_the_fits_tail() -> None:
    from ttbsim.indicators.limits import LIMITS
    from ttbsim.report.fragility import FragilityResult, probability_text

    lim = next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated")
    records = [f"r{i}" for i in range(10)] * 3
    amplitudes = [0.4] * 10 + [0.6] * 10 + [0.8] * 10
    values = [0.1] * 10 + [0.7] * 3 + [0.1] * 7 + [0.7] * 8 + [0.1] * 2  # none exceeds at 0.4 g
    f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.6, n_bootstrap=50)
    at = (0.2, 0.4, 0.6)
    r = FragilityResult(lim, 300.0, f, at, tuple(float(x) for x in f.curve(np.array(at))),
                        tuple((0.0, 1.0) for _ in at))
    texts = [probability_text(r, i) for i in range(3)]
    assert ["fit's tail" in t for t in texts] == [True, True, False]
    # where nothing exceeds, the bound the 10 independent records give: 1 - 0.05^(1/10) = 25.9 %
    bound = f"P ≤ {100 * (1 - 0.05 ** 0.1):.0f} % (95 %, 10 independent events)"
    assert [bound in t for t in texts] == [True, True, False], texts
    assert "none of 10 jobs at 0.4 g" in texts[0]
    from ttbsim.report.fragility import sentence

    text = sentence(r, explicit_at=True)
    assert "at 0.2 g (the fit's tail; none of 10 jobs at 0.4 g" in text and "at 0.4 g (the fit's tail;" in text
    assert "at 0.6 g (the fit's tail" not in text


def test_exceedances_at_one_amplitude_are_flagged_as_not_resolving_the_fit() -> None:
    from ttbsim.indicators.limits import LIMITS
    from ttbsim.report.fragility import FragilityResult, sentence

    records = [f"r{i}" for i in range(10)] * 3
    amplitudes = [0.6] * 10 + [0.8] * 10 + [1.0] * 10
    values = [0.1] * 20 + [0.7] * 3 + [0.1] * 7  # three jobs exceed, all at 1.0 g
    f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.6, n_bootstrap=20)
    assert f.kind == "unresolved" and f.at_bound.startswith("every exceedance is at one amplitude (1 g)")
    assert math.isnan(f.theta_g) and math.isnan(f.beta)  # no number the data cannot give
    lim = next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated")
    r = FragilityResult(lim, 300.0, f, (1.0,), (math.nan,), ((math.nan, math.nan),))
    text = sentence(r, explicit_at=False)
    assert "cannot resolve both θ and β" in text and "θ =" not in text and "β =" not in text
    spread = fit_fragility(records, amplitudes_g=amplitudes,
                           values=[0.1] * 10 + [0.7] * 2 + [0.1] * 8 + [0.7] * 5 + [0.1] * 5, limit=0.6, n_bootstrap=20)
    assert spread.at_bound == ""


def test_a_fit_on_one_event_prints_no_interval_rather_than_nan() -> None:
    """With one earthquake there is nothing to resample: the table and the probabilities say so in words
    (they printed "nan–nan" and "—–—")."""
    from ttbsim.indicators.limits import LIMITS
    from ttbsim.report.fragility import FragilityResult, probability_text

    f = fit_fragility(["A"] * 12, amplitudes_g=[0.2] * 4 + [0.4] * 4 + [0.8] * 4,
                      values=[0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0], limit=0.5, n_bootstrap=20)
    assert f.kind == "fit" and math.isnan(f.theta_interval_g[0])
    text = describe(f)
    assert "no interval: one event" in text and "nan" not in text
    lim = next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated")
    r = FragilityResult(lim, 300.0, f, (0.4,), (0.5,), ((math.nan, math.nan),))
    shown = probability_text(r, 0)
    assert "no interval" in shown and "—–—" not in shown and "nan" not in shown


def _lrr():
    from ttbsim.indicators.limits import LIMITS

    return next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated")


@pytest.mark.parametrize("values_by_amplitude, says", [
    ({0.3: [0.1, 0.7, 0.1, 0.7]}, "one amplitude (0.3 g): one observed fraction, 2 of 4, cannot resolve θ and β"),
    ({0.2: [0.1] * 4, 0.4: [0.7] * 4, 0.6: [0.7] * 4},
     "the jobs pass from none to all exceeding between 0.2 and 0.4 g: θ lies there, and β, the spread, is not"),
    ({0.2: [0.7, 0.1, 0.1, 0.1], 0.4: [0.7, 0.1, 0.1, 0.1], 0.6: [0.7, 0.1, 0.1, 0.1]},
     "the probability hardly grows with the PGA over the tested range: θ and β are not resolved"),
])
def test_what_the_data_cannot_identify_gets_words_and_no_number(values_by_amplitude, says: str) -> None:
    """One amplitude reported θ = the amplitude and β = 0.50, the optimiser's start; a fit at a bound
    printed the bound (β = 0.01 or 10.00, θ from 0.00 to inf) in the conclusions."""
    from ttbsim.report.fragility import FragilityResult, sentence

    f = fit_fragility(**trials(values_by_amplitude), limit=0.6, n_bootstrap=20)
    assert f.kind == "unresolved" and not f.fitted and math.isnan(f.theta_g) and math.isnan(f.beta)
    assert describe(f) == f"no fit: {f.at_bound}" and says in f.at_bound
    r = FragilityResult(_lrr(), 300.0, f, (0.3,), (math.nan,), ((math.nan, math.nan),))
    text = sentence(r, explicit_at=True)
    assert says in text and "θ =" not in text and "β =" not in text and "inf" not in text


def test_the_sentence_says_where_the_curve_is_halfway_from_its_floor() -> None:
    """With a floor p0 the curve is p0 + (1 - p0)/2 at θ, not one half."""
    from ttbsim.report.fragility import FragilityResult, sentence

    rng = np.random.default_rng(3)
    a = np.repeat([0.1, 0.2, 0.4, 0.8], 40)  # 40 a level: with 20 a step at 0.4 g is not excluded
    values = (rng.random(len(a)) < probability(a, 0.3, 0.5, 0.5)).astype(float)
    records = [f"r{i % 20}" for i in range(len(a))]
    f = fit_fragility(records, amplitudes_g=a, values=values, limit=0.5, baseline=[1, 0], n_bootstrap=20)
    assert f.kind == "fit" and f.floor == 0.5
    assert f.curve(f.theta_g) == pytest.approx(0.75)  # the words below say what the model gives
    text = sentence(FragilityResult(_lrr(), 300.0, f, (0.4,), (0.5,), ((0.4, 0.6),)), explicit_at=False)
    assert "halfway from the floor 50 % to 1 (P = 75 %) at a PGA of θ" in text and "one half" not in text
    none = fit_fragility(records, amplitudes_g=a, values=values, limit=0.5, baseline=[0, 0], n_bootstrap=20)
    assert "reaches one half at a PGA of θ" in sentence(FragilityResult(_lrr(), 300.0, none, (0.4,), (0.5,),
                                                                        ((0.4, 0.6),)), explicit_at=False)


def test_a_spread_the_likelihood_cannot_tell_from_a_step_is_unresolved() -> None:
    """One record, two seeds: 1 of 2 exceed at 0.05 g, all above (or none, none, 1 of 2, all). The
    likelihood is flat towards β = 0, so the optimiser stopped on the ridge (β = 0.09, θ = 0.05 g were
    printed) short of the bound the old check looked for."""
    for by_amplitude, baseline in (({0.05: [0.7, 0.1], 0.1: [0.7, 0.7], 0.2: [0.7, 0.7], 0.3: [0.7, 0.7]}, []),
                                   ({0.05: [0.1, 0.1], 0.1: [0.1, 0.1], 0.2: [0.7, 0.1], 0.3: [0.7, 0.7]}, []),
                                   # a step above a floor of 1/2: a local search at β's bound missed its tread
                                   ({0.05: [0.1, 0.7], 0.1: [0.7, 0.7], 0.2: [0.7, 0.7], 0.3: [0.7, 0.7]},
                                    [0.7, 0.1])):
        f = fit_fragility(**trials(by_amplitude), limit=0.6, baseline=baseline, n_bootstrap=20)
        assert f.kind == "unresolved" and "β is not resolved" in f.at_bound, f
        assert math.isnan(f.theta_g) and math.isnan(f.beta) and "β =" not in f.at_bound
    # twenty records on four amplitudes: the same rule leaves a real spread alone
    rng = np.random.default_rng(3)
    a = np.repeat([0.1, 0.2, 0.4, 0.8], 20)
    values = (rng.random(len(a)) < probability(a, 0.3, 0.5)).astype(float)
    f = fit_fragility([f"r{i % 20}" for i in range(len(a))], amplitudes_g=a, values=values, limit=0.5, n_bootstrap=20)
    assert f.kind == "fit" and 0.3 < f.beta < 0.7


def test_an_interval_without_an_upper_end_says_so() -> None:
    from ttbsim.fragility import interval_text

    assert interval_text(0.04, math.inf) == "0.04 and above (unbounded)"
    assert interval_text(math.nan, 0.3) == "no interval" and interval_text(0.1, 0.25) == "0.10–0.25"


@pytest.mark.parametrize("values, kind", [
    ([0.1] * 20 + [0.7] * 2 + [0.1] * 8, "unresolved"),   # every exceedance at one amplitude
    ([0.1] * 30, "none-exceed"),
])
def test_a_fit_the_data_cannot_resolve_still_bounds_by_the_events(values, kind) -> None:
    """Ten records of four earthquakes: where nothing exceeds, the bound counts the 4 events (53 %), not
    the 10 records (26 %), whatever the fit's kind (the far-field report gave the lift height's
    unresolved fit 21 records' 13 % where the resolved ones said 13 events' 21 %)."""
    from ttbsim.indicators.limits import LIMITS
    from ttbsim.report.fragility import FragilityResult, bound_text

    lim = next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated")
    records = [f"r{i}" for i in range(10)] * 3
    events = [f"e{i % 4}" for i in range(10)] * 3
    amplitudes = [0.4] * 10 + [0.6] * 10 + [0.8] * 10
    f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.6, n_bootstrap=20, events=events)
    assert f.kind == kind and f.n_events == 4
    r = FragilityResult(lim, 300.0, f, (0.4,), (math.nan,), ((math.nan, math.nan),))
    bound = f"P ≤ {100 * (1 - 0.05 ** 0.25):.0f} % (95 %, 4 independent events)"
    assert bound_text(r, 0) == f"none of 10 jobs at 0.4 g: {bound}"
