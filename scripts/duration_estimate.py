"""How early each far-field job could end without moving its peaks: the data a duration proof would rest on
(issue 31; docs/explanation/amplitude-search.md, "What is left").

    python scripts/duration_estimate.py [--amplitudes 1.0,0.1] [--seed 1] [-j 2]

It runs the 21 records of configs/fragility-far-field.toml at each amplitude, at the sweep's proven pair
(5e-4 s refined at 1e-4 s), 45 s with full histories (every step), in batches of 8 on ``-j`` processes.
For each job it finds, on the histories, the earliest time after which no raw peak grows by more than
the proof's tolerance (0.5 %, judged as ttbsim.convergence.rules.relative_change judges a change: forces
against the static axle load P0, the lift against the flange height): the largest and smallest
wheel-rail force, raw LRR and lift, the car-body acceleration, the midspan acceleration and
displacement, the suspension strokes both ways, and the last lift-off, over the analysis window. It
judges them once as the proof's columns take them (the train's or bridge's worst, and the first
wheelset's or car's), and once for every column (each wheelset, car, bogie, span). It prints the job
without earthquake's times; per record, where the earthquake starts and its record ends in the run, the
time 5 s after 99 % of its Arias intensity (the estimate from the records alone), and those earliest
times at each amplitude; and the share of the steps from the earthquake's start that the jobs would keep
if each ended there.

The evaluated (filtered, windowed) peaks are not in it: it reads the histories' raw values. A time found
here is where those peaks stop growing in these runs, an estimate for a proof, not one.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
from scipy import integrate

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "fragility-far-field.toml"
TOLERANCE = 0.005  # the proof's (ttbsim.convergence.study.DEFAULT_TOLERANCE)
TAIL_S = 5.0       # the records-alone estimate's time after 99 % of the Arias intensity


def jobs_of(amplitudes: list[float], seed: int):
    """The sweep's jobs of ``seed`` at ``amplitudes``, and its job without earthquake, at the proven pair."""
    from ttbsim.sweep.plan import plan_sweep
    from ttbsim.sweep.spec import load_sweep_spec

    plan = plan_sweep(load_sweep_spec(CONFIG, amplitude_search="grid", seeds=[seed]), CONFIG)
    return [j.retimed(5e-4, 1e-4) for j in plan.jobs
            if j.record.label == "baseline" or any(abs(j.amplitude_g - a) < 1e-9 for a in amplitudes)]


def settled_s(t: np.ndarray, values: np.ndarray, scale: float) -> float:
    """The earliest time from which the running peak of ``values`` (per column) stays within the tolerance
    of its final value, judged as ttbsim.convergence.rules.relative_change judges a change (against
    max(|final|, scale)); the latest over the columns."""
    running = np.maximum.accumulate(values, axis=0)
    final = running[-1]
    size = np.maximum(np.abs(final), scale)
    close = np.abs(final - running) <= TOLERANCE * np.where(size > 0.0, size, np.inf)
    return float(np.max(t[np.argmax(close, axis=0)]))


def run_batch_of(scenarios):
    """In a worker: one batch with every step kept, reduced per job to (where its earthquake starts and its
    record ends in the run, None without one; the earliest times after which no peak grows beyond the
    tolerance, of the proof's columns and of every column; the run's length; whether it finished)."""
    from ttbsim.indicators.limits import FLANGE_HEIGHT_M
    from ttbsim.pipeline import prepare, run_batch

    warnings.simplefilter("ignore")
    full = [sc.model_copy(update={"simulation": sc.simulation.model_copy(update={"output_every": 1})})
            for sc in scenarios]
    p0 = float(np.min(prepare(full[0]).train.static_axle_load_n))
    out = []
    for r in run_batch(full):
        t = r.time_s
        moving = np.flatnonzero(np.abs(r.histories["ground/acceleration"]) > 0.0)
        begins = r.info.earthquake_start_s
        window = (t >= r.window_start_s) & (t <= r.window_end_s)
        h = {k: v[window] for k, v in r.histories.items() if k != "ground/acceleration"}
        tw = t[window]
        # each channel's peaks each way they go, with the scale the proof's rules give a change of it: per
        # column (each wheelset, car, bogie, span), and as the proof's columns take them (the train's or
        # bridge's worst, and the first wheelset's or car's)
        series = [(h["train/wheel_rail_force"], p0), (-h["train/wheel_rail_force"], p0),
                  (h["train/load_reduction_ratio"], 0.0), (np.abs(h["train/carbody_acceleration"]), 0.0),
                  (np.abs(h["bridge/midspan_acceleration"]), 0.0), (np.abs(h["bridge/midspan_displacement"]), 0.0),
                  (h["train/wheel_lift"], FLANGE_HEIGHT_M)]
        for stroke in ("train/secondary_stroke", "train/primary_stroke"):
            series += [(h[stroke], 0.0), (-h[stroke], 0.0)]
        every = max(settled_s(tw, values, scale) for values, scale in series)
        proofs = max(settled_s(tw, np.column_stack([values.max(axis=1), values[:, 0]]), scale)
                     for values, scale in series)
        lifted = h["train/wheel_lift"] > 0.0  # a lift-off's count grows where a wheel leaves the rail
        onsets = np.flatnonzero(np.any(lifted[1:] & ~lifted[:-1], axis=1))
        if onsets.size:
            every = max(every, float(tw[onsets[-1] + 1]))
            proofs = max(proofs, float(tw[onsets[-1] + 1]))
        span = (begins, float(t[moving[-1]])) if begins is not None and moving.size else None
        out.append((span, (proofs, every), float(t[-1]), r.success))
    return out


def arias_time(job, fraction: float) -> float:
    """The time after the record's start at which ``fraction`` of its Arias intensity has arrived."""
    from ttbsim.excitation.ground_motion import read_record

    gm = read_record(job.record.path)
    a = np.asarray(gm.acceleration_m_s2)
    # by the trapezoidal rule, as ttbsim.excitation.intensity integrates the Arias intensity
    cumulative = integrate.cumulative_trapezoid(a * a, dx=gm.time_step_s, initial=0.0)
    return float(np.argmax(cumulative >= fraction * cumulative[-1]) * gm.time_step_s)


def main() -> int:
    from joblib import Parallel, delayed

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--amplitudes", default="1.0,0.1", help="amplitudes in g, a comma list (default 1.0,0.1)")
    parser.add_argument("--seed", type=int, default=1, help="the irregularity seed (default 1)")
    parser.add_argument("-j", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args()
    try:
        amplitudes = [float(a) for a in args.amplitudes.split(",")]
    except ValueError:
        parser.error(f"--amplitudes {args.amplitudes!r} is not a comma list of amplitudes in g, e.g. 1.0,0.5")
    jobs = jobs_of(amplitudes, args.seed)
    missing = [a for a in amplitudes if not any(abs(j.amplitude_g - a) < 1e-9 for j in jobs)]
    if missing:
        parser.error(f"--amplitudes {', '.join(f'{a:g}' for a in missing)} g: not an amplitude of "
                     f"{CONFIG.relative_to(ROOT)} (0.1 to 1.0 g in steps of 0.1 g); give amplitudes of its grid")
    chunks = [jobs[i:i + 8] for i in range(0, len(jobs), 8)]
    parts = Parallel(n_jobs=args.j)(delayed(run_batch_of)([j.scenario for j in c]) for c in chunks)
    found = {(j.record.label, j.amplitude_g): row for c, rows in zip(chunks, parts) for j, row in zip(c, rows)}
    failed = sorted(f"{label} {a:g} g" for (label, a), row in found.items() if not row[3])
    if failed:
        print(f"failed, left out: {', '.join(failed)}")
    baseline = next(row for (label, _), row in found.items() if label == "baseline")
    print(f"the job without earthquake (seed {args.seed}): its peaks settle at {baseline[1][0]:.1f} s "
          f"(the proof's columns), {baseline[1][1]:.1f} s (every column)")
    by_label = {j.record.label: j for j in jobs if j.record.label != "baseline"}
    print(f"peaks settled, s: the proof's columns / every column\n\n| record | record in the run, s | "
          f"99 % Arias + {TAIL_S:g} s | " + " | ".join(f"{a:g} g" for a in amplitudes) + " |")
    print("|---|---|---|" + "---|" * len(amplitudes))
    kept = {a: [0.0, 0.0, 0.0] for a in amplitudes}
    estimate = [0.0, 0.0]
    for label in sorted(by_label):
        (start, end), _, length, _ = found[(label, amplitudes[0])]
        cut = min(length, start + arias_time(by_label[label], 0.99) + TAIL_S)
        cells = []
        for a in amplitudes:
            _, (proofs, every), length, done = found[(label, a)]
            if done:
                kept[a][0] += proofs - start
                kept[a][1] += every - start
                kept[a][2] += length - start
            cells.append(f"{proofs:.1f} / {every:.1f}" if done else "failed")
        estimate[0] += cut - start
        estimate[1] += length - start
        print(f"| {label} | {start:.1f}–{end:.1f} | {cut:.1f} | " + " | ".join(cells) + " |")
    shares = ", ".join(f"{a:g} g {kept[a][0] / kept[a][2]:.0%} / {kept[a][1] / kept[a][2]:.0%}" for a in amplitudes)
    print(f"\nsteps kept from the earthquake's start if each job ended where its peaks settle (the proof's "
          f"columns / every column): {shares}; at 99 % Arias + {TAIL_S:g} s: {estimate[0] / estimate[1]:.0%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
