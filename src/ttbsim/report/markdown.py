"""The text of a report: :class:`~ttbsim.report.compute.Report` → Markdown (report.md).

Every sentence is written from the computed report and claims only what it holds: the design
situation of each limit (ttbsim.indicators.limits), the scope of the model (stops or none), the
proof of the time step, and each fit with its qualifiers (ttbsim.report.fragility, ttbsim.report.ida).
"""

from __future__ import annotations

import json
import math
import time

import numpy as np

from ttbsim import __version__
from ttbsim.channels import CHANNEL
from ttbsim.constants import GRAVITY_M_S2
from ttbsim.convergence.rules import batched, proof_rows
from ttbsim.excitation.design import SOURCE as DESIGN_SOURCE
from ttbsim.excitation.spectra import SPECTRA
from ttbsim.fragility import N_BOOTSTRAP
from ttbsim.indicators.evaluation import evaluations
from ttbsim.indicators.limits import SITUATIONS, Limit, not_judged
from ttbsim.report import ida as ida_report
from ttbsim.report.compute import Report, threshold_rows, time_step_proof
from ttbsim.sweep.file import BASELINE, SweepData
from ttbsim.sweep.search import limit_label
from ttbsim.sweep.spec import exact_text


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
    speed = f"{exact_text(speeds[0])} km/h" if len(speeds) == 1 else "the speeds below"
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


def _time_step_text(data: SweepData) -> str:
    proof = time_step_proof(data)
    if proof is None:
        return "as given (not proven by `ttbsim converge`)"
    text = (f"proven by `ttbsim converge` on {', '.join(proof['labels'])} (the highest amplitude of each record): "
            f"the largest of {', '.join(f'{t:g}' for t in proof['time_steps_s'])} s whose indicators all stay "
            f"within {100 * proof['tolerance']:g} % of the finest, the lift-off events the same (table below)")
    ends = proof.get("ends_s") or {}
    if ends:
        coarsest = proof["recommended_s"] == proof["time_steps_s"][-1]
        ran = {str(r["job"]): float(r.get("duration_s", math.nan)) for r in data.rows}
        longer = sorted(k for k, end in ends.items() if ran.get(k, end) > end + 1e-9)  # run again, unsettled
        text += (f"; the candidates ran each job to the end the sweep's rule gave it at the coarsest "
                 f"({min(ends.values()):g}–{max(ends.values()):g} s), "
                 + ("the windows the jobs run" if coarsest else "which the jobs, at a finer step, may run past")
                 + (f", but for {len(longer)} that ended unsettled and ran again for longer, past the window the "
                    f"proof covered: {', '.join(longer)}" if coarsest and longer else ""))
    fine = proof.get("fine_time_step_s")
    if proof.get("refine"):
        margin = data.scenario.get("simulation", {}).get("refine_margin", 0.25)
        text += (f"; each candidate coarser than the finest was run refined at the finest where an axle force "
                 f"fell below {margin:g} of its static load (`simulation.fine_time_step_s`), and the jobs ran "
                 + (f"at {proof['recommended_s']:g} s refined at {fine:g} s so" if fine else
                    f"at {proof['recommended_s']:g} s throughout"))
    return text


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:]


def _time_step_rows(data: SweepData) -> list[list[str]]:
    """One row per candidate of the proof (ttbsim.convergence.proof_rows), the step used marked."""
    proof = time_step_proof(data)
    if proof is None:
        return []
    steps = proof["time_steps_s"]
    return [[dt + (" (used)" if steps[i] == proof["recommended_s"] else ""), worst, key, agrees, f"{wall} s"]
            for i, (dt, worst, key, agrees, wall) in enumerate(proof_rows(proof))]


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
        out.append(("speeds", ", ".join(map(exact_text, speeds)) + " km/h"))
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
    "earthquake that already exceed it: θ is the PGA at which the curve is halfway from p0 to 1, "
    "P(θ) = p0 + (1 − p0)/2 (one half where p0 = 0). Where the counts cannot identify θ and β (one amplitude, "
    "a fit that runs to a bound of its parameters, every exceedance at one amplitude) the table says why and "
    "gives no number. This fit assumes a lognormal probability of exceedance at each amplitude "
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
    header = IDA_HEADER + [f"P at {exact_text(a)} g" for a in at] + ["from"]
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
    n_events, n_records = len(groups), len(data.records())
    return (f"{n_events} event{'s' * (n_events != 1)}, {n_records} record{'s' * (n_records != 1)} ({source}): "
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


def search_text(rp: Report) -> str:
    """What a bracketing sweep ran and what its crossings rest on ("" for a sweep of the whole grid)."""
    data = rp.data
    if not data.searched:
        return ""
    bracketed = data.search_limits
    ran = sum(1 for r in data.rows if r["record"] != BASELINE)
    grid = int(data.attrs.get("grid_jobs", -1)) - len(data.baselines())
    text = (f"The sweep searched its amplitudes (amplitude_search = \"bracket\", ttbsim.sweep.search): each record, "
            f"seed and speed ran only at the amplitudes that bracket its first crossing of each of {len(bracketed)} "
            f"limits ({', '.join(bracketed)}) between two neighbouring amplitudes, {ran} of the grid's {grid} jobs "
            "with earthquake. Its crossings are the whole grid's where a response does not fall back below a limit "
            "between its crossing and the amplitudes run above it. In the stripes' fit below, each job it did not "
            "run counts with the outcome of the nearest amplitude below it that its record and seed ran (none: not "
            f"exceeded), the same assumption: {grid - ran} of the grid's {grid} jobs are implied so.")
    if not json.loads(str(data.attrs.get("amplitudes_g", "[]") or "[]")):
        text += (" The file does not name the grid's amplitudes (a sweep of an earlier version): the implied jobs "
                 "are those at the amplitudes some record ran.")
    other = [limit_label(lim) for lim in rp.limits if limit_label(lim) not in bracketed]
    if other:
        text += (f" The search did not bracket {', '.join(other)}: their crossings lie between the amplitudes run "
                 "for the others, which may be further apart than the grid's, and their stripes take the jobs run "
                 "alone, which the search chose by the other limits' outcomes.")
    return text


def durations_text(data: SweepData) -> str:
    """How long a settled sweep's jobs ran and what that leaves unseen ("" for a sweep whose jobs all ran
    in full, ttbsim.sweep.durations)."""
    rule = data.durations
    if rule.get("mode") != "settled":
        return ""
    full, margin = float(rule["full_s"]), float(rule["margin_s"])
    share = float(rule.get("significant_fraction", 0.0))
    quakes = [r for r in data.rows if r["record"] != BASELINE and r["status"] == "done"]
    if not quakes:
        return ("The sweep's rule was to end its jobs early (durations = \"settled\"), but no job with earthquake "
                "finished.")
    ran = np.array([float(r.get("duration_s", math.nan)) for r in quakes])
    early = ran < full - 1e-9
    if rule.get("rule") == "own":
        how = (f"Each job with earthquake ended once its own raw running-safety values (the raw LRR, contact loss, "
               f"the lift height) had grown by no more than {100 * float(rule['tolerance']):g} % for {margin:g} s"
               + (f" and its record's significant duration had ended in the run ({100 * share:g} % of its Arias "
                  "intensity)" if share else "")
               + ", checked as it ran; a batch ran until each of its jobs could end, and a job whose evaluated LRR "
               f"had not settled {margin:g} s before its end ran again for longer")
    else:  # a file of the unreleased first rule: the highest amplitude's settling set each record's end
        slack = float(rule.get("slack_s", 0.0))
        how = (f"Each record's jobs ended {margin + slack:g} s after the latest time from which none of its highest "
               "amplitude's running-safety values grew by more than "
               f"{100 * float(rule['tolerance']):g} %, and a job whose own values had not settled {margin:g} s before "
               "its end ran again for longer")
    text = (f"The jobs ended early (durations = \"settled\", ttbsim.sweep.durations). {how}: every job ran in "
            f"full or at least {margin:g} s past its own settling. {int(early.sum())} of the {len(quakes)} finished "
            f"jobs with earthquake ended before the scenario's {full:g} s")
    if early.any():
        text += f", at {np.min(ran[early]):.1f}–{np.max(ran[early]):.1f} s"
    text += (f"; the jobs with earthquake ran {100 * np.nansum(ran) / (len(quakes) * full):.0f} % of a full run's "
             "steps. A value that would have grown again after a job's end is not seen: the record's last shaking "
             "and the irregularity go on.")
    base = [r for r in data.baselines() if r["status"] == "done"]
    if base:
        worst = {key: max(float(r.get(key, math.nan)) for r in base)
                 for key in ("load_reduction_ratio_max", "load_reduction_ratio_max_evaluated", "wheel_lift_max_m")}
        text += (f" What the irregularity does alone, the jobs without earthquake show over the whole {full:g} s: at "
                 "most a raw LRR "
                 f"of {worst['load_reduction_ratio_max']:.2f}, an evaluated LRR of "
                 f"{worst['load_reduction_ratio_max_evaluated']:.2f} and a lift of "
                 f"{1e3 * worst['wheel_lift_max_m']:.1f} mm.")
    return text + (" The other values of a job that ended early are over its shorter run: the first wheelset's and "
                   "car's peaks, which the rule does not watch, the comfort indices (the Sperling index, an average "
                   "over the window, comes out higher), the deck's peaks and the suspension strokes.")


def _ida_markdown(rp: Report) -> list[str]:
    lines = ["", "## IDA: each record's intensity at first exceedance", "", ida_report.METHOD, ""]
    lines += [search_text(rp), ""] if rp.data.searched else []
    lines += [_events_text(rp.data) + ".", ""]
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


def report_markdown(rp: Report) -> str:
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
                  "| time step | largest change | indicator | agrees | "
                  + ("time, its batches summed" if batched(time_step_proof(data)) else "wall time") + " |",
                  "|---|---|---|---|---|"]
        lines += ["| " + " | ".join(row) + " |" for row in proof_rows]
    durations = durations_text(data)
    if durations:
        lines += ["", "## Durations", "", durations]
    lines += ["", "## Conclusions (running safety under earthquake)", ""]
    lines += [f"- {c}" for c in rp.conclusions()]
    information = _information_lines(data)
    if information:
        lines += ["", "## Information under earthquake (no verdict)", ""]
        lines += [f"- {_sentence(x)}." for x in information]
    lines += _ida_markdown(rp)
    lines += ["", "## Fragility on the stripes (maximum likelihood)", "", FRAGILITY_METHOD.format(n=_n_bootstrap(rp)),
              ""]
    lines += ["The trials count the jobs the amplitude search did not run with the outcomes its bracket implies "
              "(above, in the IDA section).", ""] if rp.data.searched else []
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
