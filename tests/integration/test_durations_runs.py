"""``durations = "settled"`` on real runs: a run's ``settled_s`` (ttbsim.integrate.recorder.Recorder.settled_s)
is what it says, a run that ends once settled (ttbsim.pipeline.Settling) is the first part of its full run, and a
settled sweep finds the full sweep's crossings with fewer steps (ttbsim.sweep.durations)."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest

from tests.integration.conftest import write_case
from tests.integration.test_sweep_axes import BASE
from tests.integration.test_sweep_search import _crossings
from ttbsim.convergence.rules import relative_change
from ttbsim.indicators.limits import FLANGE_HEIGHT_M
from ttbsim.integrate.system import CHUNK_STEPS
from ttbsim.pipeline import Settling, TtbsimWarning, run_batch
from ttbsim.report.markdown import durations_text
from ttbsim.sweep import runner
from ttbsim.sweep.file import read_summary, read_sweep_file
from ttbsim.sweep.plan import plan_sweep
from ttbsim.sweep.runner import Progress, run_sweep
from ttbsim.sweep.search import search_limits
from ttbsim.sweep.spec import load_sweep_spec
from ttbsim.sweep.store import SweepStore, trim

FULL_S = 3.0
MARGIN_S = 0.5
#: The running-safety values a settled job must keep, with the scale a change of each is judged against
#: (ttbsim.convergence.rules: the LRR against itself, the lift against the flange height).
JUDGED = {"load_reduction_ratio_max": 0.0, "load_reduction_ratio_max_evaluated": 0.0,
          "wheel_lift_max_m": FLANGE_HEIGHT_M}


@pytest.fixture(scope="module")
def case(tmp_path_factory) -> Path:
    # records A and B, seeds 1 and 2, up to 3 g (the short case's LRR, contact loss and lift cross), 3-s runs
    folder = tmp_path_factory.mktemp("durations")
    sweep = write_case(folder, BASE.replace("duration_s = 0.8", f"duration_s = {FULL_S}"), "seeds = [1, 2]\n")
    sweep.write_text(sweep.read_text().replace('"0.2:0.6:0.2"', '"0.3:3.0:0.3"').replace('"full"', '"none"'))
    return sweep


def _values(result) -> dict[str, float]:
    from ttbsim.channels import summary_values

    row = summary_values(result.peaks)
    return {**{k: row[k] for k in JUDGED}, "contact_lost": float(row["wheel_lift_off_count"] > 0)}


def test_a_run_ended_a_margin_after_it_settled_keeps_its_running_safety_values(case: Path) -> None:
    plan = plan_sweep(load_sweep_spec(case, seeds=[1], amplitudes_g=[0.6, 1.8, 3.0]), case)
    jobs = [j for j in plan.jobs if j.record.label == "B" or j.key == "baseline_0g_seed1"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TtbsimWarning)
        full = run_batch([j.scenario for j in jobs])
        ends = [min(math.ceil((r.info.settled_s + MARGIN_S) / 0.1) * 0.1, FULL_S) for r in full]
        short = [run_batch([j.ending(end).scenario])[0] for j, end in zip(jobs, ends)]
    assert any(end < FULL_S for end in ends)  # the case ends early somewhere
    late = 0.0
    for job, f, s in zip(jobs, full, short):
        assert f.window_start_s <= f.info.settled_s <= FULL_S
        late = max(late, f.info.settled_s - f.window_start_s)
        a, b = _values(f), _values(s)
        assert a["contact_lost"] == b["contact_lost"], job.key
        for key, scale in JUDGED.items():
            if not (math.isnan(a[key]) and math.isnan(b[key])):  # an evaluated LRR after contact loss: none
                assert relative_change(b[key], a[key], scale) <= 0.005, (job.key, key, a[key], b[key])
    assert late > 0.5  # the values do grow after the window opens: the check above is one


def test_a_run_that_ends_once_settled_is_the_first_part_of_its_full_run(case: Path) -> None:
    plan = plan_sweep(load_sweep_spec(case, seeds=[1, 2], amplitudes_g=[0.6, 1.8]), case)
    jobs = [j for j in plan.jobs if j.record.label != "baseline"]
    chunk_s = CHUNK_STEPS * jobs[0].scenario.simulation.time_step_s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TtbsimWarning)
        stopped = run_batch([j.scenario for j in jobs], settling=[Settling(MARGIN_S)] * len(jobs))
        end = stopped[0].scenario.simulation.duration_s
        cut = run_batch([j.ending(end).scenario for j in jobs])
        later = run_batch([j.scenario for j in jobs[:2]], settling=[Settling(MARGIN_S, 2.5), Settling(MARGIN_S)])
        with_full = run_batch([j.scenario for j in jobs[:2]], settling=[Settling(MARGIN_S), None])
    assert {r.scenario.simulation.duration_s for r in stopped} == {end} and end < FULL_S
    # the batch ended at the first chunk's end at which every job had run the margin past its raw values'
    # settling (settled_s adds the evaluated LRR, which settles with them here) and its record's significant
    # duration
    latest = max(max(r.info.settled_s + MARGIN_S, r.info.shaking_end_s) for r in stopped)
    assert latest <= end < latest + chunk_s
    for a, b in zip(stopped, cut):  # to the bit, as the scenario cut there, but the floor over the full run
        assert a.status == b.status == "done" and a.info.steps == b.info.steps == round(end / 4e-4)
        assert a.info.settled_s == b.info.settled_s and a.window_end_s == b.window_end_s == end
        assert a.peaks.keys() == b.peaks.keys()
        for key in a.peaks:
            assert a.peaks[key].tobytes() == b.peaks[key].tobytes(), key
        assert a.histories.keys() == b.histories.keys()
        for key in a.histories:
            assert a.histories[key].tobytes() == b.histories[key].tobytes(), key
    assert stopped[0].info.shaking_end_s >= cut[0].info.shaking_end_s  # 95 % of more of the record
    # not before a job's own floor, nor before a job without one may end (None: in full)
    assert {r.scenario.simulation.duration_s for r in later} == {math.ceil(2.5 / chunk_s) * chunk_s}
    assert {r.scenario.simulation.duration_s for r in with_full} == {FULL_S}


def _sweep(case: Path, out: Path, seen: list[Progress] | None = None, **kw):
    plan = plan_sweep(load_sweep_spec(case, amplitude_search="bracket", **kw), case)
    with SweepStore(out) as store:
        return run_sweep(plan, store, n_jobs=2, on_progress=(seen.append if seen is not None else None))


@pytest.fixture(scope="module")
def both(case: Path):
    return (_sweep(case, case.parent / "full.h5"),
            _sweep(case, case.parent / "settled.h5", durations="settled", settle_margin_s=MARGIN_S))


def test_a_settled_sweep_finds_the_full_sweeps_crossings_in_fewer_steps(both) -> None:
    full, settled = both
    assert all(r.status == "done" for r in full + settled)
    for lim in search_limits():
        a, b = _crossings(full, lim), _crossings(settled, lim)
        assert a.keys() == b.keys()
        for chain in a:  # the same kind; an interpolated one within 0.1 % in ln a (the evaluated peaks of a
            # shorter run move by the filter's ends, far below the tolerance's 0.5 %)
            assert a[chain].kind == b[chain].kind, (lim.key, chain)
            assert b[chain].low == pytest.approx(a[chain].low, abs=1e-3, nan_ok=True), (lim.key, chain)
            assert b[chain].high == pytest.approx(a[chain].high, abs=1e-3, nan_ok=True), (lim.key, chain)
    early = [r for r in settled if r.duration_s < FULL_S]
    assert early and sum(r.duration_s for r in settled) < 0.9 * FULL_S * len(settled)
    for r in early:  # each ran on for the margin after its own running-safety values settled
        assert r.settled_s + MARGIN_S <= r.duration_s + 1e-9, r.key
    assert all(r.duration_s == FULL_S for r in full)
    # the jobs without earthquake run in full; the highest amplitude ends early as the others do
    assert all(r.duration_s == FULL_S for r in settled if r.record == "baseline")
    assert any(r.duration_s < FULL_S for r in settled if r.amplitude_g == 3.0)


def test_the_file_and_the_report_say_how_long_the_jobs_ran(both, case: Path) -> None:
    _, settled = both
    path = case.parent / "settled.h5"
    with h5py.File(path) as f:
        rule = json.loads(f.attrs["durations"])
        summary = read_summary(f)
        solvers = [json.loads(f["jobs"][k].attrs["solver"]) for k in summary["job"]]
    assert all(s["settled_s"] == pytest.approx(t) for s, t in zip(solvers, summary["settled_s"]))
    assert rule["mode"] == "settled" and rule["margin_s"] == MARGIN_S and rule["full_s"] == FULL_S
    assert rule["rule"] == "own" and rule["check_every_steps"] == CHUNK_STEPS
    assert sorted(summary["duration_s"]) == sorted(r.duration_s for r in settled)
    with h5py.File(case.parent / "full.h5") as f:
        assert json.loads(f.attrs["durations"]) == {"mode": "full"}
    text = durations_text(read_sweep_file(path))
    n_early = sum(r.duration_s < FULL_S for r in settled if r.record != "baseline")
    assert f"{n_early} of the {sum(r.record != 'baseline' for r in settled)} finished jobs" in text
    assert "not seen" in text and "jobs without earthquake" in text


def test_a_settled_sweep_resumes_without_running_a_job(both, case: Path) -> None:
    seen: list[Progress] = []
    rows = _sweep(case, case.parent / "settled.h5", seen, durations="settled", settle_margin_s=MARGIN_S)
    assert len(rows) == len(both[1]) and seen[-1].skipped == len(rows) and seen[-1].done == len(rows)


def test_a_grid_ends_early_and_runs_again_a_job_not_settled_by_its_end(case: Path, tmp_path: Path) -> None:
    # runs that end too early: they stop 0.05 s after their raw values settle, so that the check after the run
    # (their settled_s against the sweep's margin) finds them short and runs them again, not before it
    seen: list[Progress] = []
    plan = plan_sweep(load_sweep_spec(case, seeds=[1], amplitudes_g=[1.0, 2.0, 3.0], durations="settled",
                                      settle_margin_s=MARGIN_S), case)
    own = runner.settling

    def early(plan, job, runs):
        rule = own(plan, job, runs)
        return rule if rule is None else Settling(rule.margin_s - 0.45, rule.not_before_s)

    with pytest.MonkeyPatch.context() as mp, SweepStore(tmp_path / "grid.h5") as store:
        mp.setattr(runner, "settling", early)
        rows = run_sweep(plan, store, n_jobs=1, on_progress=seen.append)
    assert len(rows) == 7 and all(r.status == "done" for r in rows)
    assert seen[-1].total > len(rows) and seen[-1].done == seen[-1].total  # some ran twice, each counted
    for r in rows:
        if r.record == "baseline":
            assert r.duration_s == FULL_S  # in full
        else:  # ran again until it ran the margin past its own settling (or in full)
            assert r.duration_s == FULL_S or r.settled_s + MARGIN_S <= r.duration_s + 1e-9, r.key
    assert any(r.duration_s < FULL_S for r in rows)


def test_a_resumed_sweep_runs_again_a_job_left_unsettled_and_counts_it(case: Path, tmp_path: Path) -> None:
    plan = plan_sweep(load_sweep_spec(case, seeds=[1], amplitudes_g=[1.0, 2.0, 3.0], durations="settled",
                                      settle_margin_s=MARGIN_S), case)
    out = tmp_path / "resume.h5"
    with SweepStore(out) as store:
        first = run_sweep(plan, store, n_jobs=1)
    # what a sweep killed before it ran a job again leaves: that job's early, unsettled result
    job = next(j for j in plan.jobs if j.key == "A_1g_seed1")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TtbsimWarning)
        short = run_batch([job.ending(0.6).scenario])[0]
    assert short.info.settled_s + MARGIN_S > 0.6  # ended before it settled for the margin
    seen: list[Progress] = []
    with SweepStore(out) as store:
        store.save(job.key, trim(short, plan.histories))
        rows = run_sweep(plan, store, n_jobs=1, on_progress=seen.append)
    assert len(rows) == len(first) == 7
    # the six kept; the one run again, as often as it took (each time to its own settling + the margin), counted
    assert seen[-1].skipped == 6 and seen[-1].done == seen[-1].total >= 8
    again = next(r for r in rows if r.key == job.key)
    assert again.duration_s == FULL_S or again.settled_s + MARGIN_S <= again.duration_s + 1e-9
    assert again.duration_s > 0.6


def test_a_settled_sweeps_proof_runs_every_candidate_to_its_jobs_ends_and_keeps_them(case: Path,
                                                                                      tmp_path: Path) -> None:
    from ttbsim.sweep.time_step import resolve_time_step

    spec = load_sweep_spec(case, seeds=[1], amplitudes_g=[1.0, 3.0], durations="settled", settle_margin_s=MARGIN_S,
                           time_step_s="auto", convergence_time_steps_s=[2e-4, 4e-4], convergence_tolerance=0.05,
                           convergence_refine=True)
    plan = plan_sweep(spec, case)
    with SweepStore(tmp_path / "proof.h5") as store:
        proven = resolve_time_step(plan, store, n_jobs=2)
        kept = store.completed()
        rows = run_sweep(proven, store, n_jobs=2)
    proof = proven.time_step_proof
    assert sorted(proof["labels"]) == ["A_3g_seed1", "B_3g_seed1"]  # the records of the latest floors first
    assert proof["recommended_s"] == 4e-4 and proof["fine_time_step_s"] == 2e-4  # the coarsest, refined
    ends = proof["ends_s"]
    assert set(ends) == set(proof["labels"]) and len(set(ends.values())) == 1  # one batch: one end
    end = next(iter(ends.values()))
    assert end < FULL_S  # they ended once settled, and every candidate ran to that end
    assert proof["steps"] == [round(end / 2e-4), round(end / 4e-4)]
    # the coarsest candidate's runs are the sweep's jobs: kept, not run again, and ended by the sweep's rule
    assert kept == set(proof["labels"])
    by_key = {r.key: r for r in rows}
    for key in kept:
        assert by_key[key].duration_s == end and by_key[key].settled_s + MARGIN_S <= end + 1e-9
        values = {k.partition("/")[2]: v[1] for k, v in proof["values"].items() if k.startswith(f"{key}/")}
        assert values["load_reduction_ratio_max"] == by_key[key].peaks["load_reduction_ratio_max"]
    from ttbsim.report.markdown import _time_step_text  # the report names the proof's windows

    assert f"at the coarsest ({end:g}–{end:g} s), the windows the jobs run" in _time_step_text(
        read_sweep_file(tmp_path / "proof.h5"))


def test_a_searching_sweeps_first_round_runs_beside_its_proof_and_changes_no_job(case: Path, tmp_path: Path,
                                                                                   monkeypatch) -> None:
    import ttbsim.pipeline
    from ttbsim.sweep import time_step
    from ttbsim.sweep.time_step import resolve_time_step

    def early(margin_s: float, not_before_s: float = 0.0) -> Settling:
        return Settling(margin_s - 0.45, not_before_s)
    # the proof's coarse runs end 0.45 s before their margin: unsettled, they must run again with the first round
    monkeypatch.setattr(ttbsim.pipeline, "Settling", early)  # what settled_proof takes, not the sweep's rounds

    spec = load_sweep_spec(case, seeds=[1, 2], amplitudes_g=[1.0, 2.0, 3.0], durations="settled",
                           settle_margin_s=MARGIN_S, amplitude_search="bracket", time_step_s="auto",
                           convergence_time_steps_s=[2e-4, 4e-4], convergence_tolerance=0.05, convergence_refine=True)
    plan = plan_sweep(spec, case)

    def swept(name: str) -> tuple[set[str], dict]:
        with SweepStore(tmp_path / name) as store:
            proven = resolve_time_step(plan, store, n_jobs=2)
            kept = store.completed()
            rows = run_sweep(proven, store, n_jobs=2)
        return kept, {r.key: (r.duration_s, r.settled_s, r.peaks) for r in rows}

    kept, rows = swept("beside.h5")
    # the proof's runs and the round the sweep runs first after them: the highest amplitude of the other seed,
    # the jobs without earthquake, and the next amplitude of the chains the proof began
    assert kept == {"A_3g_seed1", "B_3g_seed1", "A_3g_seed2", "B_3g_seed2", "baseline_0g_seed1", "baseline_0g_seed2",
                    "A_2g_seed1", "B_2g_seed1"}
    proof_end = max(plan_end for plan_end in _proof_ends(tmp_path / "beside.h5").values())
    # a proof's run that ended unsettled ran again beside the proof, for longer, and is kept so
    assert max(rows[k][0] for k in ("A_3g_seed1", "B_3g_seed1")) > proof_end
    from ttbsim.report.markdown import _time_step_text  # the report does not claim the proof covered its window

    longer = sorted(k for k in ("A_3g_seed1", "B_3g_seed1") if rows[k][0] > proof_end)
    assert f"ran again for longer, past the window the proof covered: {', '.join(longer)}" in _time_step_text(
        read_sweep_file(tmp_path / "beside.h5"))
    monkeypatch.setattr(time_step, "first_round", lambda *args: [])
    alone, again = swept("after.h5")
    assert alone == {"A_3g_seed1", "B_3g_seed1"}
    # the same jobs, batches and ends: every value to the bit
    assert rows.keys() == again.keys() and len(rows) > len(kept)
    for key, (duration, settled, peaks) in rows.items():
        other = again[key]
        assert duration == other[0] and np.array_equal(settled, other[1], equal_nan=True), key
        assert peaks.keys() == other[2].keys()
        assert all(np.array_equal(peaks[k], other[2][k], equal_nan=True) for k in peaks), key


def _proof_ends(path: Path) -> dict[str, float]:
    with h5py.File(path, "r") as f:
        return json.loads(f.attrs["time_step_proof"])["ends_s"]


def test_a_settled_sweeps_proof_keeps_no_job_when_the_coarsest_candidate_is_not_proven(case: Path,
                                                                                       tmp_path: Path) -> None:
    from ttbsim.sweep.time_step import resolve_time_step

    spec = load_sweep_spec(case, seeds=[1], amplitudes_g=[3.0], durations="settled", settle_margin_s=MARGIN_S,
                           time_step_s="auto", convergence_time_steps_s=[2e-4, 4e-4], convergence_tolerance=1e-9,
                           convergence_refine=True)
    with SweepStore(tmp_path / "strict.h5") as store:
        proven = resolve_time_step(plan_sweep(spec, case), store, n_jobs=1)
        assert proven.time_step_proof["recommended_s"] == 2e-4  # no candidate but the reference agrees to 1e-9
        assert not store.completed()  # the coarsest's runs are not the jobs: none kept


def test_a_settled_proofs_batches_end_each_at_its_own_time_the_latest_floors_first(case: Path, tmp_path: Path,
                                                                                    monkeypatch) -> None:
    from ttbsim.convergence import study
    from ttbsim.sweep.durations import record_floors
    from ttbsim.sweep.time_step import resolve_time_step

    monkeypatch.setattr(study, "PROOF_BATCH", 1)  # a batch a job: each ends by its own settling
    spec = load_sweep_spec(case, seeds=[1], amplitudes_g=[0.6, 3.0], durations="settled", settle_margin_s=MARGIN_S,
                           time_step_s="auto", convergence_time_steps_s=[2e-4, 4e-4], convergence_tolerance=0.05,
                           convergence_refine=True)
    plan = plan_sweep(spec, case)
    with SweepStore(tmp_path / "own.h5") as store:
        proof = resolve_time_step(plan, store, n_jobs=2).time_step_proof
        kept = store.summary_rows(store.completed())
    floors = record_floors(plan)
    assert proof["labels"] == sorted(proof["labels"], key=lambda k: -floors[(k.split("_")[0], 300.0)])
    assert len(set(floors.values())) == 2  # the order is one
    assert kept.keys() == set(proof["labels"])
    assert {k: row["duration_s"] for k, row in kept.items()} == proof["ends_s"]  # each batch to its job's end


def test_a_settled_proofs_jobs_are_not_kept_in_an_output_of_another_plan(case: Path, tmp_path: Path) -> None:
    from ttbsim.errors import TtbsimError
    from ttbsim.sweep.time_step import resolve_time_step

    spec = load_sweep_spec(case, seeds=[1], amplitudes_g=[3.0], durations="settled", settle_margin_s=MARGIN_S,
                           time_step_s="auto", convergence_time_steps_s=[2e-4, 4e-4], convergence_tolerance=0.05,
                           convergence_refine=True)
    with SweepStore(tmp_path / "other.h5") as store:
        store.claim("another plan's fingerprint")
        with pytest.raises(TtbsimError, match="another scenario"):
            resolve_time_step(plan_sweep(spec, case), store, n_jobs=1)
        assert not store.completed()  # refused before a job was written
