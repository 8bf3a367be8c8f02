"""``ttbsim record FILE``: read a ground-motion file and describe it."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from ttbsim import read_record
from ttbsim.cli.common import console, handle_errors


@handle_errors
def record_command(
    file: Path = typer.Argument(..., help="PEER .AT2, CSMIP .V2, two-column (time, acc) or one-column text file."),
    fmt: str = typer.Option("auto", "--format", help="auto | at2 | v2 | two-column | one-column"),
    unit: str = typer.Option("g", "--unit", help="Unit of the text formats: g | m/s2"),
    time_step_s: Optional[float] = typer.Option(None, "--dt", help="Time step of a one-column file, s."),
) -> None:
    """Check a ground-motion file before a sweep: event, station, npts, dt, duration, PGA."""
    gm = read_record(file, fmt=fmt, unit=unit, time_step_s=time_step_s)
    table = Table(title=str(file.name), show_header=False)
    for key, value in [
        ("event", gm.event), ("station", gm.station), ("component", gm.component),
        ("npts", f"{gm.npts}"), ("dt", f"{gm.time_step_s:g} s"), ("duration", f"{gm.duration_s:.2f} s"),
        ("PGA", f"{gm.pga_g:.4f} g ({gm.pga_m_s2:.3f} m/s^2) at {gm.time_of_pga_s:.2f} s"),
    ]:
        table.add_row(key, value)
    console.print(table)
