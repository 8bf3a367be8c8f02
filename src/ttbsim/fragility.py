"""Fragility curves: the probability that an indicator exceeds its limit, against the vertical PGA.

The model (a lognormal fragility function, the form of the earthquake-derailment literature, e.g.
Jin et al. 2016, J. Sound Vib. 383; Baker 2015, Earthquake Spectra 31(1)):

    P(exceed | a) = p0 + (1 - p0) Phi(ln(a / theta) / beta),

theta the median PGA (g) and beta the logarithmic standard deviation of the earthquake's part;
p0 is the floor, the fraction of the no-earthquake jobs (one per irregularity seed) that already
exceed the limit, known from them and held fixed (p0 = 0 when the irregularity alone never does).

The fit is Baker's (2015) maximum likelihood on binomial counts: at each tested amplitude a_j, n_j
jobs finished (records × irregularity seeds) and z_j of them exceeded the limit; theta and beta
maximise

    sum_j  z_j ln P(a_j) + (n_j - z_j) ln(1 - P(a_j))

(scipy.optimize.minimize on ln theta, ln beta; scipy.special.log_ndtr keeps the tails exact).

The confidence comes from a cluster bootstrap (ttbsim.ida.cluster_bootstrap): the events (earthquakes)
are drawn with replacement, then records within each drawn event, each record bringing all its jobs
(every amplitude and seed), and the fit is repeated. Records, not jobs, are the smallest unit
because the jobs of one record are not independent (its frequency content drives all of them), and
records of one earthquake are not independent either (they share its source); without events, every
record is its own. The 90 % intervals of theta and beta are the basic bootstrap intervals of ln theta
and ln beta, the band of the curve the pointwise percentiles of the resampled curves (ttbsim.ida,
which says why each; the coverage on independent records is held by tests/validation/test_fragility.py, on
clustered IDA data by tests/validation/test_ida.py).

Where every job or no job exceeds the limit, there is nothing to fit (the likelihood has no
maximum); where the data cannot identify θ and β (one amplitude; a fit that runs to a bound of the
parameters: a step from none to all exceeding, a probability that hardly grows or is near its top
from the first amplitude; every exceedance at one amplitude) the fit's numbers would be its bounds or
its start. Both cases say so (``kind``, and ``at_bound`` for the second) and carry no parameters.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

from ttbsim.ida import basic_interval, cluster_bootstrap

#: Bounds of the fit, so that a sample with every job below (above) some amplitude and above (below)
#: the next, which the likelihood would fit by beta -> 0, stays finite: beta in [0.01, 10], theta
#: within a factor of 100 of the tested range. A fit at a bound is not a result (kind "unresolved").
BETA_BOUNDS = (0.01, 10.0)
THETA_RANGE = 100.0

#: The confidence of the intervals and the number of bootstrap samples.
CONFIDENCE = 0.90
N_BOOTSTRAP = 1000


def probability(amplitude_g: np.ndarray | float, theta_g: float, beta: float, floor: float = 0.0) -> np.ndarray:
    """P(exceed | a) of the model (see the module docstring); 0 g gives the floor."""
    a = np.asarray(amplitude_g, dtype=float)
    with np.errstate(divide="ignore"):
        u = (np.log(a) - math.log(theta_g)) / beta
    return floor + (1.0 - floor) * special.ndtr(u)


def negative_log_likelihood(params: np.ndarray, amplitudes_g: np.ndarray, trials: np.ndarray, exceed: np.ndarray,
                            floor: float = 0.0) -> float:
    """-ln L of (ln theta, ln beta) on binomial counts (the binomial coefficients left out: constant)."""
    return _nll_and_gradient(params, amplitudes_g, trials, exceed, floor)[0]


_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)


def _nll_and_gradient(params: np.ndarray, amplitudes_g: np.ndarray, trials: np.ndarray, exceed: np.ndarray,
                      floor: float) -> tuple[float, np.ndarray]:
    """-ln L and its gradient in (ln theta, ln beta): with u = (ln a - ln theta) / beta,
    d ln P / du = (1 - p0) phi(u) / P and d ln(1 - P) / du = -phi(u) / Phi(-u), all in logarithms."""
    ln_theta, ln_beta = params
    beta = math.exp(ln_beta)
    u = (np.log(amplitudes_g) - ln_theta) / beta
    log_phi = -0.5 * u * u - _LOG_SQRT_2PI
    log_tail = special.log_ndtr(-u)                                      # ln Phi(-u)
    log_below = log_tail + math.log1p(-floor)                            # ln(1 - P)
    if floor > 0.0:
        log_above = np.logaddexp(math.log(floor), math.log1p(-floor) + special.log_ndtr(u))
    else:
        log_above = special.log_ndtr(u)                                  # ln P
    below = trials - exceed
    nll = -float(np.sum(exceed * log_above + below * log_below))
    d_u = -(exceed * np.exp(math.log1p(-floor) + log_phi - log_above) - below * np.exp(log_phi - log_tail))
    return nll, np.array([float(np.sum(d_u)) * (-1.0 / beta), float(np.sum(d_u * -u))])


def fit_lognormal(amplitudes_g: np.ndarray, trials: np.ndarray, exceed: np.ndarray, floor: float = 0.0,
                  start: tuple[float, float] | None = None) -> tuple[float, float]:
    """theta (g) and beta by maximum likelihood on the counts (amplitudes > 0 with trials > 0).

    ``start`` (theta, beta) seeds the optimiser (the bootstrap starts from the full sample's fit);
    by default theta starts at the amplitude nearest an observed fraction of one half, beta at 0.5.
    """
    a = np.asarray(amplitudes_g, dtype=float)
    n = np.asarray(trials, dtype=float)
    z = np.asarray(exceed, dtype=float)
    keep = (n > 0) & (a > 0)
    a, n, z = a[keep], n[keep], z[keep]
    if start is None:
        fraction = (z / n - floor) / max(1.0 - floor, 1e-12)
        start = (float(a[np.argmin(np.abs(fraction - 0.5))]), 0.5)
    lo, hi = math.log(a.min() / THETA_RANGE), math.log(a.max() * THETA_RANGE)
    x0 = np.array([min(max(math.log(start[0]), lo), hi), min(max(math.log(start[1]), math.log(BETA_BOUNDS[0])),
                                                               math.log(BETA_BOUNDS[1]))])
    # SLSQP: as exact as L-BFGS-B here (tests/validation/test_fragility.py) at about a twentieth of its
    # cost under scipy 1.17 (1.5 against 31 ms a fit), which the bootstrap's thousand refits pay
    scale = 1.0 / float(n.sum())  # -ln L per trial: the same optimum, a tolerance that means the same at any size

    def objective(x: np.ndarray, *args) -> tuple[float, np.ndarray]:
        value, grad = _nll_and_gradient(x, *args)
        return value * scale, grad * scale

    res = optimize.minimize(objective, x0, args=(a, n, z, floor), jac=True, method="SLSQP",
                            bounds=[(lo, hi), (math.log(BETA_BOUNDS[0]), math.log(BETA_BOUNDS[1]))],
                            options={"ftol": 1e-15, "maxiter": 500})
    return float(math.exp(res.x[0])), float(math.exp(res.x[1]))


@dataclass(frozen=True)
class Fragility:
    """The fragility of one indicator's limit at one speed (see the module docstring).

    ``kind``: "fit"; "none-exceed" or "all-exceed" (no fit: every finished job at every amplitude is
    below, or above, the limit); "without-earthquake" (every no-earthquake job already exceeds it);
    "unresolved" (the data cannot identify θ and β: one amplitude, a response that hardly grows with
    the PGA, a step from none to all exceeding, every exceedance at one amplitude; ``at_bound`` says
    which, and no number is given); "no-data" (no finished job computed the indicator). theta, beta and
    the intervals are NaN when there is no fit; the counts are always there.
    """

    kind: str
    amplitudes_g: np.ndarray        # the tested amplitudes (> 0)
    trials: np.ndarray              # finished jobs that computed the indicator, per amplitude
    exceed: np.ndarray              # ... of which exceeded the limit
    excluded: np.ndarray            # jobs that did not finish, per amplitude (left out, not counted)
    floor: float                    # p0: the fraction of no-earthquake jobs exceeding (NaN: none finished)
    floor_trials: int
    records: tuple[str, ...]
    theta_g: float = math.nan
    beta: float = math.nan
    theta_interval_g: tuple[float, float] = (math.nan, math.nan)
    beta_interval: tuple[float, float] = (math.nan, math.nan)
    at_bound: str = ""              # kind "unresolved": why the data cannot identify θ and β
    confidence: float = CONFIDENCE
    n_bootstrap: int = 0
    bootstrap: np.ndarray | None = None   # (n_bootstrap, 2): theta, beta of each resample (theta inf and beta
    #                                       NaN: no job of the resample exceeds; theta 0: every job does)
    n_events: int = 0               # the independent units: the events the bootstrap resamples (every kind)

    @property
    def fitted(self) -> bool:
        return self.kind == "fit"

    def curve(self, amplitude_g: np.ndarray | float) -> np.ndarray:
        """The fitted P(exceed | a)."""
        return probability(amplitude_g, self.theta_g, self.beta, self.floor_or_zero)

    @property
    def floor_or_zero(self) -> float:
        return 0.0 if math.isnan(self.floor) else self.floor

    def band(self, amplitude_g: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The pointwise 5–95 % percentiles of P(exceed | a) over the bootstrap resamples (ttbsim.ida
        says why percentiles, not the basic interval, for a curve's band).

        A resample with no exceedance at all counts as P = p0, one with every job exceeding as P = 1
        at every amplitude: they are what such a set of records shows."""
        a = np.atleast_1d(np.asarray(amplitude_g, dtype=float))
        if self.bootstrap is None or not len(self.bootstrap) or self.n_events < 2:
            nan = np.full(a.shape, np.nan)
            return nan, nan
        theta, beta = self.bootstrap[:, 0], self.bootstrap[:, 1]
        p0 = self.floor_or_zero
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (np.log(a)[None, :] - np.log(theta)[:, None]) / beta[:, None]
            curves = p0 + (1.0 - p0) * special.ndtr(u)
        curves = np.where(np.isposinf(theta)[:, None], p0, curves)       # no exceedance in the resample
        curves = np.where((theta == 0.0)[:, None], 1.0, curves)           # every job exceeding
        tail = 100 * (1 - self.confidence) / 2
        return (np.percentile(curves, tail, axis=0, method="inverted_cdf"),
                np.percentile(curves, 100 - tail, axis=0, method="inverted_cdf"))


def _counts(amplitudes: np.ndarray, exceeded: np.ndarray, levels: np.ndarray, mask: np.ndarray) -> tuple:
    n = np.array([np.sum(mask & (amplitudes == a)) for a in levels], dtype=float)
    z = np.array([np.sum(mask & (amplitudes == a) & exceeded) for a in levels], dtype=float)
    return n, z


#: Half the 95 % quantile of chi-square with one degree of freedom: a parameter value whose profile
#: log-likelihood is within this of the maximum is not excluded by the data (Wilks' likelihood ratio).
HALF_CHI2_95 = 0.5 * 3.841458820694124


def _spread_free(levels: np.ndarray, n: np.ndarray, z: np.ndarray, floor: float, theta: float, beta: float,
                 ln_theta_range: tuple[float, float]) -> str:
    """Where a step (β at its lower bound) fits within the likelihood ratio's 95 % bound of the fit — the
    likelihood flat towards β = 0, the optimiser stopped on the ridge — the step's place ("between 0.2 and
    0.4 g", "at 0.4 g"); "" where the data exclude a step."""
    best = negative_log_likelihood(np.array([math.log(theta), math.log(beta)]), levels, n, z, floor)
    ln_b = math.log(BETA_BOUNDS[0])
    # at β's bound the likelihood is a staircase in θ with its treads between the tested amplitudes, which a
    # local search can miss: every tread (geometric midpoints, beyond the ends) and every amplitude itself
    ln_a = np.log(np.unique(levels[n > 0]))
    candidates = np.concatenate([ln_a, 0.5 * (ln_a[1:] + ln_a[:-1]), [ln_a[0] - 1.0, ln_a[-1] + 1.0]])
    candidates = np.clip(candidates, *ln_theta_range)
    nll = [negative_log_likelihood(np.array([t, ln_b]), levels, n, z, floor) for t in candidates]
    k = int(np.argmin(nll))
    if nll[k] - best >= HALF_CHI2_95:
        return ""
    t = candidates[k]
    if k < len(ln_a):
        return f"at {math.exp(t):.3g} g"
    below, above = ln_a[ln_a < t], ln_a[ln_a > t]
    if not len(below):
        return f"below {math.exp(above[0]):.3g} g"
    if not len(above):
        return f"above {math.exp(below[-1]):.3g} g"
    return f"between {math.exp(below[-1]):.3g} and {math.exp(above[0]):.3g} g"


def fit_fragility(records: Sequence[str], *, amplitudes_g: Sequence[float], values: Sequence[float], limit: float,
              baseline: Sequence[float] = (), confidence: float = CONFIDENCE, n_bootstrap: int = N_BOOTSTRAP,
              seed: int = 0, failed_amplitudes_g: Sequence[float] = (),
              events: Sequence[str] | None = None) -> Fragility:
    """The fragility of ``limit`` from one value per finished job: P = p0 + (1 − p0) Φ(ln(a/θ)/β) by
    maximum likelihood on the trials, with intervals from a cluster bootstrap over the events.

    Parameters
    ----------
    records
        The record of each job.
    amplitudes_g
        Each job's amplitude (> 0), g.
    values
        Each job's peak (NaN: the job did not compute it); a value exceeds the limit when it is
        strictly above it.
    limit
        The limit, in the peak's unit.
    baseline
        The peaks of the jobs without earthquake (they set the floor p0).
    confidence
        Of the intervals.
    n_bootstrap
        Resamples.
    seed
        Of the bootstrap (a report is reproducible).
    failed_amplitudes_g
        The amplitudes of jobs that did not finish (counted, left out).
    events
        The earthquake of each job's record (default: every record its own).

    Returns
    -------
    Fragility
        θ, β, p0, their intervals, and the flags of what the data cannot resolve.
    """
    rec = np.asarray(records, dtype=object)
    amp = np.asarray(amplitudes_g, dtype=float)
    val = np.asarray(values, dtype=float)
    base = np.asarray(baseline, dtype=float)
    base = base[~np.isnan(base)]
    computed = ~np.isnan(val)
    exceeded = computed & (val > limit)
    levels = np.unique(amp)
    failed = np.asarray(failed_amplitudes_g, dtype=float)
    excluded = np.array([np.sum(failed == a) for a in levels], dtype=float)
    n, z = _counts(amp, exceeded, levels, computed)
    floor = float(np.mean(base > limit)) if len(base) else math.nan
    labels = tuple(dict.fromkeys(str(r) for r in rec[computed]))
    event_of = dict(zip(rec.tolist(), np.asarray(events, dtype=object).tolist())) if events is not None else {}
    units = len({event_of.get(r, r) for r in labels})  # the independent units: events, or records without them
    common = dict(amplitudes_g=levels, trials=n, exceed=z, excluded=excluded, floor=floor,
                  floor_trials=len(base), records=labels, confidence=confidence, n_events=units)
    if n.sum() == 0:
        return Fragility("no-data", **common)
    if floor == 1.0:
        return Fragility("without-earthquake", **common)
    if z.sum() == 0:
        return Fragility("none-exceed", **common)
    if z.sum() == n.sum():
        return Fragility("all-exceed", **common)
    p0 = 0.0 if math.isnan(floor) else floor
    tested = levels[n > 0]
    if len(tested) == 1:  # one fraction at one PGA: any θ with a matching β fits it exactly
        i = int(np.flatnonzero(n > 0)[0])
        return Fragility("unresolved", **common, at_bound=(
            f"one amplitude ({float(tested[0]):g} g): one observed fraction, {int(z[i])} of {int(n[i])}, "
            "cannot resolve θ and β"))
    zt, nt = z[n > 0], n[n > 0]
    steps = [k for k in range(1, len(tested)) if not zt[:k].any() and (zt[k:] == nt[k:]).all()]
    if steps:  # none exceed up to one amplitude, all from the next: the likelihood grows as β -> 0
        k = steps[0]
        return Fragility("unresolved", **common, at_bound=(
            f"the jobs pass from none to all exceeding between {float(tested[k - 1]):g} and "
            f"{float(tested[k]):g} g: θ lies there, and β, the spread, is not resolved"))
    theta, beta = fit_lognormal(levels, n, z, p0)
    lo_t, hi_t = math.log(levels.min() / THETA_RANGE), math.log(levels.max() * THETA_RANGE)
    reason = ""
    if abs(math.log(beta) - math.log(BETA_BOUNDS[0])) < 1e-6:
        reason = "β runs to its lower bound: the jobs pass from few to nearly all exceeding between two amplitudes"
    elif abs(math.log(theta) - hi_t) < 1e-6 or abs(math.log(beta) - math.log(BETA_BOUNDS[1])) < 1e-6:
        reason = ("the probability hardly grows with the PGA over the tested range: θ and β are not resolved (the "
                  "fit runs to a bound)")
    elif abs(math.log(theta) - lo_t) < 1e-6:
        reason = ("the probability is near its top from the lowest amplitude on: θ and β are not resolved (the fit "
                  "runs to a bound)")
    elif np.count_nonzero(z) == 1:
        reason = (f"every exceedance is at one amplitude ({float(levels[z > 0][0]):g} g): one observed fraction "
                  "cannot resolve both θ and β")
    step_at = "" if reason else _spread_free(levels, n, z, p0, theta, beta, (lo_t, hi_t))
    if step_at:
        reason = (f"β is not resolved: a step {step_at} (a spread near 0) fits the counts about as well as any "
                  "spread (within the likelihood ratio's 95 % bound); θ lies near the step")
    if reason:
        return Fragility("unresolved", **common, at_bound=reason)
    # the cluster bootstrap (ttbsim.ida): events with replacement, then records within them, each record
    # with all its jobs; basic intervals of ln theta and ln beta
    by_record = [(computed & (rec == r)) for r in labels]
    per_record = np.array([_counts(amp, exceeded, levels, m) for m in by_record])  # (R, 2, levels)

    def refit(picked: np.ndarray) -> np.ndarray:
        nb, zb = per_record[np.asarray(picked, dtype=np.int64)].sum(axis=0)
        if zb.sum() == 0:  # no exceedance in these records: theta beyond any PGA, beta undefined
            return np.array([math.inf, math.nan])
        if zb.sum() == nb.sum():  # every job exceeding: theta below any PGA
            return np.array([0.0, math.nan])
        return np.array(fit_lognormal(levels, nb, zb, p0, start=(theta, beta)))

    with warnings.catch_warnings():  # degenerate resamples are handled below, not warned about
        warnings.simplefilter("ignore")
        draws = cluster_bootstrap([event_of.get(r, r) for r in labels], refit, n_bootstrap, np.random.default_rng(seed))
        with np.errstate(divide="ignore"):
            ln_t = basic_interval(math.log(theta), np.log(draws[:, 0]), confidence, units)
            ln_b = basic_interval(math.log(beta), np.log(draws[:, 1]), confidence, units)
    return Fragility("fit", **common, theta_g=theta, beta=beta,
                     theta_interval_g=(math.exp(ln_t[0]), math.exp(ln_t[1])),
                     beta_interval=(math.exp(ln_b[0]), math.exp(ln_b[1])),
                     n_bootstrap=n_bootstrap, bootstrap=draws)


def interval_text(lo: float, hi: float, digits: int = 2) -> str:
    """An interval for the report: ``0.31–0.52``; "no interval" where it is not defined (one event);
    ``0.31 and above (unbounded)`` where the resamples put no upper end to it (some had no exceedance)."""
    if math.isnan(lo) or math.isnan(hi):
        return "no interval"
    if math.isinf(hi):
        return f"{lo:.{digits}f} and above (unbounded)"
    return f"{lo:.{digits}f}–{hi:.{digits}f}"


def describe(f: Fragility) -> str:
    """One phrase for a table: the fit, or why there is none."""
    if f.kind == "fit":
        lo, hi = f.theta_interval_g
        blo, bhi = f.beta_interval
        if math.isnan(lo) or math.isnan(blo):  # one event: nothing to resample, no interval to print
            return f"θ = {f.theta_g:.2f} g, β = {f.beta:.2f} (no interval: one event)"
        return (f"θ = {f.theta_g:.2f} g ({interval_text(lo, hi)}), β = {f.beta:.2f} ({interval_text(blo, bhi)})")
    if f.kind == "unresolved":
        return f"no fit: {f.at_bound}"
    total = int(f.trials.sum())
    if f.kind == "none-exceed":
        return f"no fit: none of the {total} finished jobs exceeds the limit up to {f.amplitudes_g.max():g} g"
    if f.kind == "all-exceed":
        return f"no fit: all {total} finished jobs exceed the limit, from {f.amplitudes_g.min():g} g on"
    if f.kind == "without-earthquake":
        return (f"no fit: every job without earthquake ({f.floor_trials}) already exceeds the limit, the "
                "irregularity alone")
    return "no fit: no finished job computed the indicator"
