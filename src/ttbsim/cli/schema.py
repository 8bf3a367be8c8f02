"""``ttbsim schema``: the keys of scenario files, as a table or as the JSON schema."""

from __future__ import annotations

import json

import typer

from ttbsim.cli import render
from ttbsim.scenario.fields import scenario_fields
from ttbsim.scenario.schema import Scenario


def schema_command(
    as_json: bool = typer.Option(False, "--json", help="Print the JSON schema instead of the table."),
) -> None:
    """Print every key of scenario files with its type, default, unit and meaning (--json: the JSON schema)."""
    if as_json:
        typer.echo(json.dumps(Scenario.model_json_schema(), indent=2))
        return
    render.field_table(scenario_fields())
