"""Derailment and comfort thresholds from a sweep's summary (numpy only).

For one record and one indicator, the peaks at the tested amplitudes a_1 < a_2 < … are compared
with a limit. The threshold is the lowest amplitude at which the peak exceeds the limit, found by
linear interpolation between the last amplitude below the limit and the first above it:
    a* = a_i + (limit - v_i) / (v_{i+1} - v_i) * (a_{i+1} - a_i).
If the lowest tested amplitude already exceeds the limit, the threshold is "at or below" it; if no
tested amplitude does, it is "not reached up to" the highest. Jobs that failed or did not run are
left out of the interpolation and listed, never read as zeros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Limit:
    key: str             # a summary column
    value: float         # in the column's unit
    label: str
    unit: str
    display_scale: float  # column unit -> display unit
    display_unit: str
    source: str

    def shown(self) -> str:
        """The limit in display units, e.g. '1.3 m/s²' or '0.6'."""
        return f"{self.value * self.display_scale:g} {self.display_unit}".strip()


#: Defaults and their standards (PARAMETERS.md §5; the Chinese standards' values there are from
#: background knowledge and must be checked against the standards before a design decision).
DEFAULT_LIMITS: tuple[Limit, ...] = (
    Limit("load_reduction_ratio_max", 0.6, "wheel load reduction ratio", "1", 1.0, "",
          "GB 5599-85 allowable limit 0.60 (TB 10621-2014 bridge checks use 0.6)"),
    Limit("carbody_acceleration_max_m_s2", 1.3, "car-body vertical acceleration", "m/s^2", 1.0, "m/s²",
          "TB 10621-type comfort limit 1.3 m/s² (0.13 g)"),
    Limit("carbody_acceleration_max_m_s2", 2.5, "car-body vertical acceleration", "m/s^2", 1.0, "m/s²",
          "GB 5599-type allowable car-body vibration 2.5 m/s²"),
    Limit("wheel_rail_force_max_n", 340e3, "wheel–rail force (axle)", "N", 1e-3, "kN",
          "170 kN per wheel (TB 10761-type vertical wheel–rail force limit, to be verified), 2 wheels per axle"),
)


@dataclass(frozen=True)
class Threshold:
    record: str
    limit: Limit
    kind: str               # "interpolated" | "at-or-below" | "not-reached" | "no-data"
    amplitude_g: float      # the threshold, the lowest amplitude (at-or-below) or the highest (not-reached)
    tested: list[float]
    excluded: list[float]   # amplitudes whose job failed or is missing

    def text(self) -> str:
        if self.kind == "interpolated":
            return f"{self.amplitude_g:.2f} g"
        if self.kind == "at-or-below":
            return f"≤ {self.amplitude_g:.2f} g (exceeded at the lowest amplitude tested)"
        if self.kind == "not-reached":
            return f"not reached up to {self.amplitude_g:.2f} g"
        return "no completed job"


def threshold(record: str, amplitudes: list[float], values: list[float], limit: Limit,
              excluded: list[float] | None = None) -> Threshold:
    """The threshold amplitude of one record for one limit (see the module docstring)."""
    pairs = sorted((a, v) for a, v in zip(amplitudes, values) if not math.isnan(v))
    excluded = sorted(excluded or [])
    tested = [a for a, _ in pairs]
    if not pairs:
        return Threshold(record, limit, "no-data", math.nan, tested, excluded)
    for i, (a, v) in enumerate(pairs):
        if v > limit.value:
            if i == 0:
                return Threshold(record, limit, "at-or-below", a, tested, excluded)
            a0, v0 = pairs[i - 1]
            return Threshold(record, limit, "interpolated", a0 + (limit.value - v0) / (v - v0) * (a - a0),
                             tested, excluded)
    return Threshold(record, limit, "not-reached", pairs[-1][0], tested, excluded)


def conclusion(limit: Limit, thresholds: list[Threshold]) -> str:
    """One sentence per indicator: which records exceed the limit and from which amplitude."""
    reached = [t for t in thresholds if t.kind in ("interpolated", "at-or-below")]
    never = [t for t in thresholds if t.kind == "not-reached"]
    value = limit.shown()
    parts = []
    if reached:
        first = min(reached, key=lambda t: t.amplitude_g)
        parts.append(f"the {limit.label} exceeds {value} for {len(reached)} of {len(thresholds)} records, first "
                     f"for {first.record} from {first.text()}")
    else:
        parts.append(f"the {limit.label} stays within {value} for every record")
    if never and reached:
        parts.append("it is not reached by " + ", ".join(f"{t.record} (up to {t.amplitude_g:g} g)" for t in never))
    sentence = "; ".join(parts) + "."
    return sentence[0].upper() + sentence[1:]
