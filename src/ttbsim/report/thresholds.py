"""Derailment and comfort thresholds from a sweep's summary (numpy only).

For one record and one indicator, the peaks at the tested amplitudes a_1 < a_2 < … are compared
with a limit. The threshold is the lowest amplitude at which the peak exceeds the limit, found by
linear interpolation between the last amplitude below the limit and the first above it:
    a* = a_i + (limit - v_i) / (v_{i+1} - v_i) * (a_{i+1} - a_i).
If the lowest tested amplitude already exceeds the limit, the threshold is "at or below" it; if no
tested amplitude does, it is "not reached up to" the highest. The sweep's baseline (no earthquake)
is every record's point at 0 g: when it already exceeds the limit, the irregularity alone does. Jobs
that failed or did not run are left out of the interpolation and listed, never read as zeros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ttbsim.indicators.limits import Limit


@dataclass(frozen=True)
class Threshold:
    record: str
    limit: Limit
    kind: str               # "interpolated" | "at-or-below" | "without-earthquake" | "not-reached" | "no-data"
    amplitude_g: float      # the threshold, the lowest amplitude (at-or-below) or the highest (not-reached)
    tested: list[float]
    excluded: list[float]   # amplitudes whose job failed or is missing

    def text(self) -> str:
        if self.kind == "interpolated":
            return f"{self.amplitude_g:.2f} g"
        if self.kind == "without-earthquake":
            return "exceeded without earthquake (the irregularity alone)"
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
            if i == 0:  # the baseline (0 g) exceeding it: the irregularity alone does
                kind = "without-earthquake" if a == 0.0 else "at-or-below"
                return Threshold(record, limit, kind, a, tested, excluded)
            a0, v0 = pairs[i - 1]
            return Threshold(record, limit, "interpolated", a0 + (limit.value - v0) / (v - v0) * (a - a0),
                             tested, excluded)
    return Threshold(record, limit, "not-reached", pairs[-1][0], tested, excluded)


def conclusion(limit: Limit, thresholds: list[Threshold]) -> str:
    """One sentence per indicator: which records exceed the limit and from which amplitude."""
    reached = [t for t in thresholds if t.kind in ("interpolated", "at-or-below", "without-earthquake")]
    never = [t for t in thresholds if t.kind == "not-reached"]
    value = limit.shown()
    parts = []
    if reached and all(t.kind == "without-earthquake" for t in reached):
        parts.append(f"the {limit.label} exceeds {value} without earthquake, from the track irregularity alone")
    elif reached:
        first = min(reached, key=lambda t: t.amplitude_g)
        when = ("without earthquake (the irregularity alone)" if first.kind == "without-earthquake"
                else f"from {first.text()}")
        parts.append(f"the {limit.label} exceeds {value} for {len(reached)} of {len(thresholds)} records, first "
                     f"for {first.record} {when}")
    else:
        parts.append(f"the {limit.label} stays within {value} for every record")
    if never and reached:
        parts.append("it is not reached by " + ", ".join(f"{t.record} (up to {t.amplitude_g:g} g)" for t in never))
    sentence = "; ".join(parts) + "."
    return sentence[0].upper() + sentence[1:]
