"""``ttbsim report``: a sweep file → report.md, self-contained report.html, CSVs and PNG figures.

Thresholds use the peaks over the whole train (every car, every wheelset) in each job's analysis
window — the conservative reading for a design review; peaks.csv also has the first car and first
wheelset that the paper plots.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from pydantic import ValidationError

from ttbsim import __version__
from ttbsim.channels import CHANNEL
from ttbsim.convergence import proof_rows
from ttbsim.errors import TtbsimError
from ttbsim.excitation.spectra import SPECTRA
from ttbsim.indicators.evaluation import evaluations
from ttbsim.indicators.limits import Limit
from ttbsim.io.atomic import atomic_path, write_text
from ttbsim.io.hdf5 import open_hdf5
from ttbsim.io.sweep import read_summary
from ttbsim.report.figures import histories_figure, peaks_figure, record_colours
from ttbsim.report.thresholds import Threshold, conclusion, threshold
from ttbsim.scenario.schema import Scenario
from ttbsim.sweep.runner import BASELINE


@dataclass
class SweepData:
    path: Path
    rows: list[dict[str, object]]
    scenario: dict
    attrs: dict[str, object]

    def records(self) -> list[str]:
        """The records of the sweep (the no-earthquake baseline is none of them)."""
        return list(dict.fromkeys(str(r["record"]) for r in self.rows if r["record"] != BASELINE))

    def baseline(self) -> dict[str, object] | None:
        """The no-earthquake job's summary row, if the sweep has one."""
        return next((r for r in self.rows if r["record"] == BASELINE), None)

    def scenario_model(self) -> Scenario:
        return Scenario.model_validate(self.scenario)


def load_sweep(path: Path) -> SweepData:
    """A sweep file as the report needs it: the summary rows (ttbsim.io.sweep), the scenario, the attributes."""
    with open_hdf5(path, "ttbsim sweep") as f:
        if "summary" not in f or not f.attrs.get("complete", False):
            raise TtbsimError(f"'{path}' has no complete sweep summary; run `ttbsim sweep` to the end first")
        columns = read_summary(f)
        rows = [{n: (v.item() if hasattr(v, "item") else v) for n, v in zip(columns, values)}
                for values in zip(*columns.values())]
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        lacking = [name for name in ("scenario", "ttbsim_version") if name not in attrs]
        lacking += [f"group {name}" for name in ("jobs",) if name not in f]
        if lacking:
            raise TtbsimError(f"'{path}' is not a sweep file ttbsim wrote (no {', '.join(lacking)}); give the .h5 "
                              "that `ttbsim sweep` wrote")
    data = SweepData(path, rows, json.loads(attrs["scenario"]), attrs)
    try:
        data.scenario_model()
    except ValidationError:
        raise TtbsimError(f"'{path}' was made by ttbsim {attrs.get('ttbsim_version', '?')}, whose scenario this "
                          f"version ({__version__}) cannot read; run the sweep again with this version") from None
    return data


def compute_thresholds(data: SweepData, limits: list[Limit]) -> list[Threshold]:
    """Per record and limit; the baseline, when it finished, is every record's point at 0 g."""
    out = []
    base = data.baseline()
    for record in data.records():
        rows = [r for r in data.rows if r["record"] == record]
        if base is not None and any(r["status"] == "done" for r in rows):
            rows = [base, *rows]  # the 0-g point of a record with results of its own (excluded if it failed)
        done = [r for r in rows if r["status"] == "done"]
        excluded = [float(r["amplitude_g"]) for r in rows if r["status"] != "done"]
        for lim in limits:
            out.append(threshold(record, [float(r["amplitude_g"]) for r in done],
                                 [float(r[lim.key]) for r in done], lim, excluded))
    return out


def _write_csv(path: Path, header: list[str], rows: list[list[object]]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


def _scenario_lines(data: SweepData) -> list[tuple[str, str]]:
    sc = data.scenario
    irr = sc["irregularity"]
    spectrum = SPECTRA.get(irr["spectrum"])
    profile = irr["spectrum"] if spectrum is None else (
        f"{spectrum.label}, {irr['min_wavelength_m']:g}–{irr['max_wavelength_m']:g} m, seed {irr['seed']}")
    cars = sc["train"]["cars"]
    return [
        ("bridge", f"{sc['bridge']['model']}, {sc['bridge']['n_spans']} spans of "
                   f"{sc['bridge']['elements_per_span'] * sc['track']['element_length_m']:g} m"),
        ("train", f"{len(cars)} cars ({', '.join(dict.fromkeys(cars))}), {sc['train']['model']}, "
                  f"{sc['train']['speed_kmh']:g} km/h, start {sc['train']['start']}"),
        ("irregularity", profile),
        ("contact", f"{sc['contact']['model']}, {sc['contact']['tread']} tread"),
        ("time", f"{sc['simulation']['duration_s']:g} s at dt = {sc['simulation']['time_step_s']:g} s, "
                 + _time_step_text(data)),
        ("earthquake", f"vertical, start {sc['earthquake']['start_s']}, scaled to each amplitude; records: "
                       + ", ".join(data.records())),
        ("damping", f"Rayleigh {sc['damping']['ratio']:g} on {', '.join(sc['damping']['layers'])}"),
    ]


def time_step_proof(data: SweepData) -> dict | None:
    """The proof of a sweep's time step (``--time-step auto``), or None when the step was given."""
    text = str(data.attrs.get("time_step_proof", "") or "")
    return json.loads(text) if text else None


def _time_step_text(data: SweepData) -> str:
    proof = time_step_proof(data)
    if proof is None:
        return "as given (not proven by `ttbsim converge`)"
    return (f"proven by `ttbsim converge` on {', '.join(proof['labels'])} (the highest amplitude of each record): "
            f"the largest of {', '.join(f'{t:g}' for t in proof['time_steps_s'])} s whose indicators all stay "
            f"within {100 * proof['tolerance']:g} % of the finest, the lift-off events the same (table below)")


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:]


def _time_step_rows(data: SweepData) -> list[list[str]]:
    """One row per candidate of the proof (ttbsim.convergence.proof_rows), the step used marked."""
    proof = time_step_proof(data)
    if proof is None:
        return []
    return [[f"{dt} s" + (" (used)" if float(dt) == proof["recommended_s"] else ""), worst, key, agrees, f"{wall} s"]
            for dt, worst, key, agrees, wall in proof_rows(proof)]


def _histories(data: SweepData, keys: list[str]) -> tuple[list, float]:
    series, window = [], math.nan
    with h5py.File(data.path, "r") as f:
        for key in keys:
            if key not in f["jobs"]:
                raise TtbsimError(f"--history-job '{key}' is not a job of the sweep; jobs are named like "
                                  f"'{next(iter(f['jobs']), 'RECORD_0.1g')}'")
            g = f["jobs"][key]
            t = g["time"][()]
            if len(t) < 3:
                continue  # the sweep kept no histories for this job
            channels = {n: g[n][()] for n in ("train/carbody_acceleration", "train/wheel_rail_force",
                                              "train/load_reduction_ratio") if n in g}
            series.append((key, t, channels))
            window = float(g["peaks"].attrs["window_start_s"])
    return series, window


def default_history_jobs(data: SweepData) -> list[str]:
    """The first record's completed jobs at its lowest, middle and highest amplitude."""
    records = data.records()
    if not records:
        return []
    done = sorted((float(r["amplitude_g"]), str(r["job"])) for r in data.rows
                  if r["record"] == records[0] and r["status"] == "done")
    picks = [done[0], done[len(done) // 2], done[-1]] if done else []
    return list(dict.fromkeys(k for _, k in picks))


def build_report(sweep: str | Path, out_dir: str | Path | None = None, limits: list[Limit] | None = None,
                 history_jobs: list[str] | None = None) -> list[Path]:
    """The report of a sweep file into ``out_dir`` (default SWEEP-report): report.md, report.html,
    thresholds.csv, peaks.csv and the figures; ``limits`` default to ttbsim.indicators.limits.LIMITS."""
    from ttbsim.indicators.limits import LIMITS

    sweep = Path(sweep)
    out_dir = Path(out_dir) if out_dir is not None else sweep.with_name(sweep.stem + "-report")
    limits = list(LIMITS) if limits is None else limits
    data = load_sweep(sweep)
    missing = sorted({lim.key for lim in limits if data.rows and lim.key not in data.rows[0]})
    if missing:
        raise TtbsimError(f"'{sweep}' has no summary column {', '.join(missing)} (made by ttbsim "
                          f"{data.attrs.get('ttbsim_version', '?')}); run the sweep again with this version")
    if out_dir.exists() and not out_dir.is_dir():
        raise TtbsimError(f"-o '{out_dir}' is a file; give a folder for the report")
    # written into a temporary folder beside it and moved in at the end: a report that fails half-way
    # leaves nothing behind that looks like one
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=out_dir.name + ".", suffix=".tmp", dir=out_dir.parent))
    try:
        written = _build(data, tmp, limits, history_jobs)
        out_dir.mkdir(exist_ok=True)
        files = []
        for path in written:
            target = out_dir / path.name
            os.replace(path, target)
            files.append(target)
        return files
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _build(data: SweepData, out_dir: Path, limits: list[Limit], history_jobs: list[str] | None) -> list[Path]:
    thresholds = compute_thresholds(data, limits)
    records = data.records()
    colours = record_colours(records)
    files: list[Path] = []
    # CSVs
    peak_cols = [c for c in data.rows[0] if c not in ("job", "record", "amplitude_g", "status", "message")]
    _write_csv(out_dir / "peaks.csv", ["job", "record", "amplitude_g", "status", *peak_cols, "message"],
               [[r["job"], r["record"], r["amplitude_g"], r["status"],
                 *("" if r["status"] != "done" else f"{float(r[c]):.6g}" for c in peak_cols), r["message"]]
                for r in data.rows])
    _write_csv(out_dir / "thresholds.csv",
               ["record", "indicator", "limit", "unit", "source", "kind", "threshold_g", "tested_g", "excluded_g"],
               [[t.record, t.limit.key, f"{t.limit.value:g}", t.limit.unit, t.limit.source, t.kind,
                 "" if math.isnan(t.amplitude_g) else f"{t.amplitude_g:.4f}",
                 " ".join(f"{a:g}" for a in t.tested), " ".join(f"{a:g}" for a in t.excluded)]
                for t in thresholds])
    files += [out_dir / "peaks.csv", out_dir / "thresholds.csv"]
    # figures
    figures: list[tuple[str, Path]] = []
    for peak in dict.fromkeys(lim.indicator for lim in limits):  # one figure per limited indicator
        key = peak.summary
        unit = "" if peak.display_unit == "-" else f", {peak.display_unit}"
        label = f"{peak.label} over the train, {'evaluated' if peak.evaluated else 'raw'}{unit}"
        curves = {}
        for record in records:
            own = [r for r in data.rows if r["record"] == record]
            base = data.baseline()
            if base is not None and any(r["status"] == "done" for r in own):
                own = [base, *own]  # the 0-g point, as in the thresholds
            rows = sorted(own, key=lambda r: float(r["amplitude_g"]))
            curves[record] = (np.array([float(r["amplitude_g"]) for r in rows]),
                              np.array([float(r[key]) if r["status"] == "done" else np.nan for r in rows]))
        lims = [lim for lim in limits if lim.key == key]
        figures.append((label, peaks_figure(out_dir / f"{peak.short}.png", curves, lims, label,
                                            peak.display_scale, colours, f"{label} against amplitude")))
    jobs = history_jobs if history_jobs is not None else default_history_jobs(data)
    series, window = _histories(data, jobs)
    if series:
        figures.append(("time histories of chosen jobs",
                        histories_figure(out_dir / "histories.png", series, window)))
    files += [p for _, p in figures]
    # text
    failed = [r for r in data.rows if r["status"] != "done"]
    missing = json.loads(str(data.attrs.get("missing_records", "[]")))
    md = _markdown(data, limits, thresholds, figures, failed, missing)
    write_text(out_dir / "report.md", md)
    write_text(out_dir / "report.html", _html(data, limits, thresholds, figures, failed, missing))
    files += [out_dir / "report.md", out_dir / "report.html"]
    return files


def _header(data: SweepData) -> list[str]:
    return [f"ttbsim {__version__} report of `{data.path.name}` (sweep file `{data.attrs.get('sweep', '?')}`, "
            f"made with ttbsim {data.attrs.get('ttbsim_version', '?')}), {time.strftime('%Y-%m-%d')}"]


def _evaluation_lines(data: SweepData, limits: list[Limit]) -> list[tuple[str, str]]:
    """How each limited indicator was evaluated: the filter and what it rests on, or raw."""
    rules = evaluations(data.scenario_model())
    out = []
    for peak in dict.fromkeys(lim.indicator for lim in limits):
        if peak.evaluated:
            ev = rules[CHANNEL[peak.channel].evaluation]
            out.append((peak.label, f"{ev.text()}; {ev.source}"))
        elif peak.reduction == "sperling":
            out.append((peak.label, "one-third-octave bands 0.5–31.6 Hz of the car-body acceleration, the GB 5599 "
                                    "line formula per band (ttbsim.indicators.ride)"))
        else:
            out.append((peak.label, "raw: every step of the analysis window, unfiltered"))
    return out


def _baseline_lines(data: SweepData, limits: list[Limit]) -> list[list[str]]:
    """Per limit: the no-earthquake job's value and whether the irregularity alone exceeds it."""
    base = data.baseline()
    if base is None:
        return []
    rows = []
    for lim in limits:
        if base["status"] != "done":
            rows.append([f"{lim.label} > {lim.shown()}", "", f"the baseline did not finish: {base['message']}"])
            continue
        value = float(base[lim.key])
        if math.isnan(value):
            rows.append([f"{lim.label} > {lim.shown()}", "", "not computed (no such indicator in this sweep, e.g. "
                                                            "no car body with the moving-force train)"])
            continue
        p = lim.indicator
        shown = f"{value * p.display_scale:.3g} {'' if p.display_unit == '-' else p.display_unit}".strip()
        verdict = ("exceeded by the irregularity alone" if lim.exceeded_by(value)
                   else f"within it ({value / lim.value:.0%} of the limit)")
        rows.append([f"{lim.label} > {lim.shown()}", shown, verdict])
    return rows


def _markdown(data, limits, thresholds, figures, failed, missing) -> str:
    lines = ["# Derailment and comfort thresholds under vertical earthquakes", "", *_header(data), "",
             "## Scenario", ""]
    lines += [f"- **{k}**: {v}" for k, v in _scenario_lines(data)]
    lines += ["", "## How the indicators are evaluated", ""]
    lines += [f"- **{k}**: {v}" for k, v in _evaluation_lines(data, limits)]
    baseline = _baseline_lines(data, limits)
    if baseline:
        finished = data.baseline()["status"] == "done"
        lines += ["", "## Without earthquake (the baseline)", "",
                  "The sweep's job without earthquake: what the track irregularity alone does. "
                  + ("It is every record's point at 0 g in the thresholds." if finished else
                     "It did not finish, so the thresholds have no point at 0 g."),
                  "", "| limit | without earthquake | |", "|---|---|---|"]
        lines += ["| " + " | ".join(row) + " |" for row in baseline]
    proof_rows = _time_step_rows(data)
    if proof_rows:
        lines += ["", "## Time step", "", _sentence(_time_step_text(data)) + ".", "",
                  "| time step | largest change | indicator | agrees | wall time |", "|---|---|---|---|---|"]
        lines += ["| " + " | ".join(row) + " |" for row in proof_rows]
    lines += ["", "## Conclusions", ""]
    for lim in limits:
        lines.append(f"- {conclusion(lim, [t for t in thresholds if t.limit is lim])}")
    lines += ["", "## Thresholds", "",
              "Lowest amplitude at which the peak over the whole train exceeds the limit, interpolated "
              "linearly between the tested amplitudes.", ""]
    header = ["record", *[f"{lim.label} > {lim.shown()}" for lim in limits]]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for record in data.records():
        cells = [t.text() for lim in limits for t in thresholds if t.record == record and t.limit is lim]
        lines.append("| " + " | ".join([record, *cells]) + " |")
    lines += ["", "Limits and their sources:", ""]
    lines += [f"- {lim.label} {lim.shown()}: {lim.source}" for lim in limits]
    lines += ["", "## Figures", ""]
    lines += [f"![{label}]({path.name})" for label, path in figures]
    lines += ["", "## Failed or missing jobs", ""]
    if failed or missing:
        lines += [f"- record not on disk, not run: {m}" for m in missing]
        lines += [f"- `{r['job']}`: {r['status']} — {r['message']}" for r in failed]
        lines += ["", "These are left out of the thresholds, not counted as zero."]
    else:
        lines.append("None: every job of the sweep finished.")
    return "\n".join(lines) + "\n"


def _html(data, limits, thresholds, figures, failed, missing) -> str:
    e = html.escape
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>ttbsim report</title><style>"
             "body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.25em .6em}"
             "img{max-width:100%}</style></head><body>",
             "<h1>Derailment and comfort thresholds under vertical earthquakes</h1>",
             f"<p>{e(_header(data)[0])}</p><h2>Scenario</h2><ul>"]
    parts += [f"<li><b>{e(k)}</b>: {e(v)}</li>" for k, v in _scenario_lines(data)]
    parts.append("</ul><h2>How the indicators are evaluated</h2><ul>")
    parts += [f"<li><b>{e(k)}</b>: {e(v)}</li>" for k, v in _evaluation_lines(data, limits)]
    parts.append("</ul>")
    baseline = _baseline_lines(data, limits)
    if baseline:
        parts.append("<h2>Without earthquake (the baseline)</h2><table><tr><th>limit</th><th>without earthquake"
                     "</th><th></th></tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in baseline]
        parts.append("</table>")
    proof_rows = _time_step_rows(data)
    if proof_rows:
        parts.append(f"<h2>Time step</h2><p>{e(_sentence(_time_step_text(data)))}.</p><table><tr><th>time step"
                     "</th><th>largest change</th><th>indicator</th><th>agrees</th><th>wall time</th></tr>")
        parts += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in proof_rows]
        parts.append("</table>")
    parts.append("<h2>Conclusions</h2><ul>")
    parts += [f"<li>{e(conclusion(lim, [t for t in thresholds if t.limit is lim]))}</li>" for lim in limits]
    parts.append("</ul><h2>Thresholds</h2><table><tr><th>record</th>")
    parts += [f"<th>{e(lim.label)} &gt; {e(lim.shown())}</th>" for lim in limits]
    parts.append("</tr>")
    for record in data.records():
        cells = [t.text() for lim in limits for t in thresholds if t.record == record and t.limit is lim]
        parts.append("<tr><td>" + "</td><td>".join(e(c) for c in [record, *cells]) + "</td></tr>")
    parts.append("</table><ul>")
    parts += [f"<li>{e(lim.label)} {e(lim.shown())}: {e(lim.source)}</li>" for lim in limits]
    parts.append("</ul><h2>Figures</h2>")
    for label, path in figures:
        b64 = base64.b64encode(path.read_bytes()).decode()
        parts.append(f"<figure><img alt='{e(label)}' src='data:image/png;base64,{b64}'>"
                     f"<figcaption>{e(label)}</figcaption></figure>")
    parts.append("<h2>Failed or missing jobs</h2><ul>")
    parts += [f"<li>record not on disk, not run: {e(m)}</li>" for m in missing]
    parts += [f"<li><code>{e(str(r['job']))}</code>: {e(str(r['status']))} — {e(str(r['message']))}</li>"
              for r in failed]
    if not failed and not missing:
        parts.append("<li>None: every job of the sweep finished.</li>")
    parts.append("</ul></body></html>")
    return "\n".join(parts)
