"""``ttbsim report`` on the smallest sweeps a user can make (the reliability issue): one record, one
amplitude, one seed; every job failed; no job exceeding; every job exceeding. Each writes a whole
report without a traceback, and no number it prints stands for what the data cannot give: no θ or β
from one amplitude, no NaN or infinity, and the thresholds and fragility say why where there is none."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from tests.integration.conftest import write_case
from ttbsim.cli.main import app

runner = CliRunner()
FILES = ("report.md", "report.html", "thresholds.csv", "fragility.csv", "ida.csv", "crossings.csv", "peaks.csv")


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory) -> dict[str, Path]:
    """Two tiny sweeps of record A at 0.4 g alone (plus the baseline): one that runs, one whose every job
    fails at its first step (a Newton iteration budget of 1)."""
    out = {}
    for name, extra in (("one", []), ("failed", ["--set", "contact.max_iterations=1"])):
        folder = tmp_path_factory.mktemp(name)
        case = write_case(folder)
        path = folder / f"{name}.h5"
        result = runner.invoke(app, ["sweep", str(case), "-o", str(path), "--records", str(folder / "rec" / "A.AT2"),
                                     "--amplitudes", "0.4", *extra])
        assert result.exit_code == (1 if name == "failed" else 0), result.output
        out[name] = path
    return out


def report(sweep: Path, out: Path, limit: float | None = None) -> str:
    args = ["report", str(sweep), "-o", str(out)]
    if limit is not None:  # one limit on the load reduction ratio: below or above every job's
        limits = out.with_suffix(".toml")
        limits.write_text(f'[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = {limit}\n'
                          'situation = "running-safety"\n')
        args += ["--limits", str(limits)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "Traceback" not in result.output + result.stderr
    for name in FILES:
        assert (out / name).is_file(), name
    md = (out / "report.md").read_text()
    assert not re.search(r"\bnan\b|\binf\b|nan–nan|—–—", md, flags=re.IGNORECASE), \
        [line for line in md.splitlines() if re.search(r"\bnan\b|\binf\b", line, flags=re.IGNORECASE)][:3]
    return md


def fragility_section(md: str) -> str:
    return md.split("## Fragility")[1].split("\n## ")[0] if "## Fragility" in md else ""


def test_one_record_one_amplitude_one_seed(sweeps, tmp_path: Path) -> None:
    md = report(sweeps["one"], tmp_path / "r")
    conclusions = md.split("## Conclusions")[1].split("\n## ")[0]
    assert "θ =" not in conclusions and "β =" not in conclusions
    with open(tmp_path / "r" / "thresholds.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    fitted = [r for r in rows if r["kind"] == "fragility-fit"]
    assert not fitted, fitted  # one amplitude identifies no fragility
    assert "one amplitude (0.4 g)" in md or "none of the" in md or "all 1 finished jobs" in md


def test_every_job_failed(sweeps, tmp_path: Path) -> None:
    md = report(sweeps["failed"], tmp_path / "r")
    assert "did not finish" in md or "no completed job" in md or "no finished job" in md
    assert "θ =" not in md and "β =" not in md


@pytest.mark.parametrize("where, says", [("above", "none of the 1 finished jobs exceeds the limit up to 0.4 g"),
                                         ("between", "all 1 finished jobs exceed the limit, from 0.4 g on")])
def test_no_job_or_every_job_exceeding(sweeps, tmp_path: Path, where: str, says: str) -> None:
    from ttbsim.sweep.file import read_sweep

    lrr = read_sweep(sweeps["one"])["load_reduction_ratio_max"]
    quiet, shaken = float(lrr["baseline_0g"]), float(lrr["A_0.4g"])
    assert quiet < shaken < 1.0
    limit = (1.0 + shaken) / 2 if where == "above" else (quiet + shaken) / 2  # the baseline stays below it
    md = report(sweeps["one"], tmp_path / "r", limit)
    assert says in md
    assert "θ =" not in md and "β =" not in md


def test_the_sweeps_result_opens_in_xarray_and_as_a_table(sweeps) -> None:
    pytest.importorskip("xarray")
    from ttbsim.sweep.file import read_sweep
    from ttbsim.sweep.runner import SweepResult

    ds = SweepResult(sweeps["one"], sweeps["one"].with_suffix(".csv"), None, []).to_xarray()
    assert ds.sizes["job"] == 2 and sorted(ds["amplitude_g"].values.tolist()) == [0.0, 0.4]
    table = read_sweep(sweeps["one"])
    assert list(table.index) == ["baseline_0g", "A_0.4g"] and ds["amplitude_g"].attrs["units"] == "g"
