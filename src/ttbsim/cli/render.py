"""The command line's tables and messages: what each command prints, rendered with rich from the
library's results (the commands themselves only parse their flags and call the library)."""

from __future__ import annotations

import json
import math

import numpy as np
import typer
from rich import box
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from ttbsim.channels import PEAK, PEAKS, summary_peak_columns
from ttbsim.cli.common import console
from ttbsim.constants import GRAVITY_M_S2
from ttbsim.convergence import Convergence
from ttbsim.convergence.rules import batched, proof_rows
from ttbsim.indicators.evaluation import evaluations
from ttbsim.indicators.limits import (
    CONTACT_LOSS_KEY,
    EN1991_2_DAMPING_RATIO,
    FLANGE_HEIGHT_M,
    LIMITS,
    limits_on,
    not_judged,
    run_has_earthquake,
)
from ttbsim.result import Result
from ttbsim.sweep.file import BASELINE
from ttbsim.sweep.plan import SweepPlan, estimated_bytes
from ttbsim.sweep.runner import Progress as SweepProgress
from ttbsim.sweep.runner import SweepResult
from ttbsim.sweep.spec import exact_text

# --- ttbsim schema, ttbsim check --------------------------------------------------------------


def field_table(rows) -> None:
    """Every key of a scenario file: type, default, unit and meaning (ttbsim.scenario.fields)."""
    table = Table(title="scenario keys (a vehicle's under vehicles.NAME)", box=box.SIMPLE_HEAD)
    table.add_column("key", no_wrap=True, min_width=max(len(r.path) for r in rows))
    for col in ("type", "default", "unit", "meaning"):
        table.add_column(col, overflow="fold")
    for r in rows:
        table.add_row(Text(r.path), Text(r.kind), Text(r.default), Text(r.unit), Text(r.description))
    console.print(table)


def resolved_table(data: dict, rows) -> None:
    """A resolved scenario key by key: its value, unit and meaning."""
    from ttbsim.scenario.fields import flatten, generic_path

    known = {r.path: r for r in rows}
    table = Table(title="the scenario, resolved", box=box.SIMPLE_HEAD)
    leaves = flatten(data)
    table.add_column("key", no_wrap=True, min_width=max(len(path) for path, _ in leaves))
    for col in ("value", "unit", "meaning"):
        table.add_column(col, overflow="fold")
    for path, value in leaves:
        row = known.get(generic_path(path))
        table.add_row(Text(path), Text(json.dumps(value)), Text(row.unit if row else ""),
                      Text(row.description if row else ""))
    console.print(table)


# --- ttbsim run ---------------------------------------------------------------------------------


def peaks_table(result: Result, raw: bool = False) -> Table:
    """The peak indicators with the limits of the registry (ttbsim.indicators.limits) they are checked
    against: the evaluated peaks (and those with no evaluated form); with ``raw``, the raw ones too."""
    from ttbsim.channels import CHANNEL, PEAK

    sc = result.scenario
    quake = run_has_earthquake(sc)
    pga = sc.earthquake.amplitude_g * GRAVITY_M_S2
    title = f"peaks over {result.window_start_s:.2f} s <= t <= {result.window_end_s:.2f} s"
    if not result.success:
        title += f" (up to the failure at t = {result.time_s[-1]:.2f} s)"
    table = Table(title=title, box=box.SIMPLE_HEAD)
    for col in ("indicator", "value", "unit", "where", "limit"):
        table.add_column(col, justify="right" if col in ("value", "limit") else "left")
    for p in PEAKS:
        if p.name not in result.peaks or (not raw and not p.evaluated and f"{p.name}_evaluated" in PEAK):
            continue
        values = np.asarray(result.peaks[p.name], dtype=float)
        lost = np.flatnonzero(np.isnan(values)) if p.at_contact_loss is not None else np.array([], dtype=int)
        if len(lost):  # not defined where the wheels left the rail: the verdict rests on contact loss
            i, value = int(lost[0]), p.at_contact_loss
        else:
            i = int(np.argmin(values) if p.worst == "min" else np.argmax(values))
            value = float(values[i])
        checks = []
        for lim in limits_on(p.name, LIMITS):
            why = not_judged(lim, quake, sc.damping.ratio, "girder" in sc.damping.layers)
            if why is not None:
                if lim.situation == "traffic" and quake and p.channel == "bridge/midspan_acceleration":
                    text = f"{value / pga:.2f} × PGA (information)"  # the girder's amplification, no verdict
                elif quake:
                    text = f"no verdict ({lim.situation} check)"
                else:
                    text = f"no verdict (needs {lim.damping_ratio_at_most:.0%} girder damping)"
                if text not in checks:
                    checks.append(text)
                continue
            flag = " [red]exceeded[/]" if lim.exceeded_by(value) else ""  # after contact loss: by the LRR 1
            shown = f"any: {lim.short}" if lim.value == 0 else f"{lim.value * p.display_scale:g} {lim.short}"
            checks.append(f"{shown}{' (informative)' if lim.situation == 'comfort' else ''}{flag}")
        per = CHANNEL[p.channel].per
        label = p.label if p.evaluated or f"{p.name}_evaluated" not in PEAK else f"{p.label} (raw)"
        shown = f"{value:.0f}" if p.reduction == "lift_off_count" else f"{value * p.display_scale:.3f}"
        nothing = p.reduction in ("lift_off_count", "lift_off_time", "max") and value == 0  # no wheelset to name
        where = f"{per} {i + 1}" if per and not nothing else ""
        if not len(lost) and np.isnan(value):
            shown = "not defined"  # e.g. an MTVV over a window shorter than its 1-s integration
        if len(lost):
            shown = "contact lost"
            where += f" (+{len(lost) - 1} more)" if len(lost) > 1 else ""
        table.add_row(label, shown, "" if len(lost) else p.display_unit, where, "; ".join(checks))
    return table


def evaluation_note(result: Result) -> str:
    """One line on how the peaks were evaluated (the filters of ttbsim.indicators.evaluation)."""
    rules = result.info.evaluation
    names = {"force": "force and LRR", "carbody": "car body", "deck": "deck"}
    parts = [f"{names[k]} {v['rule'].split(' Hz, ')[0]} Hz" if v["filter"] != "none" else f"{names[k]} raw"
             for k, v in rules.items()]
    order = next((v["filter_order"] for v in rules.values()), 4)
    return (f"peaks as the standards evaluate them (Butterworth, order {order}, zero phase): " + "; ".join(parts)
            + "; --raw adds the every-step peaks")


def situation_note(result: Result) -> str:
    """One line on which limits give a verdict in this run's design situation (ttbsim.indicators.limits)."""
    if run_has_earthquake(result.scenario):
        return ("under earthquake only running safety is judged (wheel unloading, contact loss, lift height; a "
                "planar model cannot tell flange climb); traffic and comfort limits are checks of normal running; "
                "an earthquake is a transient: for comfort read the MTVV and VDV (ISO 2631-1 §6.3), not Sperling "
                "(stationary signals)")
    return (f"without earthquake: running safety, traffic serviceability (EN 1990 A2 with "
            f"{EN1991_2_DAMPING_RATIO:.0%} girder damping, EN 1991-2 §6.4.6) and ride comfort (informative) are judged")


def run_progress():
    """A transient progress bar for one run and its two callbacks: (bar, progress(done, total), status(text))."""
    bar = Progress(TextColumn("[progress.description]{task.description}"), BarColumn(),
                   TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(), TimeRemainingColumn(), console=console,
                   transient=True)
    task = bar.add_task("preparing", total=None)
    return bar, (lambda done, total: bar.update(task, completed=done, total=total)), \
        (lambda text: bar.update(task, description=text))


def run_report(result: Result, out, raw: bool) -> None:
    """What ``ttbsim run`` prints after a run: the compile, the model and its speed, the peaks, the notes."""
    sc, s = result.scenario, result.info
    if s.compile_s > 2.0:
        console.print(f"compiled the time loop in {s.compile_s:.0f} s (first run only: numba caches it)",
                      highlight=False)
    console.print(f"{sc.bridge.model} bridge, {sc.bridge.n_spans} spans, {len(sc.train.cars)} cars at "
                  f"{sc.train.speed_kmh:g} km/h: {result.dofs} DOFs, {s.steps_done} steps of {s.time_step_s:g} s"
                  + (f" ({s.refined_steps} of them refined at {s.fine_time_step_s:g} s near a lift-off)"
                     if s.fine_time_step_s is not None and s.refined_steps is not None else "")
                  + f" in {result.wall_time_s - s.compile_s:.1f} s wall ({s.steps_per_s:.0f} steps/s)",
                  highlight=False)
    console.print(peaks_table(result, raw))
    console.print(evaluation_note(result), highlight=False)
    console.print(situation_note(result), highlight=False)
    if result.success:
        console.print(f"wrote {out}", highlight=False)
    else:
        console.print(f"wrote {out} (incomplete: status failed, histories up to the failing step)", highlight=False)


# --- ttbsim converge ----------------------------------------------------------------------------


def row_label(column: str) -> str:
    """The table's name of a summary column: the peak's label, raw or evaluated, whole train or first."""
    peak, index = summary_peak_columns()[column]
    raw = " (raw)" if not peak.evaluated and f"{peak.name}_evaluated" in PEAK else ""
    first = {None: "", 0: ", car 1" if "carbody" in column else ", ws 1"}[index]
    return f"{peak.label}{first}{raw}"


def _value(column: str, value: float) -> str:
    peak, _ = summary_peak_columns()[column]
    if math.isnan(value):
        return "—"
    if peak.reduction == "lift_off_count":
        return f"{value:.0f}"
    return f"{value * peak.display_scale:.4g}"


def _change(change: float, agrees: bool) -> str:
    text = "—" if math.isnan(change) else ("inf" if math.isinf(change) else f"{100 * change:.2f}%")
    return text if agrees else f"[red]{text}[/]"


def convergence_table(conv: Convergence) -> Table:
    steps = conv.time_steps_s
    scale = (f"; forces relative to the larger of themselves and the static axle load "
             f"{conv.force_scale_n / 1e3:.1f} kN" if conv.force_scale_n > 0 else "")
    table = Table(title=f"indicators at each time step, and below each its change from {steps[0]:g} s "
                        f"(tolerance {100 * conv.tolerance:g} %{scale})", box=box.SIMPLE_HEAD)
    table.add_column("indicator")
    table.add_column("unit")
    for r in conv.runs:
        fine = f"\n(refined: {r.fine_time_step_s:g})" if r.fine_time_step_s else ""
        table.add_column(f"{r.time_step_s:g} s{fine}", justify="right")
    for column, changes in conv.changes.items():
        peak, _ = summary_peak_columns()[column]
        cells = [f"{_value(column, r.values[column])}" + ("" if i == 0 else f"\n{_change(changes[i], ok)}")
                 for i, (r, ok) in enumerate(zip(conv.runs, conv.agrees[column]))]
        table.add_row(row_label(column), peak.display_unit, *cells)
    table.add_section()
    table.add_row("steps", "", *[str(r.steps) for r in conv.runs])
    several = batched({"labels": conv.labels})  # in batches apart: their times summed, the busiest's refined
    if conv.refine:
        table.add_row("refined" + (" (busiest batch)" if several else ""), "%",
                      *[f"{100 * r.refined_steps / max(r.steps, 1):.0f}" if r.fine_time_step_s else ""
                        for r in conv.runs])
    table.add_row("time, its batches summed (no compile)" if several else "wall time (no compile)", "s",
                  *[f"{r.wall_time_s:.1f}" for r in conv.runs])
    table.add_row("status", "", *[r.status if r.status == "done" else f"[red]{r.status}[/]" for r in conv.runs])
    table.add_row("agrees", "", *["reference" if i == 0 else ("yes" if ok else "[red]no[/]")
                                 for i, ok in enumerate(conv.passes())])
    return table


def converge_plan(sc, steps, duration: float | None, jobs: int, refine: bool = False) -> None:
    """What ``ttbsim converge`` is about to run (and a warning when --duration shortens the runs)."""
    refined = f"; the coarser refined at {steps[0]:g} s where the contact needs it" if refine else ""
    if duration is not None and duration < sc.simulation.duration_s:
        console.print(f"[yellow]warning:[/] --duration {duration:g} s shortens the runs from "
                      f"{sc.simulation.duration_s:g} s: the proof covers only the first {duration:g} s",
                      highlight=False)
    console.print(f"running {len(steps)} time steps ({', '.join(f'{d:g}' for d in steps)} s{refined}) of "
                  f"{duration or sc.simulation.duration_s:g} s on {min(jobs, len(steps))} worker"
                  f"{'s' if jobs > 1 else ''}", highlight=False)


def converge_runs(conv: Convergence) -> None:
    """The table of every indicator at every step, and the runs that stopped."""
    console.print(convergence_table(conv))
    for r in conv.runs:
        if r.status != "done":
            console.print(f"{r.time_step_s:g} s stopped: {r.message}", highlight=False)


def converge_verdict(conv: Convergence, out) -> None:
    """The recommended step (or why none coarser than the finest is), and the lift-off events."""
    steps, tolerance = conv.time_steps_s, conv.tolerance
    best = conv.recommended_s
    worst = [conv.worst(i) for i in range(len(conv.runs))]
    if best == steps[0]:
        key, change = worst[1]
        console.print(f"[red]no candidate coarser than {steps[0]:g} s agrees[/] within {100 * tolerance:g} % "
                      f"({row_label(key)} moves {100 * change:.2f} % at {steps[1]:g} s); the finest step is the "
                      "only one proven — try candidates between the first two", highlight=False)
    else:
        i = steps.index(best)
        key, change = worst[i]
        fine = conv.recommended_fine_s
        pair = f", fine_time_step_s = {fine:g}" if fine else ""
        console.print(f"recommended: [bold]simulation.time_step_s = {best:g}{pair}[/] — every indicator within "
                      f"{100 * tolerance:g} % of {steps[0]:g} s (the most moved: {row_label(key)}, "
                      f"{100 * change:.2f} %), and the wheel lift-off events the same", highlight=False)
    events = {k: v for k, v in conv.runs[0].values.items() if k.rpartition("/")[2] == "wheel_lift_off_count"}
    lifted = {k: v for k, v in events.items() if v > 0}
    if lifted:
        times = [r.values.get(k.replace("_count", "_time_s"), math.nan) for r in conv.runs for k in lifted]
        console.print(f"wheel lift-off at {steps[0]:g} s: {', '.join(f'{v:.0f} events' for v in lifted.values())} "
                      f"(the worst wheelset); time off the rail {1e3 * min(times):.1f}–{1e3 * max(times):.1f} ms "
                      "over the candidates, held to the tolerance or to one step at each end of an event",
                      highlight=False)
    elif events:
        console.print(f"no wheel lifts off at {steps[0]:g} s", highlight=False)
    console.print(f"wrote {out}", highlight=False)


# --- ttbsim calibrate-spans ---------------------------------------------------------------------


def calibration_report(cal, base, spans, tolerance: float) -> None:
    """The loops against the reference, the kinematic bound and the recommendation."""
    comparisons, bound, best = cal.comparisons, cal.bound, cal.best
    table = Table(title=f"closed loops vs a {cal.reference_spans}-span conventional bridge "
                        f"({cal.reference_dofs} DOFs, {cal.reference_wall_time_s:.0f} s); "
                        f"damping ratio {base.damping.ratio:g}", box=box.SIMPLE_HEAD)
    for col in ("spans", "DOFs", "wall s", "midspan peak mm", "ref mm", "peak err", "RMS err",
                "force err", "car-body err", "note"):
        table.add_column(col, justify="left" if col == "note" else "right")
    for c in comparisons:
        note = "< train" if c.shorter_than_train else ("ok" if c.worst_error <= tolerance else "")
        table.add_row(str(c.n_spans), str(c.dofs), f"{c.wall_time_s:.0f}", f"{c.peak_loop_m * 1e3:.3f}",
                      f"{c.peak_reference_m * 1e3:.3f}", f"{c.peak_error:+.2%}", f"{c.rms_error:.2%}",
                      f"{c.force_error:+.2%}", f"{c.carbody_error:+.2%}", note)
    console.print(table)
    console.print(f"kinematic lower bound: the ring must exceed the train ({bound.train_length_m:.1f} m: "
                  f"{bound.min_spans_train} spans or more); with the free vibration decaying as exp(-xi w1 t) "
                  f"(xi = {base.damping.ratio:g} at {base.damping.frequencies_hz[0]:.2f} Hz) it falls to "
                  f"{tolerance:g} of its amplitude in {bound.decay_distance_m:.0f} m, so a conservative ring has "
                  f"{bound.min_spans_decay} spans", highlight=False)
    if best is None:
        console.print(f"[red]no loop of {spans} spans is within {tolerance:.1%}[/]: try more spans", highlight=False)
    else:
        console.print(f"recommended: [bold]{best.n_spans} spans[/] (the smallest loop not shorter than the train "
                      f"whose midspan and force peaks are within {tolerance:.1%})")


# --- ttbsim sweep -------------------------------------------------------------------------------


class SweepView:
    """What ``ttbsim sweep`` shows while the library runs it: the plan, the time-step proof (a spinner, then
    its table), a progress bar; its methods are :func:`ttbsim.sweep.runner.sweep`'s callbacks."""

    def __init__(self, jobs: int, batch_size: int) -> None:
        self.jobs, self.batch_size = jobs, batch_size
        self._status = None
        self._bar: Progress | None = None
        self._task = None
        self.search = False

    def plan(self, plan: SweepPlan, out) -> None:
        self.search = plan.amplitude_search == "bracket"
        if self.search:
            console.print("amplitude search: each record and seed runs at the amplitudes that bracket its first "
                          "crossing of each running-safety limit (ttbsim.sweep.search); the plan's count is the "
                          "grid's, at most", highlight=False)
        if plan.durations == "settled":
            console.print(f"durations settled: each job with earthquake ends once its record's significant duration "
                          f"has ended and its own running-safety values have not grown for {plan.settle_margin_s:g} s, "
                          "and a job whose evaluated LRR had not settled by then runs again for longer "
                          "(ttbsim.sweep.durations); the jobs without earthquake run in full", highlight=False)
        for ref in plan.missing:
            console.print(f"[yellow]skipped[/] {ref.label}: not at '{ref.path}'", highlight=False)
        console.print(f"{plan.describe()} on {plan.base.bridge.model} {plan.base.bridge.n_spans} spans, "
                      f"{plan.base.simulation.duration_s:g} s; histories {plan.histories}, "
                      f"≈ {estimated_bytes(plan) / 2**20:.0f} MiB before compression; writing {out}", highlight=False)

    def proof_status(self, text: str) -> None:
        if self._status is None:
            self._status = console.status(text)
            self._status.start()
        self._status.update(text)

    def proof(self, plan: SweepPlan, estimate_s: float | None) -> None:
        self._stop_status()
        console.print(proof_table(plan.time_step_proof))
        sim = plan.base.simulation
        fine = (f", refined at {sim.fine_time_step_s:g} s where an axle force falls below {sim.refine_margin:g} of its "
                "static load" if sim.fine_time_step_s else "")
        console.print(f"time step: [bold]{sim.time_step_s:g} s{fine}[/] for every job (the largest "
                      f"candidate whose indicators all stay within {100 * plan.time_step.tolerance:g} % of "
                      f"{plan.time_step.candidates_s[0]:g} s on the proof's jobs, lift-off events the same)",
                      highlight=False)
        if estimate_s is not None:
            bound = ("at most " if plan.amplitude_search == "bracket" or plan.durations == "settled" else "")
            why = [*(["the amplitude search runs fewer jobs"] if plan.amplitude_search == "bracket" else []),
                   *(["the settled jobs end early"] if plan.durations == "settled" else [])]
            whole = f", for the whole grid in full: {' and '.join(why)}" if why else ""
            console.print(f"≈ {bound}{estimate_s / 60:.0f} min for the jobs not yet done on {self.jobs} worker"
                          f"{'s' if self.jobs > 1 else ''} (from the proof's batch at that step{whole}; a rough "
                          "guide)", highlight=False)

    def progress(self, p: SweepProgress) -> None:
        if self._bar is None:
            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[state]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                                 console=console)
            self._task = self._bar.add_task("jobs", total=p.total, state="")
            self._bar.start()
        running = min(self.jobs * self.batch_size, p.total - p.done - p.failed)  # a worker runs a batch
        search = f"search round {p.round + 1}, " if self.search else ""
        self._bar.update(self._task, total=p.total, completed=p.done + p.failed,
                         state=f"{search}running {running}, failed {p.failed}, resumed {p.skipped}")

    def close(self) -> None:
        self._stop_status()
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    def _stop_status(self) -> None:
        if self._status is not None:
            self._status.stop()
            self._status = None


def proof_table(proof: dict) -> Table:
    """The time-step proof of a sweep, one row per candidate: its worst change and where."""
    table = Table(title=f"time-step proof on {', '.join(proof['labels']) or 'the base scenario'}", box=box.SIMPLE_HEAD)
    for col in ("time step", "worst change", "indicator", "agrees",
                "s, its batches summed" if batched(proof) else "wall s"):
        table.add_column(col, justify="left" if col == "indicator" else "right")
    for dt, worst, key, agrees, wall in proof_rows(proof):
        table.add_row(dt, worst, key, agrees if agrees == "yes" else f"[red]{agrees}[/]", wall)
    return table


def sweep_summary(result: SweepResult) -> None:
    plan, rows = result.plan, result.rows
    failed = result.failed
    done = [r for r in rows if r.status == "done"]
    lrr = "; ".join(f"{lim.shown()} {lim.short}" for lim in limits_on("load_reduction_ratio_max_evaluated", LIMITS))
    force_rule = evaluations(plan.base)["force"].text().split(", zero phase")[0]
    title = f"(max over the train, evaluated: force and LRR {force_rule}; LRR limit {lrr})"
    if len(done) > MAX_TABLE_ROWS:
        console.print(aggregate_table(plan, done, title))
    else:
        console.print(job_table(plan, done, title))
    if plan.amplitude_search == "bracket":
        console.print(f"amplitude search: ran {len(rows)} of the grid's {len(plan.jobs)} jobs (the table counts the "
                      "jobs run; `ttbsim report` counts the others with the outcomes the search implies)",
                      highlight=False)
    if plan.durations == "settled":
        quakes = [r for r in rows if r.record != BASELINE and r.status == "done"]
        full = plan.base.simulation.duration_s
        early = sum(r.duration_s < full - 1e-9 for r in quakes)
        share = sum(r.duration_s for r in quakes) / max(len(quakes) * full, 1e-12)
        console.print(f"durations settled: {early} of {len(quakes)} jobs with earthquake ended before {full:g} s; they "
                      f"ran {100 * share:.0f} % of a full run's steps", highlight=False)
    console.print(f"wrote {result.path} and {result.csv_path}", highlight=False)
    if failed:
        bad = Table(title=f"{len(failed)} job(s) did not finish", box=box.SIMPLE_HEAD)
        for col in ("job", "status", "message"):
            bad.add_column(col)
        for r in failed:
            bad.add_row(Text(r.key), Text(r.status), Text(r.message))
        console.print(bad)
        raise typer.Exit(code=1)


#: Above this many finished jobs the summary is shown per amplitude (and speed), not per job (the CSV has them all).
MAX_TABLE_ROWS = 60


def job_table(plan, done, title: str) -> Table:
    table = Table(title=f"sweep summary {title}", box=box.SIMPLE_HEAD)
    axes = (["seed"] if plan.seeds else []) + (["speed km/h"] if plan.speeds_kmh else [])
    for col in ("record", "amplitude g", *axes, "car-body m/s^2", "force max kN", "LRR max", "wall s"):
        table.add_column(col, justify="left" if col == "record" else "right")
    for r in done:
        pk = r.peaks
        extra = ([str(r.seed)] if plan.seeds else []) + ([exact_text(r.speed_kmh)] if plan.speeds_kmh else [])
        table.add_row(r.record, exact_text(r.amplitude_g), *extra,
                      f"{pk['carbody_acceleration_max_evaluated_m_s2']:.2f}",
                      f"{pk['wheel_rail_force_max_evaluated_n'] / 1e3:.1f}",
                      f"{pk['load_reduction_ratio_max_evaluated']:.3f}",
                      "" if math.isnan(r.wall_time_s) else f"{r.wall_time_s:.1f}")
    return table


def aggregate_table(plan, done, title: str) -> Table:
    """Per speed and amplitude: how many jobs finished, the LRR's median and largest, how many exceed its limit."""
    lrr_limit = limits_on("load_reduction_ratio_max_evaluated", LIMITS)[0]
    table = Table(title=f"sweep summary per amplitude, over records and seeds {title}", box=box.SIMPLE_HEAD)
    for col in ("speed km/h", "amplitude g", "jobs", "car-body median m/s^2", "LRR median", "LRR max",
                f"LRR > {lrr_limit.shown()}", "contact lost"):
        table.add_column(col, justify="right")
    groups: dict[tuple[float, float], list] = {}
    for r in done:
        groups.setdefault((r.speed_kmh, r.amplitude_g), []).append(r)
    for (speed, amp), rows in sorted(groups.items()):
        # the LRR of a job whose wheels left the rail is that of contact loss, 1 (Limit.value_in)
        lrr = np.array([lrr_limit.value_in(r.peaks) for r in rows])
        car = np.array([r.peaks["carbody_acceleration_max_evaluated_m_s2"] for r in rows])
        lost = sum(float(r.peaks.get(CONTACT_LOSS_KEY, math.nan)) > 0 for r in rows)
        table.add_row(exact_text(speed), exact_text(amp), str(len(rows)), f"{np.nanmedian(car):.2f}",
                      f"{np.nanmedian(lrr):.3f}", f"{np.nanmax(lrr):.3f}", str(int(np.sum(lrr > lrr_limit.value))),
                      str(lost))
    return table


# --- ttbsim run, model = "3d" ------------------------------------------------------------------------


def _either_side(stop) -> str:
    """A lateral stop's clearances: "20 mm" where they are equal, else "to the right / to the left"."""
    right, left = 1e3 * stop.compression_clearance_m, 1e3 * stop.extension_clearance_m
    return f"{right:g} mm" if right == left else f"{right:g} R / {left:g} L mm"


def run_report_3d(result, out) -> None:
    """What ``ttbsim run`` prints after a 3-D run (ttbsim.lateral.pipeline): the model, the derailment
    indicators per wheel against their limits, the rules' status, the notes."""
    sc, run, s = result.scenario, result.run, result.safety
    steps = len(run.time_s) - 1
    cars = len(sc.train.cars)
    if run.compile_s > 2.0:
        console.print(f"compiled the 3-D time loop in {run.compile_s:.0f} s (first run only: numba caches it)",
                      highlight=False)
    console.print(f"3-D train, {cars} car{'s' if cars > 1 else ''} at {sc.train.speed_kmh:g} km/h on straight rigid "
                  "track: "
                  f"{result.dofs} DOFs, {steps} steps of {sc.simulation.time_step_s:g} s in "
                  f"{result.wall_time_s - run.compile_s:.1f} s wall; {result.rails}", highlight=False)
    table = Table(title=f"derailment indicators from t = {sc.simulation.discard_initial_s:g} s (the most of the "
                        "train, and where)")
    for col in ("indicator", "peak", "limit", "where"):
        table.add_column(col, justify="left" if col in ("indicator", "where") else "right", no_wrap=col == "where")

    def where(values: np.ndarray, times_s: np.ndarray | None = None) -> tuple[float, str]:
        v = np.where(np.isfinite(values), values, -np.inf)
        idx = np.unravel_index(int(np.argmax(v)), v.shape)
        if not values[idx] > 0.0:
            return float(values[idx]), "—"
        label = f"ws {idx[0] + 1}, {('right', 'left')[idx[1]]}"
        if times_s is not None and np.isfinite(times_s[idx]):
            label += f" at {times_s[idx]:.2f} s"
        return float(values[idx]), label

    peak, at = where(s.y_over_q_peak, s.y_over_q_peak_at_s)
    table.add_row("Y/Q (raw)", f"{peak:.3f}", f"{s.nadal_limit:.3f} Nadal", at)
    peak, at = where(s.y_over_q_mean_peak)
    table.add_row("Y/Q, 2 m sliding mean", f"{peak:.3f}", f"{s.nadal_limit:.3f} Nadal", at)
    peak, at = where(s.above_nadal_s)
    table.add_row("longest time above Nadal's limit", f"{peak:.3f} s", "GB 5599's duration rule", at)
    ratio = s.wheelset_lateral_mean_peak_n / s.prudhomme_limit_n
    k = int(np.argmax(ratio))
    h_at = s.wheelset_lateral_mean_peak_at_s
    table.add_row("H, 2 m sliding mean", f"{s.wheelset_lateral_mean_peak_n[k] / 1e3:.1f} kN",
                  f"{s.prudhomme_limit_n[k] / 1e3:.1f} kN Prud'homme",
                  f"ws {k + 1}" + (f" at {h_at[k]:.2f} s" if np.isfinite(h_at[k])
                                   and s.wheelset_lateral_mean_peak_n[k] > 0.0 else ""))
    peak, at = where(s.unloading_peak, s.unloading_peak_at_s)
    table.add_row("wheel unloading 1 - Q/Q0", f"{peak:.3f}", "", at)
    most, at = where(s.lift_off_time_s)
    count = int(s.lift_off_count.sum())
    times = f"{count} time{'' if count == 1 else 's'}, {1e3 * float(s.lift_off_time_s.sum()):.0f} ms"
    table.add_row("wheels off the rail", times if count else "never", "",
                  f"{at}: {1e3 * most:.0f} ms" if count else "—")
    peak, at = where(s.rise_peak_m, s.rise_peak_at_s)
    table.add_row("wheel rise", f"{1e3 * peak:.2f} mm", f"{1e3 * FLANGE_HEIGHT_M:.0f} mm flange", at)
    from ttbsim.lateral.pipeline import vehicle_3d

    stopped = sc.train.bump_stops == "vehicle"
    first = vehicle_3d(sc.train.cars[0])  # the stops' clearances, the same in every built-in 3-D set
    st, sf = s.strokes_m, s.stop_forces_n
    for kind, stop, lateral in (("secondary", first.secondary_stop, first.secondary_lateral_stop),
                                ("primary", first.primary_stop, None)):
        lateral_force = (f" / {max(sf[kind + '_lateral_right'], sf[kind + '_lateral_left']) / 1e3:.1f}"
                         if lateral is not None else "")
        table.add_row(f"{kind} stroke (c / e / lat)",
                      f"{1e3 * st[kind + '_compression']:.1f} / {1e3 * st[kind + '_extension']:.1f} / "
                      f"{1e3 * st[kind + '_lateral']:.1f} mm",
                      f"stops {1e3 * stop.compression_clearance_m:g} / {1e3 * stop.extension_clearance_m:g} / "
                      + (_either_side(lateral) if lateral is not None else "— mm"),
                      (f"stop force {sf[kind + '_compression'] / 1e3:.1f} / {sf[kind + '_extension'] / 1e3:.1f}"
                       f"{lateral_force} kN" if stopped else "no stops in this run"))
    console.print(table)
    stops = ("the vertical strokes meet the cars' bump stops (per air spring and axle box), the car bodies' lateral "
             "travel a stop at each bogie, the axle boxes' none (the vertical clearances and every law background "
             "knowledge, to be checked; the lateral clearance another vehicle's)" if stopped else
             "train.bump_stops = \"none\": linear suspensions past the stops' clearances")
    spin = ("the creep forces take the spin creepage (Kalker's f23; no spin moment)"
            if sc.contact.spin_creep else "contact.spin_creep = false: no spin creepage")
    console.print(f"Nadal's limit at the flange angle {np.degrees(s.flange_angle_rad):.1f} deg and mu = "
                  f"{s.friction_coefficient:g}; {stops}; {spin}; the rules and limits are background knowledge, "
                  "to be checked (docs/explanation/lateral.md): a peak above a limit is a criterion exceeded, not a "
                  "derailment shown.", highlight=False)
    for text in result.warnings:
        console.print(f"note: {text}", highlight=False)
    console.print(f"wrote {out}" + ("" if result.status == "done" else " (status failed: the indicators after "
                                     "the table's edge mean nothing)"), highlight=False)
