"""How many spans the closed loop needs: loops of N spans against a long conventional reference.

On a loop of N spans the train comes round every L_ring = N * pitch; its span 1 then stands for
spans 1, N+1, 2N+1, … of a long conventional bridge (the paper's §3 argument). While the train's
front wheelset is on lap k (x_front in [k L_ring, (k+1) L_ring)), the loop's span-1 midspan history
is compared with the reference's span kN+1: the *equivalent* history stitches those spans together.
Errors are over the analysis window (docs/explanation/model.md §8), relative to the reference:
    peak error  = (max|w_loop| - max|w_eq|) / max|w_eq|
    RMS error   = rms(w_loop - w_eq) / max|w_eq|
and likewise for the first wheelset's peak force and the first car's peak acceleration.
The closed loop is valid only when a span's vibration has died out before the train re-enters
(docs/explanation/model.md §3.2): the ring must exceed the train, and the free vibration left behind decays as
exp(-xi w1 t), so after a decay distance v ln(1/tol) / (xi w1) it is below ``tol`` of its amplitude.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ttbsim.errors import TtbsimError
from ttbsim.result import Result
from ttbsim.scenario.schema import Scenario


def with_bridge(sc: Scenario, model: str, n_spans: int) -> Scenario:
    return sc.model_copy(update={"bridge": sc.bridge.model_copy(update={"model": model, "n_spans": n_spans})})


def span_pitch_m(sc: Scenario) -> float:
    return (sc.bridge.elements_per_span + 1) * sc.track.element_length_m


def front_wheelset_x0_m(sc: Scenario, train_wheel_span_m: float) -> float:
    return -sc.train.approach_length_m if sc.train.start == "approach" else train_wheel_span_m


def auto_reference_spans(sc: Scenario, train_wheel_span_m: float) -> int:
    """Spans of a conventional bridge that the front wheelset does not leave before the end."""
    x_end = front_wheelset_x0_m(sc, train_wheel_span_m) + sc.speed_m_s * sc.simulation.duration_s
    return max(1, math.ceil(x_end / span_pitch_m(sc)) + 1)


@dataclass(frozen=True)
class DecayBound:
    train_length_m: float
    decay_distance_m: float
    min_spans_train: int     # ring longer than the train
    min_spans_decay: int     # ring longer than train + decay distance


def decay_bound(sc: Scenario, train_length_m: float, tolerance: float) -> DecayBound:
    """Kinematic lower bound on the ring (conservative: the free vibration's own amplitude)."""
    f1 = sc.damping.frequencies_hz[0]
    xi = sc.damping.ratio
    decay = math.inf if xi == 0 else sc.speed_m_s * math.log(1.0 / tolerance) / (xi * 2 * math.pi * f1)
    pitch = span_pitch_m(sc)
    return DecayBound(train_length_m, decay, math.ceil(train_length_m / pitch),
                      math.ceil((train_length_m + decay) / pitch) if math.isfinite(decay) else 10**9)


def equivalent_history(reference: Result, loop_spans: int, x_front_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The reference's midspan history of the span the loop's span 1 stands for, and the lap index."""
    mid = reference.histories["bridge/midspan_displacement"]
    pitch = span_pitch_m(reference.scenario)
    lap = np.floor(np.maximum(x_front_m, 0.0) / (loop_spans * pitch)).astype(int)
    span = lap * loop_spans
    if np.any(span >= mid.shape[1]):
        raise ValueError("the reference bridge is too short for the loop's laps")
    return mid[np.arange(len(mid)), span], lap


@dataclass(frozen=True)
class Comparison:
    n_spans: int
    dofs: int
    wall_time_s: float
    peak_loop_m: float
    peak_reference_m: float
    peak_error: float
    rms_error: float
    force_error: float
    carbody_error: float
    laps: list[int]
    loop_history_m: np.ndarray
    equivalent_history_m: np.ndarray
    shorter_than_train: bool

    @property
    def worst_error(self) -> float:
        """What the recommendation uses: the midspan and wheel–rail force peaks (the paper's Table 4
        and Figure 9). The car-body error is reported only: without irregularity or earthquake the
        car body hardly moves, and a relative error of a near-zero peak says nothing."""
        return max(abs(self.peak_error), abs(self.force_error))


def _window(result: Result) -> np.ndarray:
    t = result.time_s
    return (t >= result.window_start_s - 1e-12) & (t <= result.window_end_s + 1e-12)


def compare(loop: Result, reference: Result, x_front0_m: float, train_length_m: float) -> Comparison:
    """The loop's span 1, first wheelset and first car against the reference's equivalents."""
    n = loop.scenario.bridge.n_spans
    t = loop.time_s
    if len(t) != len(reference.time_s) or not np.allclose(t, reference.time_s):
        raise ValueError("loop and reference must be recorded at the same times")
    x_front = x_front0_m + loop.scenario.speed_m_s * t
    eq, lap = equivalent_history(reference, n, x_front)
    w = _window(loop) & _window(reference)
    w_loop = loop.histories["bridge/midspan_displacement"][:, 0]
    peak_ref = float(np.max(np.abs(eq[w])))
    peak_loop = float(np.max(np.abs(w_loop[w])))
    force_l = loop.histories["train/wheel_rail_force"][w, 0]
    force_r = reference.histories["train/wheel_rail_force"][w, 0]
    force_err = (float(force_l.max()) - float(force_r.max())) / float(force_r.max())
    body_l = loop.histories.get("train/carbody_acceleration")
    body_r = reference.histories.get("train/carbody_acceleration")
    body_err = 0.0
    if body_l is not None and body_r is not None:
        pr = float(np.max(np.abs(body_r[w, 0])))
        body_err = (float(np.max(np.abs(body_l[w, 0]))) - pr) / max(pr, 1e-12)
    return Comparison(
        n_spans=n, dofs=loop.dofs, wall_time_s=loop.wall_time_s,
        peak_loop_m=peak_loop, peak_reference_m=peak_ref, peak_error=(peak_loop - peak_ref) / peak_ref,
        rms_error=float(np.sqrt(np.mean((w_loop[w] - eq[w]) ** 2)) / peak_ref),
        force_error=float(force_err), carbody_error=float(body_err),
        laps=sorted(set(lap[w].tolist())), loop_history_m=w_loop, equivalent_history_m=eq,
        shorter_than_train=n * span_pitch_m(loop.scenario) < train_length_m,
    )


def recommend(comparisons: list[Comparison], tolerance: float) -> Comparison | None:
    """The smallest loop, not shorter than the train, whose errors are all within ``tolerance``."""
    valid = [c for c in comparisons if not c.shorter_than_train and c.worst_error <= tolerance]
    return min(valid, key=lambda c: c.n_spans) if valid else None


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate_spans` found: the reference run, one comparison per loop, the bound and
    the recommendation (None: no loop of those tried is within the tolerance)."""

    base: Scenario
    reference: Result
    reference_spans: int
    comparisons: list[Comparison]
    bound: DecayBound
    tolerance: float
    best: Comparison | None


def _run_quietly(sc: Scenario) -> Result:
    from ttbsim.pipeline import TtbsimWarning, run

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TtbsimWarning)  # a short loop is flagged in the comparison instead
        return run(sc)


def calibrate_spans(base: Scenario, *, spans: Sequence[int] = (5, 7, 9, 11), reference_spans: int | str = "auto",
                    tolerance: float = 0.01, jobs: int = 2,
                    on_status: Callable[[str], None] | None = None) -> Calibration:
    """Closed loops of each span count against a long conventional reference: ``ttbsim calibrate-spans``.

    Parameters
    ----------
    base
        The scenario (its bridge's model and span count are replaced).
    spans
        The loops' span counts.
    reference_spans
        The conventional reference's, or ``"auto"``: the shortest the train does not leave before the end.
    tolerance
        Of the midspan and force peaks, for the recommendation.
    jobs
        Worker processes.
    on_status
        Called with a short text as the runs finish.

    Returns
    -------
    Calibration
        Each loop's errors, DOFs and times, the recommended span count and the decay bound.

    Raises
    ------
    TtbsimError
        On bad input, and for a run that stops (a comparison needs whole runs).
    """
    import joblib

    from ttbsim.pipeline import prepare

    if not 0.0 < tolerance < 1.0:
        raise TtbsimError(f"--tolerance {tolerance:g} must lie between 0 and 1 (e.g. 0.01 for 1 %)")
    counts = sorted(set(int(n) for n in spans))
    if not counts or counts[0] < 1:
        raise TtbsimError(f"--spans {', '.join(map(str, spans)) or '(none)'} needs positive span counts, "
                          "e.g. 5,7,9,11")
    probe = prepare(with_bridge(base, "closed-loop", counts[-1]))
    wheel_span = float(probe.train.wheelset_x0_m[0] - probe.train.wheelset_x0_m[-1])
    needed = auto_reference_spans(base, wheel_span)
    if reference_spans == "auto":
        n_ref = needed
    else:
        try:
            n_ref = int(reference_spans)
        except ValueError:
            raise TtbsimError(f"--reference-spans '{reference_spans}' is not a number or 'auto'") from None
    if n_ref < needed:
        raise TtbsimError(f"--reference-spans {n_ref} is too short: the train leaves it before "
                          f"{base.simulation.duration_s:g} s; use at least {needed} (or auto)")
    scenarios = [with_bridge(base, "conventional", n_ref)] + [with_bridge(base, "closed-loop", n) for n in counts]
    prepare(scenarios[0])  # bad input fails here, before any run
    if on_status is not None:
        on_status(f"running a {n_ref}-span conventional reference and loops of {', '.join(map(str, counts))} "
                  f"spans on {jobs} worker{'s' if jobs > 1 else ''} "
                  f"({base.simulation.duration_s:g} s at {base.simulation.time_step_s:g} s)")
    results = joblib.Parallel(n_jobs=jobs, backend="loky")(joblib.delayed(_run_quietly)(s) for s in scenarios)
    for sc, r in zip(scenarios, results):
        if not r.success:
            raise TtbsimError(f"the {sc.bridge.model} {sc.bridge.n_spans}-span run stopped: {r.message}")
    reference, loops = results[0], results[1:]
    x0 = front_wheelset_x0_m(base, wheel_span)
    comparisons = [compare(r, reference, x0, probe.train.length_m) for r in loops]
    return Calibration(base, reference, n_ref, comparisons, decay_bound(base, probe.train.length_m, tolerance),
                       tolerance, recommend(comparisons, tolerance))


class CalibrateSpec(BaseModel):
    """What ``ttbsim calibrate-spans`` is asked for, validated in one place (the command's flags load into
    it; ``spans`` may be given as ``"5,7,9,11"``); :func:`calibrate_spans` takes :meth:`options`."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    spans: tuple[int, ...] = Field((5, 7, 9, 11), description="The closed loops' span counts, each once.")
    reference_spans: int | Literal["auto"] = Field("auto", description=(
        "The conventional reference's span count, or 'auto': the shortest the train does not leave."))
    tolerance: float = Field(0.01, description=(
        "Of the midspan and force peaks, for the recommendation, between 0 and 1."))
    jobs: int = Field(2, ge=1, description="Worker processes.")

    @field_validator("spans", mode="before")
    @classmethod
    def _spans(cls, v: object) -> object:
        if isinstance(v, str):
            try:
                v = [int(x) for x in v.split(",") if x.strip()]
            except ValueError:
                raise ValueError(f"--spans '{v}' is not a comma list of span counts, e.g. 5,7,9,11") from None
        if isinstance(v, (list, tuple)) and (not v or min(v) < 1):
            raise ValueError("--spans needs positive span counts, e.g. 5,7,9,11")
        return tuple(sorted(set(v))) if isinstance(v, (list, tuple)) else v

    @field_validator("tolerance")
    @classmethod
    def _tolerance(cls, v: float) -> float:
        if not 0.0 < v < 1.0:
            raise ValueError(f"--tolerance {v:g} must lie between 0 and 1 (e.g. 0.01 for 1 %)")
        return v

    @field_validator("reference_spans", mode="before")
    @classmethod
    def _reference(cls, v: object) -> object:
        return int(v) if isinstance(v, str) and v.strip().isdigit() else v

    def options(self) -> dict[str, object]:
        """The keywords of :func:`calibrate_spans`."""
        return {"spans": self.spans, "reference_spans": self.reference_spans, "tolerance": self.tolerance,
                "jobs": self.jobs}


def calibrate_spec(**fields: object) -> CalibrateSpec:
    """A :class:`CalibrateSpec` of ``fields`` (None: not given), or one sentence on what does not validate."""
    from ttbsim.scenario.load import validated

    return validated(CalibrateSpec, "ttbsim calibrate-spans", **fields)  # type: ignore[return-value]
