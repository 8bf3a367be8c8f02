"""Time-step convergence (``ttbsim converge``): the largest time step that changes no indicator.

The average-acceleration rule is unconditionally stable, not exact: it lengthens the period of a
mode of circular frequency w by (w dt)^2 / 12 to first order and does not damp it (Bathe, Finite
Element Procedures, §9.4.4; background knowledge, to be checked). Which modes a scenario's
indicators see, and so which dt is fine, depends on the scenario; the proof is to run it. A
scenario runs at each candidate time step, and every indicator the product reports (the summary
columns of ttbsim.channels.PEAKS: raw and evaluated, the worst of the train or bridge and the first
car or wheelset) is compared with its value at the finest step:

    change = |x(dt) - x(dt_min)| / max(|x(dt_min)|, s)   (0 where both are 0; infinite where only x(dt) is not)

with s = 0 for every indicator but the wheel–rail forces, whose scale s is the static axle load P0
(the smallest of the train's): the derailment criteria judge a wheel's unloading against its static
load (the load reduction ratio is (P0 - P_min) / P0), and a minimum force near lift-off, a few kN,
held to a fraction of itself would be held to a fraction of nothing (the paper sweep's Kobe 1.0 g:
8.2 kN moving by 100 N, 1.2 % of itself and 0.07 % of P0, while its LRR moved by 0.03 %). Maxima
are above P0, so for them nothing changes. For the same reason the largest wheel lift heights
(wheel_lift*_max_m) have the scale s = the flange height they are judged against
(ttbsim.indicators.limits.FLANGE_HEIGHT_M): a lift of a fraction of a millimetre held to 0.5 % of
itself is held to micrometres (the fragility records' linear proof: Kobe Shin-Osaka at 1.0 g, a
0.17-mm lift moving by 2 µm, 1.1 % of itself, at 4e-4 s); the lift-off events themselves are held to
their own rules below.

A candidate *agrees* when every change is within the tolerance and the wheel lift-off events agree
too, since a peak can hide a short nonlinear event that a larger step loses: the same number of
events (wheel_lift_off_*count), and a time off the rail (wheel_lift_off_*time_s) within the
tolerance or within the time resolution of the two runs, (dt + dt_min) per event (each end of an
event is located to a step). The recommendation is the largest candidate that agrees *and* every
finer candidate agrees as well: a coarse step that matches by a cancellation of errors while a finer
one does not is not a proof.

The output interval is a time, not a number of steps: each candidate records every
max(1, floor(output_every * dt_0 / dt)) steps (dt_0 the scenario's step), so the recorded rate, the
evaluated filters' block rate and the Sperling index's series are at least those of the scenario
(the same where the step divides the interval; 0.8 ms for 4e-4 s against 1 ms, say, where it does
not: the boxcar of the block means then differs by about 0.2 % at 53 Hz).

This module holds the rules (numpy only) and :func:`converge`, which runs a scenario through
ttbsim.pipeline at each candidate.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ttbsim.errors import TtbsimError
from ttbsim.indicators.limits import FLANGE_HEIGHT_M
from ttbsim.scenario.schema import Scenario

#: ``ttbsim converge``'s candidates and tolerance by default (issue 16).
DEFAULT_TIME_STEPS_S = (1e-4, 2e-4, 4e-4, 5e-4, 1e-3)
DEFAULT_TOLERANCE = 0.005

#: Lift-off columns: event counts must be equal; times agree to the tolerance or the resolution.
COUNT_COLUMNS = ("wheel_lift_off_count", "wheel_lift_off_ws1_count")
TIME_COLUMNS = {"wheel_lift_off_time_s": "wheel_lift_off_count",
                "wheel_lift_off_ws1_time_s": "wheel_lift_off_ws1_count"}


def parse_time_steps(text: str) -> tuple[float, ...]:
    """'1e-4,2e-4,4e-4' -> (1e-4, 2e-4, 4e-4), checked by :func:`check_candidates`."""
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise TtbsimError(f"--time-steps '{text}' is not a comma list of time steps in s, e.g. "
                          "1e-4,2e-4,4e-4") from None
    check_candidates(values, DEFAULT_TOLERANCE, "--time-steps")
    return values


def check_candidates(time_steps: Sequence[float], tolerance: float, what: str = "time_steps_s") -> None:
    """One sentence for a list that cannot prove anything: empty, one step, not positive, not increasing."""
    if len(time_steps) < 2:
        raise TtbsimError(f"{what} needs at least two time steps (the finest first), e.g. 1e-4,2e-4,4e-4; "
                          f"got {len(time_steps)}")
    bad = [t for t in time_steps if not (math.isfinite(t) and t > 0)]
    if bad:
        raise TtbsimError(f"{what}: {bad[0]:g} is not a positive, finite time step in s")
    for a, b in zip(time_steps[:-1], time_steps[1:]):
        if not b > a:
            raise TtbsimError(f"{what} must increase from the finest step (the reference) to the coarsest: "
                              f"{b:g} follows {a:g}")
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise TtbsimError(f"the tolerance {tolerance:g} must lie between 0 and 1 (e.g. 0.005 for 0.5 %)")


#: The version of the rules above; a sweep's cached proof made under other rules is made again.
RULES_VERSION = 3  # 2: wheel–rail forces relative to max(|x|, P0), 2026-12-17; 3: lift heights relative to
#                    max(|x|, the flange height), 2026-12-23


def relative_change(value: float, reference: float, scale: float = 0.0) -> float:
    """|x - x_ref| / max(|x_ref|, scale): 0 where both are 0, inf where only x is not, NaN where either is NaN."""
    if math.isnan(value) or math.isnan(reference):
        return math.nan
    denominator = max(abs(reference), scale)
    if denominator == 0.0:
        return 0.0 if value == 0.0 else math.inf
    return abs(value - reference) / denominator


def is_force(column: str) -> bool:
    """A wheel–rail force column of the summary (in N), whose change is relative to the static axle load."""
    return column.startswith("wheel_rail_force") and column.endswith("_n")


def is_lift_height(column: str) -> bool:
    """A largest-wheel-lift column of the summary (in m), whose change is relative to the flange height."""
    return column.startswith("wheel_lift_") and column.endswith("_max_m")


def agreement(time_steps: Sequence[float], values: Mapping[str, Sequence[float]], tolerance: float,
              force_scale_n: float = 0.0) -> tuple[dict[str, list[float]], dict[str, list[bool]]]:
    """Per indicator, the change of each candidate from the finest and whether it agrees (see the
    module docstring; ``force_scale_n`` the static axle load P0). Indicators that the finest run did
    not compute (NaN) are left out; a NaN at a coarser step (a run that failed) does not agree."""
    changes: dict[str, list[float]] = {}
    agrees: dict[str, list[bool]] = {}
    dt0 = time_steps[0]
    for key, xs in values.items():
        ref = xs[0]
        if math.isnan(ref):
            continue
        prefix, _, column = key.rpartition("/")  # "LABEL/column" for a proof of several scenarios
        scale = force_scale_n if is_force(column) else FLANGE_HEIGHT_M if is_lift_height(column) else 0.0
        ch = [relative_change(x, ref, scale) for x in xs]
        count_key = (f"{prefix}/{TIME_COLUMNS[column]}" if prefix and column in TIME_COLUMNS
                     else TIME_COLUMNS.get(column))
        if column in COUNT_COLUMNS:
            ok = [x == ref for x in xs]
        elif count_key in values:
            events = values[count_key][0]
            ok = [not math.isnan(x) and abs(x - ref) <= max(tolerance * abs(ref), events * (dt + dt0) + 1e-15)
                  for x, dt in zip(xs, time_steps)]
        else:
            ok = [c <= tolerance for c in ch]  # False for NaN
        changes[key], agrees[key] = ch, ok
    return changes, agrees


def recommend(time_steps: Sequence[float], values: Mapping[str, Sequence[float]], tolerance: float,
              force_scale_n: float = 0.0) -> float | None:
    """The largest candidate that agrees with the finest on every indicator, every finer one agreeing
    too (the finest itself when the next one already disagrees); None when there is no indicator."""
    check_candidates(time_steps, tolerance)
    _, agrees = agreement(time_steps, values, tolerance, force_scale_n)
    if not agrees:
        return None
    best = time_steps[0]
    for i, dt in enumerate(time_steps):
        if all(ok[i] for ok in agrees.values()):
            best = dt
        else:
            break
    return best


@dataclass(frozen=True)
class CandidateRun:
    """The proof's scenarios (a batch, or one) at one candidate time step."""

    time_step_s: float
    output_every: int
    status: str                 # "done", or "failed" when any of its scenarios stopped
    message: str
    values: dict[str, float]    # indicator -> value: a summary column (ttbsim.channels.summary_values),
                                # "LABEL/column" when the proof has several scenarios
    wall_time_s: float          # the run (the batch's, for several scenarios), without numba's compile
    steps: int
    warnings: list[str] = field(default_factory=list)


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

    def to_json(self) -> dict:
        """Everything but the scenario, for a sweep's file and its report."""
        return {"time_steps_s": list(self.time_steps_s), "tolerance": self.tolerance,
                "recommended_s": self.recommended_s, "duration_s": self.duration_s, "shortened": self.shortened,
                "labels": list(self.labels), "agrees": self.passes(), "force_scale_n": self.force_scale_n,
                "rules_version": RULES_VERSION,
                "wall_time_s": [r.wall_time_s for r in self.runs], "status": [r.status for r in self.runs],
                "values": {k: [r.values.get(k, math.nan) for r in self.runs] for k in self.changes},
                "changes": self.changes,
                "worst": [list(self.worst(i)) for i in range(len(self.runs))]}


def proof_rows(proof: dict) -> list[tuple[str, str, str, str, str]]:
    """A proof's table (:meth:`Convergence.to_json`), one row per candidate: time step, its largest
    change among the indicators held to the tolerance, that indicator, agrees, wall time (s)."""
    rows = []
    for i, dt in enumerate(proof["time_steps_s"]):
        key, change = proof["worst"][i] if i else ("", 0.0)
        worst = "reference" if i == 0 else (f"{100 * change:.2f} %" if key and change == change else "—")
        rows.append((f"{dt:g}", worst, key, "yes" if proof["agrees"][i] else "no", f"{proof['wall_time_s'][i]:.0f}"))
    return rows


def at_time_step(sc: Scenario, dt: float, duration_s: float | None = None) -> tuple[Scenario, int]:
    """The scenario at another time step, with the same output interval in time (module docstring)."""
    sim = sc.simulation
    every = max(1, math.floor(sim.output_every * sim.time_step_s / dt * (1 + 1e-9)))
    update = {"time_step_s": dt, "output_every": every}
    if duration_s is not None:
        update["duration_s"] = duration_s
    data = sc.model_dump()
    data["simulation"] = {**data["simulation"], **update}
    return Scenario.model_validate(data), every


def run_candidate(scenarios: Sequence[Scenario], labels: Sequence[str], dt: float,
                  duration_s: float | None = None, parent_pid: int | None = None) -> CandidateRun:
    """One candidate: the scenarios at ``dt`` as one batch (ttbsim.pipeline.run_batch), reduced to
    their summary columns (what crosses processes); in a worker of ``parent_pid``, one that exits
    when that process dies (ttbsim.workers)."""
    from ttbsim.channels import summary_values
    from ttbsim.pipeline import TtbsimWarning, run_batch
    from ttbsim.workers import die_with

    if parent_pid is not None:
        die_with(parent_pid)

    pairs = [at_time_step(sc, dt, duration_s) for sc in scenarios]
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
                        sorted({str(w.message) for w in caught if issubclass(w.category, TtbsimWarning)}))


def converge(sc: Scenario | Sequence[Scenario], *, time_steps: Sequence[float] = DEFAULT_TIME_STEPS_S,
             tolerance: float = DEFAULT_TOLERANCE, jobs: int = 2, duration_s: float | None = None,
             labels: Sequence[str] = ()) -> Convergence:
    """Run a scenario at every candidate time step and recommend the largest whose indicators agree.

    ``sc`` may be several scenarios that differ only in their earthquake (a sweep's proof jobs, named
    by ``labels``): they run as one batch at each candidate, and the recommendation holds for all.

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
    from joblib import Parallel, delayed

    from ttbsim.pipeline import prepare

    scenarios = [sc] if isinstance(sc, Scenario) else list(sc)
    if labels and len(labels) != len(scenarios):
        raise TtbsimError("converge: give one label per scenario of the proof")
    if len(scenarios) > 1 and not labels:
        raise TtbsimError("converge: several scenarios need one label each")
    labels = tuple(labels)
    time_steps = tuple(float(t) for t in time_steps)
    check_candidates(time_steps, tolerance)
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise TtbsimError(f"--duration {duration_s:g} must be a positive number of seconds")
    for dt in time_steps:  # bad input fails here, for every candidate, before any run
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prepared = prepare(at_time_step(scenarios[0], dt, duration_s)[0])
    force_scale = float(np.min(prepared.train.static_axle_load_n))  # P0, the forces' scale
    runs = Parallel(n_jobs=min(jobs, len(time_steps)), backend="loky")(
        delayed(run_candidate)(scenarios, labels, dt, duration_s, os.getpid()) for dt in time_steps)
    if runs[0].status != "done" and all(math.isnan(x) for x in runs[0].values.values()):
        raise TtbsimError(f"the run at the finest time step, {time_steps[0]:g} s, stopped ({runs[0].message}); "
                          "there is nothing to compare the others with")
    # a proof job that stops at the finest step drops out of the proof (its indicators are NaN there,
    # which agreement() leaves out); its message stays in the finest run's
    keys = list(runs[0].values)
    values = {k: [r.values.get(k, math.nan) for r in runs] for k in keys}
    changes, agrees = agreement(time_steps, values, tolerance, force_scale)
    best = recommend(time_steps, values, tolerance, force_scale)
    duration = scenarios[0].simulation.duration_s if duration_s is None else duration_s
    return Convergence(tuple(runs), tolerance, changes, agrees, best, duration,
                       duration_s is not None and duration_s < scenarios[0].simulation.duration_s,
                       scenarios[0].model_dump_json(), labels, force_scale)


def elongation_step_s(omega_rad_s: float, tolerance: float) -> float:
    """The time step at which the average-acceleration rule lengthens a period 2 pi / omega by
    ``tolerance`` to first order: (omega dt)^2 / 12 = tolerance."""
    return float(np.sqrt(12.0 * tolerance) / omega_rad_s)


class ConvergeSpec(BaseModel):
    """What ``ttbsim converge`` is asked for, validated in one place (the command's flags load into it;
    ``time_steps_s`` may be given as ``"1e-4,2e-4,4e-4"``); :func:`converge` takes :meth:`options`."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    time_steps_s: tuple[float, ...] = Field(DEFAULT_TIME_STEPS_S, description=(
        "The candidate time steps, s, finest (the reference) first."))
    tolerance: float = Field(DEFAULT_TOLERANCE, description=(
        "The largest relative change of any indicator from the finest step, between 0 and 1."))
    duration_s: float | None = Field(None, description="Shorten every run to this, s (the proof covers only it).")
    jobs: int = Field(2, ge=1, description="Worker processes.")

    @field_validator("time_steps_s", mode="before")
    @classmethod
    def _steps(cls, v: object) -> object:
        if isinstance(v, str):
            return parse_time_steps(v)
        return v

    @model_validator(mode="after")
    def _candidates(self) -> "ConvergeSpec":
        check_candidates(self.time_steps_s, self.tolerance, "--time-steps")
        return self

    def options(self) -> dict[str, object]:
        """The keywords of :func:`converge`."""
        return {"time_steps": self.time_steps_s, "tolerance": self.tolerance, "jobs": self.jobs,
                "duration_s": self.duration_s}


def converge_spec(**fields: object) -> ConvergeSpec:
    """A :class:`ConvergeSpec` of ``fields`` (None: not given), or one sentence on what does not validate."""
    from ttbsim.scenario.load import validated

    return validated(ConvergeSpec, "ttbsim converge", **fields)  # type: ignore[return-value]
