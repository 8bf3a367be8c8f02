"""The IDA fit (ttbsim.ida) on synthetic clustered IDA data (tests/validation/clustered.py), and its
parts against their oracles: the first crossing against the interpolation formula, the censored fit
against scipy.stats.norm.fit on scipy.stats.CensoredData.

Coverage over 200 data sets (the issue's bar is 80 % for a 90 % interval; the count's binomial
standard deviation at 90 % is 4): the measured counts with these seeds are written beside the
assertions, and the README's Fragility section quotes them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from ttbsim.ida import censored_normal_fit, crossings, first_crossing, fit_ida

from .clustered import BETA, BETA_SEED, REPS, THETA_G, draw


@pytest.fixture(scope="module")
def coverage() -> dict[str, int]:
    rng = np.random.default_rng(20261223)
    held = dict.fromkeys(("ida_theta", "ida_beta", "ida_beta_record"), 0)
    for rep in range(REPS):
        events, records, seeds, amplitudes, values = draw(rng)
        f = fit_ida(crossings(records, events, seeds, amplitudes, values, 1.0), n_bootstrap=200, seed=rep)
        assert f.kind == "fit" and f.n_events == 5 and f.n_records == 12
        held["ida_theta"] += f.theta_interval[0] <= THETA_G <= f.theta_interval[1]
        held["ida_beta"] += f.beta_interval[0] <= BETA <= f.beta_interval[1]
        beta_r = math.sqrt(BETA ** 2 - BETA_SEED ** 2)
        held["ida_beta_record"] += f.beta_record_interval[0] <= beta_r <= f.beta_record_interval[1]
    return held


@pytest.mark.slow  # a statistical coverage check: the tier run apart (docs/explanation/checks.md)
def test_the_ida_intervals_hold_theta_and_beta_over_clustered_data(coverage: dict[str, int]) -> None:
    # measured with these seeds: theta 171, beta 183, beta_record 183 of 200 (without the sqrt(G/(G-1))
    # factor: 164, 180, 181)
    assert coverage["ida_theta"] >= 0.80 * REPS, coverage
    assert coverage["ida_beta"] >= 0.80 * REPS, coverage
    assert coverage["ida_beta_record"] >= 0.80 * REPS, coverage


def test_first_crossing_interpolates_in_ln_amplitude_and_keeps_the_first() -> None:
    # v crosses 1 between 0.2 and 0.3 g, falls back below at 0.4 g and crosses again at 0.5 g
    c = first_crossing([0.1, 0.2, 0.3, 0.4, 0.5], [0.2, 0.8, 1.3, 0.9, 1.5], 1.0)
    expected = math.log(0.2) + (1.0 - 0.8) / (1.3 - 0.8) * math.log(0.3 / 0.2)
    assert c.kind == "interpolated" and c.low == c.high == pytest.approx(expected, abs=1e-12)
    assert first_crossing([0.1, 0.2], [1.2, 2.0], 1.0).kind == "at-or-below"
    assert first_crossing([0.1, 0.2], [0.2, 0.9], 1.0).low == pytest.approx(math.log(0.2))
    count = first_crossing([0.1, 0.2, 0.3], [0, 0, 2], 0.5, count=True)
    assert count.kind == "bracketed" and (count.low, count.high) == (math.log(0.2), math.log(0.3))


def test_the_censored_fit_is_the_censored_likelihoods_maximum() -> None:
    # scipy.stats.norm.fit on CensoredData is the oracle; ours adds the (n - 1) factor to sigma
    rng = np.random.default_rng(7)
    x = rng.normal(-0.5, 0.4, 40)
    right = np.full(6, 0.0)
    interval = np.array([[-0.9, -0.7], [-0.3, -0.1]])
    low = np.concatenate([x, right, interval[:, 0]])
    high = np.concatenate([x, np.full(6, np.inf), interval[:, 1]])
    mu, sigma = censored_normal_fit(low, high)
    data = stats.CensoredData(uncensored=x, right=right, interval=interval)
    mu_ref, sigma_ref = stats.norm.fit(data)
    n = low.size
    assert mu == pytest.approx(mu_ref, abs=1e-4)
    assert sigma == pytest.approx(sigma_ref * math.sqrt(n / (n - 1)), abs=1e-4)
    exact_mu, exact_sigma = censored_normal_fit(x, x)
    assert (exact_mu, exact_sigma) == pytest.approx((np.mean(x), np.std(x, ddof=1)), abs=1e-12)
