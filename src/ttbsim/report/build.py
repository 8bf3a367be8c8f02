"""``ttbsim report``: a sweep file → report.md, self-contained report.html, CSVs and PNG figures.

Each limit is judged in its design situation (ttbsim.indicators.limits): the thresholds and the
fragility under earthquake are those of the running-safety limits (wheel unloading, on the evaluated
and the raw peaks side by side, and contact loss); the traffic and comfort limits are judged on the
jobs without earthquake only; under earthquake the deck acceleration and the suspension strokes are
information (figures, and the deck acceleration as a multiple of the PGA).

Thresholds use the peaks over the whole train (every car, every wheelset) in each job's analysis
window — the conservative reading for a design review; peaks.csv also has the first car and first
wheelset that the paper plots. Thresholds are per record (and irregularity seed and speed, on those
axes); the fragility (ttbsim.report.fragility) is per limit and speed, over every record and seed.
When the sweep has several seeds or speeds, the conclusions are the fragility's.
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
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path

import h5py
import numpy as np

from ttbsim import __version__
from ttbsim.channels import CHANNEL, PEAK
from ttbsim.constants import GRAVITY_M_S2
from ttbsim.convergence import proof_rows
from ttbsim.errors import TtbsimError
from ttbsim.excitation.design import SOURCE as DESIGN_SOURCE
from ttbsim.excitation.design import conversion_text, vertical_design_pga_g
from ttbsim.excitation.intensity import MEASURES
from ttbsim.excitation.spectra import SPECTRA
from ttbsim.fragility import N_BOOTSTRAP, describe
from ttbsim.indicators.evaluation import evaluations
from ttbsim.indicators.limits import SITUATIONS, Limit, not_judged, safety
from ttbsim.io.atomic import atomic_path, write_text
from ttbsim.io.sweep import BASELINE, SweepData, read_sweep_file
from ttbsim.report import ida as ida_report
from ttbsim.report.figures import (
    fragility_figure,
    histories_figure,
    ida_figure,
    peaks_figure,
    record_colours,
    speed_figure,
)
from ttbsim.report.fragility import FragilityResult, compute_fragilities, counts_text, probability_text, sentence
from ttbsim.report.thresholds import Threshold, conclusion, threshold


def compute_thresholds(data: SweepData, limits: list[Limit]) -> list[Threshold]:
    """Per record, seed, speed and limit; the baseline of the seed and speed, when it finished, is the
    record's point at 0 g."""
    out = []
    for speed in data.speeds():
        for seed in data.seeds():
            base = data.baseline(seed, speed)
            for record in data.records():
                rows = [r for r in data.rows if r["record"] == record and int(r["seed"]) == seed
                        and float(r["speed_kmh"]) == speed]
                if not rows:
                    continue
                if base is not None and any(r["status"] == "done" for r in rows):
                    rows = [base, *rows]  # the 0-g point of a record with results of its own (excluded if it failed)
                done = [r for r in rows if r["status"] == "done"]
                excluded = [float(r["amplitude_g"]) for r in rows if r["status"] != "done"]
                for lim in limits:
                    out.append(replace(threshold(record, [float(r["amplitude_g"]) for r in done],
                                                 [lim.value_in(r) for r in done], lim, excluded),
                                       seed=seed, speed_kmh=speed))
    return out


def threshold_cell(ts: list[Threshold]) -> str:
    """A record's threshold for a table: as it is for one seed; over several, the spread of the seeds."""
    if len(ts) == 1:
        return ts[0].text()
    found = sorted(t.amplitude_g for t in ts if t.kind == "interpolated")
    parts = []
    if found:
        median = float(np.median(found))
        parts.append(f"{median:.2f} g median of {len(found)} seeds ({found[0]:.2f}–{found[-1]:.2f} g)")
    brackets = Counter(t.text() for t in ts if t.kind == "bracketed")  # a count's: between two tested amplitudes
    parts += [f"{bracket}: {n} seed{'s' if n > 1 else ''}" for bracket, n in sorted(brackets.items())]
    for kind, what in (("at-or-below", "≤ the lowest amplitude"), ("without-earthquake", "exceeded without "
                       "earthquake"), ("not-reached", "not reached"), ("no-data", "no completed job")):
        n = sum(1 for t in ts if t.kind == kind)
        if n:
            parts.append(f"{what}: {n} seed{'s' if n > 1 else ''}")
    return "; ".join(parts)


def threshold_rows(data: SweepData, limits: list[Limit], thresholds: list[Threshold]) -> list[list[str]]:
    """The thresholds table: a row per record (and speed when there are several), a cell per limit."""
    rows = []
    speeds = data.speeds()
    for speed in speeds:
        for record in data.records():
            cells = [threshold_cell([t for t in thresholds if t.record == record and t.limit is lim
                                     and t.speed_kmh == speed]) for lim in limits]
            label = record if len(speeds) == 1 else f"{record}, {speed:g} km/h"
            rows.append([label, *cells])
    return rows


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
    if len(data.seeds()) > 1 and spectrum is not None:
        profile = f"{spectrum.label}, {irr['min_wavelength_m']:g}–{irr['max_wavelength_m']:g} m, the seeds below"
    cars = sc["train"]["cars"]
    speeds = data.speeds()
    speed = f"{speeds[0]:g} km/h" if len(speeds) == 1 else "the speeds below"
    return [
        ("bridge", f"{sc['bridge']['model']}, {sc['bridge']['n_spans']} spans of "
                   f"{sc['bridge']['elements_per_span'] * sc['track']['element_length_m']:g} m"),
        ("train", f"{len(cars)} cars ({', '.join(dict.fromkeys(cars))}), {sc['train']['model']}, "
                  f"{speed}, start {sc['train']['start']}"),
        ("irregularity", profile),
        ("contact", f"{sc['contact']['model']}, {sc['contact']['tread']} tread"),
        ("time", f"{sc['simulation']['duration_s']:g} s at dt = {sc['simulation']['time_step_s']:g} s, "
                 + _time_step_text(data)),
        ("earthquake", f"vertical, start {sc['earthquake']['start_s']}, scaled to each amplitude; records: "
                       + ", ".join(data.records()) + _after_record_text(data)),
        ("damping", f"Rayleigh {sc['damping']['ratio']:g} on {', '.join(sc['damping']['layers'])}"),
    ]


def _after_record_text(data: SweepData) -> str:
    """What a run does once its record has ended, with the records' lengths where the sweep kept them."""
    text = ("; once a record has ended the ground is at rest (zero acceleration) and the run goes on to its "
            "duration")
    meta = data.record_metadata
    if meta and meta["records"]:
        lengths = {label: float(m["duration_s"]) for label, m in meta["records"].items()}
        short = min(lengths, key=lengths.get)
        run = float(data.scenario["simulation"]["duration_s"])
        text += (f" (records {min(lengths.values()):.1f}–{max(lengths.values()):.1f} s long, the shortest "
                 f"{short}; each run {run:g} s")
        start = data.earthquake_start_s
        if start is not None:
            longer = sorted(label for label, d in lengths.items() if start + d > run)
            text += f"; the records start at {start:.2f} s"
            if longer:
                text += (f", so the last part of {len(longer)} of them, after the run's end, is not run: "
                         f"{', '.join(longer)}")
        text += ")"
    return text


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


def compute_report(sweep: str | Path, *, limits: list[Limit] | None = None, at_g: list[float] | None = None,
                   n_bootstrap: int = N_BOOTSTRAP, im: str | None = None, at_ag_g: list[float] | None = None,
                   spectrum_type: int = 1) -> Report:
    """A sweep's thresholds and fragility fits, in memory: what ``ttbsim report`` writes, before it is written.

    Parameters
    ----------
    sweep
        The HDF5 file ``ttbsim sweep`` wrote.
    limits
        The limits to judge (default: ``ttbsim.indicators.limits.LIMITS``, the unloading ones on the
        evaluated and the raw peaks). Under earthquake only the running-safety ones are judged.
    at_g
        Vertical PGAs, g, at which to give the fragility's probability (default: each tested amplitude).
    n_bootstrap
        Resamples of the cluster bootstrap over the events.
    im
        The intensity measure of the IDA's second view (``ttbsim.excitation.intensity.MEASURES``; default:
        the most efficient per limit).
    at_ag_g, spectrum_type
        Horizontal design ground accelerations, g, converted to vertical PGAs by EN 1998-1's spectrum
        type (``ttbsim.excitation.design``) and added to ``at_g``.

    Returns
    -------
    Report
        ``thresholds`` per record and limit, ``fragilities`` (the stripes' fits) and ``idas`` (the IDA
        fits, θ and β with their intervals) per limit and speed, and the sweep's data.

    Raises
    ------
    TtbsimError
        For a file without the columns the limits need, or a bad ``at_g`` or ``im``.
    """
    from ttbsim.indicators.limits import LIMITS, with_raw_unloading

    sweep = Path(sweep)
    limits = with_raw_unloading(LIMITS) if limits is None else limits
    data = read_sweep_file(sweep)
    missing = sorted({lim.key for lim in limits if data.rows and lim.key not in data.rows[0]})
    if missing:
        raise TtbsimError(f"'{sweep}' has no summary column {', '.join(missing)} (made by ttbsim "
                          f"{data.attrs.get('ttbsim_version', '?')}); run the sweep again with this version")
    if at_g is not None and (not at_g or any(not (math.isfinite(a) and a > 0) for a in at_g)):
        raise TtbsimError("--at needs one or more finite PGAs > 0 in g, e.g. --at 0.2,0.4")
    if im is not None and im not in MEASURES:
        raise TtbsimError(f"--im '{im}' is not an intensity measure ttbsim computes; use one of "
                          f"{', '.join(MEASURES)}")
    if im is not None and im != "pga" and data.record_metadata is None:
        raise TtbsimError(f"'{sweep}' holds no measures of its records (made by ttbsim "
                          f"{data.attrs.get('ttbsim_version', '?')}); run `ttbsim sweep` on it again with this "
                          "version (it re-assembles the finished jobs) or leave out --im")
    design = [(vertical_design_pga_g(ag, spectrum_type), conversion_text(ag, spectrum_type)) for ag in at_ag_g or []]
    if design:
        at_g = sorted(set((at_g or []) + [a for a, _ in design]))
    judged = safety(limits)  # under earthquake: the running-safety limits alone
    thresholds = compute_thresholds(data, judged)
    fragilities = compute_fragilities(data.rows, judged, data.speeds(), BASELINE, at_g, n_bootstrap,
                                      ida_report.record_events(data.rows, data.record_metadata))
    idas = ida_report.compute_ida(data.rows, judged, data.speeds(), BASELINE, data.record_metadata, n_bootstrap)
    failed = [r for r in data.rows if r["status"] != "done"]
    missing_records = json.loads(str(data.attrs.get("missing_records", "[]")))
    return Report(data, judged, thresholds, fragilities, [], failed, missing_records, at_g is not None, limits, idas,
                  im, design)


def write_report(report: Report, *, out_dir: str | Path, history_jobs: list[str] | None = None) -> list[Path]:
    """A computed report into a folder: report.md, report.html, thresholds.csv, fragility.csv, ida.csv,
    crossings.csv, peaks.csv and the figures.

    Written into a temporary folder beside it and moved in at the end, so that a report that fails
    half-way leaves nothing that looks like one.

    Parameters
    ----------
    report
        What :func:`compute_report` returned.
    out_dir
        The folder to write.
    history_jobs
        The jobs whose histories to draw (default: the first record's lowest, middle and highest amplitude).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise TtbsimError(f"-o '{out_dir}' is a file; give a folder for the report")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=out_dir.name + ".", suffix=".tmp", dir=out_dir.parent))
    try:
        written = _write(report, tmp, history_jobs)
        out_dir.mkdir(exist_ok=True)
        files = []
        for path in written:
            target = out_dir / path.name
            os.replace(path, target)
            files.append(target)
        return files
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def build_report(sweep: str | Path, *, out_dir: str | Path | None = None, limits: list[Limit] | None = None,
                 history_jobs: list[str] | None = None, at_g: list[float] | None = None,
                 n_bootstrap: int = N_BOOTSTRAP, im: str | None = None, at_ag_g: list[float] | None = None,
                 spectrum_type: int = 1) -> list[Path]:
    """The report of a sweep file: :func:`compute_report`, then :func:`write_report`.

    Parameters
    ----------
    sweep
        The HDF5 file ``ttbsim sweep`` wrote.
    out_dir
        The folder to write (default: SWEEP-report beside the file).
    limits, at_g, n_bootstrap, im, at_ag_g, spectrum_type
        As :func:`compute_report`.
    history_jobs
        As :func:`write_report`.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    sweep = Path(sweep)
    out_dir = Path(out_dir) if out_dir is not None else sweep.with_name(sweep.stem + "-report")
    if out_dir.exists() and not out_dir.is_dir():
        raise TtbsimError(f"-o '{out_dir}' is a file; give a folder for the report")
    report = compute_report(sweep, limits=limits, at_g=at_g, n_bootstrap=n_bootstrap, im=im, at_ag_g=at_ag_g,
                            spectrum_type=spectrum_type)
    return write_report(report, out_dir=out_dir, history_jobs=history_jobs)


def _write(report: Report, out_dir: Path, history_jobs: list[str] | None) -> list[Path]:
    data, judged, limits = report.data, report.limits, report.all_limits
    thresholds, fragilities, idas, im = report.thresholds, report.fragilities, report.idas, report.im
    records = data.records()
    colours = record_colours(records)
    files: list[Path] = []
    # CSVs
    fixed = ("job", "record", "event", "amplitude_g", "seed", "speed_kmh", "status", "message")
    peak_cols = [c for c in data.rows[0] if c not in fixed]
    _write_csv(out_dir / "peaks.csv", ["job", "record", "amplitude_g", "seed", "speed_kmh", "status", *peak_cols,
                                       "message"],
               [[r["job"], r["record"], r["amplitude_g"], r["seed"], f"{float(r['speed_kmh']):g}", r["status"],
                 *("" if r["status"] != "done" else f"{float(r[c]):.6g}" for c in peak_cols), r["message"]]
                for r in data.rows])
    _write_csv(out_dir / "thresholds.csv", THRESHOLD_COLUMNS,
               [_threshold_csv_row(t) for t in thresholds] + [_fragility_csv_row(r) for r in fragilities])
    _write_csv(out_dir / "fragility.csv",
               ["indicator", "limit", "unit", "speed_kmh", "pga_g", "probability", "probability_low",
                "probability_high", "fit"],
               [[r.limit.key, f"{r.limit.value:g}", r.limit.unit, f"{r.speed_kmh:g}", f"{a:g}", _num(p),
                 _num(lo), _num(hi), r.fragility.kind]
                for r in fragilities for a, p, (lo, hi) in zip(r.at_g, r.probability, r.interval)])
    _write_csv(out_dir / "ida.csv", IDA_COLUMNS, [_ida_csv_row(r, f) for r in idas for f in r.fits.values()])
    _write_csv(out_dir / "crossings.csv",
               ["indicator", "limit", "speed_kmh", "record", "event", "seed", "kind", "pga_low_g", "pga_high_g"],
               [[r.limit.key, f"{r.limit.value:g}", f"{r.speed_kmh:g}", rec, ev, seed, kind, _num(math.exp(lo)),
                 _num(math.exp(hi))]
                for r in idas for rec, ev, seed, kind, lo, hi in zip(r.crossings.records, r.crossings.events,
                                                                      r.crossings.seeds, r.crossings.kinds,
                                                                      r.crossings.low, r.crossings.high)])
    files += [out_dir / "peaks.csv", out_dir / "thresholds.csv", out_dir / "fragility.csv", out_dir / "ida.csv",
              out_dir / "crossings.csv"]
    # figures
    figures: list[tuple[str, Path]] = []
    speeds = data.speeds()
    for peak in dict.fromkeys(lim.indicator for lim in limits):  # one figure per limited indicator (and speed)
        key = peak.summary
        unit = "" if peak.display_unit == "-" else f", {peak.display_unit}"
        label = f"{peak.label} over the train, {'evaluated' if peak.evaluated else 'raw'}{unit}"
        for speed in speeds:
            curves = _peak_curves(data, key, speed)
            lims = [lim for lim in judged if lim.key == key]  # the others are information under earthquake
            at = "" if len(speeds) == 1 else f" at {speed:g} km/h"
            median = " (median over the irregularity seeds)" if len(data.seeds()) > 1 else ""
            name = peak.short if len(speeds) == 1 else f"{peak.short}-{speed:g}kmh"
            figures.append((label + at, peaks_figure(out_dir / f"{name}.png", curves, lims, label, peak.display_scale,
                                                     colours, f"{label} against amplitude{at}{median}")))
    for peak in (PEAK[name] for name in INFORMATION_PEAKS):  # suspension travel: information, no limit yet
        if not data.rows or peak.summary not in data.rows[0]:
            continue
        label = f"{peak.label} over the train, raw, {peak.display_unit}"
        for speed in speeds:
            at = "" if len(speeds) == 1 else f" at {speed:g} km/h"
            name = peak.short if len(speeds) == 1 else f"{peak.short}-{speed:g}kmh"
            figures.append((label + at, peaks_figure(out_dir / f"{name}.png", _peak_curves(data, peak.summary, speed),
                                                     [], label, peak.display_scale, colours,
                                                     f"{label} against amplitude{at}")))
    for i, lim in enumerate(judged):
        own = [r for r in fragilities if r.limit is lim]
        title = f"fragility: P({lim.label} > {lim.shown()}) against PGA"
        figures.append((title, fragility_figure(out_dir / f"fragility-{i + 1}-{lim.indicator.short}.png", own, title)))
    for i, r in enumerate(idas):
        shown = ["pga"]
        other = im if im is not None else r.best
        if other is not None and other != "pga" and other in r.fits:
            shown.append(other)
        at = "" if len(speeds) == 1 else f" at {r.speed_kmh:g} km/h"
        title = f"IDA fragility: P({r.limit.label} > {r.limit.shown()}){at}"
        name = f"ida-{judged.index(r.limit) + 1}-{r.limit.indicator.short}" + ("" if len(speeds) == 1
                                                                              else f"-{r.speed_kmh:g}kmh")
        figures.append((title, ida_figure(out_dir / f"{name}.png", r, shown, title)))
    if len(speeds) > 1 and any(r.fragility.fitted for r in fragilities):
        title = "running safety: median PGA of exceeding each limit against speed"
        figures.append((title, speed_figure(out_dir / "fragility-speeds.png", fragilities, title)))
    jobs = history_jobs if history_jobs is not None else default_history_jobs(data)
    series, window = _histories(data, jobs)
    if series:
        figures.append(("time histories of chosen jobs",
                        histories_figure(out_dir / "histories.png", series, window)))
    files += [p for _, p in figures]
    # text
    report = replace(report, figures=figures)
    markdown = _markdown(report)
    write_text(out_dir / "report.md", markdown)
    write_text(out_dir / "report.html", _html(markdown, report.figures))
    files += [out_dir / "report.md", out_dir / "report.html"]
    return files


@dataclass(frozen=True)
class Report:
    """What the report's text is written from."""

    data: SweepData
    limits: list[Limit]
    thresholds: list[Threshold]
    fragilities: list[FragilityResult]
    figures: list[tuple[str, Path]]
    failed: list[dict]
    missing: list[str]
    explicit_at: bool
    all_limits: list[Limit]  # the judged ones (running safety) and those judged without earthquake only
    idas: list = field(default_factory=list)    # ttbsim.report.ida.IdaResult per judged limit and speed
    im: str | None = None                        # the IDA's second measure (None: the most efficient)
    design: list = field(default_factory=list)  # (vertical PGA, its EN 1998-1 conversion) of --at-ag

    def conclusions(self) -> list[str]:
        """One sentence per limit (per limit and speed, the fragility's, when there are several seeds or
        speeds): each rests only on jobs that finished and computed the indicator."""
        if self.data.multi:
            return [sentence(r, self.explicit_at) for r in self.fragilities]
        return [conclusion(lim, [t for t in self.thresholds if t.limit is lim]) for lim in self.limits]

    def fragility_sentences(self) -> list[str]:
        return [sentence(r, self.explicit_at) for r in self.fragilities]

    def fragility_table(self) -> tuple[list[str], list[list[str]]]:
        at = self.fragilities[0].at_g if self.fragilities else ()
        same = all(r.at_g == at for r in self.fragilities)
        header = ["limit", "speed", "jobs", "fit"] + ([f"P at {a:g} g" for a in at] if same else [])
        rows = []
        for r in self.fragilities:
            row = [f"{r.limit.label} > {r.limit.shown()}", f"{r.speed_kmh:g} km/h", counts_text(r.fragility),
                   describe(r.fragility)]
            if same:
                row += [probability_text(r, i) for i in range(len(at))]
            rows.append(row)
        return header, rows


def _peak_curves(data: SweepData, key: str, speed: float) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per record at one speed: the peak against amplitude (the 0-g point the baseline), the median
    over the seeds where there are several (NaN where no seed's job finished)."""
    curves = {}
    for record in data.records():
        own = [r for r in data.rows if r["record"] == record and float(r["speed_kmh"]) == speed]
        if any(r["status"] == "done" for r in own):
            own = [*[b for b in data.baselines() if float(b["speed_kmh"]) == speed], *own]  # the 0-g points
        amps = sorted({float(r["amplitude_g"]) for r in own})
        values = []
        for a in amps:
            done = [float(r[key]) for r in own if float(r["amplitude_g"]) == a and r["status"] == "done"]
            done = [v for v in done if not math.isnan(v)]
            values.append(float(np.median(done)) if done else np.nan)
        curves[record] = (np.array(amps), np.array(values))
    return curves


THRESHOLD_COLUMNS = ["record", "seed", "speed_kmh", "indicator", "limit", "unit", "source", "kind", "threshold_g",
                     "tested_g", "excluded_g", "theta_g", "theta_low_g", "theta_high_g", "beta", "beta_low",
                     "beta_high", "jobs", "exceeding", "not_finished", "floor", "exceeded_at_g"]


def _num(x: float, digits: int = 4) -> str:
    return "" if math.isnan(x) else f"{x:.{digits}g}"


def _threshold_csv_row(t: Threshold) -> list[object]:
    return [t.record, t.seed, "" if t.speed_kmh is None else f"{t.speed_kmh:g}", t.limit.key, f"{t.limit.value:g}",
            t.limit.unit, t.limit.source, t.kind, "" if math.isnan(t.amplitude_g) else f"{t.amplitude_g:.4f}",
            " ".join(f"{a:g}" for a in t.tested), " ".join(f"{a:g}" for a in t.excluded),
            "", "", "", "", "", "", "", "", "", "", _num(t.exceeded_at_g)]


def _fragility_csv_row(r: FragilityResult) -> list[object]:
    """A fragility as a row of thresholds.csv: kind fragility-fit (or -none-exceed, -all-exceed, ...), over
    every record and seed of its speed."""
    f = r.fragility
    return ["all", "all", f"{r.speed_kmh:g}", r.limit.key, f"{r.limit.value:g}", r.limit.unit, r.limit.source,
            f"fragility-{f.kind}", "", " ".join(f"{a:g}" for a in f.amplitudes_g), "",
            _num(f.theta_g), _num(f.theta_interval_g[0]), _num(f.theta_interval_g[1]), _num(f.beta),
            _num(f.beta_interval[0]), _num(f.beta_interval[1]), int(f.trials.sum()), int(f.exceed.sum()),
            int(f.excluded.sum()), _num(f.floor), ""]


IDA_COLUMNS = ["indicator", "limit", "unit", "speed_kmh", "measure", "measure_unit", "fit", "theta", "theta_low",
               "theta_high", "beta", "beta_low", "beta_high", "beta_record", "beta_record_low", "beta_record_high",
               "beta_seed", "sufficiency_slope", "sufficiency_p", "records", "events", "seeds", "values", "censored",
               "not_reached"]


def _ida_csv_row(r, f) -> list[object]:
    """One IDA fit (ttbsim.ida.IdaFragility) of one limit, speed and measure as a row of ida.csv."""
    return [r.limit.key, f"{r.limit.value:g}", r.limit.unit, f"{r.speed_kmh:g}", f.measure, MEASURES[f.measure].unit,
            f.kind, _num(f.theta), _num(f.theta_interval[0]), _num(f.theta_interval[1]), _num(f.beta),
            _num(f.beta_interval[0]), _num(f.beta_interval[1]), _num(f.beta_record), _num(f.beta_record_interval[0]),
            _num(f.beta_record_interval[1]), _num(f.beta_seed), _num(f.sufficiency_slope), _num(f.sufficiency_p),
            f.n_records, f.n_events, f.n_seeds, f.n_crossings, f.n_censored, f.n_not_reached]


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
        elif peak.reduction in ("mtvv", "vdv"):
            out.append((peak.label, f"{peak.description}; Wk as ttbsim.indicators.ride builds it (background "
                                    "knowledge, to be checked)"))
        elif peak.reduction == "sperling":
            out.append((peak.label, "one-third-octave bands 0.5–31.6 Hz of the car-body acceleration, the GB 5599 "
                                    "line formula per band (ttbsim.indicators.ride)"))
        else:
            out.append((peak.label, "raw: every step of the analysis window, unfiltered"))
    return out


#: Peaks the report plots against amplitude as information (no limit is judged on them yet).
INFORMATION_PEAKS = ("secondary_stroke_max", "secondary_stroke_min", "primary_stroke_max", "primary_stroke_min")

#: What a vertical planar model can and cannot conclude, said in every report.
def scope(stops: bool) -> str:
    """What a vertical planar model can and cannot conclude, said in every report (``stops``: the
    sweep's suspensions meet bump stops)."""
    travel = ("The suspensions meet bump stops beyond their travel; their clearances and stop laws are typical "
              "values, to be checked against the vehicle's drawings, and where the stops are struck they decide "
              "the result." if stops else
              "The suspensions are linear, without travel limits (train.bump_stops = \"none\"): where the strokes "
              "(figures) exceed a real suspension's travel to its stops, the results there are outside the "
              "model's validity.")
    return ("The model is vertical and planar: both wheels of an axle unload together, and there is no lateral "
            "motion, flange contact or wheel climb. It can show wheel unloading (the load reduction ratio against "
            "the ladder of the standards), contact loss (the axle force at zero), how long the wheels are off the "
            "rail and how high they lift (against the flange height); it cannot show flange climb or lateral "
            f"derailment, so no result below is a derailment verdict. {travel} Traffic (EN 1990 A2, wheel–rail "
            "force) and comfort limits are checks of normal running: they are judged on the jobs without "
            "earthquake only.")


def _has_stops(data: SweepData) -> bool:
    """Whether the sweep's suspensions met bump stops (a sweep written before ttbsim had them: no)."""
    return data.scenario.get("train", {}).get("bump_stops", "none") != "none"


def _situation_of(data: SweepData, lim: Limit) -> str | None:
    """Why ``lim`` gives no verdict on the sweep's jobs without earthquake (None: it does)."""
    sc = data.scenario
    return not_judged(lim, False, float(sc["damping"]["ratio"]), "girder" in sc["damping"]["layers"])


def _baseline_lines(data: SweepData, limits: list[Limit]) -> list[list[str]]:
    """Per limit: the no-earthquake jobs' value and whether the irregularity alone exceeds it (over the
    seeds and speeds, their range and how many exceed), where the limit is judged without earthquake."""
    bases = data.baselines()
    if not bases:
        return []
    rows = []
    done = [b for b in bases if b["status"] == "done"]
    for lim in limits:
        head = f"{lim.label} > {lim.shown()} ({SITUATIONS[lim.situation]})"
        if not done:
            rows.append([head, "", f"the baseline did not finish: {bases[0]['message']}"])
            continue
        values = [v for v in (lim.value_in(b) for b in done) if not math.isnan(v)]
        if not values:
            rows.append([head, "", "not computed (no such indicator in this sweep, e.g. no car body with the "
                                   "moving-force train)"])
            continue
        p = lim.indicator
        unit = "" if p.display_unit == "-" else p.display_unit

        def shown(v: float) -> str:
            return f"{v * p.display_scale:.3g}"

        why = _situation_of(data, lim)
        if len(values) == 1:
            value = values[0]
            verdict = ("exceeded by the irregularity alone" if lim.exceeded_by(value)
                       else f"within it ({value / lim.value:.0%} of the limit)" if lim.value > 0 else "within it")
            rows.append([head, f"{shown(value)} {unit}".strip(), why or verdict])
            continue
        over = sum(lim.exceeded_by(v) for v in values)
        text = f"{shown(min(values))}–{shown(max(values))} {unit}".strip() + f" over {len(values)} jobs"
        verdict = (f"exceeded by the irregularity alone in {over} of {len(values)}" if over else
                   f"within it in all {len(values)}" + (f" (at most {max(values) / lim.value:.0%} of the limit)"
                                                         if lim.value > 0 else ""))
        rows.append([head, text, why or verdict])
    not_done = len(bases) - len(done)
    if not_done and done:
        rows.append(["", "", f"{not_done} of {len(bases)} jobs without earthquake did not finish"])
    return rows


def _information_lines(data: SweepData) -> list[str]:
    """Under earthquake, what is information and not a verdict: the deck acceleration as a multiple of
    the PGA, and the largest suspension strokes."""
    quake = [r for r in data.rows if r["record"] != BASELINE and r["status"] == "done"
             and float(r["amplitude_g"]) > 0]
    out = []
    key = "midspan_acceleration_max_evaluated_m_s2"
    if quake and key in quake[0]:
        ratio = np.array([float(r[key]) / (float(r["amplitude_g"]) * GRAVITY_M_S2) for r in quake])
        ratio = ratio[np.isfinite(ratio)]
        if len(ratio):
            out.append(f"deck (girder midspan) acceleration, evaluated: {np.min(ratio):.2f}–{np.max(ratio):.2f} × PGA "
                       f"over {len(ratio)} jobs (median {np.median(ratio):.2f}): the girder's amplification of the "
                       "ground motion, not a check of EN 1990 A2 (a traffic check, judged without earthquake)")
    ride = ("carbody_mtvv_m_s2", "carbody_vdv_m_s1_75")
    if quake and all(c in quake[0] for c in ride):
        mtvv, vdv = (np.array([float(r[c]) for r in quake]) for c in ride)
        if np.isfinite(mtvv).any() and np.isfinite(vdv).any():
            out.append(f"car-body ride under the earthquake, a transient: MTVV {np.nanmin(mtvv):.2f}–"
                       f"{np.nanmax(mtvv):.2f} m/s², VDV {np.nanmin(vdv):.2f}–{np.nanmax(vdv):.2f} m/s^1.75 "
                       "(ISO 2631-1 §6.3, Wk-weighted; "
                       "these, not the Sperling index, which is defined for stationary signals, are what a transient "
                       "calls for; comfort is information, not a verdict)")
    for name, what in (("secondary_stroke", "secondary"), ("primary_stroke", "primary")):
        cols = (f"{name}_max_m", f"{name}_min_m")
        if quake and all(c in quake[0] for c in cols):
            compr = max(float(r[cols[0]]) for r in quake)
            ext = min(float(r[cols[1]]) for r in quake)
            worst = max(quake, key=lambda r: max(float(r[cols[0]]), -float(r[cols[1]])))
            out.append(f"{what} suspension stroke: up to {1e3 * compr:.1f} mm in compression and {-1e3 * ext:.1f} mm "
                       f"in extension from the static state (largest in {worst['job']})"
                       + ("" if _has_stops(data) else "; the suspension is linear, without stops"))
    return out


def _scenario_axes(data: SweepData) -> list[tuple[str, str]]:
    seeds, speeds = data.seeds(), data.speeds()
    out = []
    if len(seeds) > 1:
        out.append(("irregularity samples", f"{len(seeds)} seeds ({_ranges(seeds)}), one profile each"))
    if len(speeds) > 1:
        out.append(("speeds", ", ".join(f"{v:g}" for v in speeds) + " km/h"))
    return out


def _ranges(values: list[int]) -> str:
    """[1, 2, 3, 7] -> '1–3, 7'."""
    out, start = [], values[0]
    for prev, cur in zip(values, values[1:] + [None]):
        if cur is None or cur != prev + 1:
            out.append(f"{start}" if start == prev else f"{start}–{prev}")
            start = cur
    return ", ".join(out)


TITLE = "Wheel unloading and contact loss under vertical earthquakes (running safety)"

FRAGILITY_METHOD = (
    "Every finished job at a speed is one trial at its PGA (records × irregularity seeds); the probability "
    "of exceeding a limit is fitted by P(a) = p0 + (1 − p0) Φ(ln(a/θ)/β) by maximum likelihood on the binomial "
    "counts per amplitude (Baker 2015, Earthquake Spectra 31(1)), p0 the fraction of the jobs without "
    "earthquake that already exceed it. This fit assumes a lognormal probability of exceedance at each amplitude "
    "and counts the jobs as trials; the independent units are fewer, so its intervals come from {n} fits of a "
    "cluster bootstrap over the events, then the records within them (each with all its jobs): the basic "
    "intervals of ln θ and ln β, widened by √(G/(G − 1)) over G events, and for the band the pointwise "
    "5–95 % percentiles of the resampled curves. "
    "Jobs that did not finish are left out and counted. A P marked \"fit's tail\" is at an amplitude below the "
    "lowest at which any job exceeded the limit: no job there exceeds it, and the number is the fitted lognormal's, "
    "not an observed fraction; where no job exceeds at the amplitude (or at the tested one above it), the "
    "Clopper–Pearson 95 % upper bound over the independent events is what the data show.")


IDA_HEADER = ["limit", "speed", "measure", "θ (90 % interval)", "β", "β_record", "β_seed"]


def _ida_table(rp: Report) -> tuple[list[str], list[list[str]]]:
    """The IDA fits' table, with P of the PGA fit at --at (and --at-ag) when they were given."""
    at = rp.fragilities[0].at_g if rp.explicit_at and rp.fragilities else ()
    header = IDA_HEADER + [f"P at {a:g} g" for a in at] + ["from"]
    return header, ida_report.table_rows(rp.idas, rp.im, at)


def _events_text(data: SweepData) -> str:
    """The records grouped by their earthquake, with where the grouping comes from."""
    events = ida_report.record_events(data.rows, data.record_metadata)
    meta = data.record_metadata
    groups: dict[str, list[str]] = {}
    for record in data.records():
        groups.setdefault(events.get(record, record), []).append(record)
    source = ("the events are read from each record's header (PEER line 2), or named in the sweep file's events table"
              if meta else "the sweep file holds no record metadata (written before ttbsim kept it): every record "
                           "counts as its own event, which overstates the independent evidence")
    return (f"{len(groups)} events, {len(data.records())} records ({source}): "
            + "; ".join(f"{e} ({', '.join(rs)})" for e, rs in groups.items()))


def _periods_text(data: SweepData) -> str:
    meta = data.record_metadata
    if not meta:
        return ""
    p = meta["periods_s"]
    return (f"The spectral measures are read at the model's own periods: the car body's bounce, "
            f"{p['carbody']:.3f} s ({1 / p['carbody']:.2f} Hz, the first car on a rigid track), and the girder's first "
            f"vertical mode, {p['girder']:.3f} s ({1 / p['girder']:.2f} Hz, `ttbsim modes`).")


def _design_lines(rp: Report) -> list[str]:
    if not rp.design:
        return []
    return [f"The design hazard as vertical PGAs ({DESIGN_SOURCE}): " + "; ".join(t for _, t in rp.design) + "."]


def _ida_markdown(rp: Report) -> list[str]:
    lines = ["", "## IDA: each record's intensity at first exceedance", "", ida_report.METHOD, "",
             _events_text(rp.data) + ".", ""]
    periods = _periods_text(rp.data)
    if periods:
        lines += [periods, ""]
    lines += [f"- {ida_report.sentence(r, rp.im)}" for r in rp.idas] + [""]
    header, rows = _ida_table(rp)
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    header, ranking = ida_report.ranking_rows(rp.idas)
    if len(ranking) > 1 and len(header) > 1:
        lines += ["", "### Which intensity measure predicts", "",
                  "Efficiency: β of ln IM* (the Arias intensity's halved: it grows as the square of the scale "
                  "factor), the smallest in bold. Sufficiency with respect to the scale factor (Luco & Cornell "
                  "2007): the slope of the residual of ln IM* on ln SF, the scale factor that brings each record to "
                  "the fitted median θ (one point per record, its seeds' mean), with its two-sided p-value; a slope "
                  "near 0 with a large p says the measure's threshold does not depend on how much a record had to be "
                  "scaled.", ""]
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(row) + " |" for row in ranking]
    return lines


def _markdown(rp: Report) -> str:
    data, limits = rp.data, rp.limits
    lines = ["# " + TITLE, "", *_header(data), "", "## What this model can conclude", "", scope(_has_stops(data)), "",
             "## Scenario", ""]
    lines += [f"- **{k}**: {v}" for k, v in _scenario_lines(data) + _scenario_axes(data)]
    lines += ["", "## How the indicators are evaluated", ""]
    lines += [f"- **{k}**: {v}" for k, v in _evaluation_lines(data, rp.all_limits)]
    baseline = _baseline_lines(data, rp.all_limits)
    if baseline:
        finished = any(b["status"] == "done" for b in data.baselines())
        lines += ["", "## Without earthquake (the baseline)", "",
                  "The sweep's jobs without earthquake: what the track irregularity alone does, and the only "
                  "jobs on which the traffic and comfort limits are judged. "
                  + ("They are each record's point at 0 g in the thresholds, and the floor of the fragility curves."
                     if finished else "None finished, so the thresholds have no point at 0 g."),
                  "", "| limit | without earthquake | |", "|---|---|---|"]
        lines += ["| " + " | ".join(row) + " |" for row in baseline]
    proof_rows = _time_step_rows(data)
    if proof_rows:
        lines += ["", "## Time step", "", _sentence(_time_step_text(data)) + ".", "",
                  "| time step | largest change | indicator | agrees | wall time |", "|---|---|---|---|---|"]
        lines += ["| " + " | ".join(row) + " |" for row in proof_rows]
    lines += ["", "## Conclusions (running safety under earthquake)", ""]
    lines += [f"- {c}" for c in rp.conclusions()]
    information = _information_lines(data)
    if information:
        lines += ["", "## Information under earthquake (no verdict)", ""]
        lines += [f"- {_sentence(x)}." for x in information]
    lines += _ida_markdown(rp)
    lines += ["", "## Fragility on the stripes (maximum likelihood)", "", FRAGILITY_METHOD.format(n=_n_bootstrap(rp)),
              ""]
    lines += [*_design_lines(rp), ""] if rp.design else []
    if not data.multi:
        lines += [f"- {c}" for c in rp.fragility_sentences()] + [""]
    header, rows = rp.fragility_table()
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    lines += ["", "## Thresholds", "",
              "Lowest amplitude at which the peak over the whole train exceeds the limit, interpolated "
              "linearly between the tested amplitudes (a count of events, which has nothing between its "
              "integers, as the bracket of the last amplitude without the event and the first with it)"
              + (", for each irregularity seed (the table: their spread)." if len(data.seeds()) > 1 else "."), ""]
    header = ["record", *[f"{lim.label} > {lim.shown()}" for lim in limits]]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in threshold_rows(data, limits, rp.thresholds)]
    lines += ["", "Limits, their design situations and sources:", ""]
    lines += [f"- {lim.label} {lim.shown()} ({SITUATIONS[lim.situation]}): {lim.source}" for lim in rp.all_limits]
    lines += ["", "## Figures", ""]
    lines += [f"![{label}]({path.name})" for label, path in rp.figures]
    lines += ["", "## Failed or missing jobs", ""]
    if rp.failed or rp.missing:
        lines += [f"- record not on disk, not run: {m}" for m in rp.missing]
        lines += [f"- `{r['job']}`: {r['status']} — {r['message']}" for r in rp.failed]
        lines += ["", "These are left out of the thresholds and the fragility, not counted as zero."]
    else:
        lines.append("None: every job of the sweep finished.")
    return "\n".join(lines) + "\n"


def _n_bootstrap(rp: Report) -> int:
    return max((r.fragility.n_bootstrap for r in rp.fragilities), default=N_BOOTSTRAP) or N_BOOTSTRAP


#: The HTML report's page around the rendered Markdown.
HTML_PAGE = ("<!doctype html><html><head><meta charset='utf-8'><title>ttbsim report</title><style>"
             "body{{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}}"
             "table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:.25em .6em}}"
             "img{{max-width:100%}}</style></head><body>\n{body}</body></html>\n")


def _html(markdown: str, figures: list[tuple[str, Path]]) -> str:
    """report.md rendered as CommonMark with tables (markdown-it-py, which rich already depends on), so that
    the HTML says what the Markdown means; raw HTML in the text is escaped, and the figures are embedded
    as data URIs, so the page stands alone."""
    from markdown_it import MarkdownIt

    renderer = MarkdownIt("commonmark", {"html": False}).enable("table")
    body = renderer.render(markdown)
    for _, path in figures:
        b64 = base64.b64encode(path.read_bytes()).decode()
        body = body.replace(f'src="{html.escape(path.name)}"', f'src="data:image/png;base64,{b64}"')
    return HTML_PAGE.format(body=body)
