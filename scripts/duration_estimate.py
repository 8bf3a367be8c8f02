"""How early each far-field job could end without moving its peaks: the data a duration proof would rest on
(issue 31; docs/explanation/amplitude-search.md, "What is left").

    python scripts/duration_estimate.py [--amplitudes 1.0,0.1] [--seed 1] [-j 2]

It runs the 21 records of configs/fragility-far-field.toml at each amplitude, at the sweep's proven pair
(5e-4 s refined at 1e-4 s), 45 s with full histories (every step), in batches of 8 on ``-j`` processes.
For each job it finds, on the histories, the earliest time after which no raw peak the proof compares
grows by more than its tolerance (0.5 %; the forces relative to the static axle load P0, as
ttbsim.convergence.rules judges them): the train-wide largest and smallest wheel-rail force, largest raw
LRR, largest car-body and midspan acceleration, midspan displacement and wheel lift, over the analysis
window. It prints, per record, where the earthquake's record starts and ends in the run, the time 5 s after
99 % of its Arias intensity (the estimate from the records alone), and that earliest time at each amplitude;
and the share of the steps from the first earthquake's start that the jobs would keep if each ended there.

The evaluated (filtered, windowed) peaks are not in it: it reads the histories' raw values. A time found
here is where those peaks stop growing in these runs, an estimate for a proof, not one.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "fragility-far-field.toml"
TOLERANCE = 0.005  # the proof's (ttbsim.convergence.study.DEFAULT_TOLERANCE)
TAIL_S = 5.0       # the records-alone estimate's time after 99 % of the Arias intensity


def jobs_of(amplitudes: list[float], seed: int):
    from ttbsim.sweep.plan import plan_sweep
    from ttbsim.sweep.spec import load_sweep_spec

    plan = plan_sweep(load_sweep_spec(CONFIG, amplitude_search="grid", seeds=[seed]), CONFIG)
    return [j.retimed(5e-4, 1e-4) for j in plan.jobs
            if j.record.label != "baseline" and any(abs(j.amplitude_g - a) < 1e-9 for a in amplitudes)]


def run_batch_of(scenarios):
    """In a worker: one batch with every step kept, reduced to (the earthquake's first and last non-zero
    time, the earliest time after which no peak grows beyond the tolerance, the run's length)."""
    from ttbsim.pipeline import prepare, run_batch

    warnings.simplefilter("ignore")
    full = [sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"output_every": 1})})
            for sc in scenarios]
    p0 = float(np.min(prepare(full[0]).train.static_axle_load_n))
    out = []
    for r in run_batch(full):
        t = r.time_s
        ground = np.abs(r.histories["ground/acceleration"])
        moving = np.flatnonzero(ground > 0.0)
        window = (t >= r.window_start_s) & (t <= r.window_end_s)
        force = r.histories["train/wheel_rail_force"][window]
        series = {  # train-wide running peaks and the scale a change is judged against
            "force max": (force.max(axis=1), p0), "force min": (-force.min(axis=1), p0),
            "raw LRR": (r.histories["train/load_reduction_ratio"][window].max(axis=1), None),
            "car body |a|": (np.abs(r.histories["train/carbody_acceleration"][window]).max(axis=1), None),
            "midspan |a|": (np.abs(r.histories["bridge/midspan_acceleration"][window]).max(axis=1), None),
            "midspan |u|": (np.abs(r.histories["bridge/midspan_displacement"][window]).max(axis=1), None),
            "wheel lift": (r.histories["train/wheel_lift"][window].max(axis=1), None)}
        tw = t[window]
        last = 0.0
        for values, scale in series.values():
            running = np.maximum.accumulate(values)
            final = running[-1]
            size = scale if scale is not None else abs(final)
            if size == 0.0:
                continue
            # the earliest time from which the running peak stays within the tolerance of its final value
            close = np.abs(final - running) <= TOLERANCE * size
            last = max(last, float(tw[np.argmax(close)]))
        out.append((float(t[moving[0]]) if moving.size else np.nan, float(t[moving[-1]]) if moving.size else np.nan,
                    last, float(t[-1])))
    return out


def arias_time(job, fraction: float) -> float:
    """The time after the record's start at which ``fraction`` of its Arias intensity has arrived."""
    from ttbsim.excitation.ground_motion import read_record

    gm = read_record(job.record.path)
    a = np.asarray(gm.acceleration_m_s2)
    cumulative = np.cumsum(a * a)
    return float(np.argmax(cumulative >= fraction * cumulative[-1]) * gm.time_step_s)


def main() -> int:
    from joblib import Parallel, delayed

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--amplitudes", default="1.0,0.1", help="amplitudes in g, a comma list (default 1.0,0.1)")
    parser.add_argument("--seed", type=int, default=1, help="the irregularity seed (default 1)")
    parser.add_argument("-j", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args()
    amplitudes = [float(a) for a in args.amplitudes.split(",")]
    jobs = jobs_of(amplitudes, args.seed)
    chunks = [jobs[i:i + 8] for i in range(0, len(jobs), 8)]
    parts = Parallel(n_jobs=args.j)(delayed(run_batch_of)([j.scenario for j in c]) for c in chunks)
    found = {(j.record.label, j.amplitude_g): row for c, rows in zip(chunks, parts) for j, row in zip(c, rows)}
    records = sorted({j.record.label for j in jobs})
    first = {j.record.label: j for j in jobs}
    print(f"| record | record in the run, s | 99 % Arias + {TAIL_S:g} s | "
          + " | ".join(f"peaks settled, {a:g} g" for a in amplitudes) + " |")
    print("|---|---|---|" + "---|" * len(amplitudes))
    kept = {a: [0.0, 0.0] for a in amplitudes}
    estimate = [0.0, 0.0]
    for label in records:
        start, end, _, length = found[(label, amplitudes[0])]
        cut = min(length, start + arias_time(first[label], 0.99) + TAIL_S)
        cells = []
        for a in amplitudes:
            _, _, settled, length = found[(label, a)]
            kept[a][0] += settled - start
            kept[a][1] += length - start
            cells.append(f"{settled:.1f}")
        estimate[0] += cut - start
        estimate[1] += length - start
        print(f"| {label} | {start:.1f}–{end:.1f} | {cut:.1f} | " + " | ".join(cells) + " |")
    shares = ", ".join(f"{a:g} g {kept[a][0] / kept[a][1]:.0%}" for a in amplitudes)
    print(f"steps kept from the earthquake's start if each job ended where its peaks settle: {shares}; "
          f"at 99 % Arias + {TAIL_S:g} s: {estimate[0] / estimate[1]:.0%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
