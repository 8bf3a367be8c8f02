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
from dataclasses import dataclass

import numpy as np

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
