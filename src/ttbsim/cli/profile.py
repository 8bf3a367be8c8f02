"""``ttbsim profile SCENARIO``: the exact irregularity profile a run uses, its RMS, its PSD."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich import box
from rich.table import Table

from ttbsim.cli.common import console, handle_errors
from ttbsim.excitation.irregularity import profile_statistics, welch_psd
from ttbsim.excitation.spectra import D1_BAND_M, SPECTRA
from ttbsim.io.atomic import atomic_path, check_output
from ttbsim.pipeline import prepare
from ttbsim.scenario.load import load_scenario, scenario_files


def _mm(value: float | None) -> str:
    return "" if value is None else f"{value * 1e3:.3f}"


@handle_errors
def profile_command(
    scenario: Optional[Path] = typer.Argument(None, help="Scenario TOML file (default: the built-in quickstart)."),
    output: Optional[Path] = typer.Option(None, "-o", "--output",
                                          help="CSV to write: distance_m, irregularity_m "
                                               "(default: SCENARIO-profile.csv)."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="PNG of the sample and its PSD over the formula."),
    set_: list[str] = typer.Option([], "--set", help="Override a field: PATH=VALUE (TOML value), repeatable."),
) -> None:
    """Write the irregularity profile the run of SCENARIO uses, and print its RMS against its spectrum's."""
    sc = load_scenario(scenario, overrides=set_)
    out = output or Path(f"{scenario.stem if scenario else 'quickstart'}-profile.csv")
    inputs = scenario_files(sc, scenario)
    check_output(out, (".csv",), inputs, outputs=[plot] if plot else [])
    if plot is not None:
        check_output(plot, (".png",), inputs, flag="--plot")
    p = prepare(sc)
    profile, irr = p.profile, sc.irregularity
    x = profile.x0_m + profile.dx_m * np.arange(len(profile.values_m))
    with atomic_path(out) as tmp:
        np.savetxt(tmp, np.column_stack([x, profile.values_m]), fmt="%.6f,%.9e", header="distance_m,irregularity_m",
                   comments="")
    stats = profile_statistics(profile, irr)
    console.print(f"irregularity: {profile.description}", highlight=False)
    console.print(f"x = {x[0]:.2f} to {x[-1]:.2f} m (0: the bridge start) every {profile.dx_m * 1e3:g} mm",
                  highlight=False)
    table = Table(box=box.SIMPLE_HEAD)
    for col in ("RMS over", "sample mm", "spectrum mm"):
        table.add_column(col, justify="left" if col == "RMS over" else "right")
    band = "" if stats.band_m is None else f"{stats.band_m[0]:g}–{stats.band_m[1]:g} m"
    table.add_row(f"the band {band}".strip(), _mm(stats.rms_m), _mm(stats.rms_spectrum_m))
    table.add_row(f"EN 13848-1 D1, {D1_BAND_M[0]:g}–{D1_BAND_M[1]:g} m", _mm(stats.d1_rms_m),
                  _mm(stats.d1_rms_spectrum_m))
    console.print(table)
    if stats.rms_spectrum_m is not None and x[-1] - x[0] < 20 * stats.band_m[1]:
        console.print(f"(the run covers {x[-1] - x[0]:.0f} m, less than 20 of the longest wavelengths: the sample's "
                      "RMS scatters about the spectrum's)", highlight=False)
    console.print(f"wrote {out}", highlight=False)
    if plot is not None:
        from ttbsim.report.figures import profile_figure

        omega, psd = welch_psd(profile)
        spectrum = SPECTRA.get(irr.spectrum)
        formula = None if spectrum is None else spectrum.psd(omega)
        if spectrum is not None:  # the formula inside the band only: the sample has nothing outside
            lo, hi = 2 * np.pi / irr.max_wavelength_m, 2 * np.pi / irr.min_wavelength_m
            formula = np.where((omega >= lo) & (omega <= hi), formula, np.nan)
        profile_figure(plot, x, profile.values_m, omega, psd, formula, f"irregularity: {profile.description}",
                       stats.band_m)
        console.print(f"wrote {plot}", highlight=False)
