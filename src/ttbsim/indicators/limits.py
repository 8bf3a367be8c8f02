"""The limits ttbsim checks indicators against: one registry, used by the run table, the sweep table
and the report. Each limit names its peak indicator (ttbsim.channels.PEAKS), its value in SI units,
its source and its design situation. The limits apply to the evaluated peaks (filtered as the
standards filter them, ttbsim.indicators.evaluation); :func:`on_raw` moves a set of limits onto the
raw peaks.

A limit is judged only in its own design situation (:data:`SITUATIONS`, :func:`not_judged`):

- *running safety*: the wheel unloading ladder, contact loss and the lift height against the flange
  height, in every run, with or without earthquake. A vertical planar model unloads both wheels of
  an axle together: the load reduction ratio is an unloading indicator (GB 5599's allowable
  unloading), not flange climb or derailment, which need the lateral model.
- *traffic serviceability*: checks of normal running (EN 1990 A2 deck acceleration, the vertical
  wheel–rail force). Judged on runs without earthquake only; the deck acceleration moreover only with
  the girder damping EN 1991-2 §6.4.6 prescribes for it (:data:`EN1991_2_DAMPING_RATIO`). Under an
  earthquake the deck acceleration measures the girder's amplification of the ground motion: shown as
  information (a value and a multiple of the PGA), never as a verdict.
- *ride comfort* (informative): the car-body acceleration limits and Sperling, for normal running
  (Sperling is defined for stationary signals). Judged on runs without earthquake only, and then as
  information on comfort, not safety.

The Chinese standards' texts were not available to this project: the values tagged "background
knowledge, to be checked" come from docs/explanation/parameters.md §5 and must be checked against the
standard before a design decision. ``ttbsim report --limits FILE.toml`` replaces them.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from ttbsim.channels import PEAK, Peak, peak_units, raw_of
from ttbsim.errors import TtbsimError
from ttbsim.scenario.schema import Scenario

TO_BE_CHECKED = "background knowledge, to be checked"
#: The flange height of the built-in cars' wheel profile (S1002, EN 13715 designation S1002/h28), m.
FLANGE_HEIGHT_M = 0.028
#: The sweep summary's column that says a job's wheels left the rail (lift-off events, the most of a wheelset).
CONTACT_LOSS_KEY = "wheel_lift_off_count"

#: The design situations a limit belongs to, with the words a table or report uses for each.
SITUATIONS = {
    "running-safety": "running safety",
    "traffic": "traffic serviceability (without earthquake)",
    "comfort": "ride comfort (informative, without earthquake)",
}
#: The girder damping ratio EN 1991-2 §6.4.6 (Table 6.6) gives for prestressed concrete spans of 20 m and
#: more, with which the EN 1990 A2 deck acceleration is checked (background knowledge, to be checked).
EN1991_2_DAMPING_RATIO = 0.01


@dataclass(frozen=True)
class Limit:
    """An upper limit on a peak indicator (a peak above ``value`` exceeds it)."""

    peak: str        # the peak indicator (ttbsim.channels.PEAKS)
    value: float     # in the peak's SI unit
    label: str       # what the limit is on, for sentences and table headers
    short: str       # the standard, for narrow tables
    source: str      # standard and clause, or TO_BE_CHECKED
    situation: str = "running-safety"  # a key of SITUATIONS
    #: the girder damping ratio the check is defined with: judged only on runs with at most this damping
    damping_ratio_at_most: float | None = None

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

    def value_in(self, row: Mapping[str, object]) -> float:
        """The value the limit is judged on in a sweep summary row: its column, or, where that is not
        defined because the wheels left the rail (NaN with lift-off), what the quantity is at contact
        loss (the LRR 1: ``Peak.at_contact_loss``), so that the verdict rests on contact loss."""
        value = float(row[self.key])  # type: ignore[arg-type]
        lost = self.indicator.at_contact_loss
        if math.isnan(value) and lost is not None and float(row.get(CONTACT_LOSS_KEY, math.nan)) > 0:  # type: ignore[arg-type]
            return lost
        return value


def run_has_earthquake(scenario: Scenario) -> bool:
    """Whether a run is under earthquake: a record and an amplitude."""
    return scenario.earthquake.record != "none" and scenario.earthquake.amplitude_g > 0


def not_judged(limit: Limit, earthquake: bool, damping_ratio: float, girder_damped: bool = True) -> str | None:
    """Why ``limit`` gives no verdict on a run (None: it does), from the run's design situation: with or
    without earthquake, and its girder damping ratio (``girder_damped``: the Rayleigh damping is on
    the girder layer)."""
    if limit.situation == "running-safety":
        return None
    if earthquake:
        return "not judged under earthquake: a check of " + SITUATIONS[limit.situation].split(" (")[0]
    if limit.damping_ratio_at_most is not None and not (
            girder_damped and damping_ratio <= limit.damping_ratio_at_most + 1e-12):
        return (f"not judged: needs the girder damping of EN 1991-2 §6.4.6 ({limit.damping_ratio_at_most:.0%}), "
                f"this run has {damping_ratio:.0%}" + ("" if girder_damped else " off the girder"))
    return None


LIMITS: tuple[Limit, ...] = (
    # running safety: the wheel-unloading ladder (both wheels of an axle together in a planar model) and
    # contact loss
    Limit("load_reduction_ratio_max_evaluated", 0.6, "wheel load reduction ratio", "GB 5599",
          f"GB 5599-85 allowable wheel unloading 0.60; TB 10621-2014 bridge checks use 0.6 ({TO_BE_CHECKED})"),
    Limit("load_reduction_ratio_max_evaluated", 0.65, "wheel load reduction ratio", "GB 5599 danger",
          f"GB 5599-85 danger limit 0.65 ({TO_BE_CHECKED})"),
    Limit("load_reduction_ratio_max_evaluated", 0.8, "wheel load reduction ratio", "GB/T 5599-2019",
          f"GB/T 5599-2019 dynamic (instantaneous) unloading 0.80 ({TO_BE_CHECKED})"),
    Limit("wheel_lift_off_count", 0.0, "wheel contact loss (lift-off events)", "contact loss",
          "LRR = 1: the axle force reaches zero and the wheels leave the rail (a definition, not a standard's "
          "limit; the lift height decides what follows, which needs the flange height)"),
    Limit("wheel_lift_max", FLANGE_HEIGHT_M, "wheel lift height", "flange height",
          f"the flange height of the S1002 wheel profile, 28 mm above the running circle (EN 13715 designation "
          f"S1002/h28; computed from the profile's published definition, the standard's text not read): a wheel "
          f"lifted higher no longer has its flange beside the rail head; the paper names no profile, S1002 is "
          f"assumed for the ICE-3 cars ({TO_BE_CHECKED})"),
    # traffic serviceability: checks of normal running, without earthquake
    Limit("wheel_rail_force_max_evaluated", 340e3, "wheel–rail force (axle)", "TB 10761",
          f"170 kN per wheel, TB 10761-type vertical wheel–rail force limit, 2 wheels per axle ({TO_BE_CHECKED})",
          "traffic"),
    Limit("midspan_acceleration_max_abs_evaluated", 5.0, "bridge deck vertical acceleration", "EN 1990 A2",
          f"EN 1990 Annex A2 (A2.4.4.2.1), 5 m/s² for direct-fastened (ballastless) track, with the girder damping "
          f"of EN 1991-2 §6.4.6 (1 % for prestressed concrete spans of 20 m and more) ({TO_BE_CHECKED})",
          "traffic", EN1991_2_DAMPING_RATIO),
    # ride comfort, informative: for normal running
    Limit("carbody_acceleration_max_abs_evaluated", 1.3, "car-body vertical acceleration", "TB 10621",
          f"TB 10621-type comfort limit 1.3 m/s² (0.13 g) ({TO_BE_CHECKED})", "comfort"),
    Limit("carbody_acceleration_max_abs_evaluated", 2.5, "car-body vertical acceleration", "GB 5599",
          f"GB 5599-type allowable car-body vibration 2.5 m/s² ({TO_BE_CHECKED})", "comfort"),
    Limit("sperling_index", 2.5, "Sperling index (vertical)", "GB 5599 excellent",
          f"GB 5599 ride grades: below 2.5 excellent, 2.5–2.75 good, 2.75–3.0 acceptable; for stationary "
          f"signals ({TO_BE_CHECKED})", "comfort"),
)


def safety(limits: list[Limit] | tuple[Limit, ...]) -> list[Limit]:
    """The running-safety limits of a set: what thresholds and fragilities under earthquake are fitted for."""
    return [lim for lim in limits if lim.situation == "running-safety"]


def with_raw_unloading(limits: list[Limit] | tuple[Limit, ...]) -> list[Limit]:
    """``limits`` with each evaluated wheel-unloading limit followed by the same limit on the raw peak: the
    evaluation's low-pass moves the unloading thresholds, so a report shows both."""
    out = []
    for lim in limits:
        out.append(lim)
        if lim.indicator.evaluated and raw_of(lim.indicator).name == "load_reduction_ratio_max":
            out.append(replace(lim, peak=raw_of(lim.indicator).name, label=f"{lim.label} (raw)"))
    return out


def on_raw(limits: list[Limit] | tuple[Limit, ...]) -> list[Limit]:
    """The same limits applied to the raw peaks (every step, unfiltered) instead."""
    return [replace(lim, peak=raw_of(lim.indicator).name) for lim in limits]


def limits_on(peak: str, limits: tuple[Limit, ...] | list[Limit] = LIMITS) -> list[Limit]:
    return [lim for lim in limits if lim.peak == peak]


def _peak_of(key: object) -> str | None:
    """A limit file's key: a peak name or its sweep summary column, raw or evaluated; the limit goes
    on the evaluated peak where there is one (the report's --raw moves every limit onto the raw)."""
    if not isinstance(key, str):  # a list or a table is no key (and cannot be looked up)
        return None
    name = key if key in PEAK else next((p.name for p in PEAK.values() if p.summary == key), None)
    if name is None:
        return None
    return name if f"{name}_evaluated" not in PEAK else f"{name}_evaluated"


#: The fields of a [[limit]] table of a limits file.
LIMIT_FIELDS = frozenset({"key", "value", "label", "source", "situation"})


def load_limits(path: Path | None, lrr_limit: float | None = None) -> list[Limit]:
    """The registry, replaced by a TOML file's ``[[limit]]`` tables, the LRR value by ``lrr_limit``.

    A table has ``key`` (a peak indicator, or its summary column), ``value`` (SI units) and
    optionally ``label``, ``source`` and ``situation`` (a key of SITUATIONS; default: that of the
    registry's limit on the same indicator, else running safety).
    """
    limits = list(LIMITS)
    if path is not None:
        if Path(path).is_dir():
            raise TtbsimError(f"--limits '{path}' is a folder; give a TOML file of [[limit]] tables")
        try:
            data = tomllib.loads(Path(path).read_text("utf-8"))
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
            situation = t.get("situation", base.situation if base else "running-safety")
            if situation not in SITUATIONS:
                raise TtbsimError(f"--limits '{path}', limit {i + 1}: situation '{situation}' is none of "
                                  f"{', '.join(SITUATIONS)}")
            twin = next((j for j, lim in enumerate(limits) if lim.peak == peak and lim.value == float(value)), None)
            if twin is not None:
                raise TtbsimError(f"--limits '{path}': limit {i + 1} repeats limit {twin + 1} ({peak} = {value:g}); "
                                  "give each limit once")
            limits.append(Limit(peak, float(value), label, source, source, situation,
                                base.damping_ratio_at_most if base else None))
        if not limits:
            raise TtbsimError(f"--limits '{path}' defines no [[limit]] table")
    if lrr_limit is not None:  # the ladder on the LRR becomes this one value, whichever peak the limits use
        if not (math.isfinite(lrr_limit) and lrr_limit > 0):
            raise TtbsimError(f"--lrr-limit {lrr_limit} is not a finite number > 0; give e.g. 0.6")
        text = f"--lrr-limit {lrr_limit:g}"
        out, seen = [], set()
        for lim in limits:
            if raw_of(lim.indicator).name == "load_reduction_ratio_max":
                if lim.peak in seen:
                    continue
                seen.add(lim.peak)
                lim = replace(lim, value=lrr_limit, short=text, source=text)
            out.append(lim)
        limits = out
    return limits
