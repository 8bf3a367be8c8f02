"""``ttbsim sweep``: records × amplitudes, resumable, on two cores or a dask cluster."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer
from rich import box
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from ttbsim.cli.common import console, handle_errors
from ttbsim.convergence import parse_time_steps, proof_rows
from ttbsim.errors import TtbsimError
from ttbsim.indicators.evaluation import evaluations
from ttbsim.indicators.limits import LIMITS, limits_on
from ttbsim.io.atomic import check_output
from ttbsim.sweep.runner import (
    DEFAULT_BATCH_SIZE,
    check_backend,
    estimated_bytes,
    plan_inputs,
    plan_sweep,
    resolve_time_step,
    run_sweep,
)
from ttbsim.sweep.runner import Progress as SweepProgress
from ttbsim.sweep.store import SweepStore


@handle_errors
def sweep_command(
    sweep: Path = typer.Argument(..., help="Sweep file (TOML with a 'scenario' key) or a scenario file."),
    records: Optional[list[Path]] = typer.Option(None, "--records", help="Record files or folders (repeatable)."),
    amplitudes: Optional[str] = typer.Option(None, "--amplitudes", help="START:STOP:STEP or a comma list, in g."),
    jobs: int = typer.Option(2, "-j", "--jobs", min=1, help="Worker processes (loky)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="HDF5 file (default: SWEEP.h5)."),
    backend: str = typer.Option("loky", "--backend", help="loky (this machine) or dask (a cluster)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="dask scheduler, e.g. tcp://HOST:8786."),
    histories: Optional[str] = typer.Option(None, "--histories", help="full | decimated | none"),
    batch_size: int = typer.Option(DEFAULT_BATCH_SIZE, "--batch-size", min=1,
                                   help="Jobs integrated together at most (8: one vector lane group)."),
    skip_missing: bool = typer.Option(False, "--skip-missing", help="Run the records that are on disk."),
    set_: list[str] = typer.Option([], "--set", help="Override a field of the base scenario: PATH=VALUE."),
    time_step: Optional[str] = typer.Option(None, "--time-step",
                                            help="Every job's time step in s, or 'auto': proven first by "
                                                 "ttbsim converge on the highest amplitude of each record."),
    time_steps: Optional[str] = typer.Option(None, "--time-steps",
                                             help="The candidates of --time-step auto, finest first "
                                                  "(default 1e-4,2e-4,4e-4,5e-4,1e-3)."),
    tolerance: Optional[float] = typer.Option(None, "--tolerance",
                                              help="The tolerance of --time-step auto (default 0.005)."),
) -> None:
    """Run every record × amplitude on the base scenario; re-running resumes where it stopped."""
    if histories not in (None, "full", "decimated", "none"):
        raise TtbsimError(f"--histories '{histories}' is not one of full, decimated, none")
    check_backend(backend)
    if (time_steps is not None or tolerance is not None) and time_step != "auto":
        raise TtbsimError("--time-steps and --tolerance choose the proof of --time-step auto; add --time-step auto "
                          "or leave them out")
    plan = plan_sweep(sweep, [str(r) for r in records] if records else None, amplitudes, histories, set_,
                      skip_missing, time_step, parse_time_steps(time_steps) if time_steps else None, tolerance)
    out = output or Path(f"{sweep.stem}.h5")
    check_output(out, inputs=plan_inputs(plan))
    for ref in plan.missing:
        console.print(f"[yellow]skipped[/] {ref.label}: not at '{ref.path}'", highlight=False)
    n_records = len({j.record.label for j in plan.jobs}) - 1  # the baseline has none
    console.print(f"{len(plan.jobs)} jobs ({n_records} records × {(len(plan.jobs) - 1) // max(n_records, 1)} "
                  "amplitudes, and the baseline without earthquake) "
                  f"on {plan.base.bridge.model} {plan.base.bridge.n_spans} spans, "
                  f"{plan.base.simulation.duration_s:g} s; "
                  f"histories {plan.histories}, ≈ {estimated_bytes(plan) / 2**20:.0f} MiB before compression; "
                  f"writing {out}", highlight=False)
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[state]}"), TimeElapsedColumn(), TimeRemainingColumn())
    with SweepStore(out) as store:
        if plan.time_step is not None:
            with console.status("proving the time step") as status:
                plan = resolve_time_step(plan, store, jobs, lambda text: status.update(text))
            console.print(proof_table(plan.time_step_proof))
            console.print(f"time step: [bold]{plan.base.simulation.time_step_s:g} s[/] for every job (the largest "
                          f"candidate whose indicators all stay within {100 * plan.time_step.tolerance:g} % of "
                          f"{plan.time_step.candidates_s[0]:g} s on the proof's jobs, lift-off events the same)",
                          highlight=False)
        rows = _run(plan, store, jobs, backend, scheduler, batch_size, columns)
    _summary(plan, rows, out, store)


def proof_table(proof: dict) -> Table:
    """The time-step proof of a sweep, one row per candidate: its worst change and where."""
    table = Table(title=f"time-step proof on {', '.join(proof['labels']) or 'the base scenario'}", box=box.SIMPLE_HEAD)
    for col in ("time step s", "worst change", "indicator", "agrees", "wall s"):
        table.add_column(col, justify="left" if col == "indicator" else "right")
    for dt, worst, key, agrees, wall in proof_rows(proof):
        table.add_row(dt, worst, key, agrees if agrees == "yes" else f"[red]{agrees}[/]", wall)
    return table


def _run(plan, store, jobs, backend, scheduler, batch_size, columns):
    with Progress(*columns, console=console) as bar:
        task = bar.add_task("jobs", total=len(plan.jobs), state="")

        def show(p: SweepProgress) -> None:
            running = min(jobs * batch_size, p.total - p.done - p.failed)  # a worker runs a batch
            bar.update(task, completed=p.done + p.failed,
                       state=f"running {running}, failed {p.failed}, resumed {p.skipped}")

        return run_sweep(plan, store, n_jobs=jobs, backend=backend, scheduler=scheduler, batch_size=batch_size,
                         on_progress=show)


def _summary(plan, rows, out, store) -> None:
    failed = [r for r in rows if r.status != "done"]
    done = [r for r in rows if r.status == "done"]
    lrr = "; ".join(f"{lim.shown()} {lim.short}" for lim in limits_on("load_reduction_ratio_max_evaluated", LIMITS))
    force_rule = evaluations(plan.base)["force"].text().split(", zero phase")[0]
    table = Table(title=f"sweep summary (max over the train, evaluated: force and LRR {force_rule}; "
                        f"LRR limit {lrr})", box=box.SIMPLE_HEAD)
    for col in ("record", "amplitude g", "car-body m/s^2", "force max kN", "LRR max", "wall s"):
        table.add_column(col, justify="left" if col == "record" else "right")
    for r in done:
        pk = r.peaks
        table.add_row(r.record, f"{r.amplitude_g:g}", f"{pk['carbody_acceleration_max_evaluated_m_s2']:.2f}",
                      f"{pk['wheel_rail_force_max_evaluated_n'] / 1e3:.1f}",
                      f"{pk['load_reduction_ratio_max_evaluated']:.3f}",
                      "" if math.isnan(r.wall_time_s) else f"{r.wall_time_s:.1f}")
    console.print(table)
    console.print(f"wrote {out} and {store.csv_path}", highlight=False)
    if failed:
        bad = Table(title=f"{len(failed)} job(s) did not finish", box=box.SIMPLE_HEAD)
        for col in ("job", "status", "message"):
            bad.add_column(col)
        for r in failed:
            bad.add_row(Text(r.key), Text(r.status), Text(r.message))
        console.print(bad)
        raise typer.Exit(code=1)
