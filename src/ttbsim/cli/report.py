"""``ttbsim report SWEEP.h5``: the derailment-threshold report of a sweep."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ttbsim.cli.common import console, handle_errors
from ttbsim.errors import TtbsimError


@handle_errors
def report_command(
    sweep: Path = typer.Argument(..., help="The .h5 file that `ttbsim sweep` wrote."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Folder to write (default: SWEEP-report)."),
    lrr_limit: Optional[float] = typer.Option(None, "--lrr-limit", help="Wheel load reduction ratio limit (0.6)."),
    limits: Optional[Path] = typer.Option(
        None, "--limits", help="TOML file of \\[\\[limit]] tables (key, value in SI units, source) replacing the "
                               "built-in limits."),
    history_job: Optional[list[str]] = typer.Option(None, "--history-job",
                                                    help="Job whose time histories to plot (repeatable)."),
    raw: bool = typer.Option(False, "--raw", help="Apply every limit to the raw peaks (every step, "
                                                  "unfiltered) only; by default the unloading limits go on both."),
    at: Optional[str] = typer.Option(None, "--at", help="PGAs in g at which to give the fragility's probability, "
                                                        "a comma list (default: each tested amplitude)."),
) -> None:
    """Write report.md, report.html, thresholds.csv, fragility.csv, peaks.csv and PNG figures."""
    from ttbsim.indicators.limits import load_limits, on_raw, with_raw_unloading
    from ttbsim.report.build import build_report

    out = output or sweep.with_name(sweep.stem + "-report")
    chosen = load_limits(limits, lrr_limit)
    at_g = None
    if at is not None:
        try:
            at_g = [float(x) for x in at.split(",") if x.strip()]
        except ValueError:
            raise TtbsimError(f"--at '{at}' is not a comma list of PGAs in g, e.g. --at 0.2,0.4") from None
    # the unloading limits on the evaluated and on the raw peaks side by side, unless --raw moves all onto the raw
    files = build_report(sweep, out, on_raw(chosen) if raw else with_raw_unloading(chosen), history_job, at_g)
    for f in files:
        console.print(f"wrote {f}", highlight=False)
