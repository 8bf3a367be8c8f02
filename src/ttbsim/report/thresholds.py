"""Derailment and comfort thresholds from a sweep's summary (numpy only).

For one record and one indicator, the peaks at the tested amplitudes a_1 < a_2 < … are compared
with a limit. The threshold is the lowest amplitude at which the peak exceeds the limit, found by
linear interpolation between the last amplitude below the limit and the first above it:
    a* = a_i + (limit - v_i) / (v_{i+1} - v_i) * (a_{i+1} - a_i).
A count of events (the wheel lift-offs) has no values between its integers to interpolate: its
threshold lies between the last amplitude without the event and the first with it, and is given as
that bracket (``kind`` "bracketed"; ``amplitude_g`` its lower end, the conservative one, which the
seeds' medians use). If the lowest tested amplitude already exceeds the limit, the threshold is "at or
below" it; if no tested amplitude does, it is "not reached up to" the highest. The sweep's baseline (no earthquake)
is every record's point at 0 g: when it already exceeds the limit, the irregularity alone does. Jobs
that failed or did not run are left out of the interpolation and listed, never read as zeros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ttbsim.indicators.limits import Limit
from ttbsim.sweep.spec import exact_text


@dataclass(frozen=True)
class Threshold:
    record: str
    limit: Limit
    kind: str               # "interpolated" | "bracketed" | "at-or-below" | "without-earthquake" | "not-reached"
                            # | "no-data"
    amplitude_g: float      # the threshold (bracketed: its lower end), the lowest amplitude (at-or-below) or
                            # the highest (not-reached)
    tested: list[float]
    excluded: list[float]   # amplitudes whose job failed or is missing
    seed: int | None = None         # the irregularity seed of the jobs (the report sets it)
    speed_kmh: float | None = None  # ... and their speed
    exceeded_at_g: float = math.nan  # bracketed: the first tested amplitude that exceeds the limit

    def text(self) -> str:
        if self.kind == "interpolated":
            return f"{self.amplitude_g:.2f} g"
        if self.kind == "bracketed":
            return f"{self.amplitude_g:.2f}–{self.exceeded_at_g:.2f} g"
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
            if limit.indicator.reduction == "lift_off_count":
                return Threshold(record, limit, "bracketed", a0, tested, excluded, exceeded_at_g=a)
            return Threshold(record, limit, "interpolated", a0 + (limit.value - v0) / (v - v0) * (a - a0),
                             tested, excluded)
    return Threshold(record, limit, "not-reached", pairs[-1][0], tested, excluded)


def _covered(t: Threshold) -> str:
    """The amplitudes a record's result rests on, and the failed ones above them (which it cannot cover)."""
    text = f"{t.record} (tested {exact_text(min(t.tested))}–{exact_text(max(t.tested))} g"
    above = [a for a in t.excluded if a > max(t.tested)]
    if above:
        text += f"; the jobs at {', '.join(map(exact_text, above))} g did not finish"
    return text + ")"


def conclusion(limit: Limit, thresholds: list[Threshold]) -> str:
    """One sentence per indicator: which records exceed the limit and from which amplitude.

    It rests only on jobs that finished and computed the indicator, and says the amplitudes it covers:
    a record with no such job (every job failed; a moving-force train has no car body) is named as
    such, never counted as staying within the limit.
    """
    reached = [t for t in thresholds if t.kind in ("interpolated", "bracketed", "at-or-below", "without-earthquake")]
    never = [t for t in thresholds if t.kind == "not-reached"]
    nodata = [t for t in thresholds if t.kind == "no-data"]
    value = limit.shown()
    if not reached and not never:
        records = ", ".join(t.record for t in nodata) or "none"
        return (f"No finished job computed the {limit.label} (records: {records}): nothing can be concluded on "
                f"the limit {value}.")
    parts = []
    if reached and all(t.kind == "without-earthquake" for t in reached):
        parts.append(f"the {limit.label} exceeds {value} without earthquake, from the track irregularity alone")
    elif reached:
        first = min(reached, key=lambda t: t.amplitude_g)
        when = ("without earthquake (the irregularity alone)" if first.kind == "without-earthquake"
                else f"between {first.amplitude_g:.2f} and {first.exceeded_at_g:.2f} g" if first.kind == "bracketed"
                else f"from {first.text()}")
        parts.append(f"the {limit.label} exceeds {value} for {len(reached)} of {len(thresholds)} records, first "
                     f"for {first.record} {when}")
    if never:
        lead = "it is not reached by " if reached else f"the {limit.label} stays within {value} for "
        parts.append(lead + ", ".join(_covered(t) for t in never))
    if nodata:
        parts.append("no finished job computed it for " + ", ".join(t.record for t in nodata))
    sentence = "; ".join(parts) + "."
    return sentence[0].upper() + sentence[1:]
