"""``durations = "settled"``: each record's jobs end once the record has ended and its response has settled, not
at the scenario's end.

A job's running-safety values (the raw and evaluated LRR, contact loss, the lift height) are what a
fragility's crossings rest on (ttbsim.sweep.search.search_limits). After the record's strong motion
they stop growing; the run's later steps then change none of them. The rule, in the order a sweep
runs it (ttbsim.sweep.runner):

1. The jobs without earthquake and the highest amplitude of each record (every seed and speed) run
   in full. Each run says from when none of its running-safety values grew by more than the
   time-step proof's 0.5 % (``settled_s``, ttbsim.integrate.recorder.Recorder.settled_s).
2. Each record's other jobs end ``SLACK_S`` + ``settle_margin_s`` after the latest ``settled_s`` of
   its highest amplitude's jobs, and not before the record's significant duration has ended in the run
   (``shaking_end_s``: 95 % of its Arias intensity arrived, ttbsim.excitation.intensity.significant_end_s),
   rounded up to a whole ``ROUND_S``, at most the full duration (:func:`record_ends`). A record whose
   highest amplitude did not finish everywhere runs in full.
3. Every job that ended early must show the same of itself: its own ``settled_s`` at least
   ``settle_margin_s`` before its end (:func:`unsettled`). One that does not runs again, to its own
   ``settled_s`` + ``settle_margin_s`` (at most in full), until it does.

So every job in the output either ran in full or ran at least ``settle_margin_s`` past the time its
running-safety values last grew. What the rule cannot see is a value that grows again after the end:
the irregularity goes on and its own peaks come at their places on the track. The jobs without
earthquake run in full and show how large those are; docs/explanation/durations.md gives what the
far-field study shows of it. The other peaks of an early-ended job (the comfort and deck values, the
strokes) are over its shorter run, and the report says so.

Jobs of one batch share a duration (ttbsim.pipeline.BATCH_FIELDS), so :func:`batches_by_end` sorts a
round's jobs by their ends and gives each batch the latest end of its jobs.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping

from ttbsim.errors import TtbsimError
from ttbsim.excitation.intensity import SIGNIFICANT_FRACTION
from ttbsim.excitation.irregularity import grid_step_m, period_points
from ttbsim.integrate.recorder import SETTLE_TOLERANCE
from ttbsim.pipeline import batch_signature
from ttbsim.sweep.file import BASELINE
from ttbsim.sweep.plan import SEEDLESS_SPECTRA, Job, SweepPlan

#: The ends are rounded up to a whole number of these, s.
ROUND_S = 0.1
#: Room for the other amplitudes' own settling, which may come later than the highest's (s): a record's
#: end is its highest amplitude's settling + SLACK_S + the margin. Two of the recorder's chunks at 5e-4 s
#: (its settling times' resolution); on the far-field study 411 of the 444 jobs below the highest
#: amplitude settled within 1 s of it (docs/explanation/durations.md).
SLACK_S = 1.0
#: More than any train's length (m): the track a run covers beyond its speed x duration.
TRAIN_LENGTH_BOUND_M = 1000.0
#: Slack in comparing times that went through a file (s).
_EPS_S = 1e-9


def rule_text() -> str:
    """What of the rule a sweep's fingerprint names besides its margin (ttbsim.sweep.plan.plan_fingerprint):
    an output made with another room, floor or tolerance is another plan."""
    return f"room={SLACK_S:g},floor={SIGNIFICANT_FRACTION:g},tolerance={SETTLE_TOLERANCE:g},again=own"


def check_settled(plan: SweepPlan) -> None:
    """One sentence where a settled sweep's early ends would change its jobs' track: a random profile's
    period grows with a run that covers more than ttbsim.excitation.irregularity.PERIOD_M of track, and an
    early-ended job would then meet another profile than the full runs of its seed."""
    sc = plan.base
    if sc.irregularity.spectrum in SEEDLESS_SPECTRA:
        return
    dx = grid_step_m(sc.irregularity.min_wavelength_m)
    span_m = sc.speed_m_s * sc.simulation.duration_s + TRAIN_LENGTH_BOUND_M
    if period_points(dx, span_m) != period_points(dx):
        period_m = period_points(dx) * dx
        longest_s = (period_m - TRAIN_LENGTH_BOUND_M) / sc.speed_m_s
        raise TtbsimError(f"durations = \"settled\" needs runs of at most {math.floor(longest_s):.0f} s at "
                          f"{sc.train.speed_kmh:g} km/h, not {sc.simulation.duration_s:g} s (the track they cover must "
                          f"lie within one period of their random profile, {period_m / 1e3:.2f} km, or a job ended "
                          "early would meet another profile than one run in full); shorten simulation.duration_s or "
                          "use durations = \"full\"")


def full_duration_s(plan: SweepPlan) -> float:
    return float(plan.base.simulation.duration_s)


def top_amplitude_jobs(plan: SweepPlan) -> dict[str, list[Job]]:
    """Per record, its jobs at the plan's highest amplitude (every seed and speed)."""
    top = max(plan.amplitudes_g)
    out: dict[str, list[Job]] = {}
    for job in plan.jobs:
        if job.record.label != BASELINE and job.amplitude_g == top:
            out.setdefault(job.record.label, []).append(job)
    return out


def first_jobs(plan: SweepPlan) -> set[str]:
    """The keys of the jobs that run in full first: the jobs without earthquake and the highest amplitude."""
    return {j.key for j in plan.jobs if j.record.label == BASELINE} | {
        j.key for jobs in top_amplitude_jobs(plan).values() for j in jobs}


def record_ends(plan: SweepPlan, runs: Mapping[str, Mapping[str, float] | None]) -> dict[str, float]:
    """Per record, when its jobs end (step 2 of the module docstring); a record whose highest-amplitude
    jobs have not all run yet is left out (its jobs wait for them)."""
    full = full_duration_s(plan)
    ends: dict[str, float] = {}
    for label, jobs in top_amplitude_jobs(plan).items():
        if not all(j.key in runs for j in jobs):
            continue
        rows = [runs[j.key] or {} for j in jobs]
        settled = [float(r.get("settled_s", math.nan)) for r in rows]
        if any(math.isnan(s) for s in settled):  # failed, or a value the run did not know: in full
            ends[label] = full
            continue
        shaking = [float(r.get("shaking_end_s", math.nan)) for r in rows]
        if any(math.isnan(s) for s in shaking):  # the record's significant duration not known: in full
            ends[label] = full
            continue
        ends[label] = max(_end(plan, max(settled) + SLACK_S), min(math.ceil(max(shaking) / ROUND_S - 1e-9) * ROUND_S,
                                                                   full))
    return ends


def unsettled(plan: SweepPlan, row: Mapping[str, float] | None) -> bool:
    """Whether a finished job ended early before its own values had settled for ``settle_margin_s``
    (step 3): it then runs again, to its own settling + the margin (at most in full)."""
    if row is None:
        return False
    duration = float(row.get("duration_s", math.nan))
    if math.isnan(duration) or duration >= full_duration_s(plan) - _EPS_S:
        return False
    settled = float(row.get("settled_s", math.nan))
    return math.isnan(settled) or settled + plan.settle_margin_s > duration + _EPS_S


def settled_round(plan: SweepPlan, wanted: list[Job], runs: Mapping[str, Mapping[str, float] | None]) -> list[Job]:
    """The next jobs of a settled sweep at their ends: ``wanted`` (the round the grid or the search asks
    for), every finished job that ended early unsettled (step 3), and a first job that did not run in
    full (one that became the highest amplitude when the plan changed), in the plan's order."""
    full = full_duration_s(plan)
    short_first = {k for k in first_jobs(plan) if runs.get(k) and runs[k].get("duration_s", full) < full - _EPS_S}
    keys = {j.key for j in wanted} | {k for k, row in runs.items() if unsettled(plan, row)} | short_first
    return ending_jobs(plan, [j for j in plan.jobs if j.key in keys], runs)


def _end(plan: SweepPlan, settled_s: float) -> float:
    """``settled_s`` + the margin, rounded up to a whole ROUND_S, at most the full duration (NaN: full)."""
    full = full_duration_s(plan)
    if math.isnan(settled_s):
        return full
    return min(math.ceil((settled_s + plan.settle_margin_s) / ROUND_S - 1e-9) * ROUND_S, full)


def ending_jobs(plan: SweepPlan, jobs: list[Job], runs: Mapping[str, Mapping[str, float] | None]) -> list[Job]:
    """``jobs`` at their ends: the first jobs in full, a job that ended early unsettled again to its own
    ``settled_s`` + the margin, the others at their record's end; a job whose record has no end yet is
    left out (it runs later)."""
    ends = record_ends(plan, runs)
    first = first_jobs(plan)
    full = full_duration_s(plan)
    out = []
    for job in jobs:
        row = runs.get(job.key)
        if job.key in first:
            end = full
        elif unsettled(plan, row):
            end = _end(plan, float(row.get("settled_s", math.nan)))
        else:
            end = ends.get(job.record.label)  # None: its record's highest amplitude has not run everywhere
        if end is not None:
            out.append(job if end >= full else job.ending(end))
    return out


def batches_by_end(jobs: list[Job], batch_size: int) -> list[list[Job]]:
    """Batches of up to ``batch_size`` jobs of one batch signature (their end aside), by their ends, each
    job run to the latest end of its batch."""
    groups: dict[str, list[Job]] = {}
    for job in jobs:
        groups.setdefault(batch_signature(job.scenario, duration=False), []).append(job)
    out: list[list[Job]] = []
    for group in groups.values():
        group = sorted(group, key=lambda j: j.scenario.simulation.duration_s)  # stable: the plan's order
        for i in range(0, len(group), batch_size):
            batch = group[i:i + batch_size]
            end = max(j.scenario.simulation.duration_s for j in batch)
            out.append([j if j.scenario.simulation.duration_s == end else j.ending(end) for j in batch])
    return out


def durations_attribute(plan: SweepPlan, runs: Mapping[str, Mapping[str, float] | None]) -> str:
    """The sweep file's ``durations`` attribute (JSON): the mode and, with "settled", the margin, the room
    (SLACK_S), the full duration, the tolerance, the share of the Arias intensity that ends the record's
    significant duration and each record's end."""
    if plan.durations != "settled":
        return json.dumps({"mode": "full"})
    return json.dumps({"mode": "settled", "margin_s": plan.settle_margin_s, "slack_s": SLACK_S,
                       "full_s": full_duration_s(plan), "tolerance": SETTLE_TOLERANCE,
                       "significant_fraction": SIGNIFICANT_FRACTION, "ends_s": record_ends(plan, runs)})
