"""``ttbsim calibrate-spans SCENARIO``: the smallest closed loop that reproduces a long bridge."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich import box
from rich.table import Table

from ttbsim.calibrate import calibrate_spans
from ttbsim.cli.common import console, handle_errors
from ttbsim.errors import TtbsimError
from ttbsim.io.calibration import write_calibration


def _spans(text: str) -> list[int]:
    try:
        values = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise TtbsimError(f"--spans '{text}' is not a comma list of span counts, e.g. 5,7,9,11") from None
    if not values or values[0] < 1:
        raise TtbsimError(f"--spans '{text}' needs positive span counts, e.g. 5,7,9,11")
    return values


@handle_errors
def calibrate_command(
    scenario: Path = typer.Argument(..., help="Scenario TOML file (its bridge settings are replaced)."),
    spans: str = typer.Option("5,7,9,11", "--spans", help="Closed-loop span counts to try."),
    reference_spans: str = typer.Option("auto", "--reference-spans",
                                        help="Spans of the conventional reference, or 'auto'."),
    tolerance: float = typer.Option(0.01, "--tolerance", help="Allowed relative error of the peaks (0-1)."),
    jobs: int = typer.Option(2, "-j", "--jobs", min=1, help="Worker processes."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="HDF5 file (default: SCENARIO-spans.h5)."),
    set_: list[str] = typer.Option([], "--set", help="Override a field: PATH=VALUE (TOML value), repeatable."),
) -> None:
    """Run closed loops of each span count and a long conventional bridge; recommend the smallest loop."""
    from ttbsim.scenario.load import load_scenario

    if not 0.0 < tolerance < 1.0:
        raise TtbsimError(f"--tolerance {tolerance:g} must lie between 0 and 1 (e.g. 0.01 for 1 %)")
    base = load_scenario(scenario, overrides=set_)
    with console.status("integrating"):
        cal = calibrate_spans(base, spans=_spans(spans), reference_spans=reference_spans, tolerance=tolerance,
                              jobs=jobs, on_status=lambda text: console.print(text, highlight=False))
    reference, comparisons, bound, best = cal.reference, cal.comparisons, cal.bound, cal.best
    n_ref = cal.reference_spans
    table = Table(title=f"closed loops vs a {n_ref}-span conventional bridge ({reference.dofs} DOFs, "
                        f"{reference.wall_time_s:.0f} s); damping ratio {base.damping.ratio:g}", box=box.SIMPLE_HEAD)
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
    out = output or Path(f"{scenario.stem}-spans.h5")
    write_calibration(out, reference.time_s, comparisons, n_ref, reference.dofs, reference.wall_time_s, bound,
                      tolerance, best.n_spans if best else None, base.model_dump_json())
    console.print(f"wrote {out}", highlight=False)
    if best is None:
        raise typer.Exit(code=1)
