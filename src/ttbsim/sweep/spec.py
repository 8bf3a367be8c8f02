"""Sweep files: a base scenario × records × amplitudes (× irregularity seeds × speeds), validated by pydantic.

A sweep file (TOML):

    scenario = "elcentro-9.toml"        # base scenario, relative to this file
    records_dir = "../../shared/records"  # where record names are looked up (relative to this file)
    records = ["kobe1995", "imperial-valley1979", "NORTHR1994_MUL-UP.AT2"]  # manifest keys, files or dirs
    amplitudes_g = [0.1, 0.2, 0.3]        # or amplitudes = "0.1:1.0:0.1" (start:stop:step, inclusive)
    irregularity_samples = 10             # seeds 1 .. 10 of the irregularity; or seeds = [1, 2, 7]
    speeds_kmh = [250, 300, 350]          # train speeds (default: the base scenario's)
    histories = "decimated"               # full | decimated | none
    set = ["simulation.duration_s=45"]    # --set overrides applied to the base scenario
    time_step_s = "auto"                  # or seconds; auto: proven first (ttbsim.convergence), with
    convergence_time_steps_s = [1e-4, 2e-4, 4e-4, 5e-4, 1e-3]   # these candidates (the default)
    convergence_tolerance = 0.005                                 # and this tolerance (the default)
    convergence_refine = true             # the coarser candidates refined at the finest near lift-offs

A record entry is a key of the records manifest (``records/manifest.toml``: resolved to its expected
file name in ``records_dir``), a file path, or a folder (every ``.AT2`` and ``.V2`` in it).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ttbsim.errors import TtbsimError
from ttbsim.excitation.ground_motion import RECORD_SUFFIXES, read_record
from ttbsim.excitation.manifest import load_manifest
from ttbsim.scenario.load import format_validation_error, missing_file, read_toml

#: Histories kept per job: as recorded, every DECIMATION-th recorded row, or peaks only.
DECIMATION = 10


#: A sweep of more jobs than this is refused before its plan is built (each job holds a resolved
#: scenario; 100 000 of them take about a gigabyte, and a day of the paper's 45-s runs is ~20 000).
MAX_JOBS = 100_000


def parse_seeds(text: str) -> list[int]:
    """``"1,2,5"`` -> [1, 2, 5]; ``"1:10"`` -> [1, 2, …, 10] (inclusive): irregularity seeds, each once."""
    bad = f"seeds '{text}' are not a comma list (e.g. 1,2,5) or a range FIRST:LAST (e.g. 1:10) of integers >= 0"
    try:
        if ":" in text:
            first, last = (int(x) for x in text.split(":"))
            if last < first or last - first + 1 > MAX_JOBS:
                raise ValueError
            values = list(range(first, last + 1))
        else:
            values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise TtbsimError(bad) from None
    return check_seeds(values, f"seeds '{text}'")


#: The largest seed a sweep can store (its summary's seed column is a 64-bit integer).
MAX_SEED = 2**63 - 1


def check_seeds(values: list[int], where: str) -> list[int]:
    if not values or any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in values):
        raise TtbsimError(f"{where} must be one or more integers >= 0 (the irregularity's random seed)")
    if any(v > MAX_SEED for v in values):
        raise TtbsimError(f"{where}: a seed above {MAX_SEED} (2^63 - 1) cannot be stored; use a smaller seed")
    if len(set(values)) != len(values):
        raise TtbsimError(f"{where} repeat a seed; list each once")
    return values


def parse_speeds(text: str) -> list[float]:
    """``"250,300,350"`` -> [250.0, 300.0, 350.0]: train speeds in km/h, each once, finite and > 0."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise TtbsimError(f"speeds '{text}' are not a comma list of km/h (e.g. 250,300,350)") from None
    return check_speeds(values, f"speeds '{text}'")


def check_speeds(values: list[float], where: str) -> list[float]:
    if not values or any(isinstance(v, (bool, str)) or not (math.isfinite(v) and v > 0) for v in values):
        raise TtbsimError(f"{where} must be one or more finite speeds > 0 in km/h")
    if len({speed_tag(v) for v in values}) != len(values):
        raise TtbsimError(f"{where} repeat a speed; list each once")
    return values


def exact_text(value: float) -> str:
    """A number as job keys and the summary CSV show it: every digit it has and none more (0.3, 1,
    0.3000004, 297.5), so that two values that differ never share a key and a key names the value the
    job ran with (the shortest text that reads back as the same float: without an exponent up to 24
    characters, with one beyond, 1e-300 not 300 digits)."""
    text = np.format_float_positional(float(value), trim="-")
    return text if len(text) <= 24 else np.format_float_scientific(float(value), trim="-")


def speed_tag(speed_kmh: float) -> str:
    """A speed as job keys show it: ``300kmh``, ``297.5kmh`` (:func:`exact_text`)."""
    return f"{exact_text(speed_kmh)}kmh"


def parse_amplitudes(text: str) -> list[float]:
    """``"0.1:1.0:0.1"`` → [0.1, 0.2, …, 1.0] (inclusive, never past STOP); ``"0.1,0.2,0.4"`` → [0.1, 0.2, 0.4]."""
    bad = (f"amplitudes '{text}' are not START:STOP:STEP (e.g. 0.1:1.0:0.1) or a comma list "
           "(e.g. 0.1,0.2,0.4) of finite values in g")
    try:
        if ":" in text:
            # in decimal, as written: 0.1 + 2 x 0.1 is 0.3, not 0.30000000000000004, and no digit is rounded away
            start, stop, step = (Decimal(x.strip()) for x in text.split(":"))
            if not all(x.is_finite() for x in (start, stop, step)) or step <= 0 or stop < start:
                raise ValueError
            n = int((stop - start) // step)
            if n + 1 > MAX_JOBS:
                raise TtbsimError(f"amplitudes '{text}' give {n + 1} values, more than a sweep may have "
                                  f"({MAX_JOBS} jobs); use a larger step")
            values = [float(start + i * step) for i in range(n + 1)]
            if start + n * step != stop:
                shown = ", ".join(exact_text(v) for v in values[:6]) + (", …" if len(values) > 6 else "")
                raise TtbsimError(f"amplitudes '{text}' do not land on {stop:f}".rstrip("0").rstrip(".")
                                  + f": they give {shown}; give a STOP the steps land on "
                                  f"({start}:{exact_text(values[-1])}:{step}) or another step")
        else:
            values = [float(x) for x in text.split(",") if x.strip()]
    except (ValueError, OverflowError, ArithmeticError):
        raise TtbsimError(bad) from None
    if not values or any(not math.isfinite(v) or v < 0 for v in values):
        raise TtbsimError(f"amplitudes '{text}' must be one or more finite, non-negative values in g")
    return values


class SweepSpec(BaseModel):
    """A sweep, typed: a sweep file loads into it (:func:`load_sweep_spec`), and the command line's flags are
    changes of its fields, validated with them as a whole. Paths are absolute once loaded.

    The text forms a sweep file may use are read here, once: ``amplitudes = "0.1:1.0:0.1"`` (or a comma
    list) for ``amplitudes_g``, ``irregularity_samples = N`` for ``seeds = [1, ..., N]``, ``"1:10"`` for
    seeds, ``"250,300"`` for speeds, a number of seconds as text for ``time_step_s``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    scenario: Path = Field(description="The base scenario file.")
    records: list[str] = Field(min_length=1, description=(
        "Records: keys of the records manifest (looked up in records_dir), files, or folders (their vertical "
        ".AT2 and .V2 files)."))
    records_dir: Path | None = Field(None, description="Where manifest keys are looked up.")
    amplitudes_g: list[float] = Field(min_length=1, description="The peak ground accelerations, g, each once.")
    histories: Literal["decimated", "full", "none"] = Field(
        "decimated", description="Histories kept per job: all, every 10th recorded row, or none (peaks only).")
    set: list[str] = Field(default_factory=list, description="Overrides of the base scenario, PATH=VALUE (TOML).")
    time_step_s: float | Literal["auto"] | None = Field(None, description=(
        "Every job's time step, s; 'auto': proven first by ttbsim converge on the highest amplitude of each "
        "record; none: the base scenario's."))
    convergence_time_steps_s: list[float] | None = Field(
        None, description="The candidates of time_step_s = 'auto', finest first.")
    convergence_tolerance: float | None = Field(None, description="The tolerance of time_step_s = 'auto'.")
    convergence_refine: bool | None = Field(None, description=(
        "time_step_s = 'auto' proves the candidates coarser than the finest refined at the finest where the "
        "contact needs it (ttbsim converge --refine); the jobs then run at the proven pair."))
    seeds: list[int] | None = Field(None, description=(
        "The irregularity's seeds, an axis of the sweep (none: the base scenario's one seed)."))
    speeds_kmh: list[float] | None = Field(None, description=(
        "Train speeds, km/h, an axis of the sweep (none: the base scenario's one speed)."))
    events: dict[str, str] = Field(default_factory=dict, description=(
        "Record label -> earthquake, where a record's header names its event otherwise (ttbsim.sweep.records)."))
    skip_missing: bool = Field(False, description="Run the records that are on disk and list the others.")
    amplitude_search: Literal["grid", "bracket"] = Field("grid", description=(
        "'grid': every record at every amplitude; 'bracket': each record, seed and speed only at the amplitudes "
        "that bracket its first crossing of each running-safety limit between two neighbouring amplitudes "
        "(ttbsim.sweep.search)."))
    durations: Literal["full", "settled"] = Field("full", description=(
        "'full': every job runs simulation.duration_s; 'settled': each job with earthquake ends once its record's "
        "significant duration has ended and its own raw running-safety values have not grown for settle_margin_s, "
        "and one whose evaluated LRR had not settled settle_margin_s before its end runs again for longer "
        "(ttbsim.sweep.durations)."))
    settle_margin_s: float = Field(10.0, gt=0.0, description=(
        "With durations = 'settled': how long a job runs on after its running-safety values settled, s."))

    @model_validator(mode="before")
    @classmethod
    def _text_forms(cls, data: object) -> object:
        if not isinstance(data, dict):
            return data
        data = dict(data)
        if "amplitudes" in data:
            if data.get("amplitudes_g") is not None:
                raise ValueError('give exactly one of amplitudes_g = [0.1, 0.2] or amplitudes = "0.1:1.0:0.1"')
            data["amplitudes_g"] = data.pop("amplitudes")
        if isinstance(data.get("amplitudes_g"), str):
            data["amplitudes_g"] = parse_amplitudes(data["amplitudes_g"])
        if "irregularity_samples" in data:
            n = data.pop("irregularity_samples")
            if data.get("seeds") is not None:
                raise ValueError("give seeds or irregularity_samples, not both (--seeds or --samples; "
                                 "irregularity_samples = N is seeds 1 to N)")
            if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_JOBS:
                raise ValueError(f"irregularity_samples must be a whole number from 1 to {MAX_JOBS}")
            data["seeds"] = list(range(1, n + 1))
        if isinstance(data.get("seeds"), str):
            data["seeds"] = parse_seeds(data["seeds"])
        if isinstance(data.get("speeds_kmh"), str):
            data["speeds_kmh"] = parse_speeds(data["speeds_kmh"])
        step = data.get("time_step_s")
        if isinstance(step, str) and step != "auto":
            try:
                data["time_step_s"] = float(step)
            except ValueError:
                raise ValueError(f"time step '{step}' is neither a number of seconds nor 'auto'") from None
        if isinstance(data.get("convergence_time_steps_s"), str):
            data["convergence_time_steps_s"] = _parse_steps(data["convergence_time_steps_s"])
        if not data.get("records"):
            raise ValueError("the sweep names no records: give records = [...] in the sweep file, or --records")
        if data.get("amplitudes_g") is None:
            raise ValueError('the sweep names no amplitudes: give amplitudes = "0.1:1.0:0.1" (or amplitudes_g = '
                             "[0.1, 0.2]) in the sweep file, or --amplitudes")
        return data

    @field_validator("time_step_s")
    @classmethod
    def _positive_step(cls, v: float | str | None) -> float | str | None:
        if isinstance(v, float) and not (math.isfinite(v) and v > 0):
            raise ValueError('time_step_s must be a positive number of seconds, or "auto"')
        return v

    @field_validator("amplitudes_g")
    @classmethod
    def _positive(cls, v: list[float]) -> list[float]:
        if any(a < 0 for a in v):
            raise ValueError("amplitudes_g needs one or more positive values in g")
        if any(a == 0 for a in v):
            raise ValueError("amplitudes_g includes 0 g, the baseline every sweep runs already (its job "
                             "baseline_0g); start at a positive amplitude, e.g. 0.1:1.0:0.1")
        return v

    @field_validator("seeds", mode="before")
    @classmethod
    def _seeds(cls, v: object) -> object:
        return check_seeds(v, "seeds") if isinstance(v, list) else v  # a bool or a string is no seed

    @field_validator("speeds_kmh", mode="before")
    @classmethod
    def _speeds(cls, v: object) -> object:
        return check_speeds(v, "speeds_kmh") if isinstance(v, list) else v  # ... and no speed

    @model_validator(mode="after")
    def _a_proof_needs_auto(self) -> "SweepSpec":
        if (self.convergence_time_steps_s is not None or self.convergence_tolerance is not None
                or self.convergence_refine is not None) and self.time_step_s != "auto":
            raise ValueError("the time-step candidates, tolerance and refinement choose the proof of --time-step auto "
                             "(time_step_s = \"auto\" in a sweep file); give it, or leave them out")
        return self


def _parse_steps(text: str) -> list[float]:
    from ttbsim.convergence.rules import parse_time_steps  # the candidates' own parser and checks

    return list(parse_time_steps(text))


#: Fields of a sweep file that name files, relative to the file's folder.
_PATH_FIELDS = ("scenario", "records_dir")
#: A change of one of these fields replaces the file's values of the others (one quantity, two forms,
#: or the options of the file's own time step).
_REPLACES = {"amplitudes_g": ("amplitudes",), "seeds": ("irregularity_samples",),
             "irregularity_samples": ("seeds",),
             "time_step_s": ("convergence_time_steps_s", "convergence_tolerance", "convergence_refine")}


def is_sweep_file(path: Path) -> bool:
    """Whether a TOML file is a sweep file (a ``scenario`` key naming its base scenario), not a scenario."""
    return isinstance(read_toml(path, "sweep or scenario").get("scenario"), str)


def load_sweep_spec(path: str | Path, **changes: object) -> SweepSpec:
    """A sweep file, or a scenario file with ``records`` and ``amplitudes_g`` among ``changes``, as a
    validated :class:`SweepSpec`.

    Parameters
    ----------
    path
        A sweep file (TOML with a ``scenario`` key) or a scenario file.
    **changes
        Fields of the spec (what the command line's flags set; None: not given). They replace the
        file's, except ``set``, whose overrides apply after the file's; the whole is validated once.
        Relative paths in the file are taken from its folder, relative record paths in ``changes``
        from the current folder.

    Returns
    -------
    SweepSpec
        Paths absolute, the text forms (``"0.1:1.0:0.1"``, ``irregularity_samples``) read.

    Raises
    ------
    TtbsimError
        One sentence for a missing file or a field that does not validate.
    """
    path = Path(path)
    if not path.is_file():
        raise TtbsimError(missing_file(path, "sweep file", "a sweep or scenario .toml file"))
    folder = path.resolve().parent
    sweep_file = is_sweep_file(path)
    if sweep_file:
        data = dict(read_toml(path, "sweep file"))
        for key in _PATH_FIELDS:
            if isinstance(data.get(key), str):
                data[key] = str(folder / data[key])
        if isinstance(data.get("records"), list):
            data["records"] = [_record_entry(e, folder) if isinstance(e, str) else e for e in data["records"]]
    else:
        if not changes.get("records") or changes.get("amplitudes_g") is None:
            raise TtbsimError(f"'{path}' is a scenario, not a sweep file; give --records and --amplitudes "
                              "(e.g. --records ../shared/records --amplitudes 0.1:1.0:0.1)")
        data = {"scenario": str(path.resolve())}
    given = {k: v for k, v in changes.items() if v is not None}
    if isinstance(given.get("records"), list):
        given["records"] = [_record_entry(str(e), Path.cwd()) for e in given["records"]]
    elif sweep_file and data.get("records_dir") is None:
        data["records_dir"] = str(folder)  # the file's manifest keys are looked up beside it
    if given.get("set") is not None:  # the changes' overrides apply after the file's own
        given["set"] = [*data.get("set", []), *given["set"]]
    for key, value in given.items():
        if key == "time_step_s" and value == "auto":
            continue  # the file's candidates and tolerance serve the flag's proof as well
        for other in _REPLACES.get(key, ()):
            data.pop(other, None)
    try:
        return SweepSpec.model_validate({**data, **given})
    except ValidationError as exc:
        raise TtbsimError(format_validation_error(exc, str(path))) from None
    except TtbsimError as exc:  # a check of the spec's own (seeds, speeds, amplitudes): name the file
        raise TtbsimError(f"{path}: {exc}") from None


def _record_entry(entry: str, folder: Path) -> str:
    """A record entry as the spec keeps it: a manifest key as it is, a path made absolute from ``folder``."""
    if entry in {e.key for e in load_manifest()}:
        return entry
    path = Path(entry).expanduser()
    return str(path if path.is_absolute() else folder / path)


@dataclass(frozen=True)
class RecordRef:
    """One record of a sweep: a label for tables and the file it should be in."""

    label: str
    path: Path
    hint: str  # how to get it when it is missing


def _axis_of(path: Path) -> str:
    """A folder's file's component axis, from its header (a file that does not read is kept: the sweep's
    check of its records then names what is wrong with it)."""
    try:
        return read_record(path).axis
    except TtbsimError:
        return "unknown"


def resolve_records(entries: list[str], base: Path, records_dir: Path | None) -> list[RecordRef]:
    """Manifest keys, files and folders → record references (missing files are kept, to report)."""
    manifest = {e.key: e for e in load_manifest()}
    refs: list[RecordRef] = []
    for entry in entries:
        if entry in manifest:
            m = manifest[entry]
            folder = records_dir if records_dir is not None else base
            refs.append(RecordRef(entry, (folder / m.file_name).resolve(),
                                  f"download {m.event} {m.year}, {m.station}, {m.component}"
                                  + (f" (PEER RSN {m.rsn})" if m.rsn else "")
                                  + f" as {m.file_name} (records/README.md)"))
            continue
        path = Path(entry).expanduser()
        path = (path if path.is_absolute() else base / path).resolve()
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.suffix.upper() in RECORD_SUFFIXES)
            if not found:
                raise TtbsimError(f"records folder '{entry}' holds no .AT2 or .V2 file; put the PEER "
                                  "(or CSMIP Volume 2) records there")
            axes = {p: _axis_of(p) for p in found}
            left_out = [p.name for p in found if axes[p] == "horizontal"]
            if left_out and len(left_out) == len(found):
                raise TtbsimError(f"records folder '{entry}' holds only horizontal components "
                                  f"({', '.join(left_out[:3])}{', …' if len(left_out) > 3 else ''}) and the model is "
                                  "vertical; give the folder of the vertical records (…-UP, …DWN, …-V)")
            if left_out:
                warnings.warn(f"records folder '{entry}': {len(left_out)} horizontal component(s) left out, the "
                              f"model is vertical: {', '.join(left_out)}", stacklevel=2)
            refs += [RecordRef(p.stem, p, "") for p in found if axes[p] != "horizontal"]
        else:
            refs.append(RecordRef(path.stem, path, "check the path or download it (records/README.md)"))
    labels = [r.label for r in refs]
    if len(set(labels)) != len(labels):
        dup = next(x for x in labels if labels.count(x) > 1)
        raise TtbsimError(f"record '{dup}' is named twice in the sweep; list each record once")
    return refs
