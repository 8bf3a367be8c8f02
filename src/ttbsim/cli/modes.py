"""``ttbsim modes SCENARIO``: natural frequencies of the track–bridge (the paper's Table 3)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich import box
from rich.table import Table

from ttbsim import load_scenario, scenario_modes
from ttbsim.cli.common import console, handle_errors


@handle_errors
def modes_command(
    scenario: Optional[Path] = typer.Argument(None, help="Scenario TOML file (default: the built-in quickstart)."),
    n: int = typer.Option(10, "-n", min=1, help="How many modes, lowest first."),
    compare_spans: Optional[int] = typer.Option(
        None, "--compare-spans", min=1, help="Also a conventional bridge of this many spans, side by side."),
    set_: list[str] = typer.Option([], "--set", help="Override a field: PATH=VALUE (TOML value), repeatable."),
) -> None:
    """Print the lowest natural frequencies of the scenario's track–bridge model."""
    sc = load_scenario(scenario, overrides=set_)
    models = [(f"{sc.bridge.model} {sc.bridge.n_spans}", sc)]
    if compare_spans is not None:
        other = sc.model_copy(update={"bridge": sc.bridge.model_copy(
            update={"model": "conventional", "n_spans": compare_spans})})
        models.append((f"conventional {compare_spans}", other))
    results = [(name, scenario_modes(s, n=n)) for name, s in models]
    table = Table(title="natural frequencies of the track–bridge (no train)", box=box.SIMPLE_HEAD)
    table.add_column("mode", justify="right")
    for name, _ in results:
        table.add_column(f"{name} Hz", justify="right")
        table.add_column("layer · span", justify="left")
    if len(results) == 2:
        table.add_column("difference", justify="right")
    for i in range(n):
        row = [str(i + 1)]
        for _, m in results:
            row += [f"{m.frequencies_hz[i]:.4f}", f"{m.layer[i]} · {m.dominant_span[i] + 1}"]
        if len(results) == 2:
            a, b = results[0][1].frequencies_hz[i], results[1][1].frequencies_hz[i]
            # a bridge of N spans has N modes per girder-bending family: compare within the first
            family = min(s.bridge.n_spans for _, s in models)
            row.append(f"{(a - b) / b * 100:+.3f} %" if i < family else "—")
        table.add_row(*row)
    console.print(table)
    if len(results) == 2:
        console.print("A bridge of N spans has N girder modes per bending family; modes are compared within "
                      "the first family.", highlight=False)
