"""Vertical ground-motion records: readers, a synthetic record, and scaling to a target peak.

Conventions (stated once, here):

- A :class:`GroundMotion` stores its samples as read, in **m/s²**, positive **up** (PEER
  component ``UP``). A record in g is converted once, when it is read, with
  :data:`~ttbsim.constants.GRAVITY_M_S2` (9.81 m/s² per g).
- A CSMIP Volume 2 record in cm/s² is converted once, when it is read (× 0.01).
- A PEER ``DWN`` component (sensor axis pointing down) is multiplied by −1 when read, so that it
  too is up-positive; its ``component`` then reads ``"DWN (sign flipped to up)"``.
- Sample k is at record time k·dt, s (the first row of a two-column file is record time 0).
- The model's vertical axis is positive **down** (docs/explanation/model.md §1). Up-positive becomes down-positive
  in one place only: :func:`scaled_acceleration`, which gives the model its a_g(t).

A malformed file raises :class:`RecordError` naming the file (and the line to blame, where there
is one), what is wrong and how to mend it.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from scipy import signal

from ttbsim.constants import GRAVITY_M_S2
from ttbsim.errors import TtbsimError

__all__ = ["GroundMotion", "RecordError", "read_at2", "read_one_column", "read_record",
           "read_two_column", "read_v2", "scaled_acceleration", "synthetic_record"]

_UNIT_FACTOR = {"g": GRAVITY_M_S2, "m/s2": 1.0}
_FORMATS = ("auto", "at2", "v2", "two-column", "one-column")
RECORD_SUFFIXES = (".AT2", ".V2")  # the record files a records folder is read for (upper case)
_STEP_RTOL = 1e-6  # allowed relative scatter of the time step of a two-column file


class RecordError(TtbsimError):
    """A record that cannot be read or used; the message names the file (and line), what, the fix.

    ``path`` and ``line`` are also kept as attributes, for callers that want them.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None):
        super().__init__(message)
        self.path, self.line = path, line


def _error(path: str, problem: str, fix: str, line: int | None = None) -> RecordError:
    where = f"earthquake record '{path}'" + (f", line {line}," if line is not None else "")
    return RecordError(f"{where} {problem}; {fix}", path=path, line=line)


@dataclass(frozen=True, eq=False)
class GroundMotion:
    """One uniformly sampled vertical acceleration history (``eq=False``: arrays have no ``==``).

    Attributes
    ----------
    time_step_s : float
        Sample interval dt, s.
    acceleration_m_s2 : ndarray, shape (npts,)
        Ground acceleration, m/s², positive **up**; sample k at time k·dt. Read-only.
    event, station, component : str
        From the file header (``component`` e.g. ``"UP"``); empty where the format has none.
    source : str
        The file as given to the reader, or ``"synthetic(seed=…)"``.
    """

    time_step_s: float
    acceleration_m_s2: np.ndarray
    event: str
    station: str
    component: str
    source: str

    def __post_init__(self) -> None:
        acc = np.array(self.acceleration_m_s2, dtype=float)  # own copy, then frozen
        if acc.ndim != 1 or acc.size == 0:
            raise ValueError(f"acceleration_m_s2 must be a non-empty 1-D array, not {acc.shape}")
        if not (math.isfinite(self.time_step_s) and self.time_step_s > 0):
            raise ValueError(f"time_step_s must be finite and > 0, not {self.time_step_s}")
        acc.setflags(write=False)
        object.__setattr__(self, "acceleration_m_s2", acc)
        object.__setattr__(self, "time_step_s", float(self.time_step_s))

    @property
    def npts(self) -> int:
        """Number of samples."""
        return int(self.acceleration_m_s2.size)

    @property
    def duration_s(self) -> float:
        """Time of the last sample, (npts − 1)·dt, s."""
        return (self.npts - 1) * self.time_step_s

    @property
    def pga_m_s2(self) -> float:
        """Peak ground acceleration max|a|, m/s²."""
        return float(np.max(np.abs(self.acceleration_m_s2)))

    @property
    def pga_g(self) -> float:
        """Peak ground acceleration, g (g = 9.81 m/s²)."""
        return self.pga_m_s2 / GRAVITY_M_S2

    @property
    def axis(self) -> Literal["vertical", "horizontal", "unknown"]:
        """Which component the record is, from its header's component (``component_axis``)."""
        return component_axis(self.component, Path(self.source).stem)

    @property
    def time_of_pga_s(self) -> float:
        """Time of the (first) sample where |a| is largest, s."""
        return int(np.argmax(np.abs(self.acceleration_m_s2))) * self.time_step_s


# ------------------------------------------------------------------------------------ components

#: A record's component as its header (or, where the header is silent, its file name) names it.
VERTICAL_COMPONENTS = frozenset({"UP", "DWN", "DOWN", "V", "VER", "VERT", "Z", "UD"})
HORIZONTAL_COMPONENTS = frozenset({"N", "S", "E", "W", "NS", "SN", "EW", "WE", "L", "T", "LN", "TR", "LONG",
                                   "TRAN", "TRANS", "H1", "H2", "R"})
_AZIMUTH = re.compile(r"^(\d{1,3}|[NS]\d{1,2}[EW])$")  # PEER 000, 090, 262; N45E
_VERTICAL_NAME = re.compile(r"(UP|DWN|DOWN|-V|VER|VERT|-Z|UD)$", re.IGNORECASE)
_HORIZONTAL_NAME = re.compile(r"(\d{3}|-N|-E|-L|-T|-LN|-TR)$", re.IGNORECASE)


def component_axis(component: str, stem: str = "") -> Literal["vertical", "horizontal", "unknown"]:
    """'vertical', 'horizontal' or 'unknown' from a header's component (``"UP"``, ``"DWN (sign flipped
    to up)"``, ``"90"``, ``"LN"``); where it names none, from the file name's end (``…-UP``, ``…000``)."""
    token = component.split(" (")[0].strip().upper()
    if token:
        if token in VERTICAL_COMPONENTS:
            return "vertical"
        if token in HORIZONTAL_COMPONENTS or _AZIMUTH.match(token):
            return "horizontal"
        return "unknown"
    if _VERTICAL_NAME.search(stem):
        return "vertical"
    if _HORIZONTAL_NAME.search(stem):
        return "horizontal"
    return "unknown"


def check_vertical(record: GroundMotion, horizontal_allowed: bool = False) -> GroundMotion:
    """The record, if it may drive the vertical model: a horizontal component is refused in one sentence
    unless the scenario says it is meant (``earthquake.horizontal_component = "run"``)."""
    if record.axis == "horizontal" and not horizontal_allowed:
        raise RecordError(f"{Path(record.source).name} is a horizontal component (its header names the component "
                          f"'{record.component}') and the model is vertical; give the station's vertical record "
                          "(…-UP, …DWN, …-V), or set earthquake.horizontal_component = \"run\" if it is meant")
    return record


# --------------------------------------------------------------------------------------- reading
def _read_text(path: str | os.PathLike) -> tuple[str, str]:
    name = os.fspath(path)
    if not Path(name).is_file():
        raise _error(name, "is a folder" if Path(name).is_dir() else "does not exist",
                     "give the record's file, or download the record as records/README.md describes")
    try:
        text = Path(name).read_text(encoding="latin-1")  # ASCII in practice; latin-1 always decodes
    except OSError as exc:
        raise _error(name, f"cannot be read ({exc.strerror})", "check its permissions") from None
    if not text.strip():
        raise _error(name, "is empty", "re-download it or point to the right file")
    return name, text


def _parse_floats(name: str, tokens: list[str], line: int, fix: str) -> list[float]:
    values = []
    for tok in tokens:
        try:
            values.append(float(tok))
        except ValueError:
            raise _error(name, f"has '{tok}', which is not a number", fix, line) from None
        if not math.isfinite(values[-1]):
            raise _error(name, f"has the value '{tok}', which is not finite", fix, line)
    return values


def _finish(name: str, acc: np.ndarray, dt: float, event: str = "", station: str = "",
            component: str = "UP") -> GroundMotion:
    """The GroundMotion of a read record, a down-pointing component (DWN, DOWN) turned up-positive."""
    if component.upper() in ("DWN", "DOWN"):
        acc, component = -acc, f"{component} (sign flipped to up)"
    if not np.any(acc):
        raise _error(name, "holds only zeros, so it cannot be scaled to a peak",
                     "check that the right file (and column) was given")
    return GroundMotion(dt, acc, event, station, component, name)


_AT2_FIX = "re-download it from PEER or fix that line"
_AT2_LINE4 = "(expected 'NPTS=   7500, DT=   .0200 SEC,' or '7500   0.0200   NPTS, DT')"


def _at2_npts_dt(name: str, line4: str) -> tuple[int, float]:
    if "=" in line4:  # older style: NPTS=   7500, DT=   .0200 SEC, [filter text]
        found = (re.search(rf"{key}\s*=\s*([^,\s]*)", line4, re.IGNORECASE)
                 for key in ("NPTS", r"\bDT"))
        raw_n, raw_d = (m.group(1) if m else "" for m in found)
    elif "NPTS" in line4.upper():  # newer style: 7500   0.0200   NPTS, DT
        before = line4[: line4.upper().index("NPTS")]
        raw_n, raw_d = (before.replace(",", " ").split() + ["", ""])[:2]
    else:
        raw_n = raw_d = ""
    raw_d = re.sub(r"SEC$", "", raw_d, flags=re.IGNORECASE)
    for label, raw in (("NPTS", raw_n), ("DT", raw_d)):
        if not raw:
            raise _error(name, f"gives no {label} {_AT2_LINE4}", _AT2_FIX, 4)
    try:
        npts, dt = float(raw_n), float(raw_d)
    except ValueError:
        raise _error(name, f"has NPTS='{raw_n}' and DT='{raw_d}', which are not both numbers",
                     _AT2_FIX, 4) from None
    if not (npts.is_integer() and npts > 0):
        raise _error(name, f"has NPTS={raw_n}, but it must be a whole number of at least 1",
                     _AT2_FIX, 4)
    if not (math.isfinite(dt) and dt > 0):
        raise _error(name, f"has DT={raw_d}, but it must be a positive number of seconds",
                     _AT2_FIX, 4)
    return int(npts), dt


def read_at2(path: str | os.PathLike) -> GroundMotion:
    """Read a PEER NGA ``.AT2`` file: 4 header lines, then values in g (up to 5 per line).

    Line 2 is ``event, date, station, component``; line 4 is ``NPTS=   7500, DT=   .0200 SEC,``
    (perhaps followed by filter text) or, in newer files, ``7500   0.0200   NPTS, DT``.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    GroundMotion
        m/s², up-positive (values × 9.81; a ``DWN`` component also × −1).

    Raises
    ------
    RecordError
        Empty file, missing or bad NPTS/DT, a value that is not a finite number (line named),
        no values, or a count of values that disagrees with NPTS.
    """
    name, text = _read_text(path)
    lines = text.splitlines()
    if len(lines) < 4:
        raise _error(name, f"has only {len(lines)} line(s), but a PEER AT2 file has 4 header lines "
                     "then the values", "re-download it from PEER")
    if re.search(r"VELOCITY|DISPLACEMENT|UNITS OF\s+(?!G\b)", lines[2].upper()):
        raise _error(name, f"is not an acceleration history in g (it says '{lines[2].strip()}')",
                     "download the .AT2 acceleration file, or convert it to two columns", 3)
    npts, dt = _at2_npts_dt(name, lines[3])
    # event, date, station (which may hold commas), component
    fields = [f.strip() for f in lines[1].split(",")]
    middle = fields[1:-1]
    if middle and re.fullmatch(r"[\d/.\-]+", middle[0]):
        middle = middle[1:]
    event, station, component = fields[0], ", ".join(middle), fields[-1] if len(fields) > 1 else ""
    values: list[float] = []
    for number, line in enumerate(lines[4:], start=5):
        values.extend(_parse_floats(name, line.split(), number, _AT2_FIX))
    if not values:
        raise _error(name, "has no values after its 4 header lines", "re-download it from PEER")
    if len(values) != npts:
        raise _error(name, f"has NPTS={npts} in its header but {len(values)} values",
                     "re-download it from PEER or fix the header")
    acc = np.asarray(values) * GRAVITY_M_S2
    return _finish(name, acc, dt, event, station, component)


_V2_FIX = "use the CSMIP/CDMG Volume 2 file as distributed"
_V2_ACCEL = re.compile(r"^\s*(\d+)\s+POINTS OF ACCEL DATA EQUALLY SPACED AT\s+(\S+?)\.?\s+SEC", re.IGNORECASE)
_V2_FIELD = 10  # the data lines are Fortran 8F10.3: eight fields of ten characters


def read_v2(path: str | os.PathLike) -> GroundMotion:
    """Read a CSMIP/CDMG Volume 2 corrected accelerogram (``.V2``): a text header, then blocks of
    acceleration, velocity and displacement, of which the first is read.

    The block starts with a line such as ``5696 POINTS OF ACCEL DATA EQUALLY SPACED AT  .010 SEC.
    (UNITS: CM/SEC/SEC)``; its values follow in fields of ten characters, eight to a line (8F10.3,
    read by field so that values that fill their field are not run together). The event is header
    line 3, the station line 7, the component what follows ``CHAN n:`` in line 1.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    GroundMotion
        m/s², up-positive (values × 0.01; a ``DOWN`` component also × −1).

    Raises
    ------
    RecordError
        No acceleration block line, a unit other than cm/s², a bad step, a value that is not a
        finite number (line named), or fewer values than the block line announces.
    """
    name, text = _read_text(path)
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if _V2_ACCEL.match(line)), None)
    if start is None:
        raise _error(name, "has no line 'N POINTS OF ACCEL DATA EQUALLY SPACED AT DT SEC', so it is not a "
                     "Volume 2 acceleration record", _V2_FIX + ", or give another format")
    found = _V2_ACCEL.match(lines[start])
    npts, raw_dt = int(found.group(1)), found.group(2)
    try:
        dt = float(raw_dt)
    except ValueError:
        dt = float("nan")
    if not (math.isfinite(dt) and dt > 0) or npts < 1:
        raise _error(name, f"announces {npts} points at {raw_dt} s, which is not a record", _V2_FIX, start + 1)
    if "CM/SEC/SEC" not in lines[start].upper():
        raise _error(name, f"gives its acceleration in units other than cm/s² ('{lines[start].strip()}')",
                     _V2_FIX, start + 1)
    values: list[float] = []
    number = start + 1
    for number, line in enumerate(lines[start + 1:], start=start + 2):
        if len(values) >= npts or "POINTS OF" in line.upper():  # done, or the next block begins
            break
        fields = [line[k:k + _V2_FIELD] for k in range(0, len(line.rstrip()), _V2_FIELD)]
        values.extend(_parse_floats(name, [f.strip() for f in fields if f.strip()], number, _V2_FIX))
    if len(values) < npts:
        raise _error(name, f"announces {npts} acceleration values but holds {len(values)}", _V2_FIX, number)
    channel = re.search(r"CHAN\s+\d+\s*:\s*(\S+(?: DEG)?)", lines[0], re.IGNORECASE)
    component = channel.group(1) if channel else ""
    event = lines[2].strip() if len(lines) > 2 else ""
    station = lines[6].strip() if len(lines) > 6 else ""
    acc = np.asarray(values[:npts]) * 0.01
    return _finish(name, acc, dt, event, station, component)


def _data_rows(name: str, text: str, ncols: int, fix: str) -> list[tuple[int, list[float]]]:
    """(line number, values) of each row of a text record, skipping blank and '#' lines."""
    rows = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        tokens = stripped.replace(",", " ").split()
        if len(tokens) != ncols:
            raise _error(name, f"has {len(tokens)} columns where {ncols} are expected", fix, number)
        rows.append((number, _parse_floats(name, tokens, number, fix)))
    return rows


def _unit_factor(name: str, unit: str) -> float:
    if unit not in _UNIT_FACTOR:
        raise _error(name, f"was given the unit '{unit}'", "use one of 'g', 'm/s2'")
    return _UNIT_FACTOR[unit]


def read_two_column(path: str | os.PathLike, unit: Literal["g", "m/s2"] = "g") -> GroundMotion:
    """Read a text record of two columns, time (s) and acceleration (``unit``, up-positive).

    Blank and ``#`` lines are skipped; blanks or commas separate the columns. The time step must
    be uniform to 1e-6 relative.

    Parameters
    ----------
    path : str or path-like
    unit : {"g", "m/s2"}
        Unit of the acceleration column.

    Returns
    -------
    GroundMotion
        m/s², up-positive; ``time_step_s`` is the mean step, s.

    Raises
    ------
    RecordError
        Fewer than 2 rows, a value that is not a finite number, time not increasing or not uniform.
    """
    name, text = _read_text(path)
    factor = _unit_factor(name, unit)
    rows = _data_rows(name, text, 2,
                      "give two columns, time in s and acceleration; start comments with '#'")
    if len(rows) < 2:
        raise _error(name, f"has {len(rows)} data row(s), but a time step needs at least 2",
                     "give the whole record")
    lines = [number for number, _ in rows]
    time, acc = np.array([values for _, values in rows]).T
    steps = np.diff(time)
    if np.any(steps <= 0):
        i = int(np.flatnonzero(steps <= 0)[0])
        raise _error(name, f"has time {time[i + 1]:g} s after {time[i]:g} s, so time does not "
                     "increase",
                     "sort the rows by time and remove duplicates", lines[i + 1])
    typical = float(np.median(steps))  # the median, so that the one odd step is the one named
    bad = np.flatnonzero(np.abs(steps - typical) > _STEP_RTOL * typical)
    if bad.size:
        i = int(bad[0])
        raise _error(name, f"has a time step of {steps[i]:.9g} s where the record's step is "
                     f"{typical:.9g} s", "resample the record to a uniform time step", lines[i + 1])
    return _finish(name, acc * factor, float((time[-1] - time[0]) / (len(time) - 1)))


def read_one_column(path: str | os.PathLike, time_step_s: float,
                    unit: Literal["g", "m/s2"] = "g") -> GroundMotion:
    """Read a text record of one acceleration value (``unit``, up-positive) per line.

    Parameters
    ----------
    path : str or path-like
    time_step_s : float
        Sample interval, s (> 0).
    unit : {"g", "m/s2"}

    Returns
    -------
    GroundMotion
        m/s², up-positive.

    Raises
    ------
    RecordError
        No values, a value that is not a finite number (line named), or time_step_s ≤ 0.
    """
    name, text = _read_text(path)
    factor = _unit_factor(name, unit)
    if time_step_s is None:
        raise _error(name, "has one column and no time step",
                     "give the sample interval in s (earthquake.record_time_step_s in a scenario, "
                     "--dt for ttbsim record)")
    if not (math.isfinite(time_step_s) and time_step_s > 0):
        raise _error(name, f"was given a time step of {time_step_s} s",
                     "give earthquake.record_time_step_s as a positive number of seconds")
    rows = _data_rows(name, text, 1,
                      "give one value per line, or two columns with fmt='two-column'")
    if not rows:
        raise _error(name, "has no values (only blank or '#' lines)",
                     "give the acceleration values")
    return _finish(name, np.array([values[0] for _, values in rows]) * factor, float(time_step_s))


def read_record(path: str | os.PathLike,
                *, fmt: Literal["auto", "at2", "v2", "two-column", "one-column"] = "auto",
                unit: Literal["g", "m/s2"] = "g",
                time_step_s: float | None = None) -> GroundMotion:
    """Read a record in any supported format (the entry point for scenarios and the CLI).

    Parameters
    ----------
    path : str or path-like
    fmt : {"auto", "at2", "v2", "two-column", "one-column"}
        ``"auto"``: a name ending in ``.AT2`` (any case) or a first line containing ``PEER`` is
        AT2; a name ending in ``.V2`` or a first line holding ``CORRECTED ACCELEROGRAM`` is a
        CSMIP Volume 2 record; otherwise the first data line decides (2 columns → two-column,
        1 → one-column).
    unit : {"g", "m/s2"}
        Unit of a text record; ignored for AT2 (always in g) and V2 (always in cm/s²).
    time_step_s : float, optional
        Sample interval, s; needed for one-column records, ignored for the others.

    Returns
    -------
    GroundMotion

    Raises
    ------
    RecordError
        Unknown ``fmt``, a format that cannot be told, or any reader's rejection.
    """
    name = os.fspath(path)
    if fmt not in _FORMATS:
        raise _error(name, f"was given the format '{fmt}'",
                     "use one of " + ", ".join(map(repr, _FORMATS)))
    if fmt == "auto":
        _, text = _read_text(name)
        first = text.splitlines()[0].upper() if text.strip() else ""
        if name.lower().endswith(".at2") or "PEER" in first:
            fmt = "at2"
        elif name.lower().endswith(".v2") or "CORRECTED ACCELEROGRAM" in first:
            fmt = "v2"
        else:
            data = [(n, ln.replace(",", " ").split()) for n, ln in enumerate(text.splitlines(), 1)
                    if ln.strip() and not ln.strip().startswith("#")]
            if not data:
                raise _error(name, "has no values (only blank or '#' lines)",
                             "give the record's values")
            number, tokens = data[0]
            if len(tokens) not in (1, 2):
                raise _error(name, f"has {len(tokens)} columns, so its format cannot be told",
                             "give a PEER file the .AT2 suffix, or text of 1 or 2 columns", number)
            fmt = "two-column" if len(tokens) == 2 else "one-column"
    if fmt == "at2":
        return read_at2(name)
    if fmt == "v2":
        return read_v2(name)
    if fmt == "two-column":
        return read_two_column(name, unit)
    return read_one_column(name, time_step_s, unit)  # type: ignore[arg-type]  # rejects None


# ------------------------------------------------------------------------------------- synthetic
#: Kanai–Tajimi ground filter for vertical motion (Kanai 1957; Tajimi 1960): ω_g rad/s, ζ_g.
KT_OMEGA_RAD_S, KT_DAMPING = 2 * np.pi * 10.0, 0.6
#: Clough–Penzien high-pass (Clough & Penzien 1975): ω_f rad/s, ζ_f.
CP_OMEGA_RAD_S, CP_DAMPING = 2 * np.pi * 0.5, 0.6
#: Jennings et al. (1968) envelope: rise s, strong phase as a fraction of the duration, end level.
ENVELOPE_RISE_S, ENVELOPE_STRONG_FRACTION, ENVELOPE_END_LEVEL = 2.0, 0.35, 0.01
SYNTHETIC_PGA_G = 0.1


def _jennings_envelope(t: np.ndarray, duration_s: float) -> np.ndarray:
    """(t/t1)² up to t1, 1 up to t2, then exp(−c(t − t2)), ENVELOPE_END_LEVEL at the end."""
    t1 = min(ENVELOPE_RISE_S, 0.2 * duration_s)
    t2 = t1 + ENVELOPE_STRONG_FRACTION * duration_s
    c = -math.log(ENVELOPE_END_LEVEL) / (duration_s - t2)
    return np.where(t < t1, (t / t1) ** 2, np.where(t <= t2, 1.0, np.exp(-c * (t - t2))))


def synthetic_record(seed: int = 0, duration_s: float = 20.0,
                     time_step_s: float = 0.01) -> GroundMotion:
    """A seeded stochastic vertical ground motion, so that ttbsim runs without downloads.

    Gaussian white noise (``numpy.random.default_rng(seed)``) goes through the Kanai–Tajimi
    filter H_KT(s) = (2ζ_g ω_g s + ω_g²)/(s² + 2ζ_g ω_g s + ω_g²) (Kanai 1957; Tajimi
    1960) and the Clough–Penzien high-pass H_CP(s) = s²/(s² + 2ζ_f ω_f s + ω_f²) (Clough &
    Penzien 1975), which removes the low frequencies that make velocity and displacement drift,
    with
    :func:`scipy.signal.lsim`; it is multiplied by a Jennings, Housner & Tsai (1968) envelope and
    scaled to a PGA of 0.1 g. ω_g = 2π·10 rad/s, ζ_g = 0.6, ω_f = 2π·0.5 rad/s, ζ_f = 0.6.

    Parameters
    ----------
    seed : int
        Seed (≥ 0): the same seed gives the same record, different seeds differ.
    duration_s : float
        Duration, s (≥ 1).
    time_step_s : float
        Sample interval, s (≤ 0.05, so that the 10 Hz ground frequency is below Nyquist).

    Returns
    -------
    GroundMotion
        m/s², up-positive, PGA 0.1 g; event ``"synthetic"``, station ``"ttbsim"``,
        component ``"UP"``.
    """
    source = f"synthetic(seed={seed})"
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise _error(source, f"was given the seed {seed!r}", "give a whole number ≥ 0")
    if not (math.isfinite(time_step_s) and 0 < time_step_s <= 0.05):
        raise _error(source, f"was given a time step of {time_step_s} s", "give 0 < dt ≤ 0.05 s")
    if not (math.isfinite(duration_s) and duration_s >= 1.0):
        raise _error(source, f"was given a duration of {duration_s} s", "give at least 1 s")
    t = np.arange(int(round(duration_s / time_step_s)) + 1) * time_step_s
    noise = np.random.default_rng(seed).standard_normal(t.size)
    wg, zg, wf, zf = KT_OMEGA_RAD_S, KT_DAMPING, CP_OMEGA_RAD_S, CP_DAMPING
    num = np.polymul([2 * zg * wg, wg**2], [1.0, 0.0, 0.0])  # H_KT · H_CP as one transfer function
    den = np.polymul([1.0, 2 * zg * wg, wg**2], [1.0, 2 * zf * wf, wf**2])
    _, filtered, _ = signal.lsim((num, den), noise, t)
    acc = filtered * _jennings_envelope(t, t[-1])
    acc *= SYNTHETIC_PGA_G * GRAVITY_M_S2 / np.max(np.abs(acc))
    return GroundMotion(time_step_s, acc, "synthetic", "ttbsim", "UP", source)


# --------------------------------------------------------------------------------------- scaling
def scaled_acceleration(record: GroundMotion, amplitude_g: float, start_s: float,
                        times_s: np.ndarray) -> np.ndarray:
    """The model's ground acceleration a_g(t), positive **down**, m/s² (docs/explanation/model.md §6).

    a_g(t) = −A·g·a(t − t0)/max|a|, with a the up-positive record linearly interpolated
    between its samples, and exactly 0 for t < t0 and t > t0 + duration. The minus sign is the
    one place where the record's up-positive convention becomes the model's down-positive one.

    Parameters
    ----------
    record : GroundMotion
    amplitude_g : float
        Target peak A, g (≥ 0); 0 gives zeros.
    start_s : float
        Model time t0 at which the record begins, s.
    times_s : array_like, shape (n,)
        Model times, s.

    Returns
    -------
    ndarray, shape (n,)
        a_g at ``times_s``, m/s², positive down.
    """
    times = np.asarray(times_s, dtype=float)
    if not (math.isfinite(amplitude_g) and amplitude_g >= 0):
        raise TtbsimError(f"earthquake amplitude {amplitude_g} g is not allowed; "
                          "give a peak of 0 g or more")
    if not math.isfinite(start_s):
        raise TtbsimError(f"earthquake start {start_s} s is not a finite time; "
                          "give a number of seconds")
    out = np.zeros_like(times)
    if amplitude_g == 0:
        return out
    if record.pga_m_s2 == 0:
        raise _error(record.source, "holds only zeros, so it cannot be scaled to a peak",
                     "use another record")
    factor = amplitude_g * GRAVITY_M_S2 / record.pga_m_s2
    with np.errstate(over="ignore", invalid="ignore"):
        peak = factor * float(np.max(np.abs(record.acceleration_m_s2)))
    if not (math.isfinite(factor) and math.isfinite(peak)
            and math.isclose(peak, amplitude_g * GRAVITY_M_S2, rel_tol=1e-9)):
        raise TtbsimError(f"earthquake.amplitude_g = {amplitude_g:g} g cannot be reached by scaling "
                          f"{record.source} (its peak {record.pga_m_s2 / GRAVITY_M_S2:.4g} g, the factor "
                          f"{factor:.3g}): the scaled record is not finite; give an amplitude of a few g at most")
    tau = times - start_s
    inside = (tau >= 0) & (tau <= record.duration_s)
    record_times = np.arange(record.npts) * record.time_step_s
    out[inside] = -factor * np.interp(
        tau[inside], record_times, record.acceleration_m_s2)
    return out
