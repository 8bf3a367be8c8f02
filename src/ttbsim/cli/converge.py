"""``ttbsim converge SCENARIO``: the scenario at several time steps, every indicator's change from the
finest, and the largest time step that changes none beyond the tolerance (ttbsim.convergence)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ttbsim.cli import render
from ttbsim.cli.common import console, handle_errors, naming
from ttbsim.convergence import converge, converge_spec
from ttbsim.convergence.rules import DEFAULT_TOLERANCE
from ttbsim.errors import TtbsimError
from ttbsim.io.atomic import check_output
from ttbsim.scenario.load import load_scenario, scenario_files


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
    refine: bool = typer.Option(False, "--refine",
                                help="Run the candidates coarser than the finest refined at the finest where the "
                                     "contact needs it (simulation.fine_time_step_s)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output",
                                          help="HDF5 file to write (default: SCENARIO-converge.h5)."),
    set_: list[str] = typer.Option([], "--set", help="Override a field: PATH=VALUE (TOML value), repeatable."),
) -> None:
    """Run the scenario at each candidate time step and recommend the largest that changes no indicator."""
    spec = converge_spec(time_steps_s=time_steps, tolerance=tolerance, duration_s=duration, jobs=jobs,
                         refine=refine)
    sc = load_scenario(scenario, overrides=set_)
    out = output or Path(f"{scenario.stem if scenario else 'quickstart'}-converge.h5")
    check_output(out, inputs=scenario_files(sc, scenario))
    with console.status("integrating"), naming(scenario):
        conv = converge(sc, **spec.options(), on_plan=render.converge_plan)
    render.converge_runs(conv)
    conv.write(out)
    if conv.recommended_s is None:
        raise TtbsimError("no indicator was computed at the finest time step")
    render.converge_verdict(conv, out)
