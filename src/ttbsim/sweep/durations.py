"""``durations = "settled"``: each job ends once its record has ended and its response has settled, not at
the scenario's end.

A job's running-safety values (the raw and evaluated LRR, contact loss, the lift height) are what a
fragility's crossings rest on (ttbsim.sweep.search.search_limits). After the record's strong motion
they stop growing; the run's later steps then change none of them. The rule:

1. The jobs without earthquake run in full: they show what the irregularity does alone.
2. Every job with earthquake ends after the first chunk of the recorder's (CHUNK_STEPS steps) at whose
   end its raw running-safety values (the raw LRR, the lift, contact loss) have grown by no more than the
   time-step proof's 0.5 % for ``settle_margin_s``, and its record's significant duration has ended in
   the run (``shaking_end_s``: 95 % of its Arias intensity arrived over the scenario's whole duration,
   ttbsim.excitation.intensity.significant_end_s), or at the scenario's end
   (ttbsim.pipeline.Settling). The run watches itself: nothing is planned from other jobs.
   A batch ends when every job of it may end: a job that could have ended earlier runs on with its
   batch, and its values are then the longer run's.
3. After the run, each job's ``settled_s`` (ttbsim.integrate.recorder.Recorder.settled_s) adds the
   evaluated LRR, whose filter needs the whole series. A job that ended early with its ``settled_s``
   less than ``settle_margin_s`` before its end (:func:`unsettled`) runs again, not before its own
   ``settled_s`` + ``settle_margin_s`` (at most in full), until it passes.

So every job in the output either ran in full or ran at least ``settle_margin_s`` past the time its
running-safety values last grew. What the rule cannot see is a value that grows again after the end:
the irregularity goes on and its own peaks come at their places on the track. The jobs without
earthquake run in full and show how large those are; docs/explanation/durations.md gives what the
far-field study shows of it. The other peaks of an early-ended job (the comfort and deck values, the
strokes) are over its shorter run, and the report says so.

A job that ends early is the first part of its full run (the same scenario, the same chunks), so its
random profile and first steps are those of its seed's full runs. :func:`batches_by_end` puts together
the jobs expected to end about the same time, from the jobs of their records already run.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping

from ttbsim.errors import TtbsimError
from ttbsim.excitation.intensity import SIGNIFICANT_FRACTION
from ttbsim.excitation.irregularity import grid_step_m, period_points
from ttbsim.integrate.recorder import SETTLE_TOLERANCE
from ttbsim.integrate.system import CHUNK_STEPS
from ttbsim.pipeline import Settling, batch_signature
from ttbsim.sweep.file import BASELINE
from ttbsim.sweep.plan import SEEDLESS_SPECTRA, Job, SweepPlan

#: The floor of a job run again (its own settling + the margin) is rounded up to a whole number of these, s.
ROUND_S = 0.1
#: More than any train's length (m): the track a run covers beyond its speed x duration.
TRAIN_LENGTH_BOUND_M = 1000.0
#: Slack in comparing times that went through a file (s).
_EPS_S = 1e-9


def rule_text() -> str:
    """What of the rule a sweep's fingerprint names besides its margin (ttbsim.sweep.plan.plan_fingerprint):
    an output made under another rule, floor or tolerance is another plan."""
    return f"own,floor={SIGNIFICANT_FRACTION:g},tolerance={SETTLE_TOLERANCE:g},every={CHUNK_STEPS}"


def cuts_keep_profile(plan: SweepPlan) -> bool:
    """Whether the plan's runs, cut anywhere, meet the random profile of their full runs: the track a full run
    covers lies within one period of its profile (a longer run has a longer period,
    ttbsim.excitation.irregularity.period_points). A job that ends early is its full run's first part either
    way; the settled time-step proof runs its finer candidates as scenarios cut at the jobs' ends, and needs
    this (ttbsim.sweep.time_step.settled_proof)."""
    sc = plan.base
    if sc.irregularity.spectrum in SEEDLESS_SPECTRA:
        return True
    dx = grid_step_m(sc.irregularity.min_wavelength_m)
    return period_points(dx, sc.speed_m_s * sc.simulation.duration_s + TRAIN_LENGTH_BOUND_M) == period_points(dx)


def full_duration_s(plan: SweepPlan) -> float:
    return float(plan.base.simulation.duration_s)


def unsettled(plan: SweepPlan, row: Mapping[str, float] | None) -> bool:
    """Whether a finished job ended early before its own values had settled for ``settle_margin_s``
    (step 3): it then runs again, not before its own settling + the margin (at most in full)."""
    if row is None:
        return False
    duration = float(row.get("duration_s", math.nan))
    if math.isnan(duration) or duration >= full_duration_s(plan) - _EPS_S:
        return False
    settled = float(row.get("settled_s", math.nan))
    return math.isnan(settled) or settled + plan.settle_margin_s > duration + _EPS_S


def settled_round(plan: SweepPlan, wanted: list[Job], runs: Mapping[str, Mapping[str, float] | None]) -> list[Job]:
    """The next jobs of a settled sweep: ``wanted`` (the round the grid or the search asks for), every
    finished job that ended early unsettled (step 3), and a job without earthquake that did not run in full
    (an output of another plan's), in the plan's order."""
    full = full_duration_s(plan)
    short_base = {j.key for j in plan.jobs if j.record.label == BASELINE and runs.get(j.key)
                  and runs[j.key].get("duration_s", full) < full - _EPS_S}  # type: ignore[union-attr]
    keys = {j.key for j in wanted} | {k for k, row in runs.items() if unsettled(plan, row)} | short_base
    return [j for j in plan.jobs if j.key in keys]


def settling(plan: SweepPlan, job: Job, runs: Mapping[str, Mapping[str, float] | None]) -> Settling | None:
    """How ``job`` may end early (None: it runs in full, a job without earthquake): after its own settling
    + the margin, and, if it runs again (step 3), not before its earlier run's settling + the margin."""
    if job.record.label == BASELINE:
        return None
    row = runs.get(job.key)
    if not unsettled(plan, row):
        return Settling(plan.settle_margin_s)
    settled = float(row.get("settled_s", math.nan))  # type: ignore[union-attr]
    if math.isnan(settled):
        return None  # its values not known at its end: in full
    return Settling(plan.settle_margin_s, min(math.ceil((settled + plan.settle_margin_s) / ROUND_S - 1e-9) * ROUND_S,
                                              full_duration_s(plan)))


def record_floors(plan: SweepPlan) -> dict[tuple[str, float], float]:
    """Per record and speed, when the record's significant duration ends in a run (the floor of step 2,
    ``RunInfo.shaking_end_s``), from the records before any job runs: what a round's jobs are batched by
    before any job of their record has run. A record that does not read is left out (its jobs fail on
    their own)."""
    from ttbsim.excitation.intensity import significant_end_s
    from ttbsim.pipeline import ground_motion, prepare

    out: dict[tuple[str, float], float] = {}
    entries: dict[float, tuple[float, int]] = {}
    for job in plan.jobs:
        key = (job.record.label, job.speed_kmh)
        if job.record.label == BASELINE or key in out:
            continue
        sc = job.scenario
        try:
            if job.speed_kmh not in entries:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    p = prepare(sc)
                entries[job.speed_kmh] = (p.entry_time_s, p.n_steps)
            _, _, ground = ground_motion(sc, *entries[job.speed_kmh])
        except TtbsimError:
            continue
        end = significant_end_s(ground, sc.simulation.time_step_s)
        if end is not None:
            out[key] = end
    return out


def expected_ends_s(plan: SweepPlan, jobs: list[Job], runs: Mapping[str, Mapping[str, float] | None],
                    floors: Mapping[tuple[str, float], float]) -> dict[str, float]:
    """When each of ``jobs`` is expected to end, to batch it with jobs that end about then: the latest of the
    ends the jobs of its record (and speed) run so far would have had alone (their significant duration's
    end, or their settling + the margin), and not before its record's floor (``floors``, :func:`record_floors`)
    nor, for a job run again, its own; the full duration for a job without earthquake."""
    full = full_duration_s(plan)
    alone: dict[tuple[str, float], float] = {}  # per record and speed, over the jobs run so far
    for j in plan.jobs:
        row = runs.get(j.key)
        if row:
            settled, shaking = float(row.get("settled_s", math.nan)), float(row.get("shaking_end_s", math.nan))
            end = full if math.isnan(settled) else min(max(settled + plan.settle_margin_s,
                                                           0.0 if math.isnan(shaking) else shaking), full)
            key = (j.record.label, j.speed_kmh)
            alone[key] = max(alone.get(key, end), end)
    out: dict[str, float] = {}
    for job in jobs:
        rule = settling(plan, job, runs)
        key = (job.record.label, job.speed_kmh)
        floor = floors.get(key, 0.0)
        out[job.key] = full if rule is None else max(alone.get(key, floor), floor, rule.not_before_s)
    return out


def batches_by_end(jobs: list[Job], batch_size: int, ends_s: Mapping[str, float]) -> list[list[Job]]:
    """Batches of up to ``batch_size`` jobs of one batch signature, the jobs sorted by their expected ends
    (``ends_s``, :func:`expected_ends_s`), latest first, so that a batch, which runs until its last job may
    end, holds jobs that end about the same time. The jobs without earthquake, which run in full, have
    batches of their own.

    The batches come latest end first, in the order the workers should take them: the longest start
    first, and a round ends on short batches, so that one worker waits less for the other at the round's
    end (the longest-processing-time-first rule of scheduling). A group's last batch, the one not full, is
    then its shortest. Stable: the plan's order among equal ends."""
    groups: dict[tuple[str, bool], list[Job]] = {}
    for job in jobs:
        groups.setdefault((batch_signature(job.scenario), job.record.label == BASELINE), []).append(job)
    out: list[list[Job]] = []
    for group in groups.values():
        group = sorted(group, key=lambda j: -ends_s[j.key])
        out += [group[i:i + batch_size] for i in range(0, len(group), batch_size)]
    return sorted(out, key=lambda b: -max(ends_s[j.key] for j in b))


def durations_attribute(plan: SweepPlan) -> str:
    """The sweep file's ``durations`` attribute (JSON): the mode and, with "settled", the margin, the full
    duration, the tolerance, the share of the Arias intensity that ends the record's significant duration
    and the steps between two checks of a run's settling."""
    if plan.durations != "settled":
        return json.dumps({"mode": "full"})
    return json.dumps({"mode": "settled", "rule": "own", "margin_s": plan.settle_margin_s,
                       "full_s": full_duration_s(plan), "tolerance": SETTLE_TOLERANCE,
                       "significant_fraction": SIGNIFICANT_FRACTION, "check_every_steps": CHUNK_STEPS})
