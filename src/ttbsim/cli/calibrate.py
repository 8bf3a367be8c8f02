"""``ttbsim calibrate-spans SCENARIO``: the smallest closed loop that reproduces a long bridge."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ttbsim.calibrate import calibrate_spans, calibrate_spec
from ttbsim.cli import render
from ttbsim.cli.common import console, handle_errors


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
    from ttbsim.io.atomic import check_output
    from ttbsim.scenario.load import load_scenario, scenario_files

    spec = calibrate_spec(spans=spans, reference_spans=reference_spans, tolerance=tolerance, jobs=jobs)
    base = load_scenario(scenario, overrides=set_)
    out = check_output(output or Path(f"{scenario.stem}-spans.h5"), inputs=scenario_files(base, scenario))
    with console.status("integrating"):
        cal = calibrate_spans(base, **spec.options(), on_status=lambda text: console.print(text, highlight=False))
    render.calibration_report(cal, base, spans, spec.tolerance)
    cal.write(out)
    console.print(f"wrote {out}", highlight=False)
    if cal.best is None:
        raise typer.Exit(code=1)
