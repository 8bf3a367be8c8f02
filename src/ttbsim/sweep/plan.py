"""A sweep's plan: its jobs, each a resolved scenario, and how they group into batches.

A job is one (record, amplitude) on the base scenario, and one irregularity seed and train speed
where the sweep has those axes (``seeds`` / ``irregularity_samples``, ``speeds_kmh``); every sweep
adds one job without earthquake per seed and speed, the baseline (``baseline_0g``), which shows what
the irregularity alone does. Jobs that share everything but the earthquake's record and amplitude
and the irregularity's seed see the same contact positions at every step (ttbsim.pipeline.BATCH_FIELDS);
they are grouped and integrated together as columns of one batch (``ttbsim.pipeline.run_batch``),
up to ``batch_size`` a batch. ttbsim.sweep.runner runs a plan; ttbsim.sweep.time_step proves its time
step when it is ``"auto"``.

Job keys: ``RECORD_AMPLITUDEg``, then ``_seedN`` when the sweep has a seeds axis and ``_SPEEDkmh``
when it has a speeds axis (``kobe1995_0.3g_seed4_300kmh``); the baseline's record is ``baseline``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from ttbsim.convergence import at_time_step
from ttbsim.convergence.rules import DEFAULT_TIME_STEPS_S, DEFAULT_TOLERANCE, check_candidates
from ttbsim.convergence.study import check_refinable
from ttbsim.errors import TtbsimError
from ttbsim.excitation.ground_motion import check_vertical, read_record
from ttbsim.pipeline import batch_signature
from ttbsim.scenario.load import format_validation_error, load_scenario, scenario_files
from ttbsim.scenario.schema import Scenario
from ttbsim.sweep.file import BASELINE
from ttbsim.sweep.spec import (
    DECIMATION,
    MAX_JOBS,
    RecordRef,
    SweepSpec,
    exact_text,
    resolve_records,
    speed_tag,
)


@dataclass(frozen=True)
class Job:
    key: str
    record: RecordRef
    amplitude_g: float
    scenario: Scenario

    @property
    def seed(self) -> int:
        return self.scenario.irregularity.seed

    @property
    def speed_kmh(self) -> float:
        return self.scenario.train.speed_kmh

    def retimed(self, dt: float, fine_s: float | None = None) -> "Job":
        """The job at the time step ``dt``, refined at ``fine_s`` where the contact needs it (None: not)."""
        return Job(self.key, self.record, self.amplitude_g, at_time_step(self.scenario, dt, fine_s=fine_s)[0])

    def ending(self, duration_s: float) -> "Job":
        """The job run for ``duration_s`` instead (ttbsim.sweep.durations)."""
        return Job(self.key, self.record, self.amplitude_g,
                   _changed(self.scenario, f"the job {self.key}'s duration", simulation={"duration_s": duration_s}))


@dataclass(frozen=True)
class TimeStepRule:
    """``time_step_s = "auto"``: the candidates and tolerance of the proof (ttbsim.convergence)."""

    candidates_s: tuple[float, ...]
    tolerance: float
    refine: bool = False  # the coarser candidates refined at the finest (ttbsim converge --refine)


@dataclass(frozen=True)
class SweepPlan:
    jobs: list[Job]
    missing: list[RecordRef]
    histories: str
    base: Scenario
    source: str
    time_step: TimeStepRule | None = None   # "auto": resolved by resolve_time_step before the jobs run
    time_step_proof: dict | None = None      # ... and its proof, once resolved (Convergence.to_json)
    seeds: tuple[int, ...] | None = None     # the seeds axis (None: the base scenario's seed only)
    speeds_kmh: tuple[float, ...] | None = None  # the speeds axis (None: the base scenario's speed only)
    events: dict[str, str] | None = None       # record label -> event where the sweep file names it
    scenario_path: str = ""                    # the base scenario's file ("" or "quickstart": built in)
    amplitude_search: str = "grid"             # "grid" or "bracket" (ttbsim.sweep.search)
    durations: str = "full"                    # "full" or "settled" (ttbsim.sweep.durations)
    settle_margin_s: float = 10.0              # ... with "settled": the time run after the values settled

    @property
    def records(self) -> list[str]:
        """The labels of the records that have jobs, in the sweep's order."""
        return list(dict.fromkeys(j.record.label for j in self.jobs if j.record.label != BASELINE))

    @property
    def amplitudes_g(self) -> list[float]:
        return sorted({j.amplitude_g for j in self.jobs if j.record.label != BASELINE})

    def describe(self) -> str:
        """``1110 jobs (11 records × 10 amplitudes × 10 irregularity seeds, and 10 baselines without earthquake)``."""
        axes = [f"{len(self.records)} records", f"{len(self.amplitudes_g)} amplitudes"]
        if self.seeds is not None:
            axes.append(f"{len(self.seeds)} irregularity seeds")
        if self.speeds_kmh is not None:
            axes.append(f"{len(self.speeds_kmh)} speeds")
        n_base = sum(1 for j in self.jobs if j.record.label == BASELINE)
        base = "the baseline" if n_base == 1 else f"{n_base} baselines"
        return f"{len(self.jobs)} jobs ({' × '.join(axes)}, and {base} without earthquake)"




def job_key(label: str, amplitude_g: float, seed: int | None = None, speed_kmh: float | None = None) -> str:
    """``kobe1995_0.3g``, with ``_seed4`` on a seeds axis and ``_300kmh`` on a speeds axis."""
    key = f"{label}_{exact_text(amplitude_g)}g"
    if seed is not None:
        key += f"_seed{seed}"
    if speed_kmh is not None:
        key += f"_{speed_tag(speed_kmh)}"
    return key


def _changed(base: Scenario, what: str, **tables: dict) -> Scenario:
    """The base scenario with fields of its tables changed, validated whole (the bounds across tables,
    a wavelength against speed x time step, hold for every job); one sentence naming ``what`` if not."""
    data = base.model_dump()
    for table, fields in tables.items():
        data[table] = {**data[table], **fields}
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise TtbsimError(format_validation_error(exc, what)) from None


def _variant(base: Scenario, seed: int | None, speed_kmh: float | None) -> Scenario:
    """The base scenario at one seed and speed of the sweep's axes (None: the base's own)."""
    tables = {}
    if seed is not None:
        tables["irregularity"] = {"seed": seed}
    if speed_kmh is not None:
        tables["train"] = {"speed_kmh": speed_kmh}
    return _changed(base, f"the sweep's speed {speed_kmh:g} km/h" if speed_kmh is not None else "the sweep",
                    **tables) if tables else base


def _with_earthquake(sc: Scenario, record: str, amplitude_g: float) -> Scenario:
    return _changed(sc, f"the sweep's amplitude {amplitude_g:g} g", earthquake={"record": record,
                                                                                "amplitude_g": amplitude_g})


#: irregularity.spectrum values whose profile does not depend on the seed
SEEDLESS_SPECTRA = ("none", "harmonic", "file")


def plan_sweep(spec: SweepSpec, source: str | Path = "") -> SweepPlan:
    """A validated sweep -> the list of its jobs, each with its resolved scenario.

    ``spec.time_step_s``: a number sets every job's time step (the output interval kept in seconds),
    ``"auto"`` leaves it to :func:`resolve_time_step`. ``spec.seeds`` and ``spec.speeds_kmh`` add the
    irregularity-seed and speed axes. ``source`` is the file the sweep was read from (an input that no
    output may overwrite; by default the base scenario).
    """
    base = load_scenario(spec.scenario, overrides=list(spec.set))
    amps, seeds, speeds_kmh = list(spec.amplitudes_g), spec.seeds, spec.speeds_kmh
    rule = None
    if spec.time_step_s == "auto":
        rule = TimeStepRule(tuple(spec.convergence_time_steps_s or DEFAULT_TIME_STEPS_S),
                            DEFAULT_TOLERANCE if spec.convergence_tolerance is None else spec.convergence_tolerance,
                            bool(spec.convergence_refine))
        check_candidates(rule.candidates_s, rule.tolerance, "the time-step candidates")
        if rule.refine:
            check_refinable(rule.candidates_s, "the time-step candidates")
    elif spec.time_step_s is not None:
        base = at_time_step(base, float(spec.time_step_s))[0]
    refs = resolve_records(spec.records, Path.cwd(), spec.records_dir)
    if any(r.label == BASELINE for r in refs):
        raise TtbsimError(f"a record is named '{BASELINE}', the name of the sweep's job without earthquake; "
                          "rename the record file")
    named = sorted(set(spec.events) - {r.label for r in refs})
    if named:
        raise TtbsimError(f"the sweep file's events table names '{named[0]}', which is not a record of the sweep; "
                          f"use the record labels ({', '.join(r.label for r in refs[:3])}, …)")
    missing = [r for r in refs if not r.path.is_file()]
    if missing and not spec.skip_missing:
        names = "; ".join(f"{r.label} (expected at '{r.path}'{': ' + r.hint if r.hint else ''})" for r in missing)
        raise TtbsimError(f"{len(missing)} record(s) not on disk: {names}; get them from the PEER database as "
                          "records/README.md describes, or pass --skip-missing to run the others")
    if seeds is not None and base.irregularity.spectrum in SEEDLESS_SPECTRA:
        raise TtbsimError(f"the sweep has irregularity seeds but irregularity.spectrum = "
                          f"'{base.irregularity.spectrum}' does not depend on the seed (every seed would run "
                          "the same profile); use a random spectrum, or leave the seeds out")
    n_variants = len(seeds or [None]) * len(speeds_kmh or [None])
    n_jobs = (len(amps) * sum(1 for r in refs if r not in missing) + 1) * n_variants
    if n_jobs > MAX_JOBS:
        raise TtbsimError(f"the sweep has {n_jobs} jobs, more than {MAX_JOBS}; split it into several sweeps")
    keys = [job_key("x", a) for a in amps]
    if len(set(keys)) != len(keys):
        raise TtbsimError(f"the amplitudes {', '.join(f'{a:g}' for a in amps)} repeat a value; list each once")
    if not any(r not in missing for r in refs):
        raise TtbsimError("the sweep has no job to run (no record on disk); check --records")
    jobs = []
    # per speed (jobs of one speed batch together), the baselines first: the no-earthquake job of each
    # seed, what the irregularity alone does (it shares the others' batch signature and rides along)
    for speed in speeds_kmh or [None]:
        for seed in seeds or [None]:
            sc = _with_earthquake(_variant(base, seed, speed), "none", 0.0)
            jobs.append(Job(job_key(BASELINE, 0.0, seed, speed), RecordRef(BASELINE, Path("none"), ""), 0.0, sc))
        for ref in refs:
            if ref in missing:
                continue
            for amp in amps:
                for seed in seeds or [None]:  # the seeds of one record and amplitude side by side in a batch
                    sc = _with_earthquake(_variant(base, seed, speed), str(ref.path), amp)
                    jobs.append(Job(job_key(ref.label, amp, seed, speed), ref, amp, sc))
    return SweepPlan(jobs, missing, spec.histories, base, str(source or spec.scenario), rule,
                     seeds=None if seeds is None else tuple(seeds),
                     speeds_kmh=None if speeds_kmh is None else tuple(speeds_kmh), events=dict(spec.events) or None,
                     scenario_path=str(spec.scenario or ""), amplitude_search=spec.amplitude_search,
                     durations=spec.durations, settle_margin_s=spec.settle_margin_s)


def plan_inputs(plan: SweepPlan) -> list[Path]:
    """The files a sweep reads: its sweep file, its base scenario's file, the irregularity's profile file
    and its records (an output must be none)."""
    scenario = [Path(plan.scenario_path)] if plan.scenario_path else []
    base = scenario_files(plan.base.model_copy(update={"earthquake": plan.base.earthquake.model_copy(
        update={"record": "none"})}), plan.source)
    return [*base, *scenario, *{j.record.path for j in plan.jobs if j.record.label != BASELINE}]


def estimated_bytes(plan: SweepPlan) -> int:
    """Uncompressed size of the histories the sweep will keep (the file is gzip-compressed)."""
    sc = plan.base
    n_rows = int(round(sc.simulation.duration_s / sc.simulation.time_step_s)) // sc.simulation.output_every + 1
    if plan.histories == "decimated":
        n_rows = (n_rows - 1) // DECIMATION + 1
    elif plan.histories == "none":
        n_rows = 1
    n_cars, n_ws = len(sc.train.cars), 4 * len(sc.train.cars)
    columns = 2 + n_cars + 2 * n_ws + 2 * sc.bridge.n_spans
    return len(plan.jobs) * n_rows * columns * 8


# Jobs integrated together by default: one lane group of the compiled loop (kernel.LANES = 8). A batch
# of B costs a lane group per 8 columns in the banded substitutions, M p + C q and the contact Newton,
# so a batch wants whole groups. One process alone on the AVX2 host (AMD EPYC, 2026-12-17), the loop's
# time for 12 000 steps at 5e-4 s: B = 1 1.7 s, 8 6.0 s, 16 7.3 s (0.46 s a job against 0.75), 24 11.2 s,
# 32 18.6 s; but with two workers side by side, as a sweep runs, 32 jobs of 10 s took 18.6 s in
# batches of 8 and 19.8 s in batches of 16 (two lane groups' arrays, ~3.5 MB a step, outgrow the 1 MiB
# L2 of each core: an inference). Eight, which also cuts a sweep into more pieces for the workers.
DEFAULT_BATCH_SIZE = 8


def make_batches(jobs: list[Job], batch_size: int) -> list[list[Job]]:
    """Group jobs by batch signature, keep the job order, cut groups into batches of ``batch_size``."""
    groups: dict[str, list[Job]] = {}
    for job in jobs:
        groups.setdefault(batch_signature(job.scenario), []).append(job)
    return [group[i:i + batch_size] for group in groups.values() for i in range(0, len(group), batch_size)]


#: The version of what a job's results hold (peaks and how they are evaluated): bump it when a change
#: makes results of an earlier version not comparable, so that a resume does not mix them (2: the
#: lift-off peaks and evaluated peaks refined between samples, 2026-12-17; 3: the seed and speed of each
#: job in the summary, the seeds and speeds axes, 2026-12-17).
RESULTS_VERSION = 3


def plan_fingerprint(plan: SweepPlan) -> str:
    """What finished jobs depend on besides what their keys name (record, amplitude, and the seed and
    speed on those axes): a resume must match it (the results' layout version too, which changes with
    the peaks and their evaluation)."""
    data = json.loads(batch_signature(plan.base))  # without record, amplitude, seed
    if plan.seeds is None:
        data["irregularity"]["seed"] = plan.base.irregularity.seed
    if plan.speeds_kmh is not None:
        data["train"].pop("speed_kmh", None)  # each job's key names its speed
    text = json.dumps(data, sort_keys=True) + "|histories=" + plan.histories + f"|results={RESULTS_VERSION}"
    if plan.durations != "full":  # the jobs' ends by the rule (a full sweep's fingerprint as before)
        from ttbsim.sweep import durations  # it plans on this module

        text += f"|durations={plan.durations},{plan.settle_margin_s:g},{durations.rule_text()}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def record_hashes(plan: SweepPlan) -> dict[str, str]:
    """Record label -> SHA-256 of its file's bytes (the first 16 hex digits), for every record on disk."""
    out: dict[str, str] = {}
    for job in plan.jobs:
        if job.record.label in (BASELINE, *out) or not job.record.path.is_file():
            continue
        digest = hashlib.sha256()
        with open(job.record.path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
        out[job.record.label] = digest.hexdigest()[:16]
    return out


def check_records(jobs: list[Job]) -> dict[str, str]:
    """Read every record once, in the main process: job key -> message for the jobs of bad records."""
    bad: dict[str, str] = {}
    seen: dict[Path, str | None] = {}
    for job in jobs:
        if job.record.label == BASELINE:
            continue  # no record
        path = job.record.path
        if path not in seen:
            try:
                sc = job.scenario.earthquake
                check_vertical(read_record(path, fmt=sc.format, unit=sc.unit, time_step_s=sc.record_time_step_s),
                               sc.horizontal_component == "run")
                seen[path] = None
            except TtbsimError as exc:
                seen[path] = str(exc)
        if seen[path] is not None:
            bad[job.key] = seen[path]  # type: ignore[assignment]
    return bad


def default_output(source: str | Path) -> Path:
    """The output of a sweep read from ``source`` when none is given: SOURCE's stem .h5, in the current folder."""
    return Path(f"{Path(source).stem}.h5")
