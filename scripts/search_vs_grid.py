"""The amplitude search against the whole grid, on a sweep's own results (docs/explanation/amplitude-search.md).

    python scripts/search_vs_grid.py GRID.h5 [BRACKET.h5]

GRID.h5 is a sweep that ran every amplitude. The script replays the search (ttbsim.sweep.search) on
its jobs: for each record, seed and speed, the amplitudes the search would have run, taken from the
grid's results. It prints the runs per chain against the grid's; the jobs of each round with their
batches of 8 and the batch times two workers would take (each round's batches split between them);
the fewest jobs any search would need (each chain's crossings known); and, for each running-safety
limit, how many first crossings (ttbsim.ida.first_crossing) differ from the grid's and by how much in
g. With BRACKET.h5, a sweep of the same plan run with amplitude_search = "bracket", it compares that
file's jobs and crossings with the grid's instead of a replay; any two sweeps of the same chains compare so
(one run with durations = "settled" against one run in full, ttbsim.sweep.durations).
"""

from __future__ import annotations

import math
import sys
from collections import defaultdict
from pathlib import Path

import h5py
import numpy as np

from ttbsim.ida import first_crossing
from ttbsim.sweep.file import BASELINE, SUMMARY_PEAKS, read_summary
from ttbsim.sweep.search import exceeds, next_amplitudes, search_limits


def chains(path: Path) -> tuple[dict[tuple, dict[float, dict | None]], list[float], int]:
    """Per (record, seed, speed) the finished amplitudes with their summary rows (None: failed); the
    amplitudes; the jobs without earthquake."""
    with h5py.File(path, "r") as f:
        cols = read_summary(f)
    out: dict[tuple, dict[float, dict | None]] = defaultdict(dict)
    numeric = [k for k in SUMMARY_PEAKS if k in cols]  # the peaks (not the wall time, duration, settling)
    for i, record in enumerate(cols["record"]):
        if record == BASELINE:
            continue
        key = (str(record), int(cols["seed"][i]), float(cols["speed_kmh"][i]))
        row = {k: float(cols[k][i]) for k in numeric} if cols["status"][i] == "done" else None
        out[key][float(cols["amplitude_g"][i])] = row
    grid = sorted({a for runs in out.values() for a in runs})
    return dict(out), grid, int(np.sum(cols["record"] == BASELINE))


def replay(runs: dict[float, dict | None], grid: list[float]) -> tuple[dict[float, dict | None], list[list[float]]]:
    """The search on one chain's grid results: the runs it makes, and the amplitudes of each of its rounds."""
    made: dict[float, dict | None] = {}
    rounds: list[list[float]] = []
    while nxt := next_amplitudes(grid, made, search_limits()):
        rounds.append(nxt)
        made.update({a: runs.get(a) for a in nxt})
    return made, rounds


def floor(runs: dict[float, dict | None], grid: list[float]) -> int:
    """The fewest jobs that bracket every first crossing of one chain on the grid, its crossings known: for
    each limit the grid's first amplitude that exceeds it and the one below, and the highest amplitude
    where a limit is not reached (only a run there says so)."""
    need: set[float] = set()
    for lim in search_limits():
        over = [i for i, a in enumerate(grid) if runs.get(a) is not None and exceeds(lim, runs[a])]
        if over:
            need.update(grid[i] for i in (min(over) - 1, min(over)) if i >= 0)
        else:
            need.add(grid[-1])
    return len(need)


def crossing(runs: dict[float, dict | None], lim):
    done = [(a, r) for a, r in sorted(runs.items()) if r is not None]
    return first_crossing([a for a, _ in done], [lim.value_in(r) for _, r in done], lim.value,
                          count=lim.indicator.reduction == "lift_off_count")


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print(__doc__)
        return 2
    full, grid, baselines = chains(Path(argv[1]))
    if len(argv) == 3:
        searched, _, _ = chains(Path(argv[2]))
        rounds = []
        missing = sorted(set(full) ^ set(searched))
        if missing:
            print(f"the two sweeps have other chains: {missing[:3]}")
            return 1
        differ = sum(1 for c in searched for a, r in searched[c].items()
                     if not np.array_equal(list((r or {}).values()), list((full[c].get(a) or {}).values()),
                                           equal_nan=True))
        print(f"jobs of the search whose peaks are not the grid's to the bit: {differ}")
    else:
        searched, rounds = {}, []
        for c, runs in full.items():
            searched[c], chain_rounds = replay(runs, grid)
            for i, amplitudes in enumerate(chain_rounds):  # the sweep's round i runs every chain's round i
                rounds.extend([0] * (i + 1 - len(rounds)))
                rounds[i] += len(amplitudes)
    n_runs = [len(v) for v in searched.values()]
    print(f"{len(full)} chains on {len(grid)} amplitudes: {np.mean(n_runs):.2f} runs a chain (grid {len(grid)}), "
          f"{sum(n_runs)} jobs with earthquake against {sum(len(v) for v in full.values())}"
          + (f", in {len(rounds)} rounds" if rounds else ""))
    if rounds:  # the first round also runs the jobs without earthquake
        batches = [math.ceil((n + baselines * (i == 0)) / 8) for i, n in enumerate(rounds)]
        print(f"jobs a round {rounds}; batches of 8 {batches} ({sum(batches)}); "
              f"on two workers {sum(math.ceil(b / 2) for b in batches)} batch times")
        least = sum(floor(runs, grid) for runs in full.values())
        print(f"knowing every crossing in advance, a chain would still run {least / len(full):.2f} jobs "
              f"({least} in all): both ends of each limit's bracket, the highest amplitude where one is not reached")
    worst = 0.0
    for lim in search_limits():
        kinds, moved, changed, other_kind = defaultdict(int), [], 0, 0
        for c in full:
            a, b = crossing(full[c], lim), crossing(searched[c], lim)
            kinds[a.kind] += 1
            if a.kind != b.kind or (a.exact and a.low != b.low) or (a.kind == "bracketed" and a != b):
                changed += 1
                other_kind += a.kind != b.kind or (a.kind == "bracketed" and a != b)
                if a.exact and b.exact:
                    moved.append(abs(math.exp(a.low) - math.exp(b.low)))
        worst = max([worst, *moved])
        shown = ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()))
        print(f"{lim.key} > {lim.value:g}: {changed} of {len(full)} crossings differ from the grid's"
              + (f" (by up to {max(moved):.4f} g)" if moved else "") + f", {other_kind} of them in kind or bracket;"
              f" the grid's: {shown}")
    print(f"largest change of an interpolated crossing: {worst:.4f} g")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
