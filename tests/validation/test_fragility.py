"""The fragility fit (ttbsim.fragility) on data drawn from a known lognormal fragility.

The oracle: P(exceed | a) = Phi(ln(a / theta) / beta) with theta = 0.5 g, beta = 0.4, sampled at 10
amplitudes (0.1-1.0 g) with 30 trials each, each trial index one "record" (it brings one job at every
amplitude, as a record does in a sweep). Two properties are held:

- coverage: over 100 independent data sets the 90 % bootstrap interval (basic, over records, each its
  own event: ttbsim.ida) holds the true theta, and the true beta, in at least 80 of them (the issue's
  bar). The expected count is 90 and its binomial standard deviation 3. Measured with these seeds:
  theta 85, beta 88 (the BCa interval this fit had before the cluster bootstrap held 86 and 80).
- the fit is the likelihood's maximum: a direct scipy.optimize fit (Nelder-Mead, no gradient, from
  another start) of the binomial likelihood written here from scipy.stats agrees within 1e-4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

from ttbsim.fragility import fit_fragility, fit_lognormal, probability

THETA_G, BETA = 0.5, 0.4
AMPLITUDES_G = np.round(0.1 * np.arange(1, 11), 10)
TRIALS = 30


def draw(rng: np.random.Generator, floor: float = 0.0) -> tuple[list[str], list[float], list[float]]:
    """One data set: TRIALS records, each with one job at every amplitude; value 1 = exceeded, 0 = not."""
    p = probability(AMPLITUDES_G, THETA_G, BETA, floor)
    records, amplitudes, values = [], [], []
    for i in range(TRIALS):
        exceeded = rng.random(len(AMPLITUDES_G)) < p
        records += [f"record{i}"] * len(AMPLITUDES_G)
        amplitudes += AMPLITUDES_G.tolist()
        values += exceeded.astype(float).tolist()
    return records, amplitudes, values


def direct_fit(amplitudes, trials, exceed, floor=0.0) -> tuple[float, float]:
    def nll(x):
        p = floor + (1 - floor) * stats.norm.cdf(np.log(amplitudes / math.exp(x[0])) / math.exp(x[1]))
        return -np.sum(stats.binom.logpmf(exceed, trials, np.clip(p, 1e-300, 1 - 1e-16)))

    res = optimize.minimize(nll, np.log([0.3, 0.7]), method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})
    return math.exp(res.x[0]), math.exp(res.x[1])


@pytest.mark.slow  # a statistical coverage check: the tier run apart (docs/explanation/checks.md)
def test_the_bootstrap_interval_covers_the_true_fragility() -> None:
    rng = np.random.default_rng(20261217)
    theta_in = beta_in = 0
    for rep in range(100):
        records, amplitudes, values = draw(rng)
        f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.5, n_bootstrap=200, seed=rep)
        assert f.kind == "fit"
        theta_in += f.theta_interval_g[0] <= THETA_G <= f.theta_interval_g[1]
        beta_in += f.beta_interval[0] <= BETA <= f.beta_interval[1]
    assert theta_in >= 80 and beta_in >= 80, (theta_in, beta_in)


def test_the_fit_is_the_maximum_of_the_binomial_likelihood() -> None:
    rng = np.random.default_rng(7)
    for floor in (0.0, 0.1):
        records, amplitudes, values = draw(rng, floor)
        # ten jobs without earthquake, one of them exceeding for the floor of 0.1, none for 0
        baseline = [1.0] + [0.0] * 9 if floor else [0.0] * 10
        f = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=0.5, baseline=baseline, n_bootstrap=10)
        assert f.floor == floor
        theta, beta = direct_fit(f.amplitudes_g, f.trials, f.exceed, floor)
        assert abs(f.theta_g - theta) < 1e-4 and abs(f.beta - beta) < 1e-4, (f.theta_g, theta, f.beta, beta)
        # and the fit recovers the truth roughly (300 trials: theta within 20 %, beta within 50 %)
        assert abs(f.theta_g / THETA_G - 1) < 0.2 and abs(f.beta / BETA - 1) < 0.5


def test_fit_lognormal_on_exact_fractions_returns_the_parameters() -> None:
    # counts that are exactly n P(a): the likelihood's maximum is the truth (to the optimiser's tolerance)
    n = np.full(len(AMPLITUDES_G), 1e6)
    z = n * probability(AMPLITUDES_G, THETA_G, BETA)
    theta, beta = fit_lognormal(AMPLITUDES_G, n, z)
    assert abs(theta - THETA_G) < 1e-6 and abs(beta - BETA) < 1e-6
