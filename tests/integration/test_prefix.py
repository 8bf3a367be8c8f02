"""Shared first steps (ttbsim.integrate.prefix): a batch whose columns integrate the steps before
the first earthquake once per seed, or take them from the process's cache, gives every column the
run it has alone from the start, to the bit.

The driver's chunk is shortened to 256 steps so that a run of 2000 steps shares three chunks (768
steps: the earthquake starts at 0.08 s, step 800); with ``output_every = 3`` the recorder's blocks
straddle the chunk boundaries, and the analysis window starts at 0, so the running peaks, the
lift-off counts and the block sums of the evaluated (filtered) peaks are all under way when the
shared steps end.
"""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.integrate import driver
from ttbsim.integrate.prefix import PREFIXES, shared_steps
from ttbsim.pipeline import run_batch
from ttbsim.scenario.load import scenario_from_dict

CHUNK = 256
SHARED = 768  # the steps before step 800, down to whole chunks


@pytest.fixture(autouse=True)
def short_chunks(monkeypatch):
    monkeypatch.setattr(driver, "CHUNK_STEPS", CHUNK)
    PREFIXES.clear()
    yield
    PREFIXES.clear()


def job(seed: int, amplitude_g: float | None, **overrides):
    earthquake = {"record": "none" if amplitude_g is None else "synthetic", "amplitude_g": amplitude_g or 0.0,
                  "start_s": 0.08}
    base = {"simulation": {"duration_s": 0.2, "time_step_s": 1e-4, "discard_initial_s": 0.0,
                           "settle_after_entry_s": 0.0, "output_every": 3},
            "train": {"start": "on-bridge", "cars": ["ICE3-motor", "ICE3-trailer"]},
            "bridge": {"model": "closed-loop", "n_spans": 9},
            "irregularity": {"seed": seed},
            "earthquake": earthquake}
    for key, value in overrides.items():
        base.setdefault(key, {}).update(value)
    return scenario_from_dict(base)


def assert_bitwise(got, alone) -> None:
    assert got.status == alone.status and got.message == alone.message
    assert got.info.newton_iterations_total == alone.info.newton_iterations_total
    assert got.info.newton_iterations_max == alone.info.newton_iterations_max
    # the running-safety values' settling, from the recorder's envelope carried through the prefix
    assert got.info.settled_s == alone.info.settled_s and got.info.shaking_end_s == alone.info.shaking_end_s
    assert got.histories.keys() == alone.histories.keys() and got.peaks.keys() == alone.peaks.keys()
    for name, values in alone.histories.items():
        assert np.array_equal(got.histories[name], values), name
    for name, values in alone.peaks.items():
        assert np.array_equal(got.peaks[name], values, equal_nan=True), name


def test_the_shared_steps_end_before_the_first_moving_ground_on_whole_chunks() -> None:
    ground = np.zeros((2001, 3))
    assert shared_steps(ground) == 0  # no earthquake in the batch: nothing to share
    ground[800, 1] = 0.3
    assert shared_steps(ground) == 768  # steps 1..799 see still ground; 768 is three chunks
    ground[769, 2] = -1e-12  # any column's first motion counts, however small
    assert shared_steps(ground) == 768
    ground[768, 0] = 1e-9  # rows 0..767 still: steps 1..767, two chunks
    assert shared_steps(ground) == 512
    ground[200, 0] = 1.0  # less than a chunk
    assert shared_steps(ground) == 0


# the numpy reference engine's pass takes 25 s: the tier run apart (the compiled loop's equals it, test_kernel.py)
@pytest.mark.parametrize("engine", ["compiled", pytest.param("reference", marks=pytest.mark.slow)])
def test_a_batch_that_shares_its_first_steps_is_bitwise_the_runs_that_do_not(engine) -> None:
    jobs = [job(1, 0.2), job(2, 0.6), job(1, 0.9), job(2, 0.2), job(1, None)]
    together = run_batch(jobs, engine=engine)
    assert [r.info.shared_steps for r in together] == [SHARED] * len(jobs)
    assert {"load_reduction_ratio_max_evaluated", "wheel_rail_force_max_evaluated"} <= together[0].peaks.keys()
    assert len(PREFIXES) == 2  # one prefix a seed, the no-earthquake job's included
    forces = [r.histories["train/wheel_rail_force"] for r in together]
    assert np.array_equal(forces[0][:SHARED // 3], forces[2][:SHARED // 3])  # one seed: one start
    assert not np.array_equal(forces[0][-1], forces[2][-1])  # then each its own earthquake
    for got, sc in zip(together, jobs):
        alone = run_batch([sc], engine=engine, share_steps=False)[0]
        assert alone.info.shared_steps == 0
        assert_bitwise(got, alone)


def test_a_later_batch_takes_the_shared_steps_of_a_seed_from_the_cache() -> None:
    run_batch([job(1, 0.2), job(2, 0.6)])
    PREFIXES.hits = PREFIXES.misses = 0
    later = [job(2, 0.9), job(3, 0.4), job(2, 0.1)]
    together = run_batch(later)
    assert (PREFIXES.hits, PREFIXES.misses) == (1, 1)  # seed 2 held, seed 3 integrated here
    assert len(PREFIXES) == 3
    for got, sc in zip(together, later):
        assert_bitwise(got, run_batch([sc], share_steps=False)[0])


def test_a_batch_of_another_duration_takes_the_shared_steps_of_a_seed_from_the_cache() -> None:
    # the steps before the earthquake do not depend on the run's end (durations = "settled" batches by end)
    run_batch([job(1, 0.2), job(2, 0.6)])
    PREFIXES.hits = PREFIXES.misses = 0
    shorter = [job(2, 0.9, simulation={"duration_s": 0.15}), job(1, 0.4, simulation={"duration_s": 0.15})]
    together = run_batch(shorter)
    assert (PREFIXES.hits, PREFIXES.misses) == (2, 0) and len(PREFIXES) == 2
    for got, sc in zip(together, shorter):
        assert got.info.shared_steps == SHARED
        assert_bitwise(got, run_batch([sc], share_steps=False)[0])


def test_a_failure_within_the_shared_steps_fails_each_column_as_alone() -> None:
    # one Newton iteration cannot converge: every column stops at step 1, within the shared steps
    jobs = [job(1, 0.2, contact={"max_iterations": 1}), job(2, 0.6, contact={"max_iterations": 1})]
    together = run_batch(jobs)
    assert len(PREFIXES) == 0  # nothing is kept of steps that failed
    for got, sc in zip(together, jobs):
        alone = run_batch([sc], share_steps=False)[0]
        assert got.status == "failed" and "at step 1 " in got.message
        assert_bitwise(got, alone)
