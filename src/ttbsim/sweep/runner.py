"""Expand a sweep into jobs and run them with joblib (loky by default, dask.distributed on request).

A job is one (record, amplitude) on the base scenario, and one irregularity seed and train speed
where the sweep has those axes (``seeds`` / ``irregularity_samples``, ``speeds_kmh``); every sweep
adds one job without earthquake per seed and speed, the baseline (``baseline_0g``), which shows what
the irregularity alone does. Jobs that share everything but the earthquake's record and amplitude
and the irregularity's seed see the same contact positions at every step (ttbsim.pipeline.BATCH_FIELDS);
they are grouped and integrated together as columns of one batch (``ttbsim.pipeline.run_batch``),
up to ``batch_size`` a batch. Results come back to the main process, which alone writes the output
(``SweepStore``).

Job keys: ``RECORD_AMPLITUDEg``, then ``_seedN`` when the sweep has a seeds axis and ``_SPEEDkmh``
when it has a speeds axis (``kobe1995_0.3g_seed4_300kmh``); the baseline's record is ``baseline``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import h5py

from ttbsim.convergence import (
    DEFAULT_TIME_STEPS_S,
    DEFAULT_TOLERANCE,
    RULES_VERSION,
    at_time_step,
    check_candidates,
    converge,
)
from ttbsim.errors import TtbsimError
from ttbsim.excitation.ground_motion import check_vertical, read_record
from ttbsim.io.atomic import check_output, write_text
from ttbsim.io.sweep import BASELINE, JobRow, sweep_attributes
from ttbsim.pipeline import TtbsimWarning, batch_signature, prepare, run_batch
from ttbsim.result import Result
from ttbsim.scenario.load import load_scenario
from ttbsim.scenario.schema import Scenario
from ttbsim.sweep.records import record_metadata
from ttbsim.sweep.spec import (
    DECIMATION,
    MAX_JOBS,
    RecordRef,
    SweepSpec,
    load_sweep_spec,
    resolve_records,
    speed_tag,
)
from ttbsim.sweep.store import SweepStore, trim
from ttbsim.workers import die_with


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

    def retimed(self, dt: float) -> "Job":
        return Job(self.key, self.record, self.amplitude_g, at_time_step(self.scenario, dt)[0])


@dataclass(frozen=True)
class TimeStepRule:
    """``time_step_s = "auto"``: the candidates and tolerance of the proof (ttbsim.convergence)."""

    candidates_s: tuple[float, ...]
    tolerance: float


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
    key = f"{label}_{amplitude_g:.6g}g"
    if seed is not None:
        key += f"_seed{seed}"
    if speed_kmh is not None:
        key += f"_{speed_tag(speed_kmh)}"
    return key


def _variant(base: Scenario, seed: int | None, speed_kmh: float | None) -> Scenario:
    """The base scenario at one seed and speed of the sweep's axes (None: the base's own)."""
    update = {}
    if seed is not None:
        irr = {**base.irregularity.model_dump(), "seed": seed}
        update["irregularity"] = type(base.irregularity).model_validate(irr)
    if speed_kmh is not None:
        train = {**base.train.model_dump(), "speed_kmh": speed_kmh}
        update["train"] = type(base.train).model_validate(train)
    return base.model_copy(update=update) if update else base


def _with_earthquake(sc: Scenario, record: str, amplitude_g: float) -> Scenario:
    eq = {**sc.earthquake.model_dump(), "record": record, "amplitude_g": amplitude_g}
    return sc.model_copy(update={"earthquake": type(sc.earthquake).model_validate(eq)})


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
                            DEFAULT_TOLERANCE if spec.convergence_tolerance is None else spec.convergence_tolerance)
        check_candidates(rule.candidates_s, rule.tolerance, "the time-step candidates")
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
                     speeds_kmh=None if speeds_kmh is None else tuple(speeds_kmh), events=dict(spec.events) or None)


def plan_inputs(plan: SweepPlan) -> list[Path]:
    """The files a sweep reads: its sweep (or scenario) file and its records (an output must be none)."""
    return [Path(plan.source), *{j.record.path for j in plan.jobs if j.record.label != BASELINE}]


def proof_jobs(plan: SweepPlan) -> list[Job]:
    """The jobs ``time_step_s = "auto"`` proves its time step on: the highest amplitude of each record,
    at the sweep's first irregularity seed and its highest speed.

    Why these: the response grows with the amplitude, and the short nonlinear events a coarse step
    can lose (wheel lift-off) appear first at the highest amplitude; the records differ in frequency
    content, so each gets its own. The highest speed passes the irregularity's wavelengths at the
    highest frequencies (v / lambda), the hardest case for a step; the seeds are samples of one
    spectrum, so one of them stands for all. They share the base scenario, so they run as one batch
    at each candidate (ttbsim.convergence.converge).
    """
    top: dict[str, Job] = {}
    seed = plan.seeds[0] if plan.seeds else None
    fastest = max(plan.speeds_kmh) if plan.speeds_kmh else None
    for job in plan.jobs:
        if job.record.label == BASELINE or (seed is not None and job.seed != seed) or \
                (fastest is not None and job.speed_kmh != fastest):
            continue
        best = top.get(job.record.label)
        if best is None or job.amplitude_g > best.amplitude_g:
            top[job.record.label] = job
    return list(top.values())


def resolve_time_step(plan: SweepPlan, store: SweepStore, n_jobs: int = 2,
                      on_status: Callable[[str], None] | None = None) -> SweepPlan:
    """A plan with ``time_step_s = "auto"`` -> the same plan at the proven time step, its proof attached.

    The proof is kept in the output's jobs folder (and file), so a resumed sweep does not repeat it.
    When the base scenario, the proof's jobs or their records, the candidates or the tolerance changed,
    it is redone if no job has finished yet, and refused if one has (its jobs ran at the old step).
    Records that do not read are left out of the proof; their jobs fail on their own later.
    """
    if plan.time_step is None:
        return plan
    unreadable = _check_records(plan.jobs)
    jobs = [j for j in proof_jobs(plan) if j.key not in unreadable]  # a bad record fails its own jobs later
    if not jobs:
        raise TtbsimError("--time-step auto has no job to prove the step on: no record of the sweep reads; "
                          "check the records, or give --time-step in seconds")
    rule = plan.time_step
    hashes = record_hashes(plan)
    key = hashlib.sha256(json.dumps([plan_fingerprint(plan), [j.key for j in jobs], list(rule.candidates_s),
                                     rule.tolerance, [hashes.get(j.record.label, "") for j in jobs],
                                     RULES_VERSION]).encode()).hexdigest()[:16]
    saved = store.jobs_dir / "time-step-proof.json"
    proof, previous_key = None, None
    if saved.is_file():  # a sweep under way
        stored = json.loads(saved.read_text())
        previous_key = stored.get("key")
        proof = stored["proof"] if previous_key == key else None
    elif store.output.is_file():  # a sweep assembled (its jobs folder is gone)
        try:
            with h5py.File(store.output, "r") as f:
                previous_key = str(f.attrs.get("time_step_proof_key", "")) or None
                if previous_key == key:
                    proof = json.loads(f.attrs["time_step_proof"])
        except OSError:
            previous_key = None  # not an HDF5 file: claim() refuses it below, after no proof
    if proof is None and previous_key is not None and store.completed():
        raise TtbsimError(f"'{store.output}' holds jobs run at a time step proven on other jobs, records, candidates "
                          "or tolerance; give another -o, or delete it (and its .jobs folder) to prove again")
    if proof is None:
        if on_status:
            on_status(f"proving the time step on {len(jobs)} job(s) at {len(rule.candidates_s)} candidates")
        conv = converge([j.scenario for j in jobs], time_steps=rule.candidates_s, tolerance=rule.tolerance, jobs=n_jobs,
                        labels=[j.key for j in jobs])
        proof = conv.to_json()
        write_text(saved, json.dumps({"key": key, "proof": proof}))
    if proof.get("recommended_s") is None:
        raise TtbsimError("--time-step auto: the proof computed no indicator at the finest candidate; give "
                          "--time-step in seconds")
    dt = float(proof["recommended_s"])
    return dataclasses.replace(plan, jobs=[j.retimed(dt) for j in plan.jobs], base=at_time_step(plan.base, dt)[0],
                               time_step_proof={**proof, "key": key})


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


def execute_batch(batch: list[tuple[str, Scenario]], histories: str = "full",
                  started_dir: str | None = None, parent_pid: int | None = None) -> list[tuple[str, str, Result | str]]:
    """Run one batch (in a worker); every job comes back as (key, "result", Result) — done, or failed
    on the way with its histories up to the failure — or (key, "error", message) when it produced
    no result (bad input found only here, an unexpected exception).

    The results are trimmed to the histories the sweep keeps here, in the worker, so that only what
    is written travels back to the main process. With ``started_dir`` it first leaves a marker
    KEY.started there for each job, so that when a worker dies the main process can tell the jobs
    it held from those that never started.
    """
    keys = [k for k, _ in batch]
    if parent_pid is not None:
        die_with(parent_pid)
    if started_dir is not None:
        for key in keys:
            Path(started_dir, f"{key}.started").touch()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TtbsimWarning)  # kept in each Result.warnings
        try:
            outcomes = run_batch([sc for _, sc in batch])
        except TtbsimError as exc:
            if len(batch) == 1:
                return [(keys[0], "error", str(exc))]
            # one bad job (e.g. a record that does not read) must not fail its batch: run them one by one
            return [out for item in batch for out in execute_batch([item], histories)]
        except Exception as exc:  # noqa: BLE001 - a bug must not stop the other jobs; it is reported
            if len(batch) == 1:
                return [(keys[0], "error", f"{type(exc).__name__}: {exc}")]
            return [out for item in batch for out in execute_batch([item], histories)]
    return [(k, "result", trim(r, histories)) for k, r in zip(keys, outcomes)]


@dataclass
class Progress:
    total: int
    done: int = 0
    failed: int = 0
    skipped: int = 0


#: The version of what a job's results hold (peaks and how they are evaluated): bump it when a change
#: makes results of an earlier version not comparable, so that a resume does not mix them (2: the
#: lift-off peaks and evaluated peaks refined between samples, 2026-12-17; 3: the seed and speed of each
#: job in the summary, the seeds and speeds axes, 2026-12-17).
RESULTS_VERSION = 3

#: How many times a sweep starts a new worker pool after a worker died, for the jobs that had not started.
MAX_POOL_RESTARTS = 3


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


def _check_records(jobs: list[Job]) -> dict[str, str]:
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


def run_sweep(plan: SweepPlan, store: SweepStore, n_jobs: int = 2, backend: str = "loky",
              scheduler: str | None = None, batch_size: int = DEFAULT_BATCH_SIZE,
              on_progress: Callable[[Progress], None] | None = None) -> list[JobRow]:
    """Run the jobs not yet done, write each as it finishes, assemble the output; returns the summary.

    Checked in this process before any job starts: the plan matches the one the finished jobs were
    made with, every record reads (a record that does not fails its jobs, the others go on), and the
    base scenario prepares (its warnings reach the caller). A worker that dies fails its jobs only.
    """
    import joblib

    check_backend(backend)
    if plan.time_step is not None and plan.time_step_proof is None:
        raise TtbsimError("the sweep's time step is 'auto' but was not resolved; call resolve_time_step first")
    done = store.completed()
    finished = {j.record.label for j in plan.jobs if j.key in done and j.record.label != BASELINE}
    store.claim(plan_fingerprint(plan), record_hashes(plan), finished)
    todo = [j for j in plan.jobs if j.key not in done]
    progress = Progress(total=len(plan.jobs), skipped=len(plan.jobs) - len(todo), done=len(plan.jobs) - len(todo))
    if todo:  # the base scenario's checks at each speed, on the jobs without a record: a bad record fails its
        # own jobs only
        for sc in {batch_signature(j.scenario): j.scenario for j in plan.jobs if j.record.label == BASELINE}.values():
            prepare(sc)
    unreadable = _check_records(todo)
    for key, message in unreadable.items():
        store.save_failure(key, message)
        progress.failed += 1
    todo = [j for j in todo if j.key not in unreadable]  # earlier failures are retried
    if on_progress:
        on_progress(progress)
    batches = make_batches(todo, batch_size)
    for marker in store.jobs_dir.glob("*.started"):  # an earlier run's
        marker.unlink(missing_ok=True)
    run_one = functools.partial(execute_batch, histories=plan.histories, started_dir=str(store.jobs_dir),
                                parent_pid=os.getpid() if backend == "loky" else None)
    pending = {j.key for j in todo}
    attempts = 0
    while batches:
        # a worker that dies (out of memory, a signal) fails the jobs it held; the jobs that had not
        # started go back to the queue, in a new pool (at most MAX_POOL_RESTARTS times)
        attempts += 1
        payloads = [[(j.key, j.scenario) for j in b] for b in batches]
        try:
            for outcomes in _map(run_one, payloads, n_jobs, backend, scheduler, joblib):
                for key, kind, value in outcomes:
                    if kind == "result":
                        store.save(key, value)  # type: ignore[arg-type]
                        if value.success:  # type: ignore[union-attr]
                            progress.done += 1
                        else:
                            progress.failed += 1
                    else:
                        store.save_failure(key, str(value))
                        progress.failed += 1
                    pending.discard(key)
                    if on_progress:
                        on_progress(progress)
            batches = []
        except TtbsimError:
            raise
        except Exception as exc:  # noqa: BLE001 - a worker killed: fail what it held, requeue the rest
            why = f"the worker process running it died ({type(exc).__name__}: {exc}); run the sweep again to retry"
            left = [b for b in batches if any(j.key in pending for j in b)]
            held = [b for b in left if any((store.jobs_dir / f"{j.key}.started").is_file() for j in b)]
            give_up = attempts > MAX_POOL_RESTARTS or not held  # no marker seen: cannot tell, do not loop
            for b in (left if give_up else held):
                for j in b:
                    if j.key in pending:
                        store.save_failure(j.key, why)
                        pending.discard(j.key)
                        progress.failed += 1
            batches = [] if give_up else [b for b in left if b not in held]
            if on_progress:
                on_progress(progress)
    for marker in store.jobs_dir.glob("*.started"):
        marker.unlink(missing_ok=True)
    meta = record_metadata({j.record.label: str(j.record.path) for j in plan.jobs if j.record.label != BASELINE},
                           plan.base, plan.events)
    attrs = sweep_attributes(sweep=plan.source, scenario_json=plan.base.model_dump_json(), histories=plan.histories,
                             missing_records=[r.label for r in plan.missing], plan_fingerprint=plan_fingerprint(plan),
                             record_hashes=getattr(store, "record_hashes", {}),
                             time_step_s=plan.base.simulation.time_step_s, time_step_proof=plan.time_step_proof,
                             seeds=list(plan.seeds) if plan.seeds is not None else None,
                             speeds_kmh=list(plan.speeds_kmh) if plan.speeds_kmh is not None else None, records=meta)
    events = {label: r["event"] for label, r in meta["records"].items()}
    rows = store.assemble([(j.key, j.record.label, j.amplitude_g, j.seed, j.speed_kmh) for j in plan.jobs], attrs,
                          events)
    return rows


@dataclass(frozen=True)
class SweepResult:
    """What a sweep made: its output file and CSV summary, the plan it ran and a row per job."""

    path: Path
    csv_path: Path
    plan: SweepPlan
    rows: list[JobRow]

    @property
    def failed(self) -> list[JobRow]:
        """The jobs that did not finish (failed, or without a result)."""
        return [r for r in self.rows if r.status != "done"]


def default_output(source: str | Path) -> Path:
    """The output of a sweep read from ``source`` when none is given: SOURCE's stem .h5, in the current folder."""
    return Path(f"{Path(source).stem}.h5")


def sweep(spec: SweepSpec, *, output: str | Path | None = None, source: str | Path = "", n_jobs: int = 2,
          backend: str = "loky", scheduler: str | None = None, batch_size: int = DEFAULT_BATCH_SIZE,
          on_plan: Callable[[SweepPlan, Path], None] | None = None,
          on_proof_status: Callable[[str], None] | None = None,
          on_proof: Callable[[SweepPlan, float | None], None] | None = None,
          on_progress: Callable[[Progress], None] | None = None) -> SweepResult:
    """Plan, run (resuming what an earlier run finished) and assemble a sweep: what ``ttbsim sweep`` does.

    Parameters
    ----------
    spec
        The sweep (:func:`ttbsim.sweep.spec.load_sweep_spec` reads one from a file).
    output
        The HDF5 file to write (the CSV summary goes beside it); default :func:`default_output` of
        ``source``. Checked before anything runs: no input of the sweep, no folder, writable.
    source
        The file the spec was read from, an input no output may overwrite (default: the base scenario).
    n_jobs, backend, scheduler, batch_size
        Worker processes, ``"loky"`` (this machine) or ``"dask"`` (a cluster at ``scheduler``, or a local
        one of ``n_jobs`` workers), and the most jobs integrated together.
    on_plan, on_proof_status, on_proof, on_progress
        Called with the plan and the output before anything runs; with the proof's state while the time
        step is proven; with the plan at its proven step and the estimated seconds of the jobs left
        (None without a proof); with the progress as jobs finish.

    Returns
    -------
    SweepResult
        The output file, its CSV, the plan and one row per job.

    Raises
    ------
    TtbsimError
        On a bad sweep, output or backend, before any job runs.
    """
    check_backend(backend)
    source = source or spec.scenario
    plan = plan_sweep(spec, source)
    out = Path(output) if output is not None else default_output(source)
    check_output(out, inputs=plan_inputs(plan))
    if on_plan:
        on_plan(plan, out)
    with SweepStore(out) as store:
        if plan.time_step is not None:
            plan = resolve_time_step(plan, store, n_jobs, on_proof_status)
            if on_proof:
                on_proof(plan, time_estimate_s(plan, store, n_jobs, batch_size))
        rows = run_sweep(plan, store, n_jobs=n_jobs, backend=backend, scheduler=scheduler, batch_size=batch_size,
                         on_progress=on_progress)
        return SweepResult(out, store.csv_path, plan, rows)


def run_sweep_file(path: str | Path, *, output: str | Path | None = None, n_jobs: int = 2, backend: str = "loky",
                   scheduler: str | None = None, batch_size: int = DEFAULT_BATCH_SIZE, **changes: object) -> Path:
    """A sweep file run end to end: :func:`sweep` of :func:`ttbsim.sweep.spec.load_sweep_spec` ``(path, **changes)``.

    Parameters
    ----------
    path
        A sweep file, or a scenario file with ``records`` and ``amplitudes_g`` among ``changes``.
    output
        The HDF5 file (default: the file's stem .h5 in the current folder).
    n_jobs, backend, scheduler, batch_size
        As :func:`sweep`.
    **changes
        Fields of :class:`~ttbsim.sweep.spec.SweepSpec` that replace the file's (``records``,
        ``amplitudes_g``, ``seeds``, ``speeds_kmh``, ``histories``, ``set``, ``time_step_s``, ...).

    Returns
    -------
    pathlib.Path
        The output file.

    Examples
    --------
    >>> out = run_sweep_file("configs/paper-sweep.toml", output="kobe.h5", records=["kobe1995"],
    ...                      amplitudes_g=[0.2, 0.4], set=["simulation.duration_s=8"])  # doctest: +SKIP
    """
    spec = load_sweep_spec(path, **changes)
    return sweep(spec, output=output, source=path, n_jobs=n_jobs, backend=backend, scheduler=scheduler,
                 batch_size=batch_size).path


def time_estimate_s(plan: SweepPlan, store: SweepStore, n_jobs: int, batch_size: int) -> float | None:
    """The sweep's remaining wall time from its time-step proof: the proof ran its jobs (at most a few lane
    groups) as one batch at the chosen step, and a batch of up to ``batch_size`` costs about as much when
    both fill the same lane groups; None without a proof. A rough guide."""
    proof = plan.time_step_proof
    if not proof or proof.get("recommended_s") is None:
        return None
    try:
        wall = proof["wall_time_s"][proof["time_steps_s"].index(proof["recommended_s"])]
    except (KeyError, ValueError, IndexError):
        return None
    done = store.completed()
    todo = [j for j in plan.jobs if j.key not in done]
    batches = make_batches(todo, batch_size)
    n_proof = max(len(proof.get("labels") or [1]), 1)
    from ttbsim.integrate.kernel import batch_width  # the lane groups' columns a batch fills

    per_batch = wall * max(batch_width(min(batch_size, len(todo) or 1)) / batch_width(n_proof), 1.0)
    return math.ceil(len(batches) / max(n_jobs, 1)) * per_batch


BACKENDS = ("loky", "dask")


def check_backend(backend: str) -> None:
    """One sentence for a backend ttbsim does not have (before any file is made)."""
    if backend not in BACKENDS:
        raise TtbsimError(f"unknown backend '{backend}'; use loky (one machine) or dask (a cluster)")


def _map(func, payloads, n_jobs: int, backend: str, scheduler: str | None, joblib) -> Iterator:
    if backend == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise TtbsimError("--backend dask needs dask.distributed: pip install 'ttbsim[dask]'") from None
        cluster = None if scheduler else LocalCluster(n_workers=n_jobs, threads_per_worker=1, processes=True,
                                                      host="127.0.0.1", dashboard_address=":0")
        try:
            client = Client(scheduler or cluster)
        except OSError as exc:
            raise TtbsimError(f"cannot reach the dask scheduler at '{scheduler}' ({exc}); start it with "
                              "`dask scheduler` and workers with `dask worker ADDRESS`") from None
        try:
            with joblib.parallel_config(backend="dask"):
                yield from joblib.Parallel(n_jobs=-1, return_as="generator_unordered")(
                    joblib.delayed(func)(p) for p in payloads)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        return
    check_backend(backend)
    if n_jobs == 1:
        yield from (func(p) for p in payloads)
        return
    yield from joblib.Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered")(
        joblib.delayed(func)(p) for p in payloads)
