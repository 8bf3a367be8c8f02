"""Benchmarks that print numbers: one JSON line per case.

    python scripts/bench.py                    # per-step cost: 9-span loop (both engines), 115-span bridge
    python scripts/bench.py --elcentro         # issue 6 figure 1: one 45-s El Centro 0.4 g run, one core
    python scripts/bench.py --batch            # figure 2: ten (and eight) amplitudes together vs one run
    python scripts/bench.py --sweep            # figure 3: the paper sweep, and 63 stand-in jobs, 2 workers (~20 min)
    python scripts/bench.py --conventional-45  # figure 4: 45-s run of the 115-span bridge, peak memory
    python scripts/bench.py --converged 4e-4   # issue 16: figures 1 and 3 at a proven time step, and the
                                               # paper sweep with --time-step auto (proof + jobs)
    python scripts/bench.py --stops            # issue 30: the bump stops' cost, Kobe KJMA 0.2 and 1.0 g, stops
                                               # at their defaults vs train.bump_stops = "none"
    python scripts/bench.py --avx2-code        # issue 31: on an AVX-512 host, the loop built for AVX2 against
                                               # its own code, on a far-field batch (~10 min)
    python scripts/bench.py --all              # all of them
    python scripts/bench.py --save docs/benchmarks   # any of the above, also written to a file there

``--save DIR`` writes the printed lines to ``DIR/DATE-COMMIT.jsonl`` as well; the documentation's
benchmarks page is generated from the files of docs/benchmarks/, each with its CPU, vector extension,
date and commit (the first line).

Every case: 8-car ICE-3 at 300 km/h, nonlinear Hertz contact, the default irregularity (TB/T 3352-2014),
dt = 1e-4 s, one core per run (BLAS threads pinned to 1 before numpy loads). The per-step cases start
with the train on the bridge so both models carry the whole train over the measured steps; wall_s
counts the time loop only (after a short warm-up that loads the compiled kernel), setup_s the
assembly, factorisation and rail-compliance columns. The ratio of cost per step, 115 spans / 9 spans,
is figure 4's first half. Records come from ../shared/records (``--records``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import h5py  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

from ttbsim.pipeline import integrate, prepare, run, run_batch  # noqa: E402
from ttbsim.scenario.load import load_scenario, scenario_from_dict  # noqa: E402
from ttbsim.scenario.schema import Scenario  # noqa: E402
from ttbsim.sweep.file import read_summary  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def per_step_case(name: str, bridge_model: str, n_spans: int, steps: int,
                  engine: str = "compiled") -> dict[str, object]:
    dt = 1e-4
    sc = scenario_from_dict({
        "simulation": {"duration_s": steps * dt, "time_step_s": dt, "discard_initial_s": 0.0,
                       "settle_after_entry_s": 0.0},
        "train": {"start": "on-bridge"},
        "bridge": {"model": bridge_model, "n_spans": n_spans},
    })
    t0 = time.perf_counter()
    p = prepare(sc)
    prepare_s = time.perf_counter() - t0
    it = integrate(p, p.ground_m_s2, engine)  # loads (or compiles) the kernel first, timed apart
    assert it.failure is None, it.failure
    return {"case": name, "engine": engine, "dofs": p.dofs, "steps": p.n_steps, "wall_s": round(it.loop_s, 3),
            "steps_per_s": round(p.n_steps / it.loop_s, 1), "setup_s": round(prepare_s + it.setup_s, 3),
            "compile_or_load_s": round(it.compile_s, 2), "half_bandwidth": it.engine.half_bandwidth}


def elcentro(record: Path, extra: list[str]) -> Scenario:
    return load_scenario(ROOT / "configs" / "elcentro-9.toml",
                         overrides=[f"earthquake.record={json.dumps(str(record))}", *extra])


def elcentro_case(record: Path, dt: float | None = None) -> dict[str, object]:
    from ttbsim.convergence import at_time_step

    def at(sc: Scenario) -> Scenario:
        return sc if dt is None else at_time_step(sc, dt)[0]

    run(at(elcentro(record, ["simulation.duration_s=6"])))  # warm-up: loads (or compiles) the kernel
    result = run(at(elcentro(record, [])))
    assert result.success, result.message
    s = result.info
    if dt is None:
        return {"case": "figure 1: closed-loop-9 El Centro 0.4 g, 45 s, one core", "dofs": result.dofs,
                "steps": s.steps, "wall_s": round(result.wall_time_s, 1),
                "steps_per_s": round(s.steps_per_s, 1), "target_s": 60, "paper_s": 950}
    return {"case": f"issue 16: closed-loop-9 El Centro 0.4 g, 45 s at dt = {dt:g} s, one core", "dofs": result.dofs,
            "steps": s.steps, "wall_s": round(result.wall_time_s, 1), "steps_per_s": round(s.steps_per_s, 1),
            "target_s": 10}


def batch_case(record: Path, duration_s: float) -> list[dict[str, object]]:
    """Ten amplitudes of one record integrated together vs one alone (same duration); then eight,
    one lane group of the compiled loop (the sweep's default batch)."""
    extra = [f"simulation.duration_s={duration_s}"]
    run(elcentro(record, ["simulation.duration_s=6"]))  # warm-up
    one = run(elcentro(record, extra)).info.batch_wall_time_s
    rows = []
    for count in (10, 8):
        amplitudes = [round(0.1 * k, 1) for k in range(1, count + 1)]
        together = run_batch([elcentro(record, [*extra, f"earthquake.amplitude_g={a}"]) for a in amplitudes])
        wall = together[0].info.batch_wall_time_s
        rows.append({"case": f"figure 2: {count} amplitudes of El Centro together vs one run ({duration_s:g} s each)",
                     "one_run_wall_s": round(one, 1), "together_wall_s": round(wall, 1),
                     "ratio": round(wall / one, 2), "target_ratio_for_10": 3.0,
                     "per_job_gain": round(count * one / wall, 2)})
    return rows


def stops_case(records: Path, repeats: int = 3) -> list[dict[str, object]]:
    """The bump stops' cost a step: Kobe KJMA at 0.2 g (the stops struck lightly) and 1.0 g (struck
    hard, every wheelset off the rail), 15 s at the proven 5e-4 s, with the vehicle's stops and with
    ``train.bump_stops = "none"``, run alternately ``repeats`` times; the loop's seconds of each."""
    kobe = records / "KOBE1995_KJM-UP.AT2"

    def scenario(amplitude_g: float, stops: str, duration_s: float = 15.0) -> Scenario:
        return elcentro(kobe, [f"simulation.duration_s={duration_s}", "simulation.time_step_s=5e-4",
                               f"earthquake.amplitude_g={amplitude_g}", f'train.bump_stops="{stops}"'])

    run(scenario(0.2, "vehicle", 6.0))  # warm-up: loads (or compiles) the kernel
    rows = []
    for amplitude_g in (0.2, 1.0):
        loop_s: dict[str, list[float]] = {"vehicle": [], "none": []}
        for _ in range(repeats):
            for stops in ("vehicle", "none"):
                result = run(scenario(amplitude_g, stops))
                assert result.success, result.message
                loop_s[stops].append(round(result.info.loop_s, 2))
        rows.append({"case": f"issue 30: Kobe KJMA {amplitude_g:g} g, 15 s at 5e-4 s, one core, loop seconds, "
                             "with the stops / linear, alternately",
                     "with_stops_s": loop_s["vehicle"], "linear_s": loop_s["none"],
                     "ratio_of_medians": round(float(np.median(loop_s["vehicle"]) / np.median(loop_s["none"])), 3)})
    return rows


def refined_case(records: Path, amplitude_g: float = 1.0) -> list[dict[str, object]]:
    """Issue 31: a step refined where the contact needs it (simulation.fine_time_step_s). Kobe KJMA at
    ``amplitude_g``, 15 s, the 8-car train, one core: 1e-4 s throughout (the reference), 5e-4 and 1e-3 s
    refined at 1e-4 s, and 5e-4 s throughout, one after the other; each run's wall time, steps refined
    and largest change from the reference by the proof's rules (ttbsim.convergence.rules)."""
    from ttbsim.channels import summary_values
    from ttbsim.convergence.rules import DEFAULT_TOLERANCE, agreement
    from ttbsim.pipeline import prepare

    kobe = records / "KOBE1995_KJM-UP.AT2"
    cases = [(1e-4, None), (5e-4, 1e-4), (1e-3, 1e-4), (5e-4, None)]

    def scenario(dt: float, fine: float | None, duration_s: float = 15.0) -> Scenario:
        extra = [f"simulation.duration_s={duration_s}", f"simulation.time_step_s={dt}",
                 f"simulation.output_every={round(1e-3 / dt)}", f"earthquake.amplitude_g={amplitude_g}"]
        return elcentro(kobe, extra + ([f"simulation.fine_time_step_s={fine}"] if fine else []))

    run(scenario(5e-4, 1e-4, 6.0))  # warm-up: loads (or compiles) the kernel
    results = []
    for dt, fine in cases:
        t0 = time.perf_counter()
        result = run(scenario(dt, fine))
        assert result.success, result.message
        results.append((time.perf_counter() - t0, result))
    values = [summary_values(r.peaks) for _, r in results]
    table = {k: [v[k] for v in values] for k in values[0]}
    p0 = float(np.min(prepare(scenario(*cases[0], 6.0)).train.static_axle_load_n))
    changes, agrees = agreement([dt for dt, _ in cases], table, DEFAULT_TOLERANCE, p0)
    rows = []
    for i, ((dt, fine), (wall, result)) in enumerate(zip(cases, results)):
        judged = {k: c[i] for k, c in changes.items() if "count" not in k and "time_s" not in k and c[i] == c[i]}
        worst = max(judged, key=judged.get) if i else ""
        rows.append({"case": f"issue 31: Kobe KJMA {amplitude_g:g} g, 15 s, 8 cars, one core, "
                             f"{dt:g} s" + (f" refined at {fine:g} s" if fine else " throughout"),
                     "wall_s": round(wall, 1), "steps": result.info.steps,
                     "refined_steps": result.info.refined_steps,
                     "largest_change": round(judged[worst], 6) if i else None, "indicator": worst or None,
                     "lift_off_events": table["wheel_lift_off_count"][i],
                     "agrees": all(ok[i] for ok in agrees.values())})
    return rows


def lateral_case(repeats: int = 3) -> list[dict[str, object]]:
    """Issue 34's pieces, one core: the contact tables of the S1002 on 60E1 (201 shifts, and a Hertz
    ellipse and Kalker coefficients for each contact), and one kicked run of the test bogie on them (5 s
    of motion at 216 km/h, a 5-mm kick); the best of ``repeats``, with the run's right-hand sides."""
    from ttbsim.contact.analysis import analyse
    from ttbsim.contact.spec import WheelRail
    from ttbsim.lateral import nonlinear
    from ttbsim.lateral.spec import LinearBogie

    tables = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        analysis = analyse(WheelRail())
        tables.append(time.perf_counter() - t0)
    contact = nonlinear.WheelsetContact.from_analysis(analysis, 0.3)
    evaluations = []
    original = nonlinear.solve_ivp

    def counted(*a, **k):
        sol = original(*a, **k)
        evaluations.append(sol.nfev)
        return sol

    nonlinear.solve_ivp = counted
    try:
        nonlinear.kick_run(LinearBogie(), contact, 60.0, 5e-3, 1.0)  # warm-up: the saturation table
        runs = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            run_ = nonlinear.kick_run(LinearBogie(), contact, 60.0, 5e-3, 5.0)
            runs.append(time.perf_counter() - t0)
    finally:
        nonlinear.solve_ivp = original
    shifts = len(analysis.table.shift_m)
    best = min(runs)
    return [{"case": "issue 34: the contact tables of the S1002 on 60E1, 201 shifts, one core",
             "seconds": round(min(tables), 3), "ms_per_shift": round(1e3 * min(tables) / shifts, 2)},
            {"case": "issue 34: the test bogie on the S1002 tables, 5 s of motion at 216 km/h, RK45, one core",
             "seconds": round(best, 3), "rhs_evaluations": evaluations[-1],
             "us_per_evaluation": round(1e6 * best / evaluations[-1], 1),
             "limit_cycle_mm": round(1e3 * run_.amplitude_m, 3)}]


def three_d_case(steps: int) -> list[dict[str, object]]:
    """Issue 34's 3-D train: the 8-car ICE-3 of the 3-D sets on straight rigid track with the German
    low-interference irregularities (all four), S1002 on 60E1, at 300 km/h, dt = 1e-4 s, ``steps`` steps,
    one core, with the gauge in the contact (its tables' time apart), at the nominal gauge and with the
    two-point contact; the cost per step beside the vertical model's, and the 45-s run's time extrapolated."""
    from ttbsim.contact.analysis import analyse
    from ttbsim.contact.spec import WheelRail
    from ttbsim.excitation.track_geometry import german_track
    from ttbsim.lateral.run import Rails, build_train, run_rigid_track
    from ttbsim.lateral.vehicle import Vehicle3D
    from ttbsim.lateral.wheelrail import RailContact, over_gauge
    from ttbsim.scenario.builtin import ICE3_TRAIN, VEHICLES_3D

    dt = 1e-4
    rails = Rails.from_geometry(german_track("low", seed=1), x0_m=-300.0)
    t0 = time.perf_counter()
    nominal, tables = over_gauge(WheelRail(), float(rails.gauge.values.min()), float(rails.gauge.values.max()),
                                 n_jobs=2)
    tables_s = time.perf_counter() - t0
    contacts = {"the gauge in the contact": RailContact(nominal, 0.3, gauge_analyses=tables),
                "the nominal gauge": RailContact(analyse(WheelRail()), 0.3),
                "the two-point contact and the gauge": RailContact(nominal, 0.3, gauge_analyses=tables,
                                                                           two_point=True)}
    train = build_train([Vehicle3D(**VEHICLES_3D[name]) for name in ICE3_TRAIN], 0.0)
    rows = [{"case": "issue 34: the gauge's contact tables (German low interference, seed 1), 2 processes",
             "tables": len(tables), "wall_s": round(tables_s, 2)}]
    for engine, label in (("compiled", "the gauge in the contact"), ("compiled", "the nominal gauge"),
                          ("compiled", "the two-point contact and the gauge"),
                          ("numpy", "the gauge in the contact")):
        contact = contacts[label]
        run_rigid_track(train, contact, rails, 300 / 3.6, 20 * dt, dt, engine=engine)  # warm-up: compile
        t0 = time.perf_counter()
        run_ = run_rigid_track(train, contact, rails, 300 / 3.6, steps * dt, dt, engine=engine)
        wall = time.perf_counter() - t0
        rows.append({"case": f"issue 34: the 3-D 8-car train on rigid track, 300 km/h, {label}, {engine}, one core",
                     "dofs": train.n_dofs, "steps": steps, "wall_s": round(wall, 3),
                     "us_per_step": round(1e6 * wall / steps, 1),
                     "newton_iterations_mean": round(float(run_.iterations[1:].mean()), 2),
                     "seconds_for_45_s_extrapolated": round(wall / steps * 45.0 / dt, 1)})
    return rows


def _sweep(sweep: Path, jobs: int, out: Path, extra: list[str] = ()) -> tuple[float, int, int]:
    cmd = [sys.executable, "-m", "ttbsim", "sweep", str(sweep), "-j", str(jobs), "--skip-missing",
           "--histories", "none", "-o", str(out), *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    with h5py.File(out, "r") as f:
        status = list(read_summary(f)["status"])
    return wall, sum(s == "done" for s in status), len(status)


# The paper's sweep is 63 jobs (El Centro at 3 amplitudes, 6 records x 10); ../shared/records holds
# 4 of the 6 records. A job's cost does not depend on which record drives it (the same model,
# duration and contact work; the Newton iterations vary by a few per cent), so 7 of the records on
# disk x 9 amplitudes stand in for the 63 jobs: the same number of 45-s jobs, on the same workers.
STAND_INS = ["ELCENTRO1940_ELC-UP.AT2", "IMPVALL1979_E11-UP.AT2", "KOBE1995_KJM-UP.AT2", "KOBE1995_NIS-UP.AT2",
             "LOMAP1989_CAP-UP.AT2", "LOMAP1989_G03-UP.AT2", "NORTHR1994_LOS-UP.AT2"]


def sweep_case(jobs: int, records: Path) -> list[dict[str, object]]:
    """configs/paper-sweep.toml with the records on disk, then 63 jobs of stand-in records."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        wall, done, listed = _sweep(ROOT / "configs" / "paper-sweep.toml", jobs, Path(tmp) / "paper-sweep.h5")
        rows.append({"case": f"figure 3: configs/paper-sweep.toml, the records on disk, {jobs} workers",
                     "jobs_run": done, "jobs_in_status": listed, "wall_s": round(wall, 1),
                     "wall_min": round(wall / 60, 2)})
        spec = Path(tmp) / "stand-ins.toml"
        spec.write_text(f"scenario = {json.dumps(str(ROOT / 'configs' / 'elcentro-9.toml'))}\n"
                        f"records = {json.dumps([str(records / name) for name in STAND_INS])}\n"
                        'amplitudes = "0.1:0.9:0.1"\n')
        wall, done, listed = _sweep(spec, jobs, Path(tmp) / "stand-ins.h5")
        rows.append({"case": f"figure 3: 63 jobs of 45 s (7 records on disk x 9 amplitudes), {jobs} workers",
                     "jobs_run": done, "wall_s": round(wall, 1), "wall_min": round(wall / 60, 2), "target_min": 15,
                     "paper_h": 17})
    return rows


def converged_sweep_case(jobs: int, records: Path, dt: float) -> list[dict[str, object]]:
    """The 63 stand-in jobs at a given (proven) time step, and the paper sweep with --time-step auto:
    the proof on the highest amplitude of each record, then its jobs at the recommended step."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "stand-ins.toml"
        spec.write_text(f"scenario = {json.dumps(str(ROOT / 'configs' / 'elcentro-9.toml'))}\n"
                        f"records = {json.dumps([str(records / name) for name in STAND_INS])}\n"
                        'amplitudes = "0.1:0.9:0.1"\n')
        wall, done, listed = _sweep(spec, jobs, Path(tmp) / "stand-ins.h5", ["--time-step", f"{dt:g}"])
        rows.append({"case": f"issue 16: 63 jobs of 45 s (7 records on disk x 9 amplitudes) at dt = {dt:g} s, "
                             f"{jobs} workers", "jobs_run": done, "wall_s": round(wall, 1), "target_s": 90})
        out = Path(tmp) / "auto.h5"
        wall, done, listed = _sweep(ROOT / "configs" / "paper-sweep.toml", jobs, out, ["--time-step", "auto"])
        with h5py.File(out, "r") as f:
            proof = json.loads(f.attrs["time_step_proof"])
        rows.append({"case": f"issue 16: configs/paper-sweep.toml --time-step auto, the records on disk, "
                             f"{jobs} workers",
                     "jobs_run": done, "wall_s": round(wall, 1), "time_step_s": proof["recommended_s"],
                     "proof_wall_s_per_candidate": [round(w, 1) for w in proof["wall_time_s"]]})
    return rows


def fragility_case(jobs: int, out_dir: Path | None, config: str = "fragility") -> list[dict[str, object]]:
    """Issue 17 (``config`` "fragility") and issue 31 ("fragility-far-field"): configs/CONFIG.toml end to
    end on ``jobs`` workers, the sweep (its time-step proof included) and the report, each timed; the
    files kept in ``out_dir`` if given."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = out_dir or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        out = folder / f"{config}.h5"
        cmd = [sys.executable, "-m", "ttbsim", "sweep", str(ROOT / "configs" / f"{config}.toml"), "-j", str(jobs),
               "-o", str(out)]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)  # exit 1 if a job failed: counted below
        sweep_s = time.perf_counter() - t0
        t1 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ttbsim", "report", str(out), "-o", str(folder / f"{config}-report"),
                        "--at", "0.2,0.3,0.4", "-j", str(jobs)], check=True, stdout=subprocess.DEVNULL)
        report_s = time.perf_counter() - t1
        with h5py.File(out, "r") as f:
            summary = read_summary(f)
            status = list(summary["status"])
            proof = json.loads(f.attrs["time_step_proof"]) if f.attrs.get("time_step_proof") else {}
            batches = batch_medians(f)
            batches_s = batch_wall_sum(f)
            refined = refined_share(f)
            search = str(f.attrs.get("amplitude_search", "grid"))
            grid_jobs = int(f.attrs.get("grid_jobs", -1))
            durations = json.loads(str(f.attrs.get("durations", "") or '{"mode": "full"}'))
            ran_s = summary.get("duration_s")
            full_s = json.loads(f.attrs["scenario"])["simulation"]["duration_s"]
        issue = "issue 17" if config == "fragility" else "issue 31"
        return [{"case": f"{issue}: configs/{config}.toml end to end (sweep + report), {jobs} workers",
                 "jobs": len(status), "jobs_done": sum(s == "done" for s in status),
                 "amplitude_search": search, "grid_jobs": grid_jobs if grid_jobs > 0 else len(status),
                 "time_step_s": proof.get("recommended_s"), "fine_time_step_s": proof.get("fine_time_step_s"),
                 "refined_share_of_steps": refined, "durations": durations.get("mode", "full"),
                 "margin_s": durations.get("margin_s"),
                 "steps_share_of_full": (None if ran_s is None
                                         else round(float(np.nansum(ran_s)) / (len(status) * full_s), 3)),
                 "proof_wall_s_per_candidate": [round(w, 1) for w in proof.get("wall_time_s", [])],
                 "sweep_s": round(sweep_s, 1), "report_s": round(report_s, 1),
                 "total_min": round((sweep_s + report_s) / 60, 1), "target_min": 20,
                 "core_s_per_job": round(jobs * sweep_s / max(len(status), 1), 2),
                 "per_batch_median": batches, **busy_share(batches_s, proof, jobs * sweep_s)}]


def busy_share(batches_s: float, proof: dict, core_s: float) -> dict[str, float]:
    """The core-seconds the sweep's batches and its time-step proof kept busy, of the ``core_s`` its
    workers had (workers × the sweep's wall time), and the share idle: the jobs' batches (``batches_s``,
    their wall times summed) and the proof's candidates whose runs are not jobs (all of them, but the
    coarsest where a settled proof kept its runs as the jobs: the proof's ``ends_s``)."""
    walls = list(proof.get("wall_time_s") or [])
    steps = list(proof.get("time_steps_s") or [])
    kept = "ends_s" in proof and steps and proof.get("recommended_s") == steps[-1]
    busy = batches_s + sum(walls) - (walls[-1] if kept and walls else 0.0)
    return {"busy_core_s": round(busy, 1), "of_core_s": round(core_s, 1),
            "idle_share": round(1.0 - busy / core_s, 3) if core_s > 0 else None}


def batch_medians(f: h5py.File) -> dict[str, float]:
    """From a sweep file's jobs (their ``solver`` attributes), the median over its batches of the
    steps the compiled loop integrated (after the shared first steps), the loop's time a step (with
    the chunks' geometry and recording), the batch's time outside the loop, and the batch's time: the
    figures that tell what the code did apart from the host's speed of the day (which moves the
    step's time between runs). A batch's jobs share its loop and wall times, which identify it."""
    batches: dict[tuple[float, float], dict] = {}
    for job in f["jobs"].values():
        solver = json.loads(job.attrs["solver"])
        if "loop_s" in solver and "batch_wall_time_s" in solver:
            batches[(solver["batch_wall_time_s"], solver["loop_s"])] = solver
    if not batches:
        return {}
    rows = list(batches.values())
    steps = np.array([s["steps_done"] - s.get("shared_steps", 0) for s in rows], dtype=float)
    loop = np.array([s["loop_s"] for s in rows])
    wall = np.array([s["batch_wall_time_s"] for s in rows])
    done = steps > 0
    return {"batches": len(rows), "loop_steps": float(np.median(steps)),
            "loop_us_per_step": round(float(np.median(1e6 * loop[done] / steps[done])), 1),
            "outside_loop_s": round(float(np.median(wall - loop)), 2), "batch_s": round(float(np.median(wall)), 2)}


def batch_wall_sum(f: h5py.File) -> float:
    """A sweep file's jobs' batches' wall times, summed (a batch counted once: its jobs share its loop and
    wall times)."""
    batches = set()
    for job in f["jobs"].values():
        solver = json.loads(job.attrs["solver"])
        if "loop_s" in solver and "batch_wall_time_s" in solver:
            batches.add((solver["batch_wall_time_s"], solver["loop_s"]))
    return float(sum(wall for wall, _ in batches))


def refined_share(f: h5py.File) -> float | None:
    """From a sweep file's jobs, the share of their batches' steps integrated at the fine step
    (``simulation.fine_time_step_s``; None when no job had one)."""
    batches = {}
    for job in f["jobs"].values():
        solver = json.loads(job.attrs["solver"])
        if solver.get("refined_steps") is not None:
            batches[(solver["batch_wall_time_s"], solver["loop_s"])] = solver
    if not batches:
        return None
    steps = sum(s["steps_done"] for s in batches.values())
    return round(sum(s["refined_steps"] for s in batches.values()) / max(steps, 1), 4)


# runs ttbsim's CLI in the child and prints the child's own peak RSS (VmHWM, reset at exec) at exit;
# getrusage(RUSAGE_CHILDREN) would report at least the parent's RSS at fork time instead
_CHILD = ("import atexit, re, runpy, sys\n"
          "def _peak():\n"
          "    text = open('/proc/self/status').read()\n"
          "    print('VmHWM_kB', re.search(r'VmHWM:\\s+(\\d+)', text).group(1), file=sys.stderr)\n"
          "atexit.register(_peak)\n"
          "sys.argv = ['ttbsim', *sys.argv[1:]]\n"
          "runpy.run_module('ttbsim', run_name='__main__')\n")


# one batch of configs/fragility-far-field.toml in a child: the eight seeds 1-8 of Kobe NIS at 0.5 g, 45 s at
# 5e-4 s refined at 1e-4 s, from the start (no shared first steps), timed REPEATS times; prints the loop's
# time a step of each and every job's summary values (to compare the two builds' results)
_BATCH_CHILD = (
    "import json, sys, warnings\n"
    "from pathlib import Path\n"
    "from ttbsim.pipeline import run_batch\n"
    "from ttbsim.sweep.plan import plan_sweep\n"
    "from ttbsim.sweep.spec import load_sweep_spec\n"
    "cfg = Path(sys.argv[1])\n"
    "plan = plan_sweep(load_sweep_spec(cfg, amplitude_search='grid', seeds=list(range(1, 9))), cfg)\n"
    "jobs = [j.retimed(5e-4, 1e-4) for j in plan.jobs if j.record.label == 'RSN1111_KOBE_NIS-UP'\n"
    "        and abs(j.amplitude_g - 0.5) < 1e-9]\n"
    "warnings.simplefilter('ignore')\n"
    "out = []\n"
    "for _ in range(int(sys.argv[2])):\n"
    "    res = run_batch([j.scenario for j in jobs], share_steps=False)\n"
    "    out.append(1e6 * res[0].info.loop_s / res[0].info.steps_done)\n"
    "from ttbsim.channels import summary_values\n"
    "print(json.dumps({'us_per_step': out, 'summary': [summary_values(r.peaks) for r in res]}))\n")


def avx2_code_case(rounds: int = 2, repeats: int = 2) -> list[dict[str, object]]:
    """Issue 31: on an AVX-512 host, the compiled loop built for AVX2 (numba told the host's features without
    AVX-512, NUMBA_CPU_FEATURES, and a Zen 3 as its CPU) against the host's own code, on one batch of the
    far-field sweep. Two children at once, as a sweep's two workers run, in ``rounds`` rounds alternating
    between the two codes, ``repeats`` batches each; each code compiled first, untimed, in a cache of its own.
    It tells how much of the cost between the AVX-512 and the AVX2 host is the vector extension of the code."""
    from llvmlite import binding

    host = binding.get_host_cpu_features()
    if not host.get("avx512f", False):
        return [{"case": "issue 31: AVX2 code on an AVX-512 host", "skipped": "this host has no AVX-512"}]
    avx2 = ",".join(("+" if on and not name.startswith("avx512") else "-") + name for name, on in host.items())
    cfg = str(ROOT / "configs" / "fragility-far-field.toml")
    with tempfile.TemporaryDirectory() as tmp:
        envs = {"AVX-512": {"NUMBA_CACHE_DIR": f"{tmp}/avx512"},
                "AVX2": {"NUMBA_CACHE_DIR": f"{tmp}/avx2", "NUMBA_CPU_NAME": "znver3", "NUMBA_CPU_FEATURES": avx2}}

        def pair(code: str, n: int) -> list[dict]:
            children = [subprocess.Popen([sys.executable, "-c", _BATCH_CHILD, cfg, str(n)], stdout=subprocess.PIPE,
                                         stderr=subprocess.DEVNULL, env={**os.environ, **envs[code]}, text=True)
                        for _ in range(2)]
            return [json.loads(c.communicate()[0]) for c in children]

        for code in envs:  # compile each code once (both children of a pair share its cache afterwards)
            pair(code, 1)
        steps = {code: [] for code in envs}
        summaries = {code: [] for code in envs}
        for _ in range(rounds):
            for code in envs:
                for out in pair(code, repeats):
                    steps[code] += out["us_per_step"]
                    summaries[code].append(json.dumps(out["summary"]))  # NaN as NaN, compared as text
    rows = [{"case": f"issue 31: a far-field batch of 8 (Kobe NIS 0.5 g, 45 s, 5e-4 s refined at 1e-4 s), two at once, "
                     f"{code} code, µs a step", "best": round(min(v), 1), "median": round(float(np.median(v)), 1),
             "runs": [round(x, 1) for x in v]} for code, v in steps.items()]
    rows.append({"case": "issue 31: AVX2 code / AVX-512 code on this host, µs a step",
                 "best": round(min(steps["AVX2"]) / min(steps["AVX-512"]), 3),
                 "median": round(float(np.median(steps["AVX2"]) / np.median(steps["AVX-512"])), 3),
                 "same_summaries_to_the_bit": len(set(summaries["AVX2"]) | set(summaries["AVX-512"])) == 1})
    return rows


def conventional_45_case(record: Path) -> dict[str, object]:
    """The 45-s El Centro run on the 115-span conventional bridge, in a child process: wall and peak RSS."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", _CHILD, "run", str(ROOT / "configs" / "conventional-115.toml"),
               "--set", "simulation.duration_s=45", "--set", f"earthquake.record={json.dumps(str(record))}",
               "--set", "earthquake.amplitude_g=0.4", "--set", 'earthquake.start_s="train-on-bridge"',
               "-o", str(Path(tmp) / "conventional-45.h5")]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
    peak_kb = int(done.stderr.split("VmHWM_kB")[-1].split()[0])
    return {"case": "figure 4: conventional-115 El Centro 0.4 g, 45 s, one core", "wall_s": round(wall, 1),
            "peak_rss_mib": round(peak_kb / 1024, 1), "target_peak_mib": 2048}


def _cpuinfo() -> str:
    try:
        return Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""


def cpu_name() -> str:
    """The CPU's model name as the kernel reports it (LLVM's host name where /proc has none)."""
    for line in _cpuinfo().splitlines():
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_name()


def vector_extension() -> str:
    """The widest x86 vector extension the CPU has (what sets the compiled loop's lane cost)."""
    flags = set()
    for line in _cpuinfo().splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            break
    for name in ("avx512f", "avx2", "avx", "sse4_2"):
        if name in flags:
            return {"avx512f": "AVX-512"}.get(name, name.upper().replace("_", "."))
    return platform.machine()


def commit() -> str:
    """The repository's commit, with "+changes" where the package's sources differ from it."""
    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)
        return done.stdout.strip() if done.returncode == 0 else ""

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + ("+changes" if git("status", "--porcelain", "--", "src") else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=5000, help="time steps per per-step case (default 5000)")
    parser.add_argument("--elcentro", action="store_true", help="figure 1: the 45-s El Centro run")
    parser.add_argument("--batch", action="store_true", help="figure 2: ten amplitudes together vs one run")
    parser.add_argument("--batch-duration", type=float, default=45.0, help="duration of figure 2's runs (s)")
    parser.add_argument("--sweep", action="store_true", help="figure 3: the paper sweep with 2 workers")
    parser.add_argument("--conventional-45", action="store_true", help="figure 4: 45-s run of the 115-span bridge")
    parser.add_argument("--stops", action="store_true",
                        help="issue 30: the bump stops' cost, Kobe KJMA 0.2 and 1.0 g, with and without them")
    parser.add_argument("--all", action="store_true", help="every figure")
    parser.add_argument("--converged", type=float, default=None, metavar="DT",
                        help="issue 16: the El Centro case and the 63-job sweep at DT, the paper sweep with "
                             "--time-step auto")
    parser.add_argument("--fragility", action="store_true",
                        help="issue 17: configs/fragility.toml end to end (sweep + report) on 2 workers")
    parser.add_argument("--refined", action="store_true",
                        help="issue 31: Kobe KJMA 1.0 g, 15 s, at 1e-4 s and at 5e-4 / 1e-3 s refined at 1e-4 s")
    parser.add_argument("--far-field", action="store_true",
                        help="issue 31: configs/fragility-far-field.toml end to end (sweep + report) on 2 workers")
    parser.add_argument("--avx2-code", action="store_true",
                        help="issue 31: on an AVX-512 host, a far-field batch's step with the loop built for AVX2 "
                        "against the host's own code")
    parser.add_argument("--lateral", action="store_true",
                        help="issue 34: the contact tables, a kicked run of the test bogie on real profiles and the "
                        "3-D train's cost per step")
    parser.add_argument("--keep", type=Path, default=None, metavar="DIR",
                        help="keep the --fragility sweep and report in DIR (default: a temporary folder)")
    parser.add_argument("--records", type=Path, default=ROOT.parent / "shared" / "records",
                        help="folder of the PEER records (default ../shared/records)")
    parser.add_argument("--save", type=Path, default=None, metavar="DIR",
                        help="also write the lines to DIR/DATE-COMMIT.jsonl (docs/benchmarks for the docs' page)")
    args = parser.parse_args()
    record = args.records / "ELCENTRO1940_ELC-UP.AT2"
    header = {"machine": platform.machine(), "cpu": cpu_name(), "vector_extension": vector_extension(),
              "cpus": os.cpu_count(), "python": platform.python_version(), "numba": numba.__version__,
              "date": time.strftime("%Y-%m-%d"), "commit": commit(), "command": " ".join(sys.argv[1:])}
    saved = None
    if args.save is not None:
        args.save.mkdir(parents=True, exist_ok=True)
        saved = (args.save / f"{header['date']}-{header['commit']}.jsonl").open("a")

    def emit(row: dict[str, object]) -> None:
        line = json.dumps(row)
        print(line, flush=True)
        if saved is not None:
            saved.write(line + "\n")
            saved.flush()

    emit(header)
    rows = [per_step_case("closed-loop-9", "closed-loop", 9, args.steps),
            per_step_case("closed-loop-9", "closed-loop", 9, args.steps, engine="reference"),
            per_step_case("conventional-115", "conventional", 115, args.steps)]
    for row in rows:
        emit(row)
    ratio = rows[0]["steps_per_s"] / rows[2]["steps_per_s"]
    emit({"case": "figure 4: cost per step, conventional-115 / closed-loop-9", "value": round(ratio, 2),
          "dof_ratio": round(rows[2]["dofs"] / rows[0]["dofs"], 2), "target": 14,
          "compiled_vs_reference_9_span": round(rows[0]["steps_per_s"] / rows[1]["steps_per_s"], 2)})
    if args.elcentro or args.all:
        emit(elcentro_case(record))
    if args.batch or args.all:
        for row in batch_case(record, args.batch_duration):
            emit(row)
    if args.conventional_45 or args.all:
        emit(conventional_45_case(record))
    if args.sweep or args.all:
        for row in sweep_case(2, args.records):
            emit(row)
    if args.converged is not None:
        emit(elcentro_case(record, args.converged))
        for row in converged_sweep_case(2, args.records, args.converged):
            emit(row)
    if args.stops or args.all:
        for row in stops_case(args.records):
            emit(row)
    if args.fragility:
        for row in fragility_case(2, args.keep):
            emit(row)
    if args.refined:
        for row in refined_case(args.records):
            emit(row)
    if args.far_field:
        for row in fragility_case(2, args.keep, "fragility-far-field"):
            emit(row)
    if args.avx2_code:
        for row in avx2_code_case():
            emit(row)
    if args.lateral or args.all:
        for row in lateral_case():
            emit(row)
        three = three_d_case(args.steps)
        for row in three:
            emit(row)
        for row in three[1:4]:
            emit({"case": "issue 34: cost per step, 3-D train on rigid track (compiled, " + row["case"].split(", ")[2]
                          + ") / vertical model on the 9-span loop (compiled)",
                  "value": round(rows[0]["steps_per_s"] * row["us_per_step"] / 1e6, 2)})
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    emit({"case": "peak memory of this process", "value_mib": round(peak_mib, 1)})
    if saved is not None:
        saved.close()


if __name__ == "__main__":
    main()
