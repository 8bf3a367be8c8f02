"""What a run records: the output channels and the peak indicators, each listed once.

Conventions (docs/explanation/model.md §1, §8): SI units; z, displacements and accelerations positive downward;
wheel–rail force positive in compression; accelerations of the car body and the girder absolute
(relative + ground). A history is (n,) or (n, width), ``per`` naming what its columns are:
``car`` (front to back), ``bogie`` (front to back over the whole train: a car's front bogie, then its
rear one), ``wheelset`` (front to back over the whole train), ``span`` (1st first), ``dof`` (the train's
DOF vector, ttbsim.model.vehicle). A suspension's stroke is positive in compression.

The engines, the recorder, the HDF5 layer, the run table, the sweep summary and the report all
derive from :data:`CHANNELS` and :data:`PEAKS`:

- a channel with a :class:`Pick` is read from the integrated state at every step by both engines
  (the compiled loop gets the picks as index arrays and records them in one pass);
- a channel with a ``derive`` function is computed from other channels by the recorder
  (``ttbsim.indicators``);
- a :class:`Peak` reduces one channel over the analysis window, a chunk at a time (``max``,
  ``min``, ``max_abs``; ``lift_off_count`` and ``lift_off_time``, the events and the time with the
  axle force <= 0, every step) or from the recorded history at the end (``sperling``, and ISO 2631-1's
  ``mtvv`` and ``vdv`` of the Wk-weighted car-body acceleration); an *evaluated*
  peak reduces the channel filtered as the standards filter it (its ``evaluation``,
  ttbsim.indicators.evaluation), a raw one every step as integrated. The evaluated unloading of a
  wheelset whose wheels left the rail is not defined (NaN, "contact lost": ``Peak.at_contact_loss``).

Adding an output is one entry here plus, for a derived channel or a new reduction, the code that
computes it in ``ttbsim.indicators``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ttbsim.indicators.peaks import load_reduction_ratio
from ttbsim.model.vehicle import Strokes

#: The state arrays a Pick can read (ttbsim.integrate): track–bridge u_b, v_b, a_b (natural DOF
#: order), train u_v, v_v, a_v (measured from the train's static state), axle forces, and the contact
#: compression the step's forces leave (delta = Zw - u_r - r, m; negative by the gap where the wheels
#: are off the rail).
SOURCES = ("u_b", "v_b", "a_b", "u_v", "v_v", "a_v", "force", "compression")
#: The index sets a Pick can name (ttbsim.integrate.system.CoupledSystem.indices).
INDEX_SETS = ("carbody", "wheelset", "midspan", "vehicle")


@dataclass(frozen=True)
class Pick:
    """Entries ``at`` of the state array ``source`` at every step, plus a_g if ``absolute``."""

    source: Literal["u_b", "v_b", "a_b", "u_v", "v_v", "a_v", "force", "compression"]
    at: Literal["carbody", "wheelset", "midspan", "vehicle"]
    absolute: bool = False


@dataclass(frozen=True)
class Context:
    """What derived channels need of the model besides other channels."""

    static_axle_load_n: np.ndarray  # per wheelset, N
    secondary: Strokes = field(default_factory=Strokes.none)  # per bogie (ttbsim.model.vehicle)
    primary: Strokes = field(default_factory=Strokes.none)    # per wheelset
    separates: bool = True  # the contact law lets the wheels leave the rail (a gap, not tension, below 0)

    def width(self, per: str) -> int:
        """How many columns a derived channel ``per`` this kind has."""
        return {"wheelset": len(self.static_axle_load_n), "bogie": len(self.secondary)}[per]


@dataclass(frozen=True)
class Channel:
    name: str                       # the HDF5 path of a run's group
    per: Literal["car", "bogie", "wheelset", "span", "dof"] | None
    units: str
    positive: str | None
    description: str
    pick: Pick | None = None        # read from the state by the engines
    derive: Callable[[dict[str, np.ndarray], Context], np.ndarray] | None = None
    needs_vehicle: bool = False     # absent with the moving-force train (no vehicle DOFs)
    #: The filter its evaluated peaks use (ttbsim.indicators.evaluation: "force", "carbody", "deck");
    #: a derived channel inherits its inputs' evaluation.
    evaluation: str | None = None
    #: kept as a history (and written); False for what only feeds derived channels
    stored: bool = True


def _lrr(channels: dict[str, np.ndarray], context: Context) -> np.ndarray:
    return load_reduction_ratio(channels["train/wheel_rail_force"], context.static_axle_load_n)


def _wheel_lift(channels: dict[str, np.ndarray], context: Context) -> np.ndarray:
    """The gap between wheel and rail, max(-delta, 0); zero under a law that holds in tension."""
    compression = channels["train/contact_compression"]
    return np.maximum(-compression, 0.0) if context.separates else np.zeros_like(compression)


def _secondary_stroke(channels: dict[str, np.ndarray], context: Context) -> np.ndarray:
    return context.secondary.of(channels["train/displacement"])


def _primary_stroke(channels: dict[str, np.ndarray], context: Context) -> np.ndarray:
    return context.primary.of(channels["train/displacement"])


CHANNELS: tuple[Channel, ...] = (
    Channel("ground/acceleration", None, "m/s^2", "down", "vertical ground acceleration a_g(t) as applied"),
    Channel("train/carbody_acceleration", "car", "m/s^2", "down",
            "absolute car-body acceleration at the car-body centre, per car",
            pick=Pick("a_v", "carbody", absolute=True), needs_vehicle=True, evaluation="carbody"),
    Channel("train/wheel_rail_force", "wheelset", "N", "compression",
            "wheel-rail force per wheelset (both wheels)", pick=Pick("force", "wheelset"), evaluation="force"),
    Channel("train/load_reduction_ratio", "wheelset", "1", None,
            "(P0 - P)/P0 per wheelset, P0 the static axle load", derive=_lrr, evaluation="force"),
    Channel("train/contact_compression", "wheelset", "m", "compression",
            "wheel-rail contact compression Zw - u_r - r per wheelset (the law's argument); feeds the lift, not "
            "stored", pick=Pick("compression", "wheelset"), needs_vehicle=True, stored=False),
    Channel("train/wheel_lift", "wheelset", "m", "up",
            "gap between wheel and rail while the wheels are off it, per wheelset (0 in contact)",
            derive=_wheel_lift, needs_vehicle=True),
    Channel("bridge/midspan_displacement", "span", "m", "down",
            "girder midspan displacement relative to the ground, per span", pick=Pick("u_b", "midspan")),
    Channel("bridge/midspan_acceleration", "span", "m/s^2", "down",
            "absolute girder midspan acceleration, per span", pick=Pick("a_b", "midspan", absolute=True),
            evaluation="deck"),
    Channel("train/displacement", "dof", "m", "down",
            "the train's DOFs (ttbsim.model.vehicle), from the static state; feeds the strokes, not stored",
            pick=Pick("u_v", "vehicle"), needs_vehicle=True, stored=False),
    Channel("train/secondary_stroke", "bogie", "m", "compression",
            "secondary suspension stroke per bogie: car body at the bogie's pivot minus bogie centre, from the "
            "static state", derive=_secondary_stroke, needs_vehicle=True),
    Channel("train/primary_stroke", "wheelset", "m", "compression",
            "primary suspension stroke per wheelset (its axle boxes): bogie at the axle minus wheelset, from the "
            "static state", derive=_primary_stroke, needs_vehicle=True),
)

#: The time axis of every history (not a channel: it is the same for all).
TIME = ("time", "s", "time since the start of the run")


@dataclass(frozen=True)
class Peak:
    """A peak indicator: ``reduction`` of ``channel`` over the analysis window, per column."""

    name: str                       # peaks/<name> in HDF5
    channel: str
    reduction: Literal["max", "min", "max_abs", "sperling", "mtvv", "vdv", "lift_off_count", "lift_off_time"]
    label: str                      # the run table's row
    display_scale: float            # SI -> display unit
    display_unit: str
    summary: str                    # the sweep summary's column over the whole train (or bridge)
    summary_first: str | None = None  # ... and of the first car / wheelset, as the paper plots them
    description: str = ""
    short: str = ""                 # a short name for files (the report's figures)
    evaluated: bool = False         # of the channel filtered as its evaluation says, not raw
    #: For an evaluated peak of the wheel force: what the quantity is once the wheels have left the rail
    #: (the force 0, the LRR 1). A low-passed force is no force after contact loss, so the peak of a
    #: wheelset that lost contact is not defined (NaN, "contact lost"), and a verdict takes this value.
    at_contact_loss: float | None = None

    @property
    def worst(self) -> str:
        """Which end of the values is the worst: 'min' for a minimum, else 'max'."""
        return "min" if self.reduction == "min" else "max"


PEAKS: tuple[Peak, ...] = (
    # evaluated as the standards evaluate them (ttbsim.indicators.evaluation): what limits apply to
    Peak("carbody_acceleration_max_abs_evaluated", "train/carbody_acceleration", "max_abs",
         "car-body acc. max |a|", 1.0, "m/s^2", "carbody_acceleration_max_evaluated_m_s2",
         "carbody_acceleration_car1_evaluated_m_s2", short="carbody", evaluated=True),
    Peak("wheel_rail_force_max_evaluated", "train/wheel_rail_force", "max", "wheel–rail force max", 1e-3, "kN",
         "wheel_rail_force_max_evaluated_n", "wheel_rail_force_ws1_max_evaluated_n", short="force", evaluated=True),
    Peak("wheel_rail_force_min_evaluated", "train/wheel_rail_force", "min", "wheel–rail force min", 1e-3, "kN",
         "wheel_rail_force_min_evaluated_n", "wheel_rail_force_ws1_min_evaluated_n", short="force-min",
         evaluated=True, at_contact_loss=0.0),
    Peak("load_reduction_ratio_max_evaluated", "train/load_reduction_ratio", "max", "load reduction ratio max",
         1.0, "-", "load_reduction_ratio_max_evaluated", "load_reduction_ratio_ws1_max_evaluated", short="lrr",
         evaluated=True, at_contact_loss=1.0),
    Peak("midspan_acceleration_max_abs_evaluated", "bridge/midspan_acceleration", "max_abs", "midspan acc. max |a|",
         1.0, "m/s^2", "midspan_acceleration_max_evaluated_m_s2", short="deck-acceleration", evaluated=True),
    Peak("sperling_index", "train/carbody_acceleration", "sperling", "Sperling index (vertical)", 1.0, "-",
         "sperling_index_max", None, "vertical, over the analysis window, by one-third-octave bands", "sperling"),
    Peak("carbody_mtvv", "train/carbody_acceleration", "mtvv", "car-body MTVV", 1.0, "m/s^2",
         "carbody_mtvv_m_s2", None, "the largest 1-s running RMS of the Wk-weighted acceleration, over the "
         "analysis window (ISO 2631-1 §6.3.1, for transients; not defined for a window under 1 s)", "mtvv"),
    Peak("carbody_vdv", "train/carbody_acceleration", "vdv", "car-body VDV", 1.0, "m/s^1.75",
         "carbody_vdv_m_s1_75", None, "the fourth-power vibration dose value of the Wk-weighted acceleration "
         "over the analysis window (ISO 2631-1 §6.3.2)", "vdv"),
    Peak("midspan_displacement_max_abs", "bridge/midspan_displacement", "max_abs", "midspan disp. max |w|",
         1e3, "mm", "midspan_displacement_max_m", short="midspan-displacement"),
    # raw: every step of the analysis window, unfiltered
    Peak("carbody_acceleration_max_abs", "train/carbody_acceleration", "max_abs", "car-body acc. max |a|",
         1.0, "m/s^2", "carbody_acceleration_max_m_s2", "carbody_acceleration_car1_m_s2", short="carbody-raw"),
    Peak("wheel_rail_force_max", "train/wheel_rail_force", "max", "wheel–rail force max", 1e-3, "kN",
         "wheel_rail_force_max_n", "wheel_rail_force_ws1_max_n", short="force-raw"),
    Peak("wheel_rail_force_min", "train/wheel_rail_force", "min", "wheel–rail force min", 1e-3, "kN",
         "wheel_rail_force_min_n", "wheel_rail_force_ws1_min_n", short="force-min-raw"),
    Peak("load_reduction_ratio_max", "train/load_reduction_ratio", "max", "load reduction ratio max", 1.0, "-",
         "load_reduction_ratio_max", "load_reduction_ratio_ws1_max", short="lrr-raw"),
    Peak("midspan_acceleration_max_abs", "bridge/midspan_acceleration", "max_abs", "midspan acc. max |a|",
         1.0, "m/s^2", "midspan_acceleration_max_m_s2", short="deck-acceleration-raw"),
    # wheel lift-off, every step: the short nonlinear events a peak can hide (and a larger time step lose)
    Peak("wheel_lift_off_count", "train/wheel_rail_force", "lift_off_count", "wheel lift-off events", 1.0, "-",
         "wheel_lift_off_count", "wheel_lift_off_ws1_count",
         "events with the axle force <= 0 (the wheels carry no load), every step", "lift-off-count"),
    Peak("wheel_lift_off_time", "train/wheel_rail_force", "lift_off_time", "wheel lift-off time", 1e3, "ms",
         "wheel_lift_off_time_s", "wheel_lift_off_ws1_time_s",
         "time with the axle force <= 0, summed over the events, every step", "lift-off-time"),
    Peak("wheel_lift_max", "train/wheel_lift", "max", "wheel lift height", 1e3, "mm", "wheel_lift_max_m",
         "wheel_lift_ws1_max_m", "the largest gap between wheel and rail, every step", "lift-height"),
    # suspension travel, every step: where the linear suspension would run into its stops
    Peak("secondary_stroke_max", "train/secondary_stroke", "max", "secondary stroke (compr.)", 1e3,
         "mm", "secondary_stroke_max_m", short="secondary-stroke"),
    Peak("secondary_stroke_min", "train/secondary_stroke", "min", "secondary stroke (ext.)", 1e3,
         "mm", "secondary_stroke_min_m", short="secondary-stroke-min"),
    Peak("primary_stroke_max", "train/primary_stroke", "max", "primary stroke (compr.)", 1e3,
         "mm", "primary_stroke_max_m", short="primary-stroke"),
    Peak("primary_stroke_min", "train/primary_stroke", "min", "primary stroke (ext.)", 1e3,
         "mm", "primary_stroke_min_m", short="primary-stroke-min"),
)

CHANNEL = {c.name: c for c in CHANNELS}
PEAK = {p.name: p for p in PEAKS}


def raw_of(peak: Peak) -> Peak:
    """The raw peak of an evaluated one (the peak itself if it is raw)."""
    if not peak.evaluated:
        return peak
    return PEAK[peak.name.removesuffix("_evaluated")]


def channels_for(sprung: bool) -> tuple[Channel, ...]:
    """The channels a run records: without vehicle DOFs (moving forces) no car-body channel."""
    return tuple(c for c in CHANNELS if sprung or not c.needs_vehicle)


def peaks_for(sprung: bool) -> tuple[Peak, ...]:
    names = {c.name for c in channels_for(sprung)}
    return tuple(p for p in PEAKS if p.channel in names)


#: The unit a reduction gives its peak where it is not its channel's: the one place a peak's unit comes from
#: (a count and an index are numbers, a time off the rail is seconds, a dose value m/s^1.75).
REDUCTION_UNITS = {"sperling": "1", "lift_off_count": "1", "lift_off_time": "s", "vdv": "m/s^1.75"}


def peak_units(peak: Peak) -> str:
    """A peak's SI unit: its reduction's (:data:`REDUCTION_UNITS`), else its channel's."""
    return REDUCTION_UNITS.get(peak.reduction, CHANNEL[peak.channel].units)


def peak_index(peak: Peak) -> str:
    """What a peak's entries are indexed by, e.g. 'per wheelset'."""
    per = CHANNEL[peak.channel].per
    text = f"per {per}" if per else "scalar"
    return f"{text}, {peak.description}" if peak.description else text


def summary_units() -> dict[str, str]:
    """Unit of every summary column that comes from a peak."""
    out = {}
    for p in PEAKS:
        out[p.summary] = peak_units(p)
        if p.summary_first:
            out[p.summary_first] = peak_units(p)
    return out


def summary_peak_columns() -> dict[str, tuple[Peak, int | None]]:
    """Summary column -> (peak, column index or None for the worst over all columns), in PEAKS order
    (the train-wide column of a peak, then its first car's or wheelset's)."""
    out: dict[str, tuple[Peak, int | None]] = {}
    for p in PEAKS:
        out[p.summary] = (p, None)
        if p.summary_first:
            out[p.summary_first] = (p, 0)
    return out


def summary_values(peaks: dict[str, np.ndarray]) -> dict[str, float]:
    """The summary columns of one run's peaks (NaN where the run computed no such peak): the worst
    over the train (or bridge), and the first car's or wheelset's."""
    out = {}
    for column, (peak, index) in summary_peak_columns().items():
        values = peaks.get(peak.name)
        if values is None:
            out[column] = float("nan")
            continue
        values = np.asarray(values)
        worst = values.min() if peak.worst == "min" else values.max()
        out[column] = float(values[index] if index is not None else worst)
    return out
