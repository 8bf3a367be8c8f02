"""The amplitude search (ttbsim.sweep.search): bisection on the grid's amplitudes to each limit's first
crossing, against the first crossing of the whole grid (ttbsim.ida.first_crossing)."""

from __future__ import annotations

import math

import pytest

from ttbsim.ida import first_crossing
from ttbsim.indicators.limits import CONTACT_LOSS_KEY, Limit
from ttbsim.sweep.search import next_amplitudes, search_limits

GRID = [round(0.1 * i, 1) for i in range(1, 11)]
LRR = Limit("load_reduction_ratio_max_evaluated", 0.6, "LRR", "test", "test")
LIFT = Limit("wheel_lift_max", 0.028, "lift", "test", "test")


def row(lrr: float, lift_m: float = 0.0) -> dict[str, float]:
    return {LRR.key: lrr, LIFT.key: lift_m, CONTACT_LOSS_KEY: 0.0}


def search(response, limits, grid=GRID, fails=()):
    """Run the search to its end on ``response(a) -> row``; returns the runs, in the order run, and the rounds."""
    runs: dict[float, dict | None] = {}
    order, rounds = [], 0
    while True:
        nxt = next_amplitudes(grid, runs, limits)
        if not nxt:
            return runs, order, rounds
        assert not set(nxt) & set(runs), "the search ran an amplitude twice"
        rounds += 1
        for a in nxt:
            runs[a] = None if a in fails else response(a)
            order.append(a)


def crossing(runs: dict, limit: Limit):
    done = [(a, r) for a, r in runs.items() if r is not None]
    return first_crossing([a for a, _ in done], [limit.value_in(r) for _, r in done], limit.value)


@pytest.mark.parametrize("scale", [0.35, 0.62, 0.95, 1.3, 4.0])
def test_a_monotone_response_gets_the_grids_first_crossing_from_fewer_runs(scale: float) -> None:
    # LRR = a / scale rises through 0.6 at a = 0.6 scale; the lift passes 28 mm at a = 0.9 scale
    def response(a):
        return row(a / scale, 0.028 * (a / (0.9 * scale)) ** 2)

    runs, order, rounds = search(response, [LRR, LIFT])
    assert order[0] == GRID[-1]  # the highest amplitude first
    for lim in (LRR, LIFT):
        full = first_crossing(GRID, [lim.value_in(response(a)) for a in GRID], lim.value)
        assert crossing(runs, lim) == full
    # each limit's bisection on ten amplitudes needs at most ceil(log2 10) = 4 runs beyond the first
    assert len(runs) <= 1 + 2 * 4 and len(runs) < len(GRID)


def test_a_limit_never_reached_needs_the_top_alone_and_one_exceeded_at_the_bottom_needs_the_bottom() -> None:
    runs, _, _ = search(lambda a: row(0.1), [LRR])
    assert list(runs) == [1.0] and crossing(runs, LRR).kind == "not-reached"
    runs, _, _ = search(lambda a: row(0.9), [LRR])
    assert crossing(runs, LRR).kind == "at-or-below" and 0.1 in runs and len(runs) == 5  # 1.0, 0.5, 0.3, 0.2, 0.1


def test_a_failed_job_is_stepped_around_not_run_again_and_the_crossing_spans_the_gap() -> None:
    def response(a):
        return row(a / 1.0)  # crosses 0.6 at a = 0.6

    runs, order, _ = search(response, [LRR], fails={0.6})
    assert order.count(0.6) == 1 and runs[0.6] is None
    c = crossing(runs, LRR)
    full = first_crossing([a for a in GRID if a != 0.6], [response(a)[LRR.key] for a in GRID if a != 0.6], 0.6)
    assert c == full and math.isclose(math.exp(c.low), 0.6, rel_tol=0.02)  # interpolated across 0.5-0.7


def test_a_response_that_falls_back_below_the_limit_is_the_documented_blind_spot() -> None:
    # exceeds at 0.3, below from 0.4 to 0.9, exceeds again at 1.0: the grid's first crossing is below 0.3,
    # the search (which runs 1.0, 0.5, 0.7, ...) brackets the crossing below 1.0, as its docstring says
    def response(a):
        return row(0.7 if a in (0.3, 1.0) else 0.3)

    runs, _, _ = search(response, [LRR])
    full = first_crossing(GRID, [response(a)[LRR.key] for a in GRID], 0.6)
    assert math.exp(full.low) < 0.3 and math.exp(crossing(runs, LRR).low) > 0.9


def test_the_search_brackets_the_reports_running_safety_limits() -> None:
    keys = {(lim.key, lim.value) for lim in search_limits()}
    assert ("load_reduction_ratio_max_evaluated", 0.6) in keys and ("load_reduction_ratio_max", 0.6) in keys
    assert (CONTACT_LOSS_KEY, 0.0) in keys and ("wheel_lift_max_m", 0.028) in keys
    assert all(lim.situation == "running-safety" for lim in search_limits())


def test_the_jobs_not_run_take_the_outcome_of_the_nearest_run_below() -> None:
    from ttbsim.sweep.search import implied_trials

    def job(a, lrr, status="done"):
        return {"record": "A", "event": "E", "seed": 1, "speed_kmh": 300.0, "amplitude_g": a, "status": status,
                LRR.key: lrr, CONTACT_LOSS_KEY: 0.0}

    # the search's runs of one chain: 1.0 and 0.7 exceed, 0.5 and 0.6 do not, the job at 0.8 failed
    rows = [job(1.0, 0.9), job(0.5, 0.4), job(0.7, 0.7), job(0.6, 0.5), job(0.8, math.nan, "failed"),
            {"record": "baseline", "event": "", "seed": 1, "speed_kmh": 300.0, "amplitude_g": 0.0, "status": "done",
             LRR.key: 0.2, CONTACT_LOSS_KEY: 0.0}]
    implied = {r["amplitude_g"]: r[LRR.key] for r in implied_trials(rows, GRID, LRR)}
    assert sorted(implied) == [0.1, 0.2, 0.3, 0.4, 0.9]  # neither the jobs run nor the failed one
    assert all(implied[a] == -math.inf for a in (0.1, 0.2, 0.3, 0.4)) and implied[0.9] == math.inf
    assert all(r["status"] == "done" and r["event"] == "E" for r in implied_trials(rows, GRID, LRR))


def test_where_the_highest_amplitude_fails_the_search_starts_from_the_next_one_down() -> None:
    def response(a):
        return row(a / 1.0)  # crosses 0.6 at a = 0.6

    runs, order, _ = search(response, [LRR], fails={1.0, 0.9})
    assert order[:3] == [1.0, 0.9, 0.8] and runs[0.8] is not None
    assert crossing(runs, LRR) == first_crossing(GRID[:8], [response(a)[LRR.key] for a in GRID[:8]], 0.6)
    runs, order, _ = search(response, [LRR], fails=set(GRID))  # nothing finishes: every amplitude tried once
    assert sorted(order) == GRID and all(v is None for v in runs.values())


def test_a_finished_job_without_a_value_is_stepped_around_as_a_failed_one() -> None:
    # the value a + 0.05 crosses 0.6 at 0.55; the job at 0.5 finished without a value (NaN), which the
    # crossing steps over: the bisection must not take it as the bracket's lower end
    def response(a):
        return row(math.nan if a == 0.5 else a + 0.05)

    runs, _, _ = search(response, [LRR])
    kept = [a for a in GRID if a != 0.5]
    assert crossing(runs, LRR) == first_crossing(kept, [response(a)[LRR.key] for a in kept], 0.6)
    assert 0.4 in runs
