"""``time_step_s = "auto"``: a sweep's time step proven on its own jobs before they run (ttbsim.convergence).

The proof runs the highest amplitude of each record at every candidate time step (:func:`proof_jobs`),
keeps its result in the output's jobs folder so that a resumed sweep does not repeat it, and returns
the plan at the recommended step with the proof attached (:func:`resolve_time_step`).

A settled sweep (``durations = "settled"``, ttbsim.sweep.durations) proves the step over the runs its jobs
make: the coarsest candidate runs first, as the sweep's own jobs (ending once settled, by the sweep's rule),
and the others then run to the same ends. When that candidate is the one proven, those runs are the sweep's
jobs and are kept as such (:func:`settled_proof`). A searching sweep's first round runs beside the finer
candidates, at the coarsest, and is kept too when it is proven (:func:`first_round`): the workers run it while
they would wait for each other's reference batches, and the sweep then runs the rounds after it, with the
same jobs and batches as without.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable

from ttbsim.convergence import at_time_step, converge
from ttbsim.convergence.rules import RULES_VERSION
from ttbsim.errors import TtbsimError
from ttbsim.io.atomic import write_text
from ttbsim.result import Result
from ttbsim.sweep.durations import cuts_keep_profile
from ttbsim.sweep.file import BASELINE
from ttbsim.sweep.plan import (
    DEFAULT_BATCH_SIZE,
    Job,
    SweepPlan,
    check_records,
    make_batches,
    plan_fingerprint,
    record_hashes,
)
from ttbsim.sweep.store import SweepStore


def proof_jobs(plan: SweepPlan) -> list[Job]:
    """The jobs ``time_step_s = "auto"`` proves its time step on: the highest amplitude of each record,
    at the sweep's first irregularity seed and its highest speed.

    Why these: the response grows with the amplitude, and the short nonlinear events a coarse step
    can lose (wheel lift-off) appear first at the highest amplitude; the records differ in frequency
    content, so each gets its own. The highest speed passes the irregularity's wavelengths at the
    highest frequencies (v / lambda), the hardest case for a step; the seeds are samples of one
    spectrum, so one of them stands for all. They share the base scenario, so they run in batches of
    one lane group at each candidate (ttbsim.convergence.converge).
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
                      on_status: Callable[[str], None] | None = None,
                      batch_size: int = DEFAULT_BATCH_SIZE) -> SweepPlan:
    """A plan with ``time_step_s = "auto"`` -> the same plan at the proven time step, its proof attached.

    The proof is kept in the output's jobs folder (and file), so a resumed sweep does not repeat it.
    When the base scenario, the proof's jobs or their records, the candidates or the tolerance changed,
    it is redone if no job has finished yet, and refused if one has (its jobs ran at the old step).
    Records that do not read are left out of the proof; their jobs fail on their own later.
    """
    if plan.time_step is None:
        return plan
    unreadable = check_records(plan.jobs)
    jobs = [j for j in proof_jobs(plan) if j.key not in unreadable]  # a bad record fails its own jobs later
    if not jobs:
        raise TtbsimError("--time-step auto has no job to prove the step on: no record of the sweep reads; "
                          "check the records, or give --time-step in seconds")
    rule = plan.time_step
    hashes = record_hashes(plan)
    key = hashlib.sha256(json.dumps([plan_fingerprint(plan), [j.key for j in jobs], list(rule.candidates_s),
                                     rule.tolerance, [hashes.get(j.record.label, "") for j in jobs],
                                     RULES_VERSION] + (["refine"] if rule.refine else [])).encode()).hexdigest()[:16]
    saved = store.jobs_dir / "time-step-proof.json"
    previous_key, stored = store.stored_proof()
    proof = stored if previous_key == key else None
    if proof is None and previous_key is not None and store.completed():
        raise TtbsimError(f"'{store.output}' holds jobs run at a time step proven on other jobs, records, candidates "
                          "or tolerance; give another -o, or delete it (and its .jobs folder) to prove again")
    if proof is None:
        if on_status:
            on_status(f"proving the time step on {len(jobs)} job(s) at {len(rule.candidates_s)} candidates")
        if plan.durations == "settled" and cuts_keep_profile(plan):
            proof, kept = settled_proof(plan, jobs, n_jobs, batch_size)
        else:
            proof, kept = converge([j.scenario for j in jobs], time_steps=rule.candidates_s, tolerance=rule.tolerance,
                                   jobs=n_jobs, labels=[j.key for j in jobs], refine=rule.refine).to_json(), {}
        if kept:  # they are jobs of this plan: refused here, before they are written, if the output is another's
            store.claim(plan_fingerprint(_at(plan, proof, key)), hashes, set())
        write_text(saved, json.dumps({"key": key, "proof": proof}))
        for job_key, result in kept.items():  # after the proof: a job kept is one at the proven step
            store.save(job_key, result)
        if kept and on_status:
            first = len(kept.keys() - {j.key for j in jobs})
            on_status(f"the proof's {len(jobs)} run(s) at the proven step"
                      + (f" and the {first} of the first round run beside it" if first else "")
                      + " are kept as their jobs (they count as resumed)")
    if proof.get("recommended_s") is None:
        raise TtbsimError("--time-step auto: the proof computed no indicator at the finest candidate; give "
                          "--time-step in seconds")
    return _at(plan, proof, key)


def _at(plan: SweepPlan, proof: dict, key: str) -> SweepPlan:
    """``plan`` at the step ``proof`` recommends (the pair, with --refine), the proof attached."""
    dt = float(proof["recommended_s"])
    fine = proof.get("fine_time_step_s")
    return dataclasses.replace(plan, jobs=[j.retimed(dt, fine) for j in plan.jobs],
                               base=at_time_step(plan.base, dt, fine_s=fine)[0], time_step_proof={**proof, "key": key})


def settled_proof(plan: SweepPlan, jobs: list[Job], n_jobs: int = 2,
                  batch_size: int = DEFAULT_BATCH_SIZE) -> tuple[dict, dict]:
    """A settled sweep's proof (module docstring) on ``jobs``: the proof (Convergence.to_json, with each job's
    end in ``ends_s``) and, when the coarsest candidate is the one proven, its runs as the sweep's jobs (key ->
    Result, trimmed to the sweep's histories; none otherwise).

    The coarsest candidate's runs are the sweep's jobs at that step (ttbsim.sweep.runner.execute_batch with the
    sweep's ttbsim.pipeline.Settling), in batches of PROOF_BATCH of records whose significant durations end
    about the same time (ttbsim.sweep.durations.record_floors), the latest first; each batch ends as the
    sweep's batches do. The finer candidates then run each batch to its end (ttbsim.convergence.converge with
    that run given), so every candidate covers the same window: the one the jobs run when the coarsest is
    proven. When a finer one is proven instead (of three or more candidates), its jobs end by their own
    settling at that step, which the proof's windows need not reach; with two candidates the finer is the
    reference itself.

    A searching sweep's first round (:func:`first_round`, in batches of up to ``batch_size``) runs at the
    coarsest beside the finer candidates, on the same workers after them; it is kept with the proof's runs
    when the coarsest is proven, and thrown away otherwise."""
    import joblib

    from ttbsim.channels import summary_values
    from ttbsim.convergence.study import PROOF_BATCH, CandidateRun, candidate_tasks, merged_runs
    from ttbsim.pipeline import Settling
    from ttbsim.sweep.durations import full_duration_s, record_floors
    from ttbsim.sweep.runner import execute_batch
    from ttbsim.workers import IDLE_WORKER_TIMEOUT_S

    rule = plan.time_step
    assert rule is not None
    coarse = rule.candidates_s[-1]
    fine = rule.candidates_s[0] if rule.refine else None
    floors = record_floors(plan)
    # the latest floors first: the longest batches start first, and the last on two workers are the shortest
    ordered = sorted(jobs, key=lambda j: -floors.get((j.record.label, j.speed_kmh), math.inf))
    groups = [ordered[i:i + PROOF_BATCH] for i in range(0, len(ordered), PROOF_BATCH)]
    settle = Settling(plan.settle_margin_s)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="A worker stopped while some jobs were given", category=UserWarning)
        outcomes = joblib.Parallel(n_jobs=min(n_jobs, len(groups)), backend="loky",
                                   idle_worker_timeout=IDLE_WORKER_TIMEOUT_S)(
            joblib.delayed(execute_batch)([(j.key, j.retimed(coarse, fine).scenario, settle) for j in g],
                                          plan.histories, None, os.getpid()) for g in groups)
    full = full_duration_s(plan)
    steps = rule.candidates_s
    results: dict[str, Result] = {}
    messages: list[str] = []
    wall = 0.0
    cut: list[Job] = []
    together = True  # every batch ran as one, to one end (a batch that meets an error runs its jobs one by one)
    for group, out in zip(groups, outcomes):
        done = [value for _, kind, value in out if kind == "result"]
        for job_key, kind, value in out:
            if kind == "result":
                results[job_key] = value  # type: ignore[assignment]
                if not value.success:  # type: ignore[union-attr]
                    messages.append(f"{job_key}: {value.message}")  # type: ignore[union-attr]
            else:
                messages.append(f"{job_key}: {value}")
        ends = {r.scenario.simulation.duration_s for r in done if r.success}
        together &= len(done) == len(group) and len(ends) <= 1 and len({r.info.batch_wall_time_s for r in done}) == 1
        end = max(ends) if ends else full
        if done:
            wall += float(done[0].info.batch_wall_time_s or 0.0) - float(done[0].info.compile_s)
        cut += [j if end >= full else j.ending(end) for j in group]  # the plan's own jobs: converge retimes them
    values = {f"{j.key}/{column}": (x if results[j.key].success else math.nan)
              for j in cut if j.key in results for column, x in summary_values(results[j.key].peaks).items()}
    runs = list(results.values())
    given = CandidateRun(coarse, cut[0].retimed(coarse, fine).scenario.simulation.output_every,
                         "failed" if messages else "done", "; ".join(messages), values, wall,
                         max((int(r.info.steps_done) for r in runs), default=0),
                         sorted({w for r in runs for w in r.warnings}), fine,
                         max((int(r.info.refined_steps or 0) for r in runs), default=0))
    scenarios, labels = [j.scenario for j in cut], [j.key for j in cut]
    candidates: dict[int, CandidateRun] = {}
    beside: dict[str, Result] = {}
    if together:
        # the finer candidates, and beside them on the same workers the sweep's first round at the coarsest:
        # its batches fill the time a worker would wait for the other's last reference batch
        tasks = candidate_tasks(scenarios, labels, steps, rule.refine, skip={len(steps) - 1})
        first = first_round(plan, coarse, fine, results, batch_size) if plan.amplitude_search == "bracket" else []
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="A worker stopped while some jobs were given",
                                    category=UserWarning)
            outs = joblib.Parallel(n_jobs=min(n_jobs, len(tasks) + len(first)), backend="loky",
                                   idle_worker_timeout=IDLE_WORKER_TIMEOUT_S)(
                [task for _, task in tasks] + [joblib.delayed(execute_batch)(batch, plan.histories, None, os.getpid())
                                              for batch in first])
        candidates = {**merged_runs(tasks, outs[:len(tasks)]), len(steps) - 1: given}
        beside = {key: value for out in outs[len(tasks):] for key, kind, value in out if kind == "result"}
    # a batch that did not run as one (its jobs one by one, to their own ends): the coarsest runs again in
    # converge, to the batch's end as the others, and nothing is kept
    conv = converge(scenarios, time_steps=steps, tolerance=rule.tolerance, jobs=n_jobs, labels=labels,
                    refine=rule.refine, given=candidates or None)
    proof = {**conv.to_json(), "ends_s": {j.key: j.scenario.simulation.duration_s for j in cut}}
    proven = together and conv.recommended_s == coarse and conv.recommended_fine_s == fine
    return proof, ({**results, **beside} if proven else {})


def first_round(plan: SweepPlan, coarse: float, fine: float | None, results: dict[str, Result],
                batch_size: int) -> list[list[tuple[str, object, object]]]:
    """The batches (execute_batch's payloads) of the round a searching sweep runs first once ``results``, its
    proof's runs at the coarsest candidate, are its jobs: the same jobs, batches and rules as that round
    (ttbsim.sweep.runner.round_batches), at that candidate, a proof's run that ended unsettled among them (its
    run again replaces it, as in the sweep). Jobs of records that do not read are left to the sweep, which
    fails them."""
    from ttbsim.sweep.durations import record_floors
    from ttbsim.sweep.file import job_values
    from ttbsim.sweep.runner import next_round, round_batches

    at = _at(plan, {"recommended_s": coarse, "fine_time_step_s": fine}, "")
    runs = {key: job_values(r) if r.success else None for key, r in results.items()}
    todo = next_round(at, runs, set(runs), search=True)  # with the proof's runs that must run again for longer
    unreadable = check_records(todo)
    todo = [j for j in todo if j.key not in unreadable]
    batches, rules = round_batches(at, todo, runs, record_floors(at), batch_size)  # a settled plan's
    return [[(j.key, j.scenario, rules[j.key]) for j in b] for b in batches]


def carried_proof(plan: SweepPlan, store: SweepStore) -> tuple[dict | None, bool]:
    """For a plan with a time step given in seconds, on an output an earlier ``"auto"`` run made: the
    stored proof, when it proved this very step on the jobs this plan would prove it on (then the
    jobs it keeps and those it adds stand on it as before), and whether a stored proof is left behind
    (it proved another step, or on other jobs). A plan that has its own proof keeps it."""
    if plan.time_step is not None or plan.time_step_proof is not None:
        return plan.time_step_proof, False
    key, proof = store.stored_proof()
    if proof is None:
        return None, False
    sim = plan.base.simulation
    same_step = proof.get("recommended_s") == sim.time_step_s and proof.get("fine_time_step_s") == sim.fine_time_step_s
    same_jobs = sorted(proof.get("labels") or []) == sorted(j.key for j in proof_jobs(plan))
    if same_step and same_jobs:
        return {**proof, "key": key or proof.get("key", "")}, False
    return None, True


def time_estimate_s(plan: SweepPlan, store: SweepStore, n_jobs: int, batch_size: int) -> float | None:
    """The sweep's remaining wall time from its time-step proof; None without a proof. A rough guide.

    The proof's wall time at the chosen step is that of its jobs' lane groups (one batch, or batches of one
    lane group each: ttbsim.convergence.study.PROOF_BATCH), so a batch of up to ``batch_size`` costs it in
    the ratio of the columns they fill (a proof of one job is one column: a lane group costs less than its
    8 columns run one by one, so the estimate is then high)."""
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

    per_batch = wall * batch_width(min(batch_size, len(todo) or 1)) / batch_width(n_proof)
    return math.ceil(len(batches) / max(n_jobs, 1)) * per_batch
