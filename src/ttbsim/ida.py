"""The fragility as an incremental dynamic analysis (IDA): each record's intensity at first exceedance.

A sweep rescales the same records from amplitude to amplitude, with a few irregularity seeds each:
an IDA (Vamvatsikos & Cornell 2002), not independent trials at each amplitude. Its evidence is one
intensity per record and seed, IM*, at which the response first exceeds a limit, and its independent
units are the earthquakes (events): stations of one event share its source (Baker 2015; Luco &
Bazzurro 2007). This module works on those values (numpy and scipy only).

Conventions, stated once:

- ln IM throughout; an IM of a rescaled record is the record's own IM (unscaled, as
  ttbsim.excitation.intensity.record_measures gives it) times s^p, s = amplitude / record PGA and
  p = Measure.exponent (2 for the Arias intensity, 1 for the others). A crossing found in ln(PGA)
  is therefore one in every measure: ln IM* = ln IM_record + p (ln a* − ln PGA_record).
- **First crossing** (:func:`first_crossing`): the amplitudes a_1 < a_2 < … of finished jobs, the
  first a_j whose value v_j exceeds the limit L (strictly). The crossing is interpolated linearly in
  ln a between a_{j−1} and a_j: ln a* = ln a_{j−1} + (L − v_{j−1}) / (v_j − v_{j−1}) · ln(a_j / a_{j−1}).
  A response that comes back below the limit above a_j does not move it. Censored values are kept as
  intervals of ln a*: exceeded at the lowest amplitude → (−∞, ln a_1]; never exceeded → (ln a_max, ∞);
  a count (lift-offs), which has nothing between its integers, → (ln a_{j−1}, ln a_j].
- **The fit** (:func:`censored_normal_fit`): ln IM* ~ N(μ, β²), θ = exp μ. With nothing censored, μ and β
  are the moments of the ln IM* values, the sample standard deviation with n − 1 (the IDA fit of
  Baker 2015, eq. 2–3 as we recall them: background knowledge, to be checked). With censored values,
  μ and β maximise the censored normal likelihood (densities of the exact values, probabilities of the
  intervals; scipy.optimize), which is the same estimator with the (n − 1) factor applied to β.
- **The split of the dispersion** (a one-way random-effects model ln IM*_rs = μ + η_r + ε_rs, record
  r, seed s): β_seed² is the pooled within-record variance of the exact crossings (the one-way
  ANOVA's mean square within, Σ_r Σ_s (x_rs − x̄_r)² / Σ_r (n_r − 1), over records with two or more
  exact seeds), β_record² = max(β² − β_seed², 0): a method-of-moments (ANOVA) estimator of the
  variance components, with the censored fit's total.
- **Uncertainty by events** (:func:`cluster_bootstrap`): a two-stage cluster bootstrap (Davison &
  Hinkley 1997, §3.8): events drawn with replacement, then records with replacement within each
  drawn event, each record bringing all its seeds; the fit repeated on each resample. The intervals
  are the *basic* bootstrap intervals (Davison & Hinkley eq. 5.6) of ln θ and ln β:
  [2 t̂ − t*_(95), 2 t̂ − t*_(5)], their half-widths × √(G/(G − 1)) over G events (the bootstrap's
  variance of a mean over G units is (G − 1)/G of the unbiased one). The band of the curve is the
  pointwise 5–95 % percentiles of the resampled curves: in a curve's far tail the resampled probits
  (ln a − μ*)/β* are skewed, and reflecting them as the basic interval does put the band's upper
  edge far above the curve (0.38 where the curve is below 0.001, on the far-field sweep). Fewer than
  two events: no interval and no band.
  The basic interval was chosen over the percentile one by a measurement: on synthetic clustered IDA
  data (5 events × 2–3 records, within-event correlation 0.5, 100 data sets) the percentile interval
  held β in 69 % of them, the basic one (on ln β) in 86 %; tests/validation/test_ida.py holds the
  rates of the interval as built here. (Davison & Hinkley's section and equation numbers are
  background knowledge, to be checked.)
- **Bounds where nothing is observed** (:func:`upper_bound`): at an intensity where no unit has
  exceeded, the Clopper–Pearson 95 % upper bound 1 − 0.05^(1/n) over the n independent units (the
  events; records where every event has one).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, special, stats

#: The confidence of the intervals and the number of bootstrap resamples.
CONFIDENCE = 0.90
N_BOOTSTRAP = 1000
#: The confidence of the bound where nothing is observed.
BOUND_CONFIDENCE = 0.95


# ------------------------------------------------------------------------------------ crossings
@dataclass(frozen=True)
class Crossing:
    """IM* of one record and seed for one limit, as an interval of ln(amplitude / g).

    ``kind``: "interpolated" (low == high), "bracketed" (a count's, between two amplitudes),
    "at-or-below" (low = −inf), "not-reached" (high = +inf) or "no-data" (both NaN)."""

    kind: str
    low: float
    high: float

    @property
    def exact(self) -> bool:
        return self.kind == "interpolated"

    @property
    def censored(self) -> bool:
        return self.kind in ("bracketed", "at-or-below", "not-reached")


def first_crossing(amplitudes_g: Sequence[float], values: Sequence[float], limit: float,
                   count: bool = False) -> Crossing:
    """The first crossing of ``limit`` by one record's and seed's responses (module docstring).

    ``amplitudes_g`` (> 0) and ``values`` (NaN: the job did not finish) in any order; ``count``: the
    values are counts of events, bracketed rather than interpolated."""
    pairs = sorted((float(a), float(v)) for a, v in zip(amplitudes_g, values)
                   if a > 0 and not math.isnan(float(v)))
    if not pairs:
        return Crossing("no-data", math.nan, math.nan)
    for j, (a, v) in enumerate(pairs):
        if v > limit:
            if j == 0:
                return Crossing("at-or-below", -math.inf, math.log(a))
            a0, v0 = pairs[j - 1]
            if count:
                return Crossing("bracketed", math.log(a0), math.log(a))
            x = math.log(a0) + (limit - v0) / (v - v0) * (math.log(a) - math.log(a0))
            return Crossing("interpolated", x, x)
    return Crossing("not-reached", math.log(pairs[-1][0]), math.inf)


# ----------------------------------------------------------------------------------------- fits
def _censored_nll(params: np.ndarray, x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, np.ndarray]:
    """−ln L of a normal (μ, ln σ) on exact values ``x`` and intervals (lo, hi] (±inf allowed), with
    its gradient."""
    # called some 14 times a fit and 1000 fits a bootstrap: array methods, not np.sum's dispatch, and one
    # errstate (the report's IDA section spent most of its time here)
    mu, ln_s = params
    s = math.exp(ln_s)
    z = (x - mu) / s
    nll = float((0.5 * z * z + ln_s).sum())
    g_mu, g_ls = float(-z.sum() / s), float((1.0 - z * z).sum())
    if lo.size:
        a, b = (lo - mu) / s, (hi - mu) / s
        # ln(Φ(b) − Φ(a)) in the better-conditioned tail
        upper = a > 0
        la = np.where(upper, special.log_ndtr(-a), special.log_ndtr(b))
        lb = np.where(upper, special.log_ndtr(-b), special.log_ndtr(a))
        with np.errstate(divide="ignore", invalid="ignore"):
            log_p = la + np.log1p(-np.exp(lb - la))
            inf_a, inf_b = np.isinf(a), np.isinf(b)
            pa = np.where(inf_a, 0.0, np.exp(-0.5 * a * a - 0.5 * math.log(2 * math.pi) - log_p))
            pb = np.where(inf_b, 0.0, np.exp(-0.5 * b * b - 0.5 * math.log(2 * math.pi) - log_p))
            fa, fb = np.where(inf_a, 0.0, a * pa), np.where(inf_b, 0.0, b * pb)
        nll -= float(log_p.sum())
        # d ln P / d mu = (φ(a) − φ(b)) / (s P); d ln P / d ln s = (a φ(a) − b φ(b)) / P
        g_mu -= float((pa - pb).sum()) / s
        g_ls -= float((fa - fb).sum())
    return nll, np.array([g_mu, g_ls])


def censored_normal_fit(low: np.ndarray, high: np.ndarray,
                        start: tuple[float, float] | None = None) -> tuple[float, float]:
    """(μ, σ) of a normal on values given as intervals (low == high: exact), by the module's rule:
    the moments (σ with n − 1) when nothing is censored, else maximum likelihood with σ × √(n/(n−1)),
    the search started from ``start`` (μ, σ) where given (a bootstrap's resamples: the whole sample's fit),
    else from the moments of the values with the censored ones at their finite ends."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    n = low.size
    exact = low == high
    if n < 2:
        return (float(low[0]) if n and exact[0] else math.nan), math.nan
    if exact.all():
        return float(np.mean(low)), float(np.std(low, ddof=1))
    x, lo, hi = low[exact], low[~exact], high[~exact]
    # start: the censored values at their finite end
    if start is None or not all(math.isfinite(v) for v in start) or not start[1] > 0:
        guess = np.concatenate([x, np.where(np.isfinite(lo), lo, hi)])
        start = (float(np.mean(guess)), max(float(np.std(guess)), 0.05))
    res = optimize.minimize(_censored_nll, np.array([start[0], math.log(start[1])]), args=(x, lo, hi),
                            jac=True, method="SLSQP", bounds=[(-50.0, 50.0), (math.log(1e-4), math.log(50.0))],
                            options={"ftol": 1e-12, "maxiter": 500})
    return float(res.x[0]), float(math.exp(res.x[1]) * math.sqrt(n / (n - 1)))


def dispersion_split(records: np.ndarray, low: np.ndarray, high: np.ndarray, beta: float) -> tuple[float, float]:
    """(β_record, β_seed): the ANOVA split of the module docstring, ``records`` one label (or integer
    code) per value (NaN where no record has two exact seeds)."""
    exact = low == high
    _, code = np.unique(np.asarray(records)[exact], return_inverse=True)
    x = low[exact]
    n = np.bincount(code)
    mean = np.bincount(code, weights=x) / np.maximum(n, 1)
    keep = n[code] >= 2
    dof = int(np.sum(n[n >= 2] - 1))
    if dof == 0 or math.isnan(beta):
        return math.nan, math.nan
    seed = math.sqrt(float(np.sum((x[keep] - mean[code[keep]]) ** 2)) / dof)
    return math.sqrt(max(beta * beta - seed * seed, 0.0)), seed


# ------------------------------------------------------------------------------------ bootstrap
def cluster_bootstrap(events: Sequence[str], statistic, n_resamples: int, rng: np.random.Generator) -> np.ndarray:
    """The two-stage cluster bootstrap of the module docstring over records 0 … R − 1, ``events[i]`` the
    event of record i: ``statistic(indices)`` of each resample's record indices; returns (n_resamples, k)."""
    events = np.asarray(events, dtype=object)
    groups = [np.flatnonzero(events == e) for e in dict.fromkeys(events)]
    out = []
    for _ in range(n_resamples):
        picked = [g[rng.integers(0, g.size, g.size)] for g in (groups[i] for i in rng.integers(0, len(groups),
                                                                                              len(groups)))]
        out.append(statistic(np.concatenate(picked)))
    return np.asarray(out, dtype=float)


def basic_interval(estimate: float, draws: np.ndarray, confidence: float = CONFIDENCE,
                   n_units: int | None = None) -> tuple[float, float]:
    """The basic bootstrap interval [t̂ − k (t*_(1−α/2) − t̂), t̂ + k (t̂ − t*_(α/2))] of the finite draws.

    k = √(G/(G − 1)) over ``n_units`` = G resampled units (1 when not given): the bootstrap's variance
    of a mean over G units is (G − 1)/G of the unbiased one, which with the 5 events of a small record
    set narrows the interval by a tenth (the finite-cluster factor of cluster-robust variances,
    background knowledge, to be checked). Fewer than 2 units: no interval (NaN). NaN draws (no statistic)
    are left out; infinite ones (θ of a resample in which nothing exceeds) are kept and read without
    interpolation, so that they open the interval on their side instead of vanishing."""
    kept = draws[~np.isnan(draws)]
    if not kept.size or not math.isfinite(estimate) or (n_units is not None and n_units < 2):
        return math.nan, math.nan
    k = 1.0 if n_units is None else math.sqrt(n_units / (n_units - 1))
    tail = 100 * (1 - confidence) / 2
    method = "linear" if np.isfinite(kept).all() else "inverted_cdf"
    lo, hi = np.percentile(kept, [tail, 100 - tail], method=method)
    return float(estimate - k * (hi - estimate)), float(estimate + k * (estimate - lo))


def upper_bound(n_units: int, confidence: float = BOUND_CONFIDENCE) -> float:
    """The Clopper–Pearson upper bound of a probability with no event in ``n_units`` independent units."""
    if n_units < 1:
        return math.nan
    return float(stats.beta.ppf(confidence, 1, n_units))


# ----------------------------------------------------------------------------------- the result
@dataclass(frozen=True)
class IdaFragility:
    """The IDA fit of one limit in one intensity measure (see the module docstring).

    ``kind``: "fit"; "none-exceed" (no record's job exceeds up to the largest amplitude), "all-exceed"
    (every one at the lowest), "too-few" (fewer than two records with a crossing), "unresolved" (every
    value censored at one intensity, one amplitude run: θ and β not identified), "no-data".
    θ is in the measure's unit; the intervals are the basic bootstrap intervals over events."""

    kind: str
    measure: str
    n_events: int
    n_records: int
    n_seeds: int
    n_crossings: int            # record × seed values
    n_censored: int             # ... of which censored (not exact)
    n_not_reached: int          # ... of which never exceeded up to the largest amplitude
    theta: float = math.nan
    beta: float = math.nan
    beta_record: float = math.nan
    beta_seed: float = math.nan
    theta_interval: tuple[float, float] = (math.nan, math.nan)
    beta_interval: tuple[float, float] = (math.nan, math.nan)
    beta_record_interval: tuple[float, float] = (math.nan, math.nan)
    n_bootstrap: int = 0
    bootstrap: np.ndarray | None = field(default=None, repr=False)  # (n, 2): μ, β of each resample
    sufficiency_slope: float = math.nan   # d(residual ln IM*) / d ln SF to the median, over the records
    sufficiency_p: float = math.nan       # its two-sided p-value (scipy.stats.linregress)
    confidence: float = CONFIDENCE

    @property
    def fitted(self) -> bool:
        return self.kind == "fit"

    def curve(self, im: np.ndarray | float) -> np.ndarray:
        """P(IM* ≤ im) of the fitted lognormal."""
        with np.errstate(divide="ignore"):
            return special.ndtr((np.log(np.asarray(im, dtype=float)) - math.log(self.theta)) / self.beta)

    def band(self, im: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The pointwise 5–95 % percentiles of the resampled curves (module docstring: the basic
        interval's reflection is for θ and β; in a curve's far tail the resampled probits are skewed and
        reflecting them gives bands above the curve's own values)."""
        x = np.atleast_1d(np.log(np.asarray(im, dtype=float)))
        if self.bootstrap is None or not len(self.bootstrap) or self.n_events < 2:
            nan = np.full(x.shape, np.nan)
            return nan, nan
        mu, beta = self.bootstrap[:, 0], self.bootstrap[:, 1]
        ok = np.isfinite(mu) & np.isfinite(beta) & (beta > 0)
        curves = special.ndtr((x[None, :] - mu[ok, None]) / beta[ok, None])
        tail = 100 * (1 - self.confidence) / 2
        lo, hi = np.percentile(curves, [tail, 100 - tail], axis=0)
        return lo, hi


@dataclass(frozen=True)
class RecordCrossings:
    """One limit's crossings of every record and seed, in ln(amplitude / g) (the input of :func:`fit_ida`)."""

    records: tuple[str, ...]          # per value
    events: tuple[str, ...]           # per value: the record's event
    seeds: tuple[int, ...]
    low: np.ndarray
    high: np.ndarray
    kinds: tuple[str, ...]


def crossings(records: Sequence[str], events: dict[str, str], seeds: Sequence[int], amplitudes_g: Sequence[float],
              values: Sequence[float], limit: float, count: bool = False) -> RecordCrossings:
    """Every record's and seed's :func:`first_crossing` from one value per job (NaN: not finished)."""
    rec = np.asarray(records, dtype=object)
    sd = np.asarray(seeds, dtype=np.int64)
    amp = np.asarray(amplitudes_g, dtype=float)
    val = np.asarray(values, dtype=float)
    out_r, out_e, out_s, lo, hi, kinds = [], [], [], [], [], []
    for r in dict.fromkeys(rec):
        for s in sorted(set(sd[rec == r].tolist())):
            own = (rec == r) & (sd == s)
            c = first_crossing(amp[own], val[own], limit, count)
            if c.kind == "no-data":
                continue
            out_r.append(str(r))
            out_e.append(events.get(str(r), str(r)))
            out_s.append(int(s))
            lo.append(c.low)
            hi.append(c.high)
            kinds.append(c.kind)
    return RecordCrossings(tuple(out_r), tuple(out_e), tuple(out_s), np.array(lo, dtype=float),
                           np.array(hi, dtype=float), tuple(kinds))


def fit_ida(c: RecordCrossings, measure: str = "pga", log_im: dict[str, float] | None = None,
            log_pga: dict[str, float] | None = None, exponent: int = 1, confidence: float = CONFIDENCE,
            n_bootstrap: int = N_BOOTSTRAP, seed: int = 0) -> IdaFragility:
    """The IDA fit of one limit's crossings in one measure.

    ``log_im[record]`` and ``log_pga[record]``: ln of the record's own measure and PGA (g), unscaled, so
    that ln IM* = ln IM_record + exponent · (ln a* − ln PGA_record) and ln SF* = ln a* − ln PGA_record;
    ``log_im`` None: the measure is the PGA itself (ln IM* = ln a*). Without ``log_pga`` there is no
    sufficiency check. The bootstrap is seeded (``seed``): a report is reproducible."""
    rec = np.asarray(c.records, dtype=object)
    labels = list(dict.fromkeys(c.records))
    event_of = dict(zip(c.records, c.events))
    if log_im is not None and not log_pga:
        raise ValueError("a measure other than the PGA needs the records' PGAs (log_pga)")
    step = 1 if log_im is None else exponent
    shift = (np.zeros(len(rec)) if log_im is None
             else np.array([log_im[r] - step * log_pga[r] for r in c.records]))  # type: ignore[index]
    low, high = shift + step * c.low, shift + step * c.high
    kinds = np.asarray(c.kinds, dtype=object)
    common = dict(measure=measure, n_events=len(set(c.events)), n_records=len(labels), n_seeds=len(set(c.seeds)),
                  n_crossings=len(rec), n_censored=int(np.sum(kinds != "interpolated")),
                  n_not_reached=int(np.sum(kinds == "not-reached")), confidence=confidence)
    if not len(rec):
        return IdaFragility("no-data", **common)
    if np.all(kinds == "not-reached"):
        return IdaFragility("none-exceed", **common)
    if np.all(kinds == "at-or-below"):
        return IdaFragility("all-exceed", **common)
    if len({r for r, k in zip(c.records, c.kinds) if k != "not-reached"}) < 2:
        return IdaFragility("too-few", **common)
    bounds = np.concatenate([low, high])
    if np.ptp(bounds[np.isfinite(bounds)]) == 0:  # every value censored at one intensity: one amplitude run
        return IdaFragility("unresolved", **common)
    mu, beta = censored_normal_fit(low, high)
    b_rec, b_seed = dispersion_split(rec, low, high, beta)
    # the sufficiency check of Luco & Cornell (2007) in the IDA's terms: the residual of ln IM* against
    # ln SF, the scale factor that brings the record to the fitted median (ln SF = (ln θ − ln IM_record)/p),
    # one point per record (the mean of its seeds' exact crossings). SF at the record's own crossing would
    # not do: ln SF* = (ln IM* − ln IM_record)/p holds the residual itself and slopes up by construction
    slope = p_value = math.nan
    if log_pga:
        own_im = log_im if log_im is not None else log_pga
        xs, ys = [], []
        for r in labels:
            own = (rec == r) & (kinds == "interpolated")
            if own.any():
                xs.append((mu - own_im[r]) / step)
                ys.append(float(np.mean(low[own])) - mu)
        if len(xs) >= 3 and np.ptp(xs) > 0:
            fit = stats.linregress(xs, ys)
            slope, p_value = float(fit.slope), float(fit.pvalue)
    index = {r: np.flatnonzero(rec == r) for r in labels}
    sizes = np.array([index[r].size for r in labels])

    def statistic(picked: np.ndarray) -> np.ndarray:
        rows = np.concatenate([index[labels[i]] for i in picked])
        k = kinds[rows]
        if np.all(k == "not-reached") or np.all(k == "at-or-below"):
            return np.array([math.nan, math.nan, math.nan])
        m, b = censored_normal_fit(low[rows], high[rows], start=(mu, beta))
        draw_of = np.repeat(np.arange(len(picked)), sizes[picked])
        return np.array([m, b, dispersion_split(draw_of, low[rows], high[rows], b)[0]])

    rng = np.random.default_rng(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        draws = cluster_bootstrap([event_of[r] for r in labels], statistic, n_bootstrap, rng)
        units = common["n_events"]
        ln_theta = basic_interval(mu, draws[:, 0], confidence, units)
        ln_beta = basic_interval(math.log(beta), np.log(draws[:, 1]), confidence, units)
        ln_brec = (basic_interval(math.log(b_rec), np.log(draws[:, 2]), confidence, units) if b_rec > 0
                   else (math.nan, math.nan))
    return IdaFragility("fit", **common, theta=math.exp(mu), beta=beta, beta_record=b_rec, beta_seed=b_seed,
                        theta_interval=(math.exp(ln_theta[0]), math.exp(ln_theta[1])),
                        beta_interval=(math.exp(ln_beta[0]), math.exp(ln_beta[1])),
                        beta_record_interval=(math.exp(ln_brec[0]), math.exp(ln_brec[1])),
                        n_bootstrap=n_bootstrap, bootstrap=draws[:, :2], sufficiency_slope=slope,
                        sufficiency_p=p_value)
