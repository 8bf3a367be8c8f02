"""``durations = "settled"`` (ttbsim.sweep.durations): how each job may end, the jobs that must run again for
longer, and batches by expected end. On a plan (no job runs here; tests/integration/test_durations_runs.py runs
them)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from tests.integration.conftest import write_case
from tests.integration.test_sweep_axes import BASE
from ttbsim.convergence.rules import DEFAULT_TOLERANCE
from ttbsim.excitation.intensity import significant_end_s
from ttbsim.integrate.recorder import SETTLE_TOLERANCE
from ttbsim.pipeline import Settling, batch_signature, ground_motion, prepare
from ttbsim.sweep import durations
from ttbsim.sweep.durations import batches_by_end, expected_ends_s, record_floors, settled_round, settling, unsettled
from ttbsim.sweep.plan import SweepPlan, plan_fingerprint, plan_sweep
from ttbsim.sweep.spec import load_sweep_spec

FULL_S = 3.0
MARGIN_S = 0.5


@pytest.fixture(scope="module")
def plan(tmp_path_factory) -> SweepPlan:
    # records A and B at 0.2, 0.4, 0.6 g, seeds 1 and 2, 3 s runs
    folder = tmp_path_factory.mktemp("durations")
    sweep = write_case(folder, BASE.replace("duration_s = 0.8", f"duration_s = {FULL_S}"), "seeds = [1, 2]\n")
    return plan_sweep(load_sweep_spec(sweep, durations="settled", settle_margin_s=MARGIN_S), sweep)


def _entry(plan: SweepPlan) -> tuple[float, int]:
    p = prepare(plan.jobs[0].scenario)
    return p.entry_time_s, p.n_steps


def row(settled_s: float, duration_s: float = FULL_S) -> dict[str, float]:
    return {"settled_s": settled_s, "duration_s": duration_s}


def test_the_tolerance_is_the_time_step_proofs() -> None:
    assert SETTLE_TOLERANCE == DEFAULT_TOLERANCE


def test_every_job_with_earthquake_may_end_once_settled_and_those_without_run_in_full(plan) -> None:
    jobs = {j.key: j for j in plan.jobs}
    assert settling(plan, jobs["baseline_0g_seed1"], {}) is None
    assert settling(plan, jobs["A_0.6g_seed1"], {}) == Settling(MARGIN_S)  # the highest amplitude too
    assert settling(plan, jobs["A_0.2g_seed2"], {"A_0.2g_seed2": row(1.2, 2.5)}) == Settling(MARGIN_S)  # settled


def test_a_job_that_ended_before_its_own_values_settled_for_the_margin_runs_again(plan) -> None:
    assert not unsettled(plan, row(1.4, 1.9))      # 1.4 + 0.5 <= 1.9
    assert unsettled(plan, row(1.41, 1.9))         # 1.41 + 0.5 > 1.9
    assert unsettled(plan, row(math.nan, 1.9))     # not known: not shown settled
    assert not unsettled(plan, row(2.9))           # a full run is what it is
    assert not unsettled(plan, None)               # a failed job is no early end


def test_a_round_runs_the_wanted_jobs_and_the_unsettled_again_not_before_their_settling_and_margin(plan) -> None:
    jobs = {j.key: j for j in plan.jobs}
    runs = {"A_0.6g_seed1": row(1.0, 1.6), "B_0.6g_seed1": row(1.8, 2.4),
            "A_0.2g_seed1": row(1.51, 1.8),  # ended at 1.8 s, its own values settled at 1.51 s: again, to 2.1 s
            "A_0.4g_seed2": row(2.61, 2.8),  # ... at 2.61 s: 3.11 s is beyond the full run, so in full
            "B_0.2g_seed1": row(1.2, 2.5),   # settled 0.5 s before its end: it stays
            "B_0.4g_seed1": row(math.nan, 2.0),  # its values not known at its end: again, in full
            "baseline_0g_seed2": row(1.0, 2.0)}  # a job without earthquake that did not run in full (another plan's)
    wanted = [jobs[k] for k in ("A_0.4g_seed1", "B_0.4g_seed2")]
    again = settled_round(plan, wanted, runs)
    assert [j.key for j in again] == ["baseline_0g_seed2", "A_0.2g_seed1", "A_0.4g_seed1", "A_0.4g_seed2",
                                      "B_0.4g_seed1", "B_0.4g_seed2"]  # the plan's order
    assert all(j.scenario.simulation.duration_s == FULL_S for j in again)  # each may run to the full duration
    rules = {j.key: settling(plan, j, runs) for j in again}
    assert rules == {"baseline_0g_seed2": None, "A_0.2g_seed1": Settling(MARGIN_S, pytest.approx(2.1)),
                     "A_0.4g_seed1": Settling(MARGIN_S), "A_0.4g_seed2": Settling(MARGIN_S, FULL_S),
                     "B_0.4g_seed1": None, "B_0.4g_seed2": Settling(MARGIN_S)}


def test_batches_hold_jobs_expected_to_end_about_the_same_time_and_those_without_earthquake_apart(plan) -> None:
    jobs = {j.key: j for j in plan.jobs}
    runs = {"A_0.6g_seed1": row(1.0, 1.6), "A_0.6g_seed2": row(1.1, 1.7), "B_0.6g_seed1": row(0.6, 1.2),
            "A_0.2g_seed1": row(1.51, 1.8)}  # to run again, not before 2.1 s
    todo = [jobs[k] for k in ("baseline_0g_seed1", "A_0.2g_seed1", "A_0.2g_seed2", "A_0.4g_seed1",
                              "B_0.2g_seed1", "B_0.4g_seed2")]
    floors = {("A", 300.0): 0.9, ("B", 300.0): 1.3}
    ends = expected_ends_s(plan, todo, runs, floors)
    # the latest end its record's jobs run so far would have had alone (settled + margin, or their own floor),
    # not before its record's floor; a job run again, its floor; a job without earthquake, the full duration
    # (A: 1.51 + 0.5 s, its job that runs again; B: 0.6 + 0.5 s, below its floor)
    assert ends == {"baseline_0g_seed1": FULL_S, "A_0.2g_seed1": pytest.approx(2.1), "A_0.2g_seed2": 2.01,
                    "A_0.4g_seed1": 2.01, "B_0.2g_seed1": 1.3, "B_0.4g_seed2": 1.3}
    # nothing of its record run yet: its floor
    assert expected_ends_s(plan, [jobs["A_0.2g_seed2"]], {}, floors)["A_0.2g_seed2"] == 0.9
    shaking = {**runs, "A_0.6g_seed2": {**row(1.1, 2.2), "shaking_end_s": 2.2}}  # a job's own floor, later
    assert expected_ends_s(plan, [jobs["A_0.2g_seed2"]], shaking, floors)["A_0.2g_seed2"] == 2.2
    batches = batches_by_end(todo, 2, ends)
    # latest ends first, within the batches and between them: the longest batch starts first, and the batch
    # not full is the shortest
    assert [[j.key for j in b] for b in batches] == [["baseline_0g_seed1"], ["A_0.2g_seed1", "A_0.2g_seed2"],
                                                     ["A_0.4g_seed1", "B_0.2g_seed1"], ["B_0.4g_seed2"]]
    assert record_floors(plan) == {(r, 300.0): pytest.approx(significant_end_s(ground_motion(
        next(j for j in plan.jobs if j.record.label == r).scenario, *_entry(plan))[2], 4e-4)) for r in "AB"}
    # the jobs of a batch differ in the batch's fields only (ttbsim.pipeline.run_batch takes them)
    assert all(len({batch_signature(j.scenario) for j in b}) == 1 for b in batches)


def test_a_settled_sweep_names_its_rule_in_its_fingerprint(plan) -> None:
    # a resume of a full sweep's output as a settled one (or another margin, or rule) is another plan
    full = dataclasses.replace(plan, durations="full")
    prints = {plan_fingerprint(plan), plan_fingerprint(full),
              plan_fingerprint(dataclasses.replace(plan, settle_margin_s=5.0))}
    with pytest.MonkeyPatch.context() as mp:  # another floor is another rule
        mp.setattr(durations, "SIGNIFICANT_FRACTION", 0.9)
        prints.add(plan_fingerprint(plan))
    assert len(prints) == 4


def test_a_cut_run_keeps_its_profile_while_the_full_run_covers_less_than_a_period(tmp_path) -> None:
    # the settled proof cuts its finer candidates' runs: beyond the profile's period (20.97 km, 239 s at
    # 300 km/h) a cut run would meet another profile, so such a sweep proves over the whole duration
    from ttbsim.sweep.durations import cuts_keep_profile

    def base(duration_s: float) -> SweepPlan:
        folder = tmp_path / f"d{duration_s:g}"
        folder.mkdir()
        sweep = write_case(folder, BASE.replace("duration_s = 0.8", f"duration_s = {duration_s}"), "")
        return plan_sweep(load_sweep_spec(sweep, durations="settled"), sweep)

    assert cuts_keep_profile(base(45.0)) and cuts_keep_profile(base(239.0))
    assert not cuts_keep_profile(base(300.0))
