"""Every command that writes checks each output against every input it reads and against its other
outputs, before anything runs (the reliability issue, class "an output over an input"): a scenario,
its record, a folder or one output over another gets one sentence and leaves the inputs as they were;
a path under a folder that does not exist yet is made."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from ttbsim.cli.main import app

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]


def refused(args: list[str], *fragments: str) -> str:
    result = runner.invoke(app, args)
    assert result.exit_code == 1, result.output
    text = " ".join(result.stderr.split())
    assert text.startswith("error:") and "Traceback" not in result.output + result.stderr, text
    for fragment in fragments:
        assert fragment in text, text
    return text


@pytest.fixture
def base(tmp_path: Path) -> Path:
    record = tmp_path / "rec.csv"
    record.write_text("".join(f"{0.01 * i:.2f},{0.01 * (i % 7) - 0.03:.3f}\n" for i in range(400)))
    path = tmp_path / "base.toml"
    text = (ROOT / "configs" / "quickstart.toml").read_text()
    path.write_text(text.replace('record = "synthetic"', f'record = "{record}"\nformat = "two-column"'))
    return path


def test_profile_never_writes_over_its_scenario_or_record(base: Path) -> None:
    before = base.read_bytes(), (base.parent / "rec.csv").read_bytes()
    refused(["profile", str(base), "-o", str(base)], "-o", "must end in .csv")
    base_csv = base.parent / "base.csv"
    base_csv.write_bytes(base.read_bytes())  # a scenario that happens to end in .csv is still an input
    refused(["profile", str(base_csv), "-o", str(base_csv)], "is an input of this command")
    refused(["profile", str(base), "-o", str(base.parent / "rec.csv")], "is an input of this command",
            "rec.csv")
    refused(["profile", str(base), "--plot", str(base)], "--plot", "must end in .png")
    assert (base.read_bytes(), (base.parent / "rec.csv").read_bytes()) == before
    assert base_csv.read_bytes() == before[0]


def test_profile_refuses_one_output_over_the_other_and_a_folder(base: Path) -> None:
    out = base.parent / "p.csv"
    refused(["profile", str(base), "-o", str(out), "--plot", str(out)], "is also another output")
    png = base.parent / "p.png"
    refused(["profile", str(base), "-o", str(base.parent), "--plot", str(png)], "-o", "is a folder")
    refused(["profile", str(base), "-o", str(out), "--plot", str(base.parent)], "--plot", "is a folder")
    assert not out.exists() and not png.exists()


def test_an_output_under_a_folder_that_does_not_exist_is_made(base: Path) -> None:
    out, png = base.parent / "new" / "deeper" / "p.csv", base.parent / "other" / "p.png"
    result = runner.invoke(app, ["profile", str(base), "-o", str(out), "--plot", str(png)])
    assert result.exit_code == 0, result.output
    assert out.read_text().startswith("distance_m,irregularity_m") and png.read_bytes()[:4] == b"\x89PNG"


def test_calibrate_and_converge_never_write_over_their_scenario(base: Path) -> None:
    scenario = base.parent / "s.h5"
    scenario.write_bytes(base.read_bytes())
    refused(["calibrate-spans", str(scenario), "-o", str(scenario)], "is an input of this command")
    refused(["converge", str(scenario), "-o", str(scenario)], "is an input of this command")
    refused(["calibrate-spans", str(base), "-o", str(base.parent)], "is a folder")
    assert scenario.read_bytes() == base.read_bytes()


def test_a_sweeps_summary_and_jobs_folder_never_land_on_an_input(tmp_path: Path) -> None:
    """The CSV summary beside the output replaced a record named like it, and a records folder named like
    the jobs folder was removed once the sweep was assembled."""
    from tests.integration.conftest import write_case

    case = write_case(tmp_path)
    record = tmp_path / "rec" / "A.AT2"
    as_csv = tmp_path / "rec" / "A.csv"
    as_csv.write_bytes(record.read_bytes())
    before = as_csv.read_bytes()
    refused(["sweep", str(case), "--records", str(as_csv), "--amplitudes", "0.2", "-o", str(tmp_path / "rec" / "A.h5")],
            "would write its CSV summary", "over an input of this sweep")
    assert as_csv.read_bytes() == before
    jobs_named = tmp_path / "o.h5.jobs"
    jobs_named.mkdir()
    (jobs_named / "A.AT2").write_bytes(record.read_bytes())
    refused(["sweep", str(case), "--records", str(jobs_named), "--amplitudes", "0.2", "-o", str(tmp_path / "o.h5")],
            "would write its jobs folder")
    assert (jobs_named / "A.AT2").is_file()
    link = tmp_path / "y.h5"  # a symlinked -o writes beside its target: o.h5.jobs, the records folder
    link.symlink_to(tmp_path / "o.h5")
    refused(["sweep", str(case), "--records", str(jobs_named), "--amplitudes", "0.2", "-o", str(link)],
            "would write its jobs folder")
    assert (jobs_named / "A.AT2").is_file()


def test_a_report_never_writes_over_its_limits_file(tmp_path: Path) -> None:
    from ttbsim.errors import TtbsimError
    from ttbsim.report.render import build_report

    out = tmp_path / "rep"
    out.mkdir()
    limits = out / "thresholds.csv"
    limits.write_text('[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = 0.5\n')
    sweep = tmp_path / "s.h5"
    sweep.write_bytes(b"")
    with pytest.raises(TtbsimError, match="holds .*thresholds.csv, an input of this report"):
        build_report(sweep, out_dir=out, inputs=[limits])
    assert limits.read_text().startswith("[[limit]]")
