"""The limits ttbsim checks indicators against: one registry, used by the run table, the sweep table
and the report. Each limit names its peak indicator (ttbsim.channels.PEAKS), its value in SI units
and its source. The limits apply to the evaluated peaks (filtered as the standards filter them,
ttbsim.indicators.evaluation); :func:`on_raw` moves a set of limits onto the raw peaks.

The Chinese standards' texts were not available to this project: the values tagged "background
knowledge, to be checked" come from ../shared/PARAMETERS.md §5 and must be checked against the
standard before a design decision. ``ttbsim report --limits FILE.toml`` replaces them.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from ttbsim.channels import PEAK, Peak, peak_units, raw_of
from ttbsim.errors import TtbsimError

TO_BE_CHECKED = "background knowledge, to be checked"


@dataclass(frozen=True)
class Limit:
    """An upper limit on a peak indicator (a peak above ``value`` exceeds it)."""

    peak: str        # the peak indicator (ttbsim.channels.PEAKS)
    value: float     # in the peak's SI unit
    label: str       # what the limit is on, for sentences and table headers
    short: str       # the standard, for narrow tables
    source: str      # standard and clause, or TO_BE_CHECKED

    @property
    def indicator(self) -> Peak:
        return PEAK[self.peak]

    @property
    def key(self) -> str:
        """The sweep summary's column the limit applies to (the peak over the whole train)."""
        return self.indicator.summary

    @property
    def unit(self) -> str:
        return peak_units(self.indicator)

    def shown(self) -> str:
        """The limit in display units, e.g. '1.3 m/s^2' or '0.6'."""
        p = self.indicator
        unit = "" if p.display_unit == "-" else p.display_unit
        return f"{self.value * p.display_scale:g} {unit}".strip()

    def exceeded_by(self, value: float) -> bool:
        return value > self.value


LIMITS: tuple[Limit, ...] = (
    Limit("load_reduction_ratio_max_evaluated", 0.6, "wheel load reduction ratio", "GB 5599",
          f"GB 5599-85 allowable limit 0.60; TB 10621-2014 bridge checks use 0.6 ({TO_BE_CHECKED})"),
    Limit("carbody_acceleration_max_abs_evaluated", 1.3, "car-body vertical acceleration", "TB 10621",
          f"TB 10621-type comfort limit 1.3 m/s² (0.13 g) ({TO_BE_CHECKED})"),
    Limit("carbody_acceleration_max_abs_evaluated", 2.5, "car-body vertical acceleration", "GB 5599",
          f"GB 5599-type allowable car-body vibration 2.5 m/s² ({TO_BE_CHECKED})"),
    Limit("wheel_rail_force_max_evaluated", 340e3, "wheel–rail force (axle)", "TB 10761",
          f"170 kN per wheel, TB 10761-type vertical wheel–rail force limit, 2 wheels per axle ({TO_BE_CHECKED})"),
    Limit("sperling_index", 2.5, "Sperling index (vertical)", "GB 5599 excellent",
          f"GB 5599 ride grades: below 2.5 excellent, 2.5–2.75 good, 2.75–3.0 acceptable ({TO_BE_CHECKED})"),
    Limit("midspan_acceleration_max_abs_evaluated", 5.0, "bridge deck vertical acceleration", "EN 1990 A2",
          f"EN 1990 Annex A2 (A2.4.4.2.1), 5 m/s² for direct-fastened (ballastless) track ({TO_BE_CHECKED})"),
)


def on_raw(limits: list[Limit] | tuple[Limit, ...]) -> list[Limit]:
    """The same limits applied to the raw peaks (every step, unfiltered) instead."""
    return [replace(lim, peak=raw_of(lim.indicator).name) for lim in limits]


def limits_on(peak: str, limits: tuple[Limit, ...] | list[Limit] = LIMITS) -> list[Limit]:
    return [lim for lim in limits if lim.peak == peak]


def _peak_of(key: object) -> str | None:
    """A limit file's key: a peak name or its sweep summary column, raw or evaluated; the limit goes
    on the evaluated peak where there is one (the report's --raw moves every limit onto the raw)."""
    name = str(key) if key in PEAK else next((p.name for p in PEAK.values() if p.summary == key), None)
    if name is None:
        return None
    return name if f"{name}_evaluated" not in PEAK else f"{name}_evaluated"


#: The fields of a [[limit]] table of a limits file.
LIMIT_FIELDS = frozenset({"key", "value", "label", "source"})


def load_limits(path: Path | None, lrr_limit: float | None = None) -> list[Limit]:
    """The registry, replaced by a TOML file's ``[[limit]]`` tables, the LRR value by ``lrr_limit``.

    A table has ``key`` (a peak indicator, or its summary column), ``value`` (SI units) and
    optionally ``label`` and ``source``.
    """
    limits = list(LIMITS)
    if path is not None:
        try:
            data = tomllib.loads(path.read_text("utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise TtbsimError(f"--limits '{path}' cannot be read ({exc}); give a TOML file of [[limit]] tables")
        tables = data.get("limit", [])
        if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
            raise TtbsimError(f"--limits '{path}': 'limit' must be an array of tables, written [[limit]]")
        limits = []
        for i, t in enumerate(tables):
            unknown = sorted(set(t) - LIMIT_FIELDS)
            if unknown:  # a typo (sourc) or a unit (unit = "kN") must not be dropped in silence
                raise TtbsimError(f"--limits '{path}', limit {i + 1}: unknown field '{unknown[0]}'; a [[limit]] "
                                  f"has {', '.join(sorted(LIMIT_FIELDS))} (the value in SI units)")
            peak = _peak_of(t.get("key"))
            value = t.get("value")
            if peak is None or isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                known = ", ".join(sorted({raw_of(lim.indicator).name for lim in LIMITS}))
                raise TtbsimError(f"--limits '{path}', limit {i + 1}: needs key (one of {known}) and a finite "
                                  "number as value, in SI units")
            if value <= 0:
                raise TtbsimError(f"--limits '{path}', limit {i + 1}: value {value:g} must be > 0 (an upper limit "
                                  "on a peak, in SI units)")
            base = next((lim for lim in LIMITS if lim.peak == peak), None)
            label = str(t.get("label", base.label if base else PEAK[peak].label))
            source = str(t.get("source", "user-defined"))
            limits.append(Limit(peak, float(value), label, source, source))
        if not limits:
            raise TtbsimError(f"--limits '{path}' defines no [[limit]] table")
    if lrr_limit is not None:  # on the LRR whichever peak (evaluated or raw) the limits use
        if not (math.isfinite(lrr_limit) and lrr_limit > 0):
            raise TtbsimError(f"--lrr-limit {lrr_limit} is not a finite number > 0; give e.g. 0.6")
        text = f"--lrr-limit {lrr_limit:g}"
        limits = [replace(lim, value=lrr_limit, short=text, source=text)
                  if raw_of(lim.indicator).name == "load_reduction_ratio_max" else lim for lim in limits]
    return limits
