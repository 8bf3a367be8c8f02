"""``durations = "settled"`` (ttbsim.sweep.durations): each record's ends from its highest amplitude's
settling, the jobs that must run again for longer, and batches by end. On a plan (no job runs here)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from tests.integration.conftest import write_case
from tests.integration.test_sweep_axes import BASE
from ttbsim.convergence.rules import DEFAULT_TOLERANCE
from ttbsim.errors import TtbsimError
from ttbsim.integrate.recorder import SETTLE_TOLERANCE
from ttbsim.pipeline import batch_signature
from ttbsim.sweep import durations
from ttbsim.sweep.durations import batches_by_end, check_settled, first_jobs, record_ends, settled_round, unsettled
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


def row(settled_s: float, duration_s: float = FULL_S, shaking_end_s: float = 0.4) -> dict[str, float]:
    return {"settled_s": settled_s, "duration_s": duration_s, "shaking_end_s": shaking_end_s}


def test_the_tolerance_is_the_time_step_proofs() -> None:
    assert SETTLE_TOLERANCE == DEFAULT_TOLERANCE


def test_the_first_jobs_are_the_jobs_without_earthquake_and_the_highest_amplitude(plan) -> None:
    assert first_jobs(plan) == {"baseline_0g_seed1", "baseline_0g_seed2", "A_0.6g_seed1", "A_0.6g_seed2",
                                "B_0.6g_seed1", "B_0.6g_seed2"}


@pytest.fixture(autouse=True)
def slack(monkeypatch) -> float:
    # the room for the other amplitudes' settling, scaled to the case's 3-s runs
    monkeypatch.setattr(durations, "SLACK_S", 0.2)
    return 0.2


def test_a_records_end_is_its_latest_seeds_settling_plus_the_slack_and_margin_rounded_up(plan) -> None:
    runs = {"A_0.6g_seed1": row(1.02), "A_0.6g_seed2": row(1.11),  # 1.11 + 0.2 + 0.5 -> 1.9 (0.1 s up)
            "B_0.6g_seed1": row(2.51), "B_0.6g_seed2": row(0.4)}   # 2.51 + 0.7 > 3 s: the full run
    assert record_ends(plan, runs) == {"A": pytest.approx(1.9), "B": FULL_S}
    # a record whose highest amplitude failed somewhere, or did not say when it settled, runs in full
    assert record_ends(plan, {**runs, "A_0.6g_seed2": None})["A"] == FULL_S
    assert record_ends(plan, {**runs, "A_0.6g_seed1": row(math.nan)})["A"] == FULL_S
    # not before the record's significant duration has ended in the run (its latest over the seeds)
    assert record_ends(plan, {**runs, "A_0.6g_seed2": row(1.11, shaking_end_s=2.34)})["A"] == pytest.approx(2.4)
    assert record_ends(plan, {**runs, "A_0.6g_seed2": row(1.11, shaking_end_s=math.nan)})["A"] == FULL_S
    # ... and one whose highest amplitude has not run everywhere has no end yet
    assert "B" not in record_ends(plan, {k: v for k, v in runs.items() if k != "B_0.6g_seed2"})


def test_a_job_that_ended_before_its_own_values_settled_for_the_margin_runs_again(plan) -> None:
    assert not unsettled(plan, row(1.4, 1.9))      # 1.4 + 0.5 <= 1.9
    assert unsettled(plan, row(1.41, 1.9))         # 1.41 + 0.5 > 1.9
    assert unsettled(plan, row(math.nan, 1.9))     # not known: not shown settled
    assert not unsettled(plan, row(2.9))           # a full run is what it is
    assert not unsettled(plan, None)               # a failed job is no early end


def test_a_round_runs_the_wanted_jobs_at_their_records_ends_and_the_unsettled_again_longer(plan) -> None:
    jobs = {j.key: j for j in plan.jobs}
    runs = {"A_0.6g_seed1": row(1.0), "A_0.6g_seed2": row(1.1), "B_0.6g_seed1": row(1.8), "B_0.6g_seed2": row(1.8),
            "A_0.2g_seed1": row(1.5, 1.8),   # ended at 1.8 s, its own values settled at 1.5 s: again to 2.0 s
            "A_0.4g_seed2": row(2.61, 2.8),  # ... at 2.61 s: 3.11 s is beyond the full run, so in full
            "B_0.2g_seed1": row(1.2, 2.5)}   # settled 0.5 s before its end: it stays
    wanted = [jobs[k] for k in ("A_0.4g_seed1", "B_0.4g_seed2")]
    ends = {j.key: j.scenario.simulation.duration_s for j in settled_round(plan, wanted, runs)}
    assert ends == {"A_0.2g_seed1": pytest.approx(2.0), "A_0.4g_seed1": pytest.approx(1.8),
                    "A_0.4g_seed2": FULL_S, "B_0.4g_seed2": pytest.approx(2.5)}
    assert all(jobs[k].scenario.simulation.duration_s == FULL_S for k in ends)  # the plan's jobs keep theirs
    # without its record's highest amplitude run everywhere, a job waits (one to run again in full does not)
    waiting = settled_round(plan, wanted, {k: v for k, v in runs.items() if k != "A_0.6g_seed2"})
    assert [j.key for j in waiting] == ["A_0.2g_seed1", "A_0.4g_seed2", "B_0.4g_seed2"]


def test_batches_are_sorted_by_end_and_run_to_their_latest(plan) -> None:
    ends = {"A_0.2g_seed1": 1.2, "A_0.2g_seed2": 2.5, "A_0.4g_seed1": 1.0, "B_0.2g_seed1": 1.1, "B_0.4g_seed1": 2.0}
    jobs = [j.ending(ends[j.key]) for j in plan.jobs if j.key in ends]
    batches = batches_by_end(jobs, 2)
    assert [[j.key for j in b] for b in batches] == [["A_0.4g_seed1", "B_0.2g_seed1"],
                                                     ["A_0.2g_seed1", "B_0.4g_seed1"], ["A_0.2g_seed2"]]
    assert [{j.scenario.simulation.duration_s for j in b} for b in batches] == [{1.1}, {2.0}, {2.5}]
    # the jobs of a batch differ in the batch's fields only (ttbsim.pipeline.run_batch takes them)
    assert all(len({batch_signature(j.scenario) for j in b}) == 1 for b in batches)


def test_a_settled_sweep_names_its_rule_in_its_fingerprint(plan) -> None:
    # a resume of a full sweep's output as a settled one (or another margin) is another plan
    full = dataclasses.replace(plan, durations="full")
    prints = {plan_fingerprint(plan), plan_fingerprint(full),
              plan_fingerprint(dataclasses.replace(plan, settle_margin_s=5.0))}
    with pytest.MonkeyPatch.context() as mp:  # another room is another rule
        mp.setattr(durations, "SLACK_S", 0.4)
        prints.add(plan_fingerprint(plan))
    assert len(prints) == 4


def test_a_first_job_that_did_not_run_in_full_runs_again_in_full(plan) -> None:
    # e.g. the plan's highest amplitude changed: its new highest ran early before
    runs = {"A_0.6g_seed1": row(1.0, 1.8), "A_0.6g_seed2": row(1.1)}
    assert [(j.key, j.scenario.simulation.duration_s) for j in settled_round(plan, [], runs)] == [
        ("A_0.6g_seed1", FULL_S)]


def test_runs_whose_random_profile_would_change_with_their_end_are_refused(tmp_path) -> None:
    # 300 s at 300 km/h covers 25 km of track: the profile's period (20.97 km) would grow with the full run
    sweep = write_case(tmp_path, BASE.replace("duration_s = 0.8", "duration_s = 300.0"), "")
    long = plan_sweep(load_sweep_spec(sweep, durations="settled"), sweep)
    with pytest.raises(TtbsimError, match="at most 239 s at 300 km/h, not 300 s"):
        check_settled(long)
    check_settled(dataclasses.replace(long, base=long.jobs[0].ending(45.0).scenario))  # 45 s: the same period
