"""``ttbsim converge`` as a study: its spec, its run and its result (the rules: ttbsim.convergence.rules).

A scenario runs through ttbsim.pipeline at each candidate time step (several scenarios that differ only
in their earthquake run in batches of one lane group); :class:`Convergence` holds every indicator at every candidate,
its change from the finest, and the recommendation, and writes and reads itself
(ttbsim.convergence.file).
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from ttbsim.convergence.rules import (
    COUNT_COLUMNS,
    DEFAULT_TIME_STEPS_S,
    DEFAULT_TOLERANCE,
    RULES_VERSION,
    TIME_COLUMNS,
    agreement,
    check_candidates,
    parse_time_steps,
    recommend,
)
from ttbsim.errors import TtbsimError
from ttbsim.scenario.schema import MAX_REFINEMENT, Scenario, whole_ratio
from ttbsim.spec import StudySpec
from ttbsim.workers import IDLE_WORKER_TIMEOUT_S


@dataclass(frozen=True)
class CandidateRun:
    """The proof's scenarios (a batch, or one) at one candidate time step."""

    time_step_s: float
    output_every: int
    status: str                 # "done", or "failed" when any of its scenarios stopped
    message: str
    values: dict[str, float]    # indicator -> value: a summary column (ttbsim.channels.summary_values),
                                # "LABEL/column" when the proof has several scenarios
    wall_time_s: float          # the run (the batch's, for several scenarios; the sum of its batches' where
                                # they ran in lane groups apart: PROOF_BATCH), without numba's compile
    steps: int
    warnings: list[str] = field(default_factory=list)
    fine_time_step_s: float | None = None  # --refine: where the contact needed it, this step (the finest)
    refined_steps: int = 0      # ... the steps integrated at it (the batch's; the most of its batches')


@dataclass(frozen=True)
class Convergence:
    """The candidates' runs, their changes from the finest, and the recommended time step."""

    runs: tuple[CandidateRun, ...]
    tolerance: float
    changes: dict[str, list[float]]
    agrees: dict[str, list[bool]]
    recommended_s: float | None
    duration_s: float
    shortened: bool             # --duration: the proof covers only the first duration_s of the run
    scenario_json: str
    labels: tuple[str, ...] = ()  # the proof's scenarios when there are several (a sweep's jobs)
    force_scale_n: float = 0.0    # the static axle load P0 the forces' changes are relative to (at least)

    @property
    def time_steps_s(self) -> tuple[float, ...]:
        return tuple(r.time_step_s for r in self.runs)

    @property
    def refine(self) -> bool:
        """Whether the candidates coarser than the finest ran refined at it (ttbsim.integrate.adaptive)."""
        return any(r.fine_time_step_s is not None for r in self.runs)

    @property
    def recommended_fine_s(self) -> float | None:
        """The fine step that goes with ``recommended_s`` (``simulation.fine_time_step_s``): the finest
        candidate with ``refine`` when a coarser one is recommended, else None."""
        if not self.refine or self.recommended_s is None or self.recommended_s == self.time_steps_s[0]:
            return None
        return self.time_steps_s[0]

    def passes(self) -> list[bool]:
        """Whether each candidate agrees on every indicator."""
        return [all(ok[i] for ok in self.agrees.values()) for i in range(len(self.runs))]

    def worst(self, i: int) -> tuple[str, float]:
        """The indicator that moved most at candidate i, and its change: among those that disagree if any
        do, else among those held to the tolerance (the lift-off columns have rules of their own)."""
        failing = [k for k, ok in self.agrees.items() if not ok[i]]
        judged = [k for k in self.changes if k.rpartition("/")[2] not in (*COUNT_COLUMNS, *TIME_COLUMNS)]
        pool = {k: self.changes[k][i] for k in (failing or judged) if not math.isnan(self.changes[k][i])}
        if not pool:
            return (failing[0] if failing else ""), math.nan
        key = max(pool, key=pool.get)
        return key, pool[key]

    def write(self, path: str | Path) -> Path:
        """The proof as one HDF5 file, written atomically (layout: ttbsim.convergence.file)."""
        from ttbsim.convergence.file import write_convergence

        return write_convergence(Path(path), self)

    @classmethod
    def read(cls, path: str | Path) -> Convergence:
        """The proof a :meth:`write` (or ``ttbsim converge``) wrote, back as a :class:`Convergence`."""
        from ttbsim.convergence.file import read_convergence

        return read_convergence(path)

    def to_xarray(self):
        """The proof as an ``xarray.Dataset`` on the dimension ``time_step`` (finest first): each indicator
        as a variable (``/`` of a several-scenario key as ``__``), its change as ``change__<name>`` and
        whether it agrees as ``agrees__<name>``; per candidate ``agrees``, ``status``, ``wall_time_s``.
        Needs xarray (``pip install 'ttbsim[xarray]'``)."""
        try:
            import xarray as xr
        except ImportError:
            raise TtbsimError("Convergence.to_xarray needs xarray: pip install 'ttbsim[xarray]'") from None
        from ttbsim.channels import summary_units

        units = summary_units()
        dims = ("time_step",)
        variables: dict[str, tuple] = {
            "agrees": (dims, np.array(self.passes())),
            "status": (dims, np.array([r.status for r in self.runs], dtype=object)),
            "wall_time_s": (dims, np.array([r.wall_time_s for r in self.runs]), {"units": "s"}),
            "fine_time_step_s": (dims, np.array([r.fine_time_step_s or 0.0 for r in self.runs]),
                                 {"units": "s", "description": "0: every step at time_step"}),
            "refined_steps": (dims, np.array([r.refined_steps for r in self.runs])),
        }
        for key, changes in self.changes.items():
            name = key.replace("/", "__")
            unit = units.get(key.rpartition("/")[2], "")
            variables[name] = (dims, np.array([r.values.get(key, math.nan) for r in self.runs]), {"units": unit})
            variables[f"change__{name}"] = (dims, np.array(changes, dtype=float), {"units": "1"})
            variables[f"agrees__{name}"] = (dims, np.array(self.agrees[key]))
        coords = {"time_step": ("time_step", np.array(self.time_steps_s), {"units": "s"})}
        attrs = {"tolerance": self.tolerance, "recommended_time_step_s": self.recommended_s or 0.0,
                 "duration_s": self.duration_s, "shortened": int(self.shortened), "scenario": self.scenario_json,
                 "refine": int(self.refine), "recommended_fine_time_step_s": self.recommended_fine_s or 0.0}
        return xr.Dataset(variables, coords=coords, attrs=attrs)

    def to_json(self) -> dict:
        """Everything but the scenario, for a sweep's file and its report."""
        return {"time_steps_s": list(self.time_steps_s), "tolerance": self.tolerance,
                "recommended_s": self.recommended_s, "duration_s": self.duration_s, "shortened": self.shortened,
                "labels": list(self.labels), "agrees": self.passes(), "force_scale_n": self.force_scale_n,
                "rules_version": RULES_VERSION, "refine": self.refine, "fine_time_step_s": self.recommended_fine_s,
                "fine_time_steps_s": [r.fine_time_step_s for r in self.runs],
                "refined_steps": [r.refined_steps for r in self.runs], "steps": [r.steps for r in self.runs],
                "wall_time_s": [r.wall_time_s for r in self.runs], "status": [r.status for r in self.runs],
                "values": {k: [r.values.get(k, math.nan) for r in self.runs] for k in self.changes},
                "changes": self.changes,
                "worst": [list(self.worst(i)) for i in range(len(self.runs))]}


#: :func:`at_time_step`'s ``fine_s`` by default: the scenario's own fine step, if it has one.
KEEP = "keep"


def at_time_step(sc: Scenario, dt: float, duration_s: float | None = None,
                 fine_s: float | None | str = KEEP) -> tuple[Scenario, int]:
    """The scenario at another time step, with the same output interval in time (module docstring),
    refined at ``fine_s`` where the contact needs it (``simulation.fine_time_step_s``; None: every step
    at ``dt``; :data:`KEEP`: the scenario's own)."""
    sim = sc.simulation
    every = max(1, math.floor(sim.output_every * sim.time_step_s / dt * (1 + 1e-9)))
    update = {"time_step_s": dt, "output_every": every}
    if fine_s != KEEP:
        update["fine_time_step_s"] = fine_s
    if duration_s is not None:
        update["duration_s"] = duration_s
    data = sc.model_dump()
    data["simulation"] = {**data["simulation"], **update}
    try:
        return Scenario.model_validate(data), every
    except ValidationError as exc:
        from ttbsim.scenario.load import format_validation_error

        raise TtbsimError(format_validation_error(exc, f"at the time step {dt:g} s")) from None


def run_candidate(scenarios: Sequence[Scenario], labels: Sequence[str], dt: float,
                  duration_s: float | None = None, parent_pid: int | None = None,
                  fine_s: float | None = None) -> CandidateRun:
    """One candidate: the scenarios at ``dt`` (refined at ``fine_s`` where the contact needs it) as one
    batch (ttbsim.pipeline.run_batch), reduced to their summary columns (what crosses processes); in a
    worker of ``parent_pid``, one that exits when that process dies (ttbsim.workers)."""
    from ttbsim.channels import summary_values
    from ttbsim.pipeline import TtbsimWarning, run_batch
    from ttbsim.workers import die_with

    if parent_pid is not None:
        die_with(parent_pid)

    pairs = [at_time_step(sc, dt, duration_s, fine_s) for sc in scenarios]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", TtbsimWarning)
        results = run_batch([scd for scd, _ in pairs])
    values: dict[str, float] = {}
    for label, r in zip(labels or [""], results):
        for column, x in summary_values(r.peaks).items():
            values[f"{label}/{column}" if labels else column] = x if r.success else math.nan
    failed = [(label, r) for label, r in zip(labels or [""], results) if not r.success]
    first = results[0]
    compile_s = float(first.info.compile_s)
    batch_wall = float(first.info.batch_wall_time_s or first.wall_time_s)  # the whole batch's
    message = "; ".join(f"{label + ': ' if label else ''}{r.message}" for label, r in failed)
    return CandidateRun(dt, pairs[0][1], "failed" if failed else "done", message, values,
                        batch_wall - compile_s, int(first.info.steps_done),
                        sorted({str(w.message) for w in caught if issubclass(w.category, TtbsimWarning)}),
                        fine_s, int(first.info.refined_steps or 0))


#: The proof's scenarios per batch: one lane group (ttbsim.integrate.kernel.LANES), as a sweep's batches.
PROOF_BATCH = 8


def _merged(parts: list[CandidateRun]) -> CandidateRun:
    """One candidate's batches as one run: their values, the first failure's status, the messages, the sum
    of their wall times and the most refined steps of any of them."""
    if len(parts) == 1:
        return parts[0]
    first = parts[0]
    values = {k: v for r in parts for k, v in r.values.items()}
    failed = [r for r in parts if r.status != "done"]
    return CandidateRun(first.time_step_s, first.output_every, "failed" if failed else "done",
                        "; ".join(r.message for r in failed if r.message), values, sum(r.wall_time_s for r in parts),
                        first.steps, sorted({w for r in parts for w in r.warnings}), first.fine_time_step_s,
                        max(r.refined_steps for r in parts))


def converge(sc: Scenario | Sequence[Scenario], *, time_steps: Sequence[float] = DEFAULT_TIME_STEPS_S,
             tolerance: float = DEFAULT_TOLERANCE, jobs: int = 2, duration_s: float | None = None,
             labels: Sequence[str] = (), refine: bool = False,
             on_plan: Callable[[Scenario, tuple[float, ...], float | None, int, bool], None] | None = None,
             given: dict[int, CandidateRun] | None = None) -> Convergence:
    """Run a scenario at every candidate time step and recommend the largest whose indicators agree.

    ``sc`` may be several scenarios that differ only in their earthquake (a sweep's proof jobs, named
    by ``labels``): they run in batches of PROOF_BATCH (one lane group) at each candidate, every
    candidate's batches on the ``jobs`` workers together, and the recommendation holds for all.

    Parameters
    ----------
    sc
        The scenario, or the scenarios of one batch.
    time_steps
        The candidates, s, finest (the reference) first.
    tolerance
        The largest relative change of any indicator from the finest step.
    jobs
        Worker processes.
    duration_s
        Shorten every run to this (the proof then covers only that window).
    labels
        Names of the scenarios, for the table.
    refine
        Run each candidate coarser than the finest with the finest as its fine step
        (``simulation.fine_time_step_s``: the windows near a wheel lift-off integrated again at it); the
        finest runs every step at itself, as the reference. The recommendation is then the pair.
    on_plan
        Called with the (first) scenario, the candidates, ``duration_s``, ``jobs`` and ``refine`` once the
        input is checked, before any run.
    given
        Candidates already run, by their index in ``time_steps``: their runs as :func:`run_candidate` would
        give them, on these very scenarios (a settled sweep's proof runs its coarsest candidate as the
        sweep's jobs, and the others beside the sweep's first round: ttbsim.sweep.time_step). Scenarios of
        other durations then come in batches of PROOF_BATCH of one duration each, as those runs had them.

    Returns
    -------
    Convergence
        Every indicator at every step, its change, and ``recommended_s``.

    Raises
    ------
    TtbsimError
        For bad candidates or tolerance, bad input of the scenario, and when the run at the finest step
        fails (there is then nothing to compare to).
    """
    from joblib import Parallel

    from ttbsim.pipeline import prepare

    scenarios = [sc] if isinstance(sc, Scenario) else list(sc)
    if labels and len(labels) != len(scenarios):
        raise TtbsimError("converge: give one label per scenario of the proof")
    if len(scenarios) > 1 and not labels:
        raise TtbsimError("converge: several scenarios need one label each")
    labels = tuple(labels)
    time_steps = tuple(float(t) for t in time_steps)
    check_candidates(time_steps, tolerance)
    given = dict(given or {})
    if any(not 0 <= k < len(time_steps) for k in given):
        raise TtbsimError("converge: a given run must be of one of the candidates")
    if refine:
        check_refinable(time_steps)
    fines = candidate_fines(time_steps, refine)
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise TtbsimError(f"--duration {duration_s:g} must be a positive number of seconds")
    if duration_s is not None and duration_s > scenarios[0].simulation.duration_s:
        raise TtbsimError(f"--duration {duration_s:g} s is longer than the scenario's "
                          f"{scenarios[0].simulation.duration_s:g} s; it shortens the runs, so give at most "
                          f"{scenarios[0].simulation.duration_s:g} (or change simulation.duration_s with --set)")
    for dt, fine in zip(time_steps, fines):  # bad input fails here, for every candidate, before any run
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prepared = prepare(at_time_step(scenarios[0], dt, duration_s, fine)[0])
    force_scale = float(np.min(prepared.train.static_axle_load_n))  # P0, the forces' scale
    if on_plan is not None:
        on_plan(scenarios[0], time_steps, duration_s, jobs, refine)
    # each candidate's scenarios in batches of one lane group, every candidate's batches on the workers
    # together (candidate_tasks)
    if given and any(len({scenarios[i].simulation.duration_s for i in chunk}) > 1 for chunk in proof_chunks(scenarios)):
        raise TtbsimError(f"converge: with runs given, each batch of {PROOF_BATCH} scenarios must share one duration, "
                          "as the given runs' batches did")
    tasks = candidate_tasks(scenarios, labels, time_steps, refine, duration_s, skip=set(given))
    if tasks:
        with warnings.catch_warnings():
            # a worker done with its last batch exits after IDLE_WORKER_TIMEOUT_S while the other still runs
            # one (ttbsim.workers asks that of it); loky warns of it as if it were lost work
            warnings.filterwarnings("ignore", message="A worker stopped while some jobs were given",
                                    category=UserWarning)
            parts = Parallel(n_jobs=min(jobs, len(tasks)), backend="loky",
                             idle_worker_timeout=IDLE_WORKER_TIMEOUT_S)(task for _, task in tasks)
        given.update(merged_runs(tasks, parts))
    runs = [given[k] for k in range(len(time_steps))]
    if runs[0].status != "done" and all(math.isnan(x) for x in runs[0].values.values()):
        raise TtbsimError(f"the run at the finest time step, {time_steps[0]:g} s, stopped ({runs[0].message}); "
                          "there is nothing to compare the others with")
    # a proof job that stops at the finest step drops out of the proof (its indicators are NaN there,
    # which agreement() leaves out); its message stays in the finest run's
    keys = list(runs[0].values)
    values = {k: [r.values.get(k, math.nan) for r in runs] for k in keys}
    changes, agrees = agreement(time_steps, values, tolerance, force_scale)
    best = recommend(time_steps, values, tolerance, force_scale)
    duration = max(s.simulation.duration_s for s in scenarios) if duration_s is None else duration_s
    return Convergence(tuple(runs), tolerance, changes, agrees, best, duration,
                       duration_s is not None and duration_s < scenarios[0].simulation.duration_s,
                       scenarios[0].model_dump_json(), labels, force_scale)


def candidate_fines(time_steps: Sequence[float], refine: bool) -> list[float | None]:
    """Each candidate's fine step: none for the finest (the reference runs every step at itself); the finest
    for the others with ``refine``."""
    return [None] + [time_steps[0] if refine else None] * (len(time_steps) - 1)


def candidate_tasks(scenarios: Sequence[Scenario], labels: Sequence[str], time_steps: Sequence[float], refine: bool,
                    duration_s: float | None = None, skip: set[int] | frozenset[int] = frozenset()) -> list:
    """The runs of :func:`converge` as joblib tasks, (candidate index, delayed :func:`run_candidate`): every
    candidate not in ``skip``, in batches of PROOF_BATCH scenarios, the finest (the costliest) first, so
    that the workers share the reference instead of one of them running it alone while the other waits
    (docs/explanation/kernel.md, the far-field sweep). :func:`merged_runs` makes their outcomes the
    candidates' runs."""
    from joblib import delayed

    labels = tuple(labels)
    return [(c, delayed(run_candidate)([scenarios[i] for i in chunk], [labels[i] for i in chunk] if labels else labels,
                                       dt, duration_s, os.getpid(), fine))
            for c, (dt, fine) in enumerate(zip(time_steps, candidate_fines(time_steps, refine))) if c not in skip
            for chunk in proof_chunks(scenarios)]


def proof_chunks(scenarios: Sequence[Scenario]) -> list[list[int]]:
    """The indices of a proof's scenarios in batches of PROOF_BATCH (one lane group), in their order."""
    return [list(range(i, min(i + PROOF_BATCH, len(scenarios)))) for i in range(0, len(scenarios), PROOF_BATCH)]


def merged_runs(tasks: list, parts: Sequence[CandidateRun]) -> dict[int, CandidateRun]:
    """The outcomes ``parts`` of :func:`candidate_tasks`' ``tasks`` (in their order) as one run a candidate."""
    out: dict[int, list[CandidateRun]] = {}
    for (c, _), run in zip(tasks, parts):
        out.setdefault(c, []).append(run)
    return {c: _merged(runs) for c, runs in out.items()}


def check_refinable(time_steps: Sequence[float], what: str = "--time-steps") -> None:
    """One sentence where ``refine`` cannot refine a candidate at the finest: a candidate that is not a
    whole multiple of it (ttbsim.scenario.schema.Simulation.fine_time_step_s)."""
    finest = time_steps[0]
    for dt in time_steps[1:]:
        ratio = whole_ratio(dt, finest)
        if ratio is None or ratio > MAX_REFINEMENT:
            raise TtbsimError(f"{what} with --refine: {dt:g} s is not a whole multiple of the finest, "
                              f"{finest:g} s (at most {MAX_REFINEMENT} times), which refines it; give candidates "
                              f"that are, e.g. {finest:g},{2 * finest:g},{5 * finest:g},{10 * finest:g}")


class ConvergeSpec(StudySpec):
    """What ``ttbsim converge`` is asked for, validated in one place (the command's flags load into it;
    ``time_steps_s`` may be given as ``"1e-4,2e-4,4e-4"``); :func:`converge` takes :meth:`options`."""

    COMMAND: ClassVar[str] = "ttbsim converge"
    FLAGS: ClassVar[dict[str, str]] = {"time_steps_s": "--time-steps", "tolerance": "--tolerance",
                                       "duration_s": "--duration", "jobs": "--jobs", "refine": "--refine"}

    time_steps_s: tuple[float, ...] = Field(DEFAULT_TIME_STEPS_S, description=(
        "The candidate time steps, s, finest (the reference) first."))
    tolerance: float = Field(DEFAULT_TOLERANCE, description=(
        "The largest relative change of any indicator from the finest step, between 0 and 1."))
    duration_s: float | None = Field(None, description=(
        "Shorten every run to this, s (the proof covers only it); at most the scenario's duration."))
    jobs: int = Field(2, ge=1, description="Worker processes.")
    refine: bool = Field(False, description=(
        "Run the candidates coarser than the finest refined at the finest where the contact needs it."))

    @field_validator("time_steps_s", mode="before")
    @classmethod
    def _steps(cls, v: object) -> object:
        if isinstance(v, str):
            return parse_time_steps(v)
        return v

    @field_validator("duration_s")
    @classmethod
    def _duration(cls, v: float | None) -> float | None:
        if v is not None and not v > 0:
            raise ValueError(f"--duration {v:g} must be a positive number of seconds")
        return v

    @field_validator("tolerance")
    @classmethod
    def _tolerance(cls, v: float) -> float:
        if not 0.0 < v < 1.0:
            raise ValueError(f"--tolerance {v:g} must lie between 0 and 1 (e.g. 0.005 for 0.5 %)")
        return v

    @model_validator(mode="after")
    def _candidates(self) -> "ConvergeSpec":
        check_candidates(self.time_steps_s, self.tolerance, "--time-steps")
        if self.refine:
            check_refinable(self.time_steps_s)
        return self

    def options(self) -> dict[str, object]:
        """The keywords of :func:`converge`."""
        return {"time_steps": self.time_steps_s, "tolerance": self.tolerance, "jobs": self.jobs,
                "duration_s": self.duration_s, "refine": self.refine}


#: ``converge_spec(**fields)``: :meth:`ConvergeSpec.of`, the spec of a command's flags.
converge_spec = ConvergeSpec.of
