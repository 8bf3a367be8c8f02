"""The reference pages that are generated from the code, so that they cannot drift from it.

At ``builder-inited`` this writes, into ``docs/reference/generated/`` (not kept in git):

- ``cli.md``: every command of ``ttbsim``, its usage, its help and its parameters, read from the
  typer application's click commands;
- ``schema.md``: every field of a scenario file, by its dotted path, with type, default, unit and
  description, read from the pydantic models (``ttbsim.scenario.schema``);
- ``channels.md``: the HDF5 histories and peak indicators, read from ``ttbsim.channels``;
- ``limits.md``: the limits registry, read from ``ttbsim.indicators.limits``;
- ``benchmark-runs.md``: the runs of ``scripts/bench.py --save docs/benchmarks``, one table per file
  of ``docs/benchmarks/``, newest first, each under its CPU, vector extension, date and commit.

Each ``*_markdown()`` function returns the page's text, so that a test can read the same page
without building the site (``tests/unit/test_docs.py``).
"""

from __future__ import annotations

from pathlib import Path

GENERATED = Path(__file__).resolve().parent.parent / "reference" / "generated"


def _cell(text: object) -> str:
    """One Markdown table cell: pipes escaped, newlines folded."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _code(text: object) -> str:
    return f"`{text}`" if str(text) else ""


# --- the command line ---------------------------------------------------------------------------

def cli_markdown() -> str:
    import typer
    from typer._click.core import Context  # typer carries its own click

    from ttbsim.cli.main import app

    group = typer.main.get_command(app)
    ctx = Context(group, info_name="ttbsim")
    lines = ["# Command line", "",
             "Generated from the `ttbsim` application itself (`ttbsim COMMAND --help` prints the same).", ""]
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        sub = Context(command, info_name=name, parent=ctx)
        usage = command.get_usage(sub).removeprefix("Usage: ")
        lines += [f"## `ttbsim {name}`", "", "```text", usage, "```", "",
                  " ".join((command.help or "").split()), ""]
        rows = [command_row for param in command.params
                if (command_row := param.get_help_record(sub)) is not None and param.name != "help"]
        if rows:
            lines += ["| parameter | meaning |", "|---|---|",
                      *(f"| `{_cell(what)}` | {_cell(meaning)} |" for what, meaning in rows), ""]
    return "\n".join(lines)


# --- the scenario schema ------------------------------------------------------------------------

def schema_rows() -> list[tuple[str, str, str, str, str]]:
    """(dotted path, type, default, unit, description) of every field of a scenario file
    (``ttbsim.scenario.fields``, which ``ttbsim schema --table`` prints too)."""
    from ttbsim.scenario.fields import scenario_fields

    return [(r.path, r.kind, r.default, r.unit, r.description) for r in scenario_fields()]


def schema_markdown() -> str:
    lines = ["# Scenario schema", "",
             "Every key of a scenario file, generated from the pydantic models of `ttbsim.scenario.schema` "
             "(`ttbsim schema` prints the same table, `ttbsim schema --json` the JSON schema, `ttbsim check "
             "FILE --explain` a file resolved, key by key). Units are SI, or the unit a field's name carries "
             "(`speed_kmh`, `amplitude_g`); "
             "`-` marks a number without unit. A table's rows follow it; a vehicle's fields are those of "
             "`vehicles.NAME`, its bump stops those of `vehicles.NAME.secondary_stop` and `primary_stop`.", "",
             "| key | type | default | unit | meaning |", "|---|---|---|---|---|"]
    for path, kind, default, unit, description in schema_rows():
        lines.append(f"| `{path}` | {_cell(kind)} | {_cell(default)} | {_cell(unit)} | {_cell(description)} |")
    return "\n".join(lines) + "\n"


# --- the output channels and peaks --------------------------------------------------------------

def channels_markdown() -> str:
    from ttbsim.channels import CHANNEL, CHANNELS, PEAKS, TIME, peak_units

    lines = ["# Output channels and peak indicators", "",
             "Generated from `ttbsim.channels`, the one list the engines, the recorder, the HDF5 writer, "
             "the run table, the sweep summary and the report derive from.", "",
             "## Histories", "", "| HDF5 dataset | columns per | units | positive | meaning |",
             "|---|---|---|---|---|", f"| `{TIME[0]}` | | {TIME[1]} | | {TIME[2]} |"]
    for c in CHANNELS:
        if c.stored:
            lines.append(f"| `{c.name}` | {c.per or ''} | {_cell(c.units)} | {c.positive or ''} | "
                         f"{_cell(c.description)} |")
    lines += ["", "## Peaks", "",
              "`peaks/<name>` in a run's file, one value per column of its channel; the sweep summary "
              "holds the worst over the train or bridge (and the first car's or wheelset's).", "",
              "| name | of | reduction | filtered | units | summary columns |", "|---|---|---|---|---|---|"]
    for p in PEAKS:
        summary = ", ".join(_code(s) for s in (p.summary, p.summary_first) if s)
        lines.append(f"| `{p.name}` | `{CHANNEL[p.channel].name}` | {p.reduction} | "
                     f"{'evaluated' if p.evaluated else 'raw'} | {_cell(peak_units(p))} | {summary} |")
    return "\n".join(lines) + "\n"


def limits_markdown() -> str:
    from ttbsim.indicators.limits import LIMITS, SITUATIONS

    lines = ["# Limits", "",
             "Generated from the registry `ttbsim.indicators.limits.LIMITS`, which the run table, the sweep "
             "table and the report check. A limit is judged only in its design situation "
             "([Reports](../../how-to/reports.md)); `ttbsim report --limits FILE.toml` replaces the registry.", "",
             "| situation | indicator | limit | source |", "|---|---|---|---|"]
    for limit in LIMITS:
        lines.append(f"| {SITUATIONS[limit.situation]} | `{limit.key}` ({_cell(limit.label)}) | "
                     f"{_cell(limit.shown())} | {_cell(limit.source)} |")
    return "\n".join(lines) + "\n"


BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def _figure(value: object) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return ", ".join(_figure(v) for v in value)
    return str(value)


def benchmarks_markdown(folder: Path = BENCHMARKS) -> str:
    """One section per run file (JSON lines: the header with the machine, then one line per case)."""
    import json

    lines = ["# Benchmark runs", ""]
    files = sorted(folder.glob("*.jsonl"), reverse=True)
    if not files:
        return "\n".join(lines + ["No run is recorded yet: `python scripts/bench.py --save docs/benchmarks`.", ""])
    for path in files:
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        head, cases = rows[0], rows[1:]
        lines += [f"## {head['date']}: {head['cpu']}, {head['vector_extension']}, commit {head['commit']}", "",
                  f"`python scripts/bench.py {head.get('command', '')}`".replace(" `", "`"), "",
                  f"{head['cpus']} CPUs, {head['machine']}, Python {head['python']}, numba {head['numba']}; "
                  f"file `docs/benchmarks/{path.name}`.", "", "| case | figures |", "|---|---|"]
        for case in cases:
            figures = "; ".join(f"{k} {_figure(v)}" for k, v in case.items() if k != "case")
            lines.append(f"| {_cell(case['case'])} | {_cell(figures)} |")
        lines.append("")
    return "\n".join(lines)


PAGES = {"cli.md": cli_markdown, "schema.md": schema_markdown, "channels.md": channels_markdown,
         "limits.md": limits_markdown, "benchmark-runs.md": benchmarks_markdown}


def write_pages(app=None) -> None:  # noqa: ARG001 (Sphinx passes the application)
    GENERATED.mkdir(parents=True, exist_ok=True)
    for name, make in PAGES.items():
        path = GENERATED / name
        text = make()
        if not path.is_file() or path.read_text() != text:  # unchanged pages keep their time: no rebuild
            path.write_text(text)


def setup(app):
    app.connect("builder-inited", write_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
