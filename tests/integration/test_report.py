"""ttbsim report on a small real sweep: files, thresholds from the summary, failed jobs listed."""

from __future__ import annotations

import csv
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from tests.integration.conftest import write_at2
from ttbsim.cli.main import app
from ttbsim.indicators.limits import LIMITS, safety, with_raw_unloading
from ttbsim.report.thresholds import threshold
from ttbsim.sweep.file import read_summary

runner = CliRunner()


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture()
def sweep_file(case: Path, tmp_path: Path) -> Path:
    bad = case.parent / "rec" / "C.AT2"
    write_at2(bad, 3)
    lines = bad.read_text().splitlines()
    bad.write_text("\n".join(lines[:8]) + "\n")  # truncated: NPTS disagrees with the values
    out = tmp_path / "s.h5"
    result = runner.invoke(app, ["sweep", str(case), "-o", str(out), "--histories", "decimated"])
    assert result.exit_code == 1  # the truncated record's jobs failed, the others ran
    return out


def assert_html_says_what_the_markdown_means(page: str) -> None:
    """No Markdown syntax is left in the HTML's text: code spans became <code>, bold <strong>, tables
    <table>; the text outside <code> holds no backtick, no ``**`` and no table row."""
    from html.parser import HTMLParser

    class Text(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.depth, self.outside, self.tags = 0, [], set()

        def handle_starttag(self, tag, attrs):
            self.tags.add(tag)
            self.depth += tag == "code"

        def handle_endtag(self, tag):
            self.depth -= tag == "code"

        def handle_data(self, data):
            if not self.depth:
                self.outside.append(data)

    parser = Text()
    parser.feed(page)
    text = "".join(parser.outside)
    assert {"code", "strong", "table", "h2", "li", "img"} <= parser.tags
    assert "`" not in text and "**" not in text and "|---" not in text, [
        line for line in text.splitlines() if "`" in line or "**" in line or "|---" in line][:3]


def test_the_html_check_finds_stray_markdown() -> None:
    """The check above fails on the former HTML, which escaped the Markdown's text as it was."""
    with pytest.raises(AssertionError):
        assert_html_says_what_the_markdown_means(
            "<h2>x</h2><ul><li>report of `s.h5`</li></ul><table></table><strong>a</strong><code>b</code><img>")


def test_report_files_thresholds_and_failures(sweep_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    result = runner.invoke(app, ["report", str(sweep_file), "-o", str(out), "--lrr-limit", "0.3"])
    assert result.exit_code == 0, result.stdout + result.stderr
    for name in ("report.md", "report.html", "thresholds.csv", "peaks.csv", "lrr.png", "carbody.png",
                 "force.png", "histories.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert (out / "lrr.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and 'src="lrr.png"' not in html  # self-contained
    assert_html_says_what_the_markdown_means(html)
    md = (out / "report.md").read_text()
    assert "C_0.2g" in md and "failed" in md  # failed jobs are listed as such
    # thresholds.csv equals an independent computation from the sweep's summary
    with h5py.File(sweep_file) as f:
        s = read_summary(f)
    rec, status = s["record"], s["status"]
    rows = _csv(out / "thresholds.csv")
    lrr_rows = {r["record"]: r for r in rows if r["indicator"] == "load_reduction_ratio_max_evaluated"}
    assert "baseline" not in lrr_rows  # the baseline is no record: it is every record's point at 0 g
    assert lrr_rows["C"]["kind"] == "no-data"  # no job of C finished: the baseline alone says nothing of C
    for record in ("A", "B"):
        m = ((rec == record) | (rec == "baseline")) & (status == "done")
        amps, vals = s["amplitude_g"][m], s["load_reduction_ratio_max_evaluated"][m]
        order = np.argsort(amps)
        amps, vals = amps[order], vals[order]
        above = np.flatnonzero(vals > 0.3)
        row = lrr_rows[record]
        if len(above) == 0:
            assert row["kind"] == "not-reached" and float(row["threshold_g"]) == amps[-1]
        elif above[0] == 0:
            assert row["kind"] == "without-earthquake" and float(row["threshold_g"]) == 0.0
        else:
            i = above[0]
            expected = amps[i - 1] + (0.3 - vals[i - 1]) / (vals[i] - vals[i - 1]) * (amps[i] - amps[i - 1])
            assert row["kind"] == "interpolated"
            assert float(row["threshold_g"]) == pytest.approx(expected, abs=1e-4)
        lrr = next(lim for lim in LIMITS if lim.key == "load_reduction_ratio_max_evaluated")
        assert threshold(record, list(amps), list(vals), lrr).kind in ("interpolated", "without-earthquake",
                                                                        "not-reached")
    peaks = _csv(out / "peaks.csv")
    failed = [p for p in peaks if p["status"] == "failed"]
    assert len(failed) == 3 and all(p["load_reduction_ratio_max_evaluated"] == "" for p in failed)  # never zeros
    assert "## Without earthquake (the baseline)" in md and "## How the indicators are evaluated" in md
    assert "low-pass 20 Hz, 4th-order Butterworth, zero phase" in md


def test_report_of_a_file_that_is_not_a_sweep(tmp_path: Path) -> None:
    bogus = tmp_path / "x.h5"
    bogus.write_text("not hdf5")
    result = runner.invoke(app, ["report", str(bogus)])
    assert result.exit_code == 1 and "not an HDF5 file" in result.stderr


def test_report_checks_every_limit_of_the_registry_or_those_of_a_limits_file(sweep_file: Path,
                                                                              tmp_path: Path) -> None:
    out = tmp_path / "all"
    assert runner.invoke(app, ["report", str(sweep_file), "-o", str(out)]).exit_code == 0
    rows = _csv(out / "thresholds.csv")
    # under earthquake only the running-safety limits are judged: the unloading ladder on the evaluated and
    # the raw peaks side by side, and contact loss; one row per record and such limit, each with its source,
    # and one fragility row per limit (one speed, over every record); a figure per limited indicator
    judged = safety(with_raw_unloading(LIMITS))
    assert [lim.value for lim in judged if lim.indicator.name == "load_reduction_ratio_max"] == [0.6, 0.65, 0.8]
    assert any(lim.peak == "wheel_lift_off_count" for lim in judged)
    fragility = [r for r in rows if r["kind"].startswith("fragility-")]
    assert len(rows) - len(fragility) == 3 * len(judged)  # records A, B, C (the baseline is none of them)
    assert len(fragility) == len(judged) and {r["record"] for r in fragility} == {"all"}
    assert {(r["indicator"], float(r["limit"])) for r in rows} == {(lim.key, lim.value) for lim in judged}
    assert not {r["indicator"] for r in rows} & {"carbody_acceleration_max_evaluated_m_s2", "sperling_index_max",
                                                 "midspan_acceleration_max_evaluated_m_s2"}  # not seismic checks
    for lim in LIMITS:
        assert (out / f"{lim.indicator.short}.png").is_file(), lim.indicator.short
    for short in ("secondary-stroke", "secondary-stroke-min", "primary-stroke", "primary-stroke-min"):
        assert (out / f"{short}.png").is_file(), short  # the suspension travel, as information
    md = (out / "report.md").read_text()
    assert all(lim.source in md for lim in LIMITS)
    assert "cannot show flange climb or lateral derailment" in md and "Derailment" not in md
    info = md.split("## Information under earthquake (no verdict)")[1].split("##")[0]
    assert "× PGA" in info and "not a check of EN 1990 A2" in info and "Secondary suspension stroke" in info
    baseline = md.split("## Without earthquake (the baseline)")[1].split("##")[0]
    # the sweep's girder damping is the default 5 %: EN 1990 A2 needs 1 %, so it gives no verdict even there
    assert "needs the girder damping of EN 1991-2 §6.4.6 (1%), this run has 5%" in baseline
    limits = tmp_path / "limits.toml"  # keys by peak name or by summary column, values in SI units
    limits.write_text('[[limit]]\nkey = "wheel_rail_force_max"\nvalue = 2.0e5\nsource = "test: 200 kN"\n'
                      'situation = "running-safety"\n'
                      '[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = 0.5\n'
                      '[[limit]]\nkey = "carbody_acceleration_max_abs"\nvalue = 0.5\n')  # comfort, as the registry's
    out2 = tmp_path / "custom"
    result = runner.invoke(app, ["report", str(sweep_file), "-o", str(out2), "--limits", str(limits)])
    assert result.exit_code == 0, result.stderr
    rows = _csv(out2 / "thresholds.csv")
    assert {(r["indicator"], r["limit"], r["source"]) for r in rows} == {
        ("wheel_rail_force_max_evaluated_n", "200000", "test: 200 kN"),
        ("load_reduction_ratio_max_evaluated", "0.5", "user-defined"),
        ("load_reduction_ratio_max", "0.5", "user-defined")}
    assert "car-body vertical acceleration > 0.5 m/s^2 (ride comfort" in (out2 / "report.md").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text('[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = 0.5\nsituation = "seismic"\n')
    result = runner.invoke(app, ["report", str(sweep_file), "-o", str(tmp_path / "bad"), "--limits", str(bad)])
    assert result.exit_code == 1 and "situation 'seismic' is none of running-safety" in result.stderr
    raw = tmp_path / "raw"  # --raw: the same limits on the every-step peaks
    result = runner.invoke(app, ["report", str(sweep_file), "-o", str(raw), "--limits", str(limits), "--raw"])
    assert result.exit_code == 0, result.stderr
    assert {r["indicator"] for r in _csv(raw / "thresholds.csv")} == {"wheel_rail_force_max_n",
                                                                      "load_reduction_ratio_max"}


MALFORMED_LIMITS = ['[[limit]]\nkey = "lrr"\nvalue = 0.6\n',
                    '[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = nan\n',
                    '[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = "0.6"\n',
                    'limit = 3\n',
                    '[[limit]]\nkey = "wheel_rail_force_max"\nvalue = 170\nunit = "kN"\n',
                    '[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = 0.6\nsourc = "GB"\n',
                    '[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = -0.6\n',
                    '[[limit]]\nkey = "load_reduction_ratio_max"\nvalue = 0\n']


def test_a_malformed_limits_file_is_one_sentence(sweep_file: Path, tmp_path: Path) -> None:
    limits = tmp_path / "limits.toml"
    for text in MALFORMED_LIMITS:  # one sweep for all (the fixture runs one)
        limits.write_text(text)
        result = runner.invoke(app, ["report", str(sweep_file), "-o", str(tmp_path / "r"), "--limits", str(limits)])
        assert result.exit_code == 1 and result.stderr.startswith("error: --limits"), (text, result.stderr)
        assert "Traceback" not in result.stderr and not (tmp_path / "r").exists()
        if "unit =" in text or "sourc" in text:  # a field the file may not have is named, not dropped
            assert "unknown field" in result.stderr


def test_limits_help_shows_the_table_syntax() -> None:
    result = runner.invoke(app, ["report", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    assert "[[limit]]" in result.stdout


def test_a_bad_at_is_one_sentence_and_leaves_no_report(sweep_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    for at in ("0", "x", "nan", "-0.2,0.4", ","):  # one sweep for all (the fixture runs one)
        result = runner.invoke(app, ["report", str(sweep_file), "-o", str(out), "--at", at])
        assert result.exit_code == 1 and "--at" in result.stderr, (at, result.stderr)
        assert "Traceback" not in result.stderr
        assert not out.exists(), at


def test_the_fragility_is_fitted_and_its_probabilities_are_given_at_the_requested_pgas(sweep_file: Path,
                                                                                      tmp_path: Path) -> None:
    import numpy as np

    from ttbsim.fragility import fit_fragility
    from ttbsim.sweep.file import read_sweep

    table = read_sweep(sweep_file)
    quakes = table[table["record"] != "baseline"]
    done = quakes[quakes["status"] == "done"]
    limit = float(np.median(done["load_reduction_ratio_max_evaluated"]))  # some exceed, some do not
    out = tmp_path / "rep"
    result = runner.invoke(app, ["report", str(sweep_file), "-o", str(out), "--lrr-limit", f"{limit!r}",
                                 "--at", "0.25,0.5"])
    assert result.exit_code == 0, result.stderr
    rows = [r for r in _csv(out / "fragility.csv") if r["indicator"] == "load_reduction_ratio_max_evaluated"]
    assert [float(r["pga_g"]) for r in rows] == [0.25, 0.5]
    # the report's numbers are the fit of the summary's peaks (the same bootstrap seed: the same interval)
    f = fit_fragility(done["record"], amplitudes_g=done["amplitude_g"],
                      values=done["load_reduction_ratio_max_evaluated"], limit=limit,
                      baseline=table[table["record"] == "baseline"]["load_reduction_ratio_max_evaluated"])
    theta = [r for r in _csv(out / "thresholds.csv") if r["kind"].startswith("fragility-")
             and r["indicator"] == "load_reduction_ratio_max_evaluated"]
    assert len(theta) == 1 and theta[0]["kind"] == f"fragility-{f.kind}"  # the report's verdict is the fit's
    md = (out / "report.md").read_text()
    assert "P at 0.25 g" in md
    if f.kind != "fit":  # 6 jobs of 2 records may not tell a spread from a step: then no number, and why
        assert f.at_bound in md and all(r["probability"] == "" for r in rows)
        return
    for r, a in zip(rows, (0.25, 0.5)):
        assert float(r["probability"]) == pytest.approx(float(f.curve(a)), rel=1e-3)
        lo, hi = f.band(a)
        assert float(r["probability_low"]) == pytest.approx(float(lo[0]), rel=1e-3, abs=1e-6)
        assert float(r["probability_high"]) == pytest.approx(float(hi[0]), rel=1e-3, abs=1e-6)
    assert float(theta[0]["theta_g"]) == pytest.approx(f.theta_g, rel=1e-3)
    assert f"θ = {f.theta_g:.2f} g" in md


def test_the_ida_view_events_measures_and_the_design_hazard(sweep_file: Path, tmp_path: Path) -> None:
    import json
    import math

    from ttbsim.excitation.ground_motion import read_record
    from ttbsim.excitation.intensity import MEASURES, record_measures
    from ttbsim.ida import first_crossing
    from ttbsim.modes import model_periods_s
    from ttbsim.scenario.schema import Scenario

    # the sweep wrote each record's event (header line 2) into the summary and its measures into attrs
    with h5py.File(sweep_file) as f:
        s = read_summary(f)
        meta = json.loads(f.attrs["records"])
        base = Scenario.model_validate_json(f.attrs["scenario"])
    events = dict(zip(s["record"], s["event"]))
    assert events["A"] == "Synthetic 1" and events["B"] == "Synthetic 2" and events["baseline"] == ""
    assert "C" not in meta["records"]  # a record that does not read has no measures
    periods = model_periods_s(base)
    assert meta["periods_s"] == pytest.approx(periods)
    own = record_measures(read_record(sweep_file.parent / "rec" / "A.AT2"), periods)
    assert meta["records"]["A"]["measures"] == pytest.approx(own)
    out = tmp_path / "rep"
    result = runner.invoke(app, ["report", str(sweep_file), "-o", str(out), "--lrr-limit", "0.3", "--im", "sa_carbody",
                                 "--at-ag", "0.3", "--spectrum-type", "2"])
    assert result.exit_code == 0, result.stdout + result.stderr
    # crossings.csv: each record's first crossing, interpolated in ln a (an independent computation)
    lrr_key = "load_reduction_ratio_max_evaluated"
    rows = [r for r in _csv(out / "crossings.csv") if r["indicator"] == lrr_key]
    assert {r["record"] for r in rows} == {"A", "B"} and {r["event"] for r in rows} == {"Synthetic 1", "Synthetic 2"}
    for r in rows:
        m = (s["record"] == r["record"]) & (s["status"] == "done")
        c = first_crossing(s["amplitude_g"][m], s[lrr_key][m], 0.3)
        assert r["kind"] == c.kind
        if c.kind == "interpolated":
            assert float(r["pga_low_g"]) == pytest.approx(math.exp(c.low), rel=1e-3)
    # ida.csv: a row per limit and measure; the design hazard converted by EN 1998-1's Type 2 ratio
    ida = _csv(out / "ida.csv")
    assert {r["measure"] for r in ida} == set(MEASURES)
    md = (out / "report.md").read_text()
    assert "a_g = 0.3 g (Type 2) → a_vg = 0.45 × 0.3 = 0.135 g" in md
    assert "0.135" in {r["pga_g"] for r in _csv(out / "fragility.csv")}
    # C (whose record does not read) has no header to name its event: it counts as its own
    assert "## IDA: each record's intensity at first exceedance" in md and "3 events, 3 records" in md
    assert any(p.name.startswith("ida-") for p in out.iterdir())
    bad = runner.invoke(app, ["report", str(sweep_file), "-o", str(tmp_path / "r2"), "--im", "sa_bogus"])
    assert bad.exit_code == 1 and "Traceback" not in bad.output
    assert "--im 'sa_bogus' is not an intensity measure ttbsim computes" in " ".join(bad.output.split())


def test_the_report_is_computed_in_memory_then_written(sweep_file: Path, tmp_path: Path) -> None:
    """compute_report holds what the files say (a notebook reads θ and the thresholds without parsing a
    file); write_report writes exactly what build_report does."""
    from ttbsim.indicators.limits import load_limits
    from ttbsim.report.compute import compute_report
    from ttbsim.report.render import build_report, write_report

    limits = load_limits(None, 0.3)
    report = compute_report(sweep_file, limits=limits, n_bootstrap=40)
    assert {t.record for t in report.thresholds} >= {"A", "B"}
    written = write_report(report, out_dir=tmp_path / "a")
    build_report(sweep_file, out_dir=tmp_path / "b", limits=limits, n_bootstrap=40)
    for name in ("report.md", "thresholds.csv", "fragility.csv", "ida.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text(), name
    assert {p.name for p in written} == {p.name for p in (tmp_path / "b").iterdir()}
    rows = _csv(tmp_path / "a" / "fragility.csv")
    lrr = next(r for r in report.fragilities if r.limit.key == "load_reduction_ratio_max_evaluated")
    on_file = [float(r["probability"]) for r in rows if r["indicator"] == lrr.limit.key and r["probability"]]
    assert on_file == pytest.approx([p for p in lrr.probability if p == p], rel=1e-5)
