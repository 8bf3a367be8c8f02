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
    at: Optional[str] = typer.Option(None, "--at", help="Vertical PGAs in g at which to give the fragility's "
                                                        "probability, a comma list (default: each tested amplitude)."),
    at_ag: Optional[str] = typer.Option(None, "--at-ag", help="Horizontal design ground accelerations a_g in g "
                                        "(EN 1998-1), a comma list: converted to vertical PGAs by --spectrum-type "
                                        "and added to --at; the conversion is stated."),
    spectrum_type: int = typer.Option(1, "--spectrum-type", help="EN 1998-1 spectrum type of --at-ag: 1 "
                                      "(a_vg = 0.90 a_g) or 2 (0.45 a_g)."),
    im: Optional[str] = typer.Option(None, "--im", help="Intensity measure of the IDA's second view: pga, pgv, "
                                     "sa_carbody, sa_girder, si, arias, cav (default: the most efficient per limit)."),
) -> None:
    """Write report.md, report.html, thresholds.csv, fragility.csv, ida.csv, crossings.csv, peaks.csv and
    PNG figures."""
    from ttbsim.indicators.limits import load_limits, on_raw, with_raw_unloading
    from ttbsim.report.build import build_report

    out = output or sweep.with_name(sweep.stem + "-report")
    chosen = load_limits(limits, lrr_limit)
    at_g = _pgas(at, "--at") if at is not None else None
    at_ag_g = _pgas(at_ag, "--at-ag") if at_ag is not None else None
    # the unloading limits on the evaluated and on the raw peaks side by side, unless --raw moves all onto the raw
    files = build_report(sweep, out_dir=out, limits=on_raw(chosen) if raw else with_raw_unloading(chosen),
                         history_jobs=history_job, at_g=at_g, im=im, at_ag_g=at_ag_g, spectrum_type=spectrum_type)
    for f in files:
        console.print(f"wrote {f}", highlight=False)


def _pgas(text: str, option: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise TtbsimError(f"{option} '{text}' is not a comma list of PGAs in g, e.g. {option} 0.2,0.4") from None
