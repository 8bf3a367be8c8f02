"""``ttbsim run [SCENARIO]``: one simulation, written to HDF5, with a table of peak indicators."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich import box
from rich.table import Table

from ttbsim.cli.common import console, handle_errors
from ttbsim.io.hdf5 import write_result
from ttbsim.run import Result, run
from ttbsim.scenario.load import load_scenario

#: Display of each peak: label, what it is indexed by, scale to display units, unit, limit (display units) with its source.
DISPLAY = {
    "carbody_acceleration_max_abs": ("car-body acc. max |a|", "car", 1.0, "m/s^2", 1.3, "TB 10621"),
    "wheel_rail_force_max": ("wheel–rail force max", "wheelset", 1e-3, "kN", None, ""),
    "wheel_rail_force_min": ("wheel–rail force min", "wheelset", 1e-3, "kN", None, ""),
    "load_reduction_ratio_max": ("load reduction ratio max", "wheelset", 1.0, "-", 0.6, "GB 5599"),
    "sperling_index": ("Sperling index (vertical)", "car", 1.0, "-", 2.5, "GB 5599 excellent"),
    "midspan_displacement_max_abs": ("midspan disp. max |w|", "span", 1e3, "mm", None, ""),
    "midspan_acceleration_max_abs": ("midspan acc. max |a|", "span", 1.0, "m/s^2", 5.0, "EN 1990 A2"),
}


def peaks_table(result: Result) -> Table:
    s = result.solver
    table = Table(title=f"peaks over {s['window_start_s']:.2f} s <= t <= {s['window_end_s']:.2f} s",
                  box=box.SIMPLE_HEAD)
    for col in ("indicator", "value", "unit", "where", "limit"):
        table.add_column(col, justify="right" if col in ("value", "limit") else "left")
    for name, (label, kind, scale, unit, limit, source) in DISPLAY.items():
        if name not in result.peaks:
            continue
        values = np.asarray(result.peaks[name])
        i = int(np.argmin(values) if name.endswith("_min") else np.argmax(values))
        value = values[i] * scale
        flag = "" if limit is None or value <= limit else " [red]exceeded[/]"
        table.add_row(label, f"{value:.3f}", unit, f"{kind} {i + 1}",
                      "" if limit is None else f"{limit:g} {source}{flag}")
    return table


@handle_errors
def run_command(
    scenario: Optional[Path] = typer.Argument(None, help="Scenario TOML file (default: the built-in quickstart)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="HDF5 file to write (default: SCENARIO.h5)."),
    set_: list[str] = typer.Option([], "--set", help="Override a field: PATH=VALUE (TOML value), repeatable."),
) -> None:
    """Simulate one scenario and write its histories and peaks to HDF5."""
    sc = load_scenario(scenario, set_)
    out = output or Path(f"{scenario.stem if scenario else 'quickstart'}.h5")
    columns = (TextColumn("[progress.description]{task.description}"), BarColumn(),
               TextColumn("{task.percentage:>3.0f}%"), TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("integrating", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        result = run(sc, progress=progress)
    write_result(out, result)
    s = result.solver
    console.print(f"{sc.bridge.model} bridge, {sc.bridge.n_spans} spans, {len(sc.train.cars)} cars at "
                  f"{sc.train.speed_kmh:g} km/h: {result.dofs} DOFs, {s['steps']} steps of {s['time_step_s']:g} s "
                  f"in {result.wall_time_s:.1f} s wall ({s['steps_per_s']:.0f} steps/s)", highlight=False)
    console.print(peaks_table(result))
    console.print(f"wrote {out}", highlight=False)
