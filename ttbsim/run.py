"""``run(scenario) -> Result``: the one entry point for the CLI, sweeps, tests and notebooks.

The pipeline: resolved scenario → track–bridge and train matrices → ground motion and
irregularity → Newmark integration with wheel–rail contact → recorded histories and peaks.
Everything that can be checked before integrating (records, profile files, the analysis window)
is checked in :func:`prepare`, so bad input fails in milliseconds, not after the run.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ttbsim.contact.hertz import AxleContact
from ttbsim.errors import TtbsimError
from ttbsim.excitation.ground_motion import GroundMotion, read_record, scaled_acceleration, synthetic_record
from ttbsim.excitation.irregularity import Profile, build_profile
from ttbsim.indicators.ride import sperling_index
from ttbsim.integrate.driver import simulate
from ttbsim.integrate.recorder import Recorder
from ttbsim.integrate.stepper import CoupledStepper, NewmarkCoefficients
from ttbsim.model.track_bridge import TrackBridge, build_track_bridge
from ttbsim.model.vehicle import Train, build_train
from ttbsim.scenario.schema import Scenario

#: Steps per period of the wheelset-on-contact-spring mode below which we warn.
MIN_STEPS_PER_CONTACT_PERIOD = 20


class TtbsimWarning(UserWarning):
    """Legal but suspect input: the run goes on, the user is told."""


@dataclass
class Result:
    """A finished run. Histories are keyed by their HDF5 names; peaks by indicator name."""

    scenario: Scenario
    dofs: int
    time_s: np.ndarray
    histories: dict[str, np.ndarray]
    peaks: dict[str, np.ndarray]
    wall_time_s: float
    solver: dict[str, object]
    warnings: list[str] = field(default_factory=list)


@dataclass
class Prepared:
    """Everything built from a scenario before the time loop."""

    scenario: Scenario
    track_bridge: TrackBridge
    train: Train
    contact: AxleContact | None
    profile: Profile
    record: GroundMotion | None
    ground_m_s2: np.ndarray
    n_steps: int
    entry_time_s: float
    window_start_s: float
    window_end_s: float
    earthquake_start_s: float | None
    warnings: list[str]

    @property
    def dofs(self) -> int:
        return self.track_bridge.n_dofs + (self.train.n_dofs if self.contact is not None else 0)


def _load_record(sc: Scenario) -> GroundMotion | None:
    eq = sc.earthquake
    if eq.record == "none":
        return None
    if eq.record == "synthetic":
        return synthetic_record(seed=eq.synthetic_seed)
    return read_record(eq.record, fmt=eq.format, unit=eq.unit, time_step_s=eq.record_time_step_s)


def ground_motion(sc: Scenario, entry_s: float, n_steps: int) -> tuple[GroundMotion | None, float | None, np.ndarray]:
    """The record, the earthquake's start time and a_g at every step (down-positive, m/s^2)."""
    record = _load_record(sc)
    if record is None:
        return None, None, np.zeros(n_steps + 1)
    start = entry_s if sc.earthquake.start_s == "train-on-bridge" else float(sc.earthquake.start_s)
    times = np.arange(n_steps + 1) * sc.simulation.time_step_s
    return record, start, scaled_acceleration(record, sc.earthquake.amplitude_g, start, times)


def batch_signature(sc: Scenario) -> str:
    """The scenario without the earthquake's record and amplitude: equal signatures can share a batch."""
    data = sc.model_dump(mode="json")
    data["earthquake"] = {k: v for k, v in data["earthquake"].items() if k not in ("record", "amplitude_g")}
    data.pop("title", None)
    return json.dumps(data, sort_keys=True)


def _warn(messages: list[str], text: str) -> None:
    messages.append(text)
    warnings.warn(text, TtbsimWarning, stacklevel=3)


def prepare(sc: Scenario) -> Prepared:
    """Build matrices, excitation and checks for ``sc`` (no time stepping)."""
    messages: list[str] = []
    dt = sc.simulation.time_step_s
    n_steps = int(round(sc.simulation.duration_s / dt))
    if n_steps < 1:
        raise TtbsimError("simulation.duration_s is shorter than one time step; lengthen it")
    tb = build_track_bridge(sc)
    vehicles = [sc.vehicles[name] for name in sc.train.cars]
    train = build_train(vehicles, -sc.train.approach_length_m)
    if sc.train.start == "on-bridge":  # the last wheelset exactly at x = 0, none on the approach
        train = replace(train, wheelset_x0_m=train.wheelset_x0_m - train.wheelset_x0_m[-1])
    v = sc.speed_m_s
    entry = max(0.0, -float(train.wheelset_x0_m[-1]) / v)
    window = max(entry + sc.simulation.settle_after_entry_s, sc.simulation.discard_initial_s)
    if window >= sc.simulation.duration_s:
        raise TtbsimError(
            f"simulation.duration_s = {sc.simulation.duration_s} s ends before the analysis window opens at "
            f"t = {window:.2f} s (last wheelset on the bridge at {entry:.2f} s plus "
            f"simulation.settle_after_entry_s); lengthen the duration or shorten train.approach_length_m")
    layout = tb.layout
    window_end = sc.simulation.duration_s
    if not layout.closed:
        exit_s = (layout.length_m - float(train.wheelset_x0_m[0])) / v
        if exit_s < 0.0:
            raise TtbsimError(f"the train ({train.length_m:.1f} m) does not fit on the {layout.n_spans}-span "
                              f"conventional bridge ({layout.length_m:.1f} m) for train.start = \"on-bridge\"; "
                              "use more spans (bridge.n_spans)")
        if exit_s < window_end:
            window_end = exit_s
            if exit_s <= window:
                raise TtbsimError(
                    f"the train leaves the {layout.n_spans}-span conventional bridge at t = {exit_s:.2f} s, before "
                    f"the analysis window opens at {window:.2f} s; use more spans (bridge.n_spans)")
            _warn(messages, f"the front wheelset leaves the {layout.n_spans}-span conventional bridge at "
                            f"t = {exit_s:.2f} s, before the end of the run; the exit onto the rigid subgrade is an "
                            "impact like the entry, so the analysis window closes there (use more spans to "
                            "analyse the whole run)")
    if layout.closed and layout.length_m < train.length_m:
        _warn(messages, f"the closed loop ({layout.n_spans} spans, {layout.length_m:.2f} m) is shorter than "
                        f"the train ({train.length_m:.2f} m): the train's head runs over spans its tail still "
                        "loads; use more spans (ttbsim calibrate-spans finds the smallest valid ring)")
    contact = None
    if sc.train.model == "sprung":
        contact = AxleContact.build(sc.contact.model, sc.contact.separation, sc.contact.tread,
                                    train.wheel_radius_m, train.static_axle_load_n)
        k = contact.tangent_stiffness_n_per_m(train.static_axle_load_n)
        f_contact = float(np.max(np.sqrt(k / train.wheelset_mass_kg))) / (2 * math.pi)
        if dt * f_contact * MIN_STEPS_PER_CONTACT_PERIOD > 1.0:
            _warn(messages, f"simulation.time_step_s = {dt:g} s resolves the wheelset-on-contact mode "
                            f"({f_contact:.0f} Hz) with only {1 / (dt * f_contact):.1f} steps per period; "
                            f"use at most {1 / (MIN_STEPS_PER_CONTACT_PERIOD * f_contact):.1e} s")
    x_lo = float(train.wheelset_x0_m[-1]) - 1.0
    x_hi = float(train.wheelset_x0_m[0]) + v * sc.simulation.duration_s + 1.0
    profile = build_profile(sc.irregularity, x_lo, x_hi)
    record, eq_start, ground = ground_motion(sc, entry, n_steps)
    return Prepared(sc, tb, train, contact, profile, record, ground, n_steps, entry, window, window_end,
                    eq_start, messages)


def run(sc: Scenario, progress: Callable[[int, int], None] | None = None) -> Result:
    """Simulate one scenario; raises :class:`~ttbsim.errors.TtbsimError` on bad input or failure."""
    return run_batch([sc], progress)[0]


def run_batch(scenarios: list[Scenario], progress: Callable[[int, int], None] | None = None) -> list[Result]:
    """Simulate scenarios that differ only in the earthquake's record and amplitude, together.

    They see the same contact positions at every step, so one stepper integrates them as columns of
    one right-hand side; each comes back as the Result it would have alone (to round-off).
    """
    if not scenarios:
        return []
    start = time.perf_counter()
    first = scenarios[0]
    signature = batch_signature(first)
    if any(batch_signature(sc) != signature for sc in scenarios[1:]):
        raise TtbsimError("scenarios of one batch may differ only in earthquake.record and earthquake.amplitude_g")
    p = prepare(first)
    grounds = [(p.record, p.earthquake_start_s, p.ground_m_s2)]
    grounds += [ground_motion(sc, p.entry_time_s, p.n_steps) for sc in scenarios[1:]]
    sim = first.simulation
    c = NewmarkCoefficients(sim.time_step_s, sim.newmark_gamma, sim.newmark_beta)
    t0 = time.perf_counter()
    stepper = CoupledStepper(p.track_bridge, p.train, p.contact, p.profile,
                             np.column_stack([g for _, _, g in grounds]), first.speed_m_s, c,
                             first.contact.newton_tolerance_n, first.contact.max_iterations)
    setup_s = time.perf_counter() - t0
    window = (int(math.ceil(p.window_start_s / c.dt - 1e-9)), int(math.floor(p.window_end_s / c.dt + 1e-9)))
    recorder = Recorder(p.n_steps, sim.output_every, window,
                        p.train.n_cars if p.contact is not None else None, p.train.n_wheelsets,
                        p.track_bridge.layout.n_spans, p.train.static_axle_load_n, batch_size=len(scenarios))
    t1 = time.perf_counter()
    simulate(stepper, recorder, p.n_steps, progress)
    loop_s = time.perf_counter() - t1
    times = recorder.time_step_index * c.dt
    in_window = (times >= p.window_start_s - 1e-12) & (times <= p.window_end_s + 1e-12)
    wall = time.perf_counter() - start
    nb = len(scenarios)
    results = []
    for sc, (record, eq_start, _), (histories, peaks) in zip(scenarios, grounds, recorder.finish()):
        body = histories.get("train/carbody_acceleration")
        if body is not None:
            peaks["sperling_index"] = sperling_index(body[in_window], c.dt * sim.output_every)
        solver = {
            "method": f"Newmark gamma={c.gamma} beta={c.beta}, condensed contact Newton, compiled loop",
            "steps": p.n_steps,
            "time_step_s": c.dt,
            "batch_size": nb,
            "batch_wall_time_s": wall,
            "half_bandwidth": stepper.solver_b.bandwidth,
            "newton_iterations_total": stepper.newton_iterations,
            "newton_iterations_max": stepper.max_newton_iterations,
            "newton_iterations_mean": stepper.newton_iterations / (p.n_steps * nb) if p.contact is not None else 0.0,
            "rail_compliance_columns": stepper.compliance.computed,
            "setup_s": setup_s,
            "loop_s": loop_s,
            "steps_per_s": p.n_steps / loop_s if loop_s > 0 else math.inf,
            "entry_time_s": p.entry_time_s,
            "window_start_s": p.window_start_s,
            "window_end_s": p.window_end_s,
            "earthquake_start_s": eq_start,
            "irregularity": p.profile.description,
            "record": None if record is None else record.source,
        }
        results.append(Result(sc, p.dofs, times, histories, peaks, wall / nb, solver, p.warnings))
    return results
