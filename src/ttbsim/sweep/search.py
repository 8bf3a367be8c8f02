"""The amplitude search of a sweep (``amplitude_search = "bracket"``): each record's first crossings
bracketed on the sweep's amplitudes, without running every amplitude.

A sweep rescales each record over its amplitudes a_0 < a_1 < … < a_{n−1}, an incremental dynamic
analysis (ttbsim.ida). Its evidence for a limit is the first crossing: the first amplitude whose
response exceeds the limit, interpolated in ln a with the amplitude below it (ttbsim.ida.first_crossing).
That needs the responses at those two amplitudes, not at all n. The search is a hunt and fill
(Vamvatsikos & Cornell 2004, as we recall it: background knowledge, to be checked) on the amplitudes
of the grid:

- Each **chain** (one record, seed and speed) runs first at its highest amplitude (where that job
  fails, at the next amplitude down, until one finishes).
- For each limit, of the amplitudes run so far: hi is the lowest that exceeds, lo the highest below
  hi that was run (none: below a_0). The crossing lies in (lo, hi]. A limit that no run exceeds is
  not reached (censored above the highest amplitude, as in the grid).
- While amplitudes of the grid lie strictly between lo and hi that have not been run, the chain runs
  the middle one of them next (a bisection on the grid's indices). The limits' next amplitudes of
  one round run together; a round's jobs of all chains are batched as a grid's are.
- It ends when every limit of every chain is bracketed by two adjacent run amplitudes of the grid (a
  failed job counts as run, its response unknown, as in the grid).

The state is the jobs run, nothing else: a search resumes from the jobs an earlier run finished.

**The stripes.** A fit on the jobs at each amplitude (ttbsim.fragility) needs every chain at every
amplitude: the jobs the search runs at an amplitude are chosen by the outcomes of their own chains
(only the chains that crossed low reach the low amplitudes), so the stripes of the jobs run alone are
biased towards early crossings. :func:`implied_trials` gives the outcomes the search's assumption
implies where it did not run.

**What it assumes.** Between two runs the response is taken not to exceed and come back: a chain
whose response exceeds a limit at a_j, falls below it at a higher a_k that the search runs, and
exceeds again, is bracketed at its first crossing only if the search happens to run a_j. The grid
finds every first crossing on its amplitudes; the search finds the same one wherever the response
does not come back below the limit between the first crossing and the amplitudes it ran above it.
docs/explanation/amplitude-search.md gives the comparison with the full grid on the far-field study.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from ttbsim.indicators.limits import LIMITS, Limit, safety, with_raw_unloading
from ttbsim.sweep.file import BASELINE
from ttbsim.sweep.plan import Job, SweepPlan

#: The values of a sweep's ``amplitude_search``.
SEARCH_MODES = ("grid", "bracket")


def search_limits() -> list[Limit]:
    """The limits the search brackets: the report's running-safety limits (the evaluated and raw wheel
    unloading ladder, contact loss, the lift height), ttbsim.indicators.limits."""
    return safety(with_raw_unloading(LIMITS))


def limit_label(limit: Limit) -> str:
    """A limit as a searched sweep file names it among its ``search_limits``: "COLUMN > VALUE"."""
    return f"{limit.key} > {limit.value:g}"


def exceeds(limit: Limit, row: Mapping[str, float]) -> bool | None:
    """Whether one job's summary row exceeds ``limit``; None where its value is not defined (NaN)."""
    value = limit.value_in(row)
    return None if math.isnan(value) else limit.exceeded_by(value)


def next_amplitudes(amplitudes_g: Sequence[float], runs: Mapping[float, Mapping[str, float] | None],
                    limits: Sequence[Limit]) -> list[float]:
    """The amplitudes one chain runs next (none: every limit is bracketed), module docstring.

    ``amplitudes_g``: the sweep's amplitudes; ``runs``: the amplitudes run so far, each with its job's
    summary row (None: the job failed, its response unknown)."""
    grid = sorted(amplitudes_g)
    top = len(grid) - 1
    tried = {i for i, a in enumerate(grid) if a in runs}
    if top not in tried:
        return [grid[top]]
    if all(runs[grid[i]] is None for i in tried):  # every job run so far failed: hunt down from the top
        untried = [i for i in range(len(grid)) if i not in tried]
        return [grid[untried[-1]]] if untried else []
    out: set[int] = set()
    for lim in limits:
        # a job that finished without a value for this limit (NaN) counts as one that failed: the
        # crossing (ttbsim.ida.first_crossing) steps over it, so the bisection steps around it
        verdicts = {i: v for i in tried if runs[grid[i]] is not None
                    and (v := exceeds(lim, runs[grid[i]])) is not None}
        over = [i for i, v in verdicts.items() if v]
        if not over:
            continue  # not reached: censored above the highest amplitude
        hi = min(over)
        lo = max((i for i in verdicts if i < hi), default=-1)
        between = [i for i in range(lo + 1, hi) if i not in tried]
        if between:
            out.add(between[len(between) // 2])
    return [grid[i] for i in sorted(out)]


def chain_of(job: Job) -> tuple[str, int, float]:
    """The chain a job belongs to: its record, irregularity seed and speed."""
    return job.record.label, job.seed, job.speed_kmh


def next_jobs(plan: SweepPlan, runs: Mapping[str, Mapping[str, float] | None],
              limits: Sequence[Limit] | None = None) -> list[Job]:
    """The jobs of a bracketing sweep's next round, in the plan's order (none: the search is over).

    ``runs``: the keys of the jobs run so far, each with its summary row (None: failed). The jobs without
    earthquake run in the first round; each chain's next amplitudes are :func:`next_amplitudes` over
    ``limits`` (default :func:`search_limits`)."""
    limits = search_limits() if limits is None else list(limits)
    chains: dict[tuple[str, int, float], list[Job]] = {}
    picked: set[str] = set()
    for job in plan.jobs:
        if job.record.label == BASELINE:
            if job.key not in runs:
                picked.add(job.key)
        else:
            chains.setdefault(chain_of(job), []).append(job)
    for jobs in chains.values():
        by_amplitude = {j.amplitude_g: j for j in jobs}
        run = {j.amplitude_g: runs[j.key] for j in jobs if j.key in runs}
        for amplitude in next_amplitudes(list(by_amplitude), run, limits):
            picked.add(by_amplitude[amplitude].key)
    return [j for j in plan.jobs if j.key in picked]


def implied_trials(rows: Sequence[Mapping[str, object]], amplitudes_g: Sequence[float], limit: Limit,
                   baseline_label: str = BASELINE) -> list[dict[str, object]]:
    """The outcomes a searched sweep implies for ``limit`` at the amplitudes of ``amplitudes_g`` it did not
    run: each such amplitude of a chain takes the outcome of the nearest amplitude below it that the chain
    ran and finished (none below: not exceeded), the assumption the search rests on (module docstring).

    ``rows``: the sweep's summary rows. Returns one row per implied trial with the chain's record, event,
    seed and speed, its amplitude, status "done" and the limit's column +inf (exceeded) or -inf (not)."""
    chains: dict[tuple, dict[float, Mapping[str, object]]] = {}
    for r in rows:
        if r["record"] != baseline_label:
            chains.setdefault((r["record"], int(r["seed"]), float(r["speed_kmh"])), {})[float(r["amplitude_g"])] = r
    out: list[dict[str, object]] = []
    for (record, seed, speed), runs in chains.items():
        finished = sorted((a, exceeds(limit, r)) for a, r in runs.items() if r["status"] == "done")
        event = next(iter(runs.values())).get("event", "")
        for a in sorted(amplitudes_g):
            if a in runs:
                continue
            below = [v for b, v in finished if b < a and v is not None]
            over = bool(below[-1]) if below else False
            out.append({"record": record, "event": event, "seed": seed, "speed_kmh": speed, "amplitude_g": a,
                        "status": "done", limit.key: math.inf if over else -math.inf})
    return out
