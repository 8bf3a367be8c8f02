"""``ttbsim converge SCENARIO``: the scenario at several time steps, every indicator's change from the
finest, and the largest time step that changes none beyond the tolerance (ttbsim.convergence)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer
from rich import box
from rich.table import Table

from ttbsim.channels import PEAK, summary_peak_columns
from ttbsim.cli.common import console, handle_errors, naming
from ttbsim.cli.run import record_path
from ttbsim.convergence import DEFAULT_TOLERANCE, Convergence, converge, parse_time_steps
from ttbsim.errors import TtbsimError
from ttbsim.io.atomic import check_output
from ttbsim.io.convergence import write_convergence
from ttbsim.scenario.load import load_scenario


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
    for dt in steps:
        table.add_column(f"{dt:g} s", justify="right")
    for column, changes in conv.changes.items():
        peak, _ = summary_peak_columns()[column]
        cells = [f"{_value(column, r.values[column])}" + ("" if i == 0 else f"\n{_change(changes[i], ok)}")
                 for i, (r, ok) in enumerate(zip(conv.runs, conv.agrees[column]))]
        table.add_row(row_label(column), peak.display_unit, *cells)
    table.add_section()
    table.add_row("steps", "", *[str(r.steps) for r in conv.runs])
    table.add_row("wall time (no compile)", "s", *[f"{r.wall_time_s:.1f}" for r in conv.runs])
    table.add_row("status", "", *[r.status if r.status == "done" else f"[red]{r.status}[/]" for r in conv.runs])
    table.add_row("agrees", "", *["reference" if i == 0 else ("yes" if ok else "[red]no[/]")
                                 for i, ok in enumerate(conv.passes())])
    return table


@handle_errors
def converge_command(
    scenario: Optional[Path] = typer.Argument(None, help="Scenario TOML file (default: the built-in quickstart)."),
    time_steps: str = typer.Option("1e-4,2e-4,4e-4,5e-4,1e-3", "--time-steps",
                                   help="Candidate time steps in s, finest (the reference) first."),
    tolerance: float = typer.Option(DEFAULT_TOLERANCE, "--tolerance",
                                    help="Allowed relative change of every indicator from the finest step."),
    duration: Optional[float] = typer.Option(None, "--duration",
                                             help="Shorten every run to this many seconds (the proof then "
                                                  "covers only that window)."),
    jobs: int = typer.Option(2, "-j", "--jobs", min=1, help="Worker processes."),
    output: Optional[Path] = typer.Option(None, "-o", "--output",
                                          help="HDF5 file to write (default: SCENARIO-converge.h5)."),
    set_: list[str] = typer.Option([], "--set", help="Override a field: PATH=VALUE (TOML value), repeatable."),
) -> None:
    """Run the scenario at each candidate time step and recommend the largest that changes no indicator."""
    steps = parse_time_steps(time_steps)
    sc = load_scenario(scenario, set_)
    out = output or Path(f"{scenario.stem if scenario else 'quickstart'}-converge.h5")
    check_output(out, inputs=[p for p in (scenario, record_path(sc)) if p is not None])
    if duration is not None and duration < sc.simulation.duration_s:
        console.print(f"[yellow]warning:[/] --duration {duration:g} s shortens the runs from "
                      f"{sc.simulation.duration_s:g} s: the proof covers only the first {duration:g} s",
                      highlight=False)
    console.print(f"running {len(steps)} time steps ({', '.join(f'{d:g}' for d in steps)} s) of "
                  f"{duration or sc.simulation.duration_s:g} s on {min(jobs, len(steps))} worker"
                  f"{'s' if jobs > 1 else ''}", highlight=False)
    with console.status("integrating"):
        with naming(scenario):
            conv = converge(sc, steps, tolerance, jobs, duration)
    console.print(convergence_table(conv))
    for r in conv.runs:
        if r.status != "done":
            console.print(f"{r.time_step_s:g} s stopped: {r.message}", highlight=False)
    write_convergence(out, conv)
    best = conv.recommended_s
    if best is None:
        write_convergence(out, conv)
        raise TtbsimError("no indicator was computed at the finest time step")
    worst = [conv.worst(i) for i in range(len(conv.runs))]
    if best == steps[0]:
        key, change = worst[1]
        console.print(f"[red]no candidate coarser than {steps[0]:g} s agrees[/] within {100 * tolerance:g} % "
                      f"({row_label(key)} moves {100 * change:.2f} % at {steps[1]:g} s); the finest step is the "
                      "only one proven — try candidates between the first two", highlight=False)
    else:
        i = steps.index(best)
        key, change = worst[i]
        console.print(f"recommended: [bold]simulation.time_step_s = {best:g}[/] — every indicator within "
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
