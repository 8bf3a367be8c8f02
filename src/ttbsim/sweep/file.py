"""The sweep file, written and read here alone: its layout, its writer, its readers and their
compatibility with files of earlier versions.

A sweep's output (``ttbsim sweep``) is one HDF5 file:

    / attrs       sweep (its file), scenario (the base scenario, resolved, JSON), histories, missing_records,
                  plan_fingerprint, record_hashes, time_step_s, time_step_proof (JSON, "" without a proof),
                  time_step_proof_key, seeds, speeds_kmh (JSON lists or null), records (the records'
                  events and measures, JSON: ttbsim.sweep.records), amplitude_search ("grid" | "bracket"),
                  durations (JSON: {"mode": "full"}, or "settled" with rule ("own"), margin_s, full_s, tolerance,
                  significant_fraction and check_every_steps, ttbsim.sweep.durations; absent in files before it:
                  full), grid_jobs (the jobs
                  of the full grid; -1 in files before the search), search_limits (JSON, the
                  limits a bracketing sweep bracketed, "COLUMN > VALUE"), amplitudes_g (JSON, the plan's amplitudes;
                  [] in files before it), ttbsim_version, complete
    jobs/KEY/     one run's group per job (ttbsim.io.hdf5's layout), with attrs record, amplitude_g, seed,
                  speed_kmh
    summary/      the table below

and the same table as CSV beside it (:func:`write_summary_csv`). The job without earthquake of each seed
and speed is record :data:`BASELINE`. A bracketing sweep (ttbsim.sweep.search) holds the jobs it ran: a
record's amplitudes differ from seed to seed.

The summary is a table, one row per job, written as one dataset per column under ``summary/``, each
on the dimension ``job`` (a dimension scale holding the job keys), so that
``xarray.open_dataset(path, engine="h5netcdf", group="summary")`` gives one variable per column on
the dimension ``job``:

    summary/job              (n,) str   the job keys; the dimension scale
    summary/record           (n,) str   record label ("baseline" for the job without earthquake)
    summary/event            (n,) str   the record's earthquake ("" for the jobs without earthquake)
    summary/amplitude_g      (n,) f8    g
    summary/seed             (n,) i8    the irregularity's random seed
    summary/speed_kmh        (n,) f8    km/h
    summary/status           (n,) str   done | failed | missing
    summary/<peak column>    (n,) f8    ttbsim.channels.summary_peak_columns(), NaN where not computed
    summary/wall_time_s      (n,) f8    s
    summary/duration_s       (n,) f8    s   how long the job ran (shorter than the scenario's with
                                            durations = "settled", ttbsim.sweep.durations); NaN: not run
    summary/settled_s        (n,) f8    s   from when its running-safety values grew by no more than 0.5 %
                                            (ttbsim.integrate.recorder.Recorder.settled_s); NaN: not known
    summary/message          (n,) str

Each column has ``units`` (and ``description`` where it needs one). Files of ttbsim 0.1 before this
layout hold one compound dataset ``summary`` instead; :func:`read_summary` reads both.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from pydantic import ValidationError

from ttbsim import __version__
from ttbsim.channels import summary_peak_columns, summary_units, summary_values
from ttbsim.errors import TtbsimError
from ttbsim.io.atomic import atomic_path
from ttbsim.io.hdf5 import open_hdf5, write_group
from ttbsim.result import Result
from ttbsim.scenario.schema import Scenario

#: The no-earthquake job of every sweep: its record label and key.
BASELINE = "baseline"
BASELINE_KEY = "baseline_0g"
#: Summary columns from a job's peaks (ttbsim.channels.PEAKS): column -> (peak, column index or None).
SUMMARY_PEAKS = summary_peak_columns()

TEXT_COLUMNS = ("job", "record", "event", "status", "message")
INTEGER_COLUMNS = ("seed",)


@dataclass(frozen=True)
class JobRow:
    """One job's row of the summary."""

    key: str
    record: str
    amplitude_g: float
    seed: int
    speed_kmh: float
    status: str          # "done" | "failed" | "missing"
    message: str
    peaks: dict[str, float]
    wall_time_s: float
    event: str = ""      # the record's earthquake (ttbsim.sweep.records); "" for the jobs without earthquake
    duration_s: float = math.nan  # how long the job ran (simulation.duration_s, ttbsim.sweep.durations)
    settled_s: float = math.nan   # from when its running-safety values grew by no more than 0.5 %


def job_values(result: Result) -> dict[str, float]:
    """What a sweep's rounds read of a finished job (ttbsim.sweep.search, ttbsim.sweep.durations): its
    summary values, its duration, when its running-safety values settled and when its ground motion's
    significant duration ended (NaN: not known)."""
    settled, shaking = result.info.settled_s, result.info.shaking_end_s
    return {**summary_values(result.peaks), "duration_s": float(result.scenario.simulation.duration_s),
            "settled_s": math.nan if settled is None else float(settled),
            "shaking_end_s": math.nan if shaking is None else float(shaking)}


def summary_columns() -> list[str]:
    """The summary's columns, in their order (HDF5 and CSV)."""
    return ["job", "record", "event", "amplitude_g", "seed", "speed_kmh", "status", *SUMMARY_PEAKS, "wall_time_s",
            "duration_s", "settled_s", "message"]


def sweep_attributes(*, sweep: str, scenario_json: str, histories: str, missing_records: list[str],
                     plan_fingerprint: str, record_hashes: dict[str, str], time_step_s: float,
                     time_step_proof: dict | None, seeds: list[int] | None, speeds_kmh: list[float] | None,
                     records: dict, amplitude_search: str = "grid", grid_jobs: int | None = None,
                     search_limits: list[str] | None = None,
                     amplitudes_g: list[float] | None = None, durations: str = "") -> dict[str, object]:
    """The root attributes of a sweep file (the layout above), from the plan's values."""
    return {"durations": durations or json.dumps({"mode": "full"}), "amplitude_search": amplitude_search,
            "grid_jobs": -1 if grid_jobs is None else grid_jobs,
            "search_limits": json.dumps(search_limits or []), "amplitudes_g": json.dumps(amplitudes_g or []),
            "sweep": sweep, "scenario": scenario_json, "histories": histories,
            "missing_records": json.dumps(missing_records), "plan_fingerprint": plan_fingerprint,
            "record_hashes": json.dumps(record_hashes), "time_step_s": time_step_s,
            "time_step_proof": json.dumps(time_step_proof) if time_step_proof else "",
            "time_step_proof_key": (time_step_proof or {}).get("key", ""),
            "seeds": json.dumps(seeds), "speeds_kmh": json.dumps(speeds_kmh), "records": json.dumps(records)}


def job_status(group: h5py.Group) -> str | None:
    """'done' or 'failed' for a job's group written in full, None otherwise (files before the status
    attribute knew only complete = True)."""
    status = group.attrs.get("status")
    if status is not None:
        return str(status)
    return "done" if group.attrs.get("complete", False) else None


def write_sweep_file(path: Path, jobs: Iterable[tuple[tuple[str, str, float, int, float, str], Result | str | None]],
                     attrs: dict[str, object]) -> list[JobRow]:
    """Write the sweep file at ``path`` (a temporary name the caller renames): every job's group, its
    summary row and the root attributes. ``jobs`` gives, in order, each job's (key, record, amplitude g,
    seed, speed km/h, event) and its Result, or the message of a job that produced none (a str: it
    failed; None: it was not run). Returns the summary's rows."""
    rows: list[JobRow] = []
    with h5py.File(path, "w") as out:
        group = out.create_group("jobs")
        for (key, record, amplitude, seed, speed, event), result in jobs:
            if not isinstance(result, Result):
                status = "failed" if result is not None else "missing"
                rows.append(JobRow(key, record, amplitude, seed, speed, status, result or "not run",
                                   summary_values({}), float("nan"), event))
                continue
            g = group.create_group(key)
            write_group(g, result)
            # a failed job's partial peaks stay in its group, not in the summary
            peaks = summary_values(result.peaks if result.status == "done" else {})
            settled = result.info.settled_s
            rows.append(JobRow(key, record, amplitude, seed, speed, result.status, result.message, peaks,
                               float(result.wall_time_s), event, float(result.scenario.simulation.duration_s),
                               math.nan if settled is None else float(settled)))
            g.attrs["record"] = record
            g.attrs["amplitude_g"] = amplitude
            g.attrs["seed"] = seed
            g.attrs["speed_kmh"] = speed
        write_summary(out, rows)
        for k, v in attrs.items():
            out.attrs[k] = v
        out.attrs["ttbsim_version"] = __version__
        out.attrs["complete"] = True
    return rows


def write_summary(out: h5py.File | h5py.Group, rows: list[JobRow]) -> None:
    """The summary of ``rows`` as ``summary/`` of ``out``: one dataset per column on the dimension ``job``."""
    columns: dict[str, list] = {"job": [r.key for r in rows], "record": [r.record for r in rows],
                                "event": [r.event for r in rows], "amplitude_g": [r.amplitude_g for r in rows],
                                "seed": [r.seed for r in rows], "speed_kmh": [r.speed_kmh for r in rows],
                                "status": [r.status for r in rows]}
    for column in SUMMARY_PEAKS:
        columns[column] = [r.peaks[column] for r in rows]
    columns["wall_time_s"] = [r.wall_time_s for r in rows]
    columns["duration_s"] = [r.duration_s for r in rows]
    columns["settled_s"] = [r.settled_s for r in rows]
    columns["message"] = [r.message for r in rows]
    units = {"amplitude_g": "g", "wall_time_s": "s", "duration_s": "s", "settled_s": "s", "speed_kmh": "km/h",
             **summary_units()}
    group = out.create_group("summary", track_order=True)  # the columns in the table's order
    text = h5py.string_dtype()
    job = group.create_dataset("job", data=np.array(columns["job"], dtype=object), dtype=text)
    job.make_scale("job")
    job.attrs["description"] = ("job key: RECORD_AMPLITUDEg (then _seedN, _SPEEDkmh on those axes), baseline_0g… "
                                "for the jobs without earthquake")
    for name, values in columns.items():
        if name == "job":
            continue
        if name in TEXT_COLUMNS:
            ds = group.create_dataset(name, data=np.array(values, dtype=object), dtype=text)
        elif name in INTEGER_COLUMNS:
            ds = group.create_dataset(name, data=np.asarray(values, dtype=np.int64))
            ds.attrs["units"] = "1"
        else:
            ds = group.create_dataset(name, data=np.asarray(values, dtype=float))
            ds.attrs["units"] = units.get(name, "1")
        ds.dims[0].attach_scale(job)
    group.attrs["description"] = ("one row per job; peaks over each job's analysis window; NaN where the job did "
                                  "not finish (a failed job's partial peaks are in its group)")




def write_summary_csv(path: Path, rows: list[JobRow]) -> None:
    """The summary as CSV (atomically): the job's amplitude and speed exactly as it ran with them
    (ttbsim.sweep.spec.exact_text), the peaks as the command's tables round them."""
    from ttbsim.sweep.spec import exact_text

    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(summary_columns())
        for r in rows:
            w.writerow([r.key, r.record, r.event, exact_text(r.amplitude_g), r.seed, exact_text(r.speed_kmh), r.status,
                        *(f"{v:.6g}" for v in r.peaks.values()), f"{r.wall_time_s:.3f}", f"{r.duration_s:.6g}",
                        f"{r.settled_s:.6g}", r.message])


def read_summary(f: h5py.File) -> dict[str, np.ndarray]:
    """The summary of an open sweep file as columns (text columns as str arrays)."""
    node = f["summary"]
    if isinstance(node, h5py.Dataset):  # the compound table of earlier files
        table = node[()]
        return {n: (np.array([v.decode() if isinstance(v, bytes) else str(v) for v in table[n]])
                    if table[n].dtype.kind in "OSU" else np.asarray(table[n])) for n in table.dtype.names}
    out = {"job": node["job"].asstr()[()]}
    for name, ds in node.items():
        if name != "job":
            out[name] = ds.asstr()[()] if ds.dtype.kind == "O" else ds[()]
    return out


def _require_complete(f: h5py.File, path: str | Path) -> None:
    """One sentence for a file without the summary a finished sweep writes."""
    if "summary" not in f or not f.attrs.get("complete", False):
        raise TtbsimError(f"'{path}' has no complete sweep summary; run `ttbsim sweep` to the end first")


def read_sweep(path: str | Path) -> Any:
    """A sweep's summary as a table, one row per job.

    Parameters
    ----------
    path
        The HDF5 file ``ttbsim sweep`` wrote.

    Returns
    -------
    pandas.DataFrame
        Indexed by job, a column per summary column (the layout above). Needs pandas (``pip install
        'ttbsim[xarray]'``); :func:`read_summary` gives the columns as numpy arrays without it.

    Raises
    ------
    TtbsimError
        One sentence when the file is not a sweep's, or pandas is not installed.
    """
    try:
        import pandas as pd
    except ImportError:
        raise TtbsimError("ttbsim.read_sweep gives a pandas DataFrame and needs pandas: pip install "
                          "'ttbsim[xarray]' (or read the columns with ttbsim.sweep.file.read_summary)") from None
    with open_hdf5(path, "ttbsim sweep") as f:
        _require_complete(f, path)
        columns = read_summary(f)
    return pd.DataFrame(columns).set_index("job")


# --- reading a sweep file for its report ---------------------------------------------------------


@dataclass
class SweepData:
    """A sweep file read: its summary rows (dicts), base scenario (dict) and root attributes."""

    path: Path
    rows: list[dict[str, object]]
    scenario: dict
    attrs: dict[str, object]

    def records(self) -> list[str]:
        """The records of the sweep (the no-earthquake baseline is none of them)."""
        return list(dict.fromkeys(str(r["record"]) for r in self.rows if r["record"] != BASELINE))

    def seeds(self) -> list[int]:
        return sorted({int(r["seed"]) for r in self.rows})

    def speeds(self) -> list[float]:
        return sorted({float(r["speed_kmh"]) for r in self.rows})

    def grid_amplitudes(self) -> list[float]:
        """The amplitudes the sweep planned (a searched sweep ran some of them for each record): the
        file's ``amplitudes_g``, else those of its jobs with earthquake."""
        planned = json.loads(str(self.attrs.get("amplitudes_g", "[]") or "[]"))
        return sorted(planned) if planned else sorted({float(r["amplitude_g"]) for r in self.rows
                                                       if r["record"] != BASELINE})

    @property
    def searched(self) -> bool:
        """Whether the sweep searched its amplitudes (amplitude_search = "bracket", ttbsim.sweep.search)."""
        return str(self.attrs.get("amplitude_search", "grid")) == "bracket"

    @property
    def durations(self) -> dict:
        """How long the jobs ran (ttbsim.sweep.durations): {"mode": "full"} or the settled rule and its ends."""
        return json.loads(str(self.attrs.get("durations", "") or '{"mode": "full"}'))

    @property
    def search_limits(self) -> list[str]:
        """The limits a searched sweep bracketed, as ttbsim.sweep.search.limit_label names them ([] for a grid)."""
        return json.loads(str(self.attrs.get("search_limits", "[]") or "[]"))

    @property
    def multi(self) -> bool:
        """True if the sweep has several irregularity seeds or speeds."""
        return len(self.seeds()) > 1 or len(self.speeds()) > 1

    def baselines(self) -> list[dict[str, object]]:
        """The no-earthquake jobs' summary rows (one per seed and speed)."""
        return [r for r in self.rows if r["record"] == BASELINE]

    def baseline(self, seed: int | None = None, speed_kmh: float | None = None) -> dict[str, object] | None:
        """The no-earthquake job's summary row (of a seed and speed), if the sweep has one."""
        return next((r for r in self.baselines() if (seed is None or int(r["seed"]) == seed)
                     and (speed_kmh is None or float(r["speed_kmh"]) == speed_kmh)), None)

    def scenario_model(self) -> Scenario:
        return Scenario.model_validate(self.scenario)

    @functools.cached_property
    def record_metadata(self) -> dict | None:
        """The records' events and measures as the sweep wrote them (None: a file from before ttbsim kept them)."""
        text = str(self.attrs.get("records", "") or "")
        return json.loads(text) if text else None

    @functools.cached_property
    def earthquake_start_s(self) -> float | None:
        """The model time at which the records start, from a finished job (the same for every job of a speed)."""
        keys = [str(r["job"]) for r in self.rows if r["record"] != BASELINE and r["status"] == "done"]
        if not keys:
            return None
        with h5py.File(self.path, "r") as f:
            solver = json.loads(str(f["jobs"][keys[0]].attrs.get("solver", "{}")))
        start = solver.get("earthquake_start_s")
        return None if start is None else float(start)


def read_job_histories(data: SweepData, keys: list[str]) -> tuple[list, float]:
    """The time histories the report draws of the jobs ``keys`` (car-body acceleration, wheel–rail force,
    LRR), as (key, time, {channel: values}) of the jobs that kept them, and the analysis window's start."""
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


# --- what a resume reads back of an assembled sweep file ------------------------------------------


def _read_attrs(path: Path) -> dict | None:
    try:
        with h5py.File(path, "r") as f:
            return dict(f.attrs)
    except OSError:
        return None  # not an HDF5 file: the store's claim refuses it


def read_plan_stamp(path: Path) -> dict | None:
    """An assembled sweep's plan stamp for a resume: its fingerprint, record hashes and ttbsim version
    (None: no file, not HDF5, or written before sweeps kept one)."""
    attrs = _read_attrs(path) if Path(path).is_file() else None
    if not attrs or "plan_fingerprint" not in attrs:
        return None
    return {"fingerprint": str(attrs["plan_fingerprint"]), "records": json.loads(str(attrs.get("record_hashes", "{}"))),
            "ttbsim": str(attrs.get("ttbsim_version", ""))}


def read_proof(path: Path) -> tuple[str | None, dict | None]:
    """An assembled sweep's time-step proof: its key and the proof ((None, None) without one)."""
    attrs = _read_attrs(path) if Path(path).is_file() else None
    if not attrs:
        return None, None
    text = str(attrs.get("time_step_proof", "") or "")
    return (str(attrs.get("time_step_proof_key", "")) or None), (json.loads(text) if text else None)


def assembled_jobs(path: Path) -> set[str]:
    """Keys of the jobs of a complete assembled sweep file that ran to an outcome (done, or failed)."""
    if not Path(path).is_file():
        return set()
    try:
        with h5py.File(path, "r") as f:
            if not f.attrs.get("complete", False) or "jobs" not in f:
                return set()
            return {k for k, g in f["jobs"].items() if job_status(g) is not None}
    except OSError:
        return set()


def read_sweep_file(path: Path) -> SweepData:
    """A sweep file as the report needs it: the summary rows, the base scenario, the attributes (one
    sentence for a file that is not a complete sweep of a version this one reads)."""
    with open_hdf5(path, "ttbsim sweep") as f:
        _require_complete(f, path)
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
    for r in rows:  # sweeps made before the seed and speed axes: every job at the base scenario's
        r.setdefault("seed", int(data.scenario["irregularity"]["seed"]))
        r.setdefault("speed_kmh", float(data.scenario["train"]["speed_kmh"]))
        r.setdefault("event", "")  # ... and before the event column
    return data
