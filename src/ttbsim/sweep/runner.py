"""Run a sweep's plan with joblib (loky by default, dask.distributed on request): ``ttbsim sweep``.

The batches of the plan (ttbsim.sweep.plan) run in worker processes; results come back to the main
process, which alone writes the output (ttbsim.sweep.store, the file format: ttbsim.sweep.file).
:func:`sweep` does it all: plan, prove the time step where it is ``"auto"`` (ttbsim.sweep.time_step),
run, assemble.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ttbsim.errors import TtbsimError
from ttbsim.io.atomic import check_output
from ttbsim.pipeline import Settling, TtbsimWarning, batch_signature, prepare, run_batch
from ttbsim.result import Result
from ttbsim.scenario.schema import Scenario
from ttbsim.sweep.durations import (
    batches_by_end,
    durations_attribute,
    expected_ends_s,
    record_floors,
    settled_round,
    settling,
)
from ttbsim.sweep.file import BASELINE, JobRow, job_values, sweep_attributes
from ttbsim.sweep.plan import (
    DEFAULT_BATCH_SIZE,
    SweepPlan,
    check_records,
    default_output,
    make_batches,
    plan_fingerprint,
    plan_inputs,
    plan_sweep,
    record_hashes,
)
from ttbsim.sweep.records import record_metadata
from ttbsim.sweep.search import limit_label, next_jobs, search_limits
from ttbsim.sweep.spec import (
    SweepSpec,
    load_sweep_spec,
)
from ttbsim.sweep.store import SweepStore, check_beside, trim
from ttbsim.sweep.time_step import carried_proof, resolve_time_step, time_estimate_s
from ttbsim.workers import IDLE_WORKER_TIMEOUT_S, die_with


def execute_batch(batch: list[tuple[str, Scenario, Settling | None]], histories: str = "full",
                  started_dir: str | None = None, parent_pid: int | None = None) -> list[tuple[str, str, Result | str]]:
    """Run one batch (in a worker) of (key, scenario, how it may end early: ttbsim.pipeline.Settling, None:
    in full) jobs; every job comes back as (key, "result", Result) — done, or failed on the way with its
    histories up to the failure — or (key, "error", message) when it produced no result (bad input found
    only here, an unexpected exception).

    The results are trimmed to the histories the sweep keeps here, in the worker, so that only what
    is written travels back to the main process. With ``started_dir`` it first leaves a marker
    KEY.started there for each job, so that when a worker dies the main process can tell the jobs
    it held from those that never started.
    """
    keys = [k for k, _, _ in batch]
    if parent_pid is not None:
        die_with(parent_pid)
    if started_dir is not None:
        for key in keys:
            Path(started_dir, f"{key}.started").touch()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TtbsimWarning)  # kept in each Result.warnings
        try:
            outcomes = run_batch([sc for _, sc, _ in batch], settling=[rule for _, _, rule in batch])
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
    total: int           # the jobs planned (a bracketing sweep's grows round by round)
    done: int = 0
    failed: int = 0
    skipped: int = 0
    round: int = 0       # a bracketing sweep's round (ttbsim.sweep.search), from 0


#: How many times a sweep starts a new worker pool after a worker died, for the jobs that had not started.
MAX_POOL_RESTARTS = 3


def keep_or_drop(plan: SweepPlan, store: SweepStore, drop_unplanned: bool) -> SweepPlan:
    """A change of plan on an existing output keeps what it does not re-run, or says what it would drop.

    Finished jobs of the output that the plan does not list (another seed, amplitude, record or speed)
    would vanish from the assembled file, and a time-step proof the plan no longer rests on (a step
    now given in seconds that is not the proven one, or proven on other jobs) from its attributes:
    both are refused in one sentence unless ``drop_unplanned``. A proof of the given step on the same
    jobs is carried over (ttbsim.sweep.time_step.carried_proof)."""
    planned = {j.key for j in plan.jobs}
    unplanned = sorted(store.completed() - planned)
    proof, proof_left = carried_proof(plan, store)
    if (unplanned or proof_left) and not drop_unplanned:
        what = []
        if unplanned:
            shown = ", ".join(unplanned[:3]) + (", …" if len(unplanned) > 3 else "")
            what.append(f"{len(unplanned)} finished job(s) this sweep does not plan ({shown})")
        if proof_left:
            what.append("the proof of its time step, which this sweep's time step does not rest on")
        raise TtbsimError(f"'{store.output}' holds {' and '.join(what)}; list them in the sweep to keep them, "
                          "give another -o, or pass --drop-unplanned to drop them")
    return dataclasses.replace(plan, time_step_proof=proof) if proof is not plan.time_step_proof else plan


def run_sweep(plan: SweepPlan, store: SweepStore, n_jobs: int = 2, backend: str = "loky",
              scheduler: str | None = None, batch_size: int = DEFAULT_BATCH_SIZE,
              on_progress: Callable[[Progress], None] | None = None, drop_unplanned: bool = False) -> list[JobRow]:
    """Run the jobs not yet done, write each as it finishes, assemble the output; returns the summary.

    Checked in this process before any job starts: the plan matches the one the finished jobs were
    made with, every record reads (a record that does not fails its jobs, the others go on), and the
    base scenario prepares (its warnings reach the caller). A worker that dies fails its jobs only.
    With ``plan.amplitude_search == "bracket"`` the jobs run in rounds, each chosen from the results of
    the rounds before (ttbsim.sweep.search), and the output holds the jobs run.
    """
    import joblib

    check_backend(backend)
    if plan.time_step is not None and plan.time_step_proof is None:
        raise TtbsimError("the sweep's time step is 'auto' but was not resolved; call resolve_time_step first")
    plan = keep_or_drop(plan, store, drop_unplanned)
    search = plan.amplitude_search == "bracket"
    settled = plan.durations == "settled"
    done = store.completed()
    finished = {j.record.label for j in plan.jobs if j.key in done and j.record.label != BASELINE}
    store.claim(plan_fingerprint(plan), record_hashes(plan), finished)
    runs = store.summary_rows(done & {j.key for j in plan.jobs}) if search or settled else {}
    todo = next_round(plan, runs, done, search)
    resumed = len(done & {j.key for j in plan.jobs})
    again = sum(1 for j in todo if j.key in done)  # settled: jobs that ended early unsettled, to run again longer
    progress = Progress(total=resumed + len(todo) if search else len(plan.jobs) + again, skipped=resumed - again,
                        done=resumed)
    if todo:  # the base scenario's checks at each speed, on the jobs without a record: a bad record fails its
        # own jobs only
        for sc in {batch_signature(j.scenario): j.scenario for j in plan.jobs if j.record.label == BASELINE}.values():
            prepare(sc)
    for marker in store.jobs_dir.glob("*.started"):  # an earlier run's
        marker.unlink(missing_ok=True)
    # a search's rounds share one local dask cluster (each would otherwise start its own, whose workers
    # load the compiled loop again)
    cluster = _local_cluster(n_jobs) if search and todo and backend == "dask" and scheduler is None else None
    floors = record_floors(plan) if settled and todo else {}  # the records' floors, to batch by end
    try:
        while todo:
            _run_jobs(todo, plan, store, n_jobs, backend, cluster.scheduler_address if cluster else scheduler,
                      batch_size, progress, on_progress, runs, joblib, floors)
            if not (search or settled):
                break
            todo = next_round(plan, runs, set(runs), search)
            progress.total += len(todo) if search else sum(1 for j in todo if j.key in runs)  # + the runs again
            progress.round += 1 if todo and search else 0
    finally:
        if cluster is not None:
            cluster.close()
    if on_progress:
        on_progress(progress)
    meta = record_metadata({j.record.label: str(j.record.path) for j in plan.jobs if j.record.label != BASELINE},
                           plan.base, plan.events)
    # the jobs run (a job that produced no result keeps its message); every job of the grid: a grid's file
    assembled = [j for j in plan.jobs if not search or j.key in runs or store.failure(j.key) is not None]
    searched = search and len(assembled) < len(plan.jobs)
    attrs = sweep_attributes(sweep=plan.source, scenario_json=plan.base.model_dump_json(), histories=plan.histories,
                             missing_records=[r.label for r in plan.missing], plan_fingerprint=plan_fingerprint(plan),
                             record_hashes=getattr(store, "record_hashes", {}),
                             time_step_s=plan.base.simulation.time_step_s, time_step_proof=plan.time_step_proof,
                             seeds=list(plan.seeds) if plan.seeds is not None else None,
                             speeds_kmh=list(plan.speeds_kmh) if plan.speeds_kmh is not None else None, records=meta,
                             amplitude_search="bracket" if searched else "grid", grid_jobs=len(plan.jobs),
                             search_limits=[limit_label(lim) for lim in search_limits()] if searched else [],
                             amplitudes_g=plan.amplitudes_g, durations=durations_attribute(plan))
    events = {label: r["event"] for label, r in meta["records"].items()}
    rows = store.assemble([(j.key, j.record.label, j.amplitude_g, j.seed, j.speed_kmh) for j in assembled], attrs,
                          events)
    return rows


def next_round(plan: SweepPlan, runs: dict[str, dict | None], done: set[str], search: bool) -> list:
    """The jobs to run next: the search's next round (ttbsim.sweep.search) or the grid's jobs not done; with
    ``durations = "settled"`` with the jobs that must run again for longer (ttbsim.sweep.durations)."""
    wanted = next_jobs(plan, runs) if search else [j for j in plan.jobs if j.key not in done]
    return settled_round(plan, wanted, runs) if plan.durations == "settled" else wanted


def round_batches(plan: SweepPlan, todo: list, runs: dict[str, dict | None], floors: dict,
                  batch_size: int) -> tuple[list[list], dict[str, Settling | None]]:
    """A round's batches, in the order the workers take them, and each job's rule to end early (None: in
    full): by expected end with ``durations = "settled"`` (ttbsim.sweep.durations), else the plan's order.
    The batches a sweep runs depend on the plan and on ``runs`` alone, not on when or where they run."""
    settled = plan.durations == "settled"
    rules = {j.key: settling(plan, j, runs) if settled else None for j in todo}
    if settled:
        return batches_by_end(todo, batch_size, expected_ends_s(plan, todo, runs, floors)), rules
    return make_batches(todo, batch_size), rules


def _run_jobs(todo: list, plan: SweepPlan, store: SweepStore, n_jobs: int, backend: str, scheduler: str | None,
              batch_size: int, progress: Progress, on_progress: Callable[[Progress], None] | None,
              runs: dict[str, dict | None], joblib, floors: dict) -> None:
    """Run ``todo`` in batches on the workers, save each outcome as it comes back; ``runs`` gains each
    job's summary row (None: it failed). ``floors``: a settled sweep's record_floors (ttbsim.sweep.durations)."""
    unreadable = check_records(todo)
    for key, message in unreadable.items():
        store.save_failure(key, message)
        runs[key] = None
        progress.failed += 1
    todo = [j for j in todo if j.key not in unreadable]  # earlier failures are retried
    if on_progress:
        on_progress(progress)
    batches, rules = round_batches(plan, todo, runs, floors, batch_size)
    run_one = functools.partial(execute_batch, histories=plan.histories, started_dir=str(store.jobs_dir),
                                parent_pid=os.getpid() if backend == "loky" else None)
    pending = {j.key for j in todo}
    attempts = 0
    while batches:
        # a worker that dies (out of memory, a signal) fails the jobs it held; the jobs that had not
        # started go back to the queue, in a new pool (at most MAX_POOL_RESTARTS times)
        attempts += 1
        payloads = [[(j.key, j.scenario, rules[j.key]) for j in b] for b in batches]
        try:
            for outcomes in _map(run_one, payloads, n_jobs, backend, scheduler, joblib):
                for key, kind, value in outcomes:
                    if kind == "result":
                        store.save(key, value)  # type: ignore[arg-type]
                        if value.success:  # type: ignore[union-attr]
                            progress.done += 1
                            runs[key] = job_values(value)  # type: ignore[arg-type]
                        else:
                            progress.failed += 1
                            runs[key] = None
                    else:
                        store.save_failure(key, str(value))
                        progress.failed += 1
                        runs[key] = None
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
                        runs[j.key] = None
                        pending.discard(j.key)
                        progress.failed += 1
            batches = [] if give_up else [b for b in left if b not in held]
            if on_progress:
                on_progress(progress)
    for marker in store.jobs_dir.glob("*.started"):
        marker.unlink(missing_ok=True)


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

    def to_xarray(self):
        """The sweep's summary as an ``xarray.Dataset`` on the dimension ``job``: one variable per column
        (ttbsim.sweep.file), with its units. Needs xarray (``pip install 'ttbsim[xarray]'``); each job's
        histories open the same way with ``group="jobs/KEY/train"`` and so on."""
        try:
            import xarray as xr
        except ImportError:
            raise TtbsimError("SweepResult.to_xarray needs xarray: pip install 'ttbsim[xarray]'") from None
        return xr.load_dataset(self.path, engine="h5netcdf", group="summary")


def sweep(spec: SweepSpec, *, output: str | Path | None = None, source: str | Path = "", n_jobs: int = 2,
          backend: str = "loky", scheduler: str | None = None, batch_size: int = DEFAULT_BATCH_SIZE,
          on_plan: Callable[[SweepPlan, Path], None] | None = None,
          on_proof_status: Callable[[str], None] | None = None,
          on_proof: Callable[[SweepPlan, float | None], None] | None = None,
          on_progress: Callable[[Progress], None] | None = None, drop_unplanned: bool = False) -> SweepResult:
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
    drop_unplanned
        Drop what the output holds that this sweep does not plan (finished jobs it does not list, a
        time-step proof it no longer rests on) instead of refusing (:func:`keep_or_drop`).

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
    inputs = plan_inputs(plan)
    check_output(out, inputs=inputs)
    check_beside(out, inputs + [r.path.parent for r in plan.missing])
    with warnings.catch_warnings():  # the scenario's checks, memory among them, before the store is made
        warnings.simplefilter("ignore", TtbsimWarning)  # the run of the plan warns them
        prepare(plan.jobs[0].scenario)
    if on_plan:
        on_plan(plan, out)
    with SweepStore(out) as store:
        keep_or_drop(plan, store, drop_unplanned)  # before a proof runs
        if plan.time_step is not None:
            plan = resolve_time_step(plan, store, n_jobs, on_proof_status, batch_size)
            if on_proof:
                on_proof(plan, time_estimate_s(plan, store, n_jobs, batch_size))
        rows = run_sweep(plan, store, n_jobs=n_jobs, backend=backend, scheduler=scheduler, batch_size=batch_size,
                         on_progress=on_progress, drop_unplanned=drop_unplanned)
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


BACKENDS = ("loky", "dask")


def check_backend(backend: str) -> None:
    """One sentence for a backend ttbsim does not have (before any file is made)."""
    if backend not in BACKENDS:
        raise TtbsimError(f"unknown backend '{backend}'; use loky (one machine) or dask (a cluster)")


def _local_cluster(n_jobs: int):
    """A local dask cluster of ``n_jobs`` single-threaded worker processes (one sentence without dask)."""
    try:
        from dask.distributed import LocalCluster
    except ImportError:
        raise TtbsimError("--backend dask needs dask.distributed: pip install 'ttbsim[dask]'") from None
    return LocalCluster(n_workers=n_jobs, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address=":0")


def _map(func, payloads, n_jobs: int, backend: str, scheduler: str | None, joblib) -> Iterator:
    if backend == "dask":
        try:
            from dask.distributed import Client
        except ImportError:
            raise TtbsimError("--backend dask needs dask.distributed: pip install 'ttbsim[dask]'") from None
        cluster = None if scheduler else _local_cluster(n_jobs)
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
    yield from joblib.Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered",
                               idle_worker_timeout=IDLE_WORKER_TIMEOUT_S)(
        joblib.delayed(func)(p) for p in payloads)

