"""``ttbsim stability [FILE]``: a bogie's linear critical speed (ttbsim.lateral.bogie)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich import box
from rich.table import Table

from ttbsim.cli.common import console, handle_errors
from ttbsim.lateral.bogie import critical_speed, klingel_wavelength_m
from ttbsim.lateral.spec import load_stability_file


@handle_errors
def stability_command(
    file: Optional[Path] = typer.Argument(None, help="Stability TOML file with a [bogie] table (default: the "
                                                      "test bogie, configs/test-bogie.toml)."),
) -> None:
    """Print a bogie's linear critical speed: the lowest speed at which a mode of the linearised
    bogie on conical wheels with linear creep becomes unstable."""
    spec = load_stability_file(None if file is None else str(file))
    b = spec.bogie
    lo, hi = spec.lowest_speed_kmh / 3.6, spec.highest_speed_kmh / 3.6
    result = critical_speed(b, lo, hi, n=max(50, int(spec.highest_speed_kmh - spec.lowest_speed_kmh) // 2))
    console.print(f"{spec.title or 'bogie'}: two wheelsets on conical wheels (conicity {b.conicity:g}, rolling radius "
                  f"{b.rolling_radius_m:g} m), Kalker's linear creep (f11 {b.creep_longitudinal_n:g} N, f22 "
                  f"{b.creep_lateral_n:g} N a wheel), no spin creep, no gravitational stiffness, the car body "
                  "held fixed, straight rigid track", highlight=False)
    table = Table(title="the least damped mode against speed", box=box.SIMPLE_HEAD)
    for col in ("speed km/h", "largest real part 1/s"):
        table.add_column(col, justify="right")
    picks = np.unique(np.linspace(0, len(result.speeds_m_s) - 1, 8).round().astype(int))
    for i in picks:
        table.add_row(f"{3.6 * result.speeds_m_s[i]:.0f}", f"{result.largest_real_part_1_s[i]:+.3f}")
    console.print(table)
    if result.critical_speed_m_s is None:
        console.print(f"no mode becomes unstable between {spec.lowest_speed_kmh:g} and {spec.highest_speed_kmh:g} "
                      "km/h", highlight=False)
        return
    console.print(f"linear critical speed: [bold]{result.critical_speed_kmh:.1f} km/h[/] "
                  f"({result.critical_speed_m_s:.2f} m/s); the hunting mode there: {result.frequency_hz:.2f} Hz, "
                  f"wavelength {result.wavelength_m:.2f} m (a free wheelset on these treads: "
                  f"{klingel_wavelength_m(b):.2f} m, Klingel)", highlight=False)
