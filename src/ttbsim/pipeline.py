"""``run(scenario) -> Result``: the one entry point for the CLI, sweeps, tests and notebooks.

The pipeline, one way: resolved scenario → :func:`prepare` (track–bridge and train matrices,
ground motion, irregularity, the analysis window; every check that can be made before
integrating, so bad input fails in milliseconds) → :func:`integrate` (the coupled system, an
engine, a recorder, the time loop) → :class:`~ttbsim.result.Result` (histories and peaks).

Bad input raises :class:`~ttbsim.errors.TtbsimError`. A run that stops on the way (a state that
is not finite, a contact that does not converge) returns a Result with ``status = "failed"``.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from threadpoolctl import threadpool_limits

from ttbsim.channels import Context, channels_for, peaks_for
from ttbsim.checks import check_memory, earthquake_warnings, plausibility_warnings
from ttbsim.contact.laws import AxleContact
from ttbsim.errors import SimulationError, TtbsimError
from ttbsim.excitation.ground_motion import (
    GroundMotion,
    check_vertical,
    read_record,
    scaled_acceleration,
    synthetic_record,
)
from ttbsim.excitation.intensity import significant_end_s
from ttbsim.excitation.irregularity import Profile, build_profile
from ttbsim.excitation.spectra import SPECTRA
from ttbsim.indicators.evaluation import evaluations
from ttbsim.integrate.adaptive import AdaptiveEngine, refinement
from ttbsim.integrate.driver import simulate
from ttbsim.integrate.engine import Engine
from ttbsim.integrate.newmark import NewmarkCoefficients
from ttbsim.integrate.prefix import PREFIXES, Prefix, column, shared_steps, stacked
from ttbsim.integrate.recorder import SETTLE_TOLERANCE, Recorder
from ttbsim.integrate.state import State
from ttbsim.integrate.system import CoupledSystem
from ttbsim.model.stops import bump_stops
from ttbsim.model.track_bridge import TrackBridge, build_track_bridge
from ttbsim.model.vehicle import Train, build_train
from ttbsim.result import Result, RunInfo
from ttbsim.scenario.schema import Scenario

#: Steps per period of the wheelset-on-contact-spring mode below which we warn. What it rests on:
#: ``ttbsim converge`` of configs/elcentro-9.toml (45 s, 0.4 g and 1.0 g, TB/T 3352 2-200 m; and 1.0 g
#: on the German low-interference spectrum 1-80 m, where wheels lift off): every indicator stays within
#: 0.5 % of dt = 1e-4 s up to 5e-4 s (11 steps a period of the 178 Hz mode), not at 1e-3 s (5.6
#: steps); the README's "Time step" section has the tables. The former 20 (a rule of thumb) warned
#: at anything above 2.8e-4 s. It is a floor, not a proof; a scenario's own proof is ``ttbsim converge``.
MIN_STEPS_PER_CONTACT_PERIOD = 10


class TtbsimWarning(UserWarning):
    """Legal but suspect input: the run goes on, the user is told."""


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
    try:
        return check_vertical(read_record(eq.record, fmt=eq.format, unit=eq.unit, time_step_s=eq.record_time_step_s),
                              eq.horizontal_component == "run")
    except TtbsimError as exc:  # name the field that points to the file
        raise TtbsimError(f"earthquake.record: {exc}") from None


def ground_motion(sc: Scenario, entry_s: float, n_steps: int) -> tuple[GroundMotion | None, float | None, np.ndarray]:
    """The record, the earthquake's start time and a_g at every step (down-positive, m/s^2)."""
    record = _load_record(sc)
    if record is None:
        return None, None, np.zeros(n_steps + 1)
    start = entry_s if sc.earthquake.start_s == "train-on-bridge" else float(sc.earthquake.start_s)
    times = np.arange(n_steps + 1) * sc.simulation.time_step_s
    return record, start, scaled_acceleration(record, sc.earthquake.amplitude_g, start, times)


def fine_ground_motion(sc: Scenario, record: GroundMotion | None, start_s: float | None,
                       n_steps: int) -> np.ndarray | None:
    """a_g at every fine step of ``sc`` (``simulation.fine_time_step_s``; n_steps r + 1 values), the
    record and start as :func:`ground_motion` gave them; None without a fine step."""
    r = sc.simulation.refinement
    if r == 1:
        return None
    if record is None or start_s is None:
        return np.zeros(n_steps * r + 1)
    times = np.arange(n_steps * r + 1) * (sc.simulation.time_step_s / r)
    return scaled_acceleration(record, sc.earthquake.amplitude_g, start_s, times)


#: What the columns of one batch may differ in (everything else they share: the train at one speed on
#: one track–bridge at one time step sees the same contact positions at every step).
BATCH_FIELDS = ("earthquake.record", "earthquake.amplitude_g", "irregularity.seed")


def batch_signature(sc: Scenario, duration: bool = True) -> str:
    """The scenario without the fields of BATCH_FIELDS: equal signatures can share a batch. Without
    ``duration``, without ``simulation.duration_s`` too: runs that differ only in it take the same steps
    up to the shorter one's end."""
    data = sc.model_dump(mode="json")
    for field in BATCH_FIELDS + (() if duration else ("simulation.duration_s",)):
        group, name = field.split(".")
        data[group] = {k: v for k, v in data[group].items() if k != name}
    data.pop("title", None)
    return json.dumps(data, sort_keys=True)


def profile_for(sc: Scenario, train: Train) -> Profile:
    """The irregularity profile of ``sc`` over every x its wheels reach during the run."""
    x_lo = float(train.wheelset_x0_m[-1]) - 1.0
    x_hi = float(train.wheelset_x0_m[0]) + sc.speed_m_s * sc.simulation.duration_s + 1.0
    return build_profile(sc.irregularity, x_lo, x_hi)


def _warn(messages: list[str], text: str) -> None:
    messages.append(text)
    warnings.warn(text, TtbsimWarning, stacklevel=3)


def prepare(sc: Scenario) -> Prepared:
    """Build the matrices, the excitation and every check of the input for ``sc``, without time stepping.

    Parameters
    ----------
    sc
        The validated scenario.

    Returns
    -------
    Prepared
        The track–bridge and train models, the contact law, the ground motion, the irregularity, the
        analysis window and the warnings of the input.

    Raises
    ------
    TtbsimError
        On bad input (a record that does not read, a window that never opens, a size that cannot be held).
    """
    if sc.model == "3d":
        raise TtbsimError('the scenario has model = "3d": `ttbsim run` runs it (the Python API: '
                          "ttbsim.lateral.pipeline.run_3d); sweeps, reports and the other commands take the vertical "
                          "model only in this version")
    messages: list[str] = []
    dt = sc.simulation.time_step_s
    n_steps = int(round(sc.simulation.duration_s / dt))
    if n_steps < 1:
        raise TtbsimError("simulation.duration_s is shorter than one time step; lengthen it")
    vehicles = [sc.vehicles[name] for name in sc.train.cars]
    check_memory(sc, n_steps, sum(v.length_m for v in vehicles))  # before anything of the run's size exists
    train = build_train(vehicles, -sc.train.approach_length_m)
    tb = build_track_bridge(sc)
    if sc.train.bump_stops == "vehicle" and sc.train.model == "sprung":
        train = replace(train, stops=bump_stops(vehicles, train))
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
                            f"({f_contact:.0f} Hz) with only {1 / (dt * f_contact):.1f} steps per period; below "
                            f"{MIN_STEPS_PER_CONTACT_PERIOD} the indicators of the paper's cases moved by more than "
                            f"0.5 % (use at most {1 / (MIN_STEPS_PER_CONTACT_PERIOD * f_contact):.1e} s, or prove "
                            "this scenario's step with `ttbsim converge`)")
    nyquist = 0.5 / (sc.simulation.output_every * dt)
    for key, ev in evaluations(sc).items():
        if ev.cutoffs_hz and max(ev.cutoffs_hz) >= nyquist:
            field = {"force": "force_lowpass_hz", "carbody": "carbody_lowpass_hz", "deck": "deck_lowpass_hz"}[key]
            raise TtbsimError(f"indicators.{field} = {max(ev.cutoffs_hz):g} Hz is not below the {nyquist:g} Hz "
                              "Nyquist frequency of the recorded blocks (1 / (2 output_every time_step)); lower "
                              "simulation.output_every or the cut-off")
    irr = sc.irregularity
    spectrum = SPECTRA.get(irr.spectrum)
    if spectrum is not None and not spectrum.covers(irr.min_wavelength_m, irr.max_wavelength_m):
        lo, hi = spectrum.band_m
        _warn(messages, f"irregularity band {irr.min_wavelength_m:g}-{irr.max_wavelength_m:g} m reaches outside "
                        f"{lo:g}-{hi:g} m, the band in which {irr.spectrum} is defined; the profile extrapolates "
                        "the spectrum there (irregularity.min_wavelength_m / max_wavelength_m)")
    for text in plausibility_warnings(sc):
        _warn(messages, text)
    profile = profile_for(sc, train)
    record, eq_start, ground = ground_motion(sc, entry, n_steps)
    for text in earthquake_warnings(sc, eq_start):
        _warn(messages, text)
    return Prepared(sc, tb, train, contact, profile, record, ground, n_steps, entry, window, window_end,
                    eq_start, messages)


ENGINES = ("compiled", "reference")


def build_system(p: Prepared, compliance_memory_bytes: float = 512e6,
                 profiles: list[Profile] | None = None, time_step_s: float | None = None) -> CoupledSystem:
    """The coupled system of a prepared scenario (matrices factored, static state solved), with the
    prepared profile for every column or ``profiles``, one per batch column; at the scenario's time
    step or at ``time_step_s`` (its fine step)."""
    sc = p.scenario
    sim = sc.simulation
    c = NewmarkCoefficients(sim.time_step_s if time_step_s is None else time_step_s, sim.newmark_gamma,
                            sim.newmark_beta)
    return CoupledSystem(p.track_bridge, p.train, p.contact, profiles or p.profile, sc.speed_m_s, c,
                         sc.contact.newton_tolerance_n, sc.contact.max_iterations, compliance_memory_bytes)


def make_engine(system: CoupledSystem, ground_m_s2: np.ndarray, engine: str = "compiled",
                state: State | None = None) -> Engine:
    """An engine of the given kind recording the channels of ttbsim.channels, from the static state
    or from ``state``."""
    table = system.pick_table(channels_for(system.sprung))
    if engine == "compiled":
        from ttbsim.integrate.compiled import CompiledEngine  # numba only where it runs

        return CompiledEngine(system, ground_m_s2, table, state)
    if engine == "reference":
        from ttbsim.integrate.reference import ReferenceEngine

        return ReferenceEngine(system, ground_m_s2, table, state)
    raise TtbsimError(f"engine '{engine}' is not one of {', '.join(ENGINES)}")


@dataclass
class Integration:
    """What :func:`integrate` leaves: the engine (its final state and counters), the recorder, the
    failure if one stopped the loop, and the timings (s)."""

    system: CoupledSystem
    engine: Engine
    recorder: Recorder
    failure: SimulationError | None
    setup_s: float
    compile_s: float
    loop_s: float             # the steps after shared_steps
    shared_steps: int = 0     # the steps taken over from prefixes (ttbsim.integrate.prefix)


def integrate(p: Prepared, ground_m_s2: np.ndarray, engine: str = "compiled",
              progress: Callable[[int, int], None] | None = None,
              on_status: Callable[[str], None] | None = None,
              compliance_memory_bytes: float = 512e6, profiles: list[Profile] | None = None,
              start: Sequence[Prefix] | None = None, stop_step: int | None = None,
              fine_ground_m_s2: np.ndarray | None = None,
              until: Callable[[Recorder, int], bool] | None = None) -> Integration:
    """Integrate a prepared scenario under the ground accelerations (n_steps + 1, B), one column a job,
    on the prepared irregularity profile or on ``profiles`` (one per column).

    With ``simulation.fine_time_step_s`` the windows that need it are integrated again at the fine
    step (ttbsim.integrate.adaptive), under ``fine_ground_m_s2`` (n_steps r + 1, B; zeros if None).

    ``start`` (one Prefix a column, all of the same steps) goes on from those steps instead of the
    static state (ttbsim.integrate.prefix); ``stop_step`` stops after that step instead of n_steps, and
    ``until(recorder, step)``, asked after each chunk, after the first chunk at which it says True.
    ``on_status(text)`` hears of the phases a user waits through (the kernel's first compile).
    ``compliance_memory_bytes`` bounds the rail-compliance cache (tests shrink it to make it evict).
    """
    sim = p.scenario.simulation
    t0 = time.perf_counter()
    system = build_system(p, compliance_memory_bytes, profiles)
    state = None if start is None else stacked([s.state for s in start])
    eng = make_engine(system, ground_m_s2, engine, state)
    r = sim.refinement
    if r > 1 and system.sprung:  # a moving-force train has no contact event to refine
        fine_system = build_system(p, compliance_memory_bytes, profiles, sim.fine_time_step_s)
        grounds = np.asarray(ground_m_s2).reshape(len(ground_m_s2), -1)
        fine = (np.zeros((r * (len(grounds) - 1) + 1, grounds.shape[1])) if fine_ground_m_s2 is None
                else np.asarray(fine_ground_m_s2).reshape(r * (len(grounds) - 1) + 1, -1))
        fine_eng = make_engine(fine_system, fine, engine, eng.current_state() if state is None else state)
        eng = AdaptiveEngine(eng, fine_eng, r, refinement(system, eng.table, sim.refine_margin))
    if start is not None:
        eng.iterations[:] = [s.iterations for s in start]
        eng.most[:] = [s.most for s in start]
    setup_s = time.perf_counter() - t0
    if eng.first_in_process and on_status is not None:
        on_status("loading the compiled time loop (compiling it, on a first run only, takes a minute)")
    compile_s = eng.warm_up()
    dt = sim.time_step_s
    window = (int(math.ceil(p.window_start_s / dt - 1e-9)), int(math.floor(p.window_end_s / dt + 1e-9)))
    recorder = Recorder(channels_for(system.sprung), peaks_for(system.sprung), eng.table,
                        Context(p.train.static_axle_load_n, p.train.secondary, p.train.primary,
                                system.sprung and system.contact.law.separation), p.n_steps,
                        sim.output_every, window,
                        (p.window_start_s, p.window_end_s), dt, batch_size=eng.batch_size,
                        evaluations=evaluations(p.scenario))
    if start is not None:
        recorder.resume([s.recorded for s in start])
    if on_status is not None:
        on_status("integrating")
    t1 = time.perf_counter()
    failure = simulate(eng, recorder, p.n_steps, progress, first_step=0 if start is None else start[0].steps,
                       last_step=stop_step, until=None if until is None else (lambda step: until(recorder, step)))
    return Integration(system, eng, recorder, failure, setup_s, compile_s, time.perf_counter() - t1,
                       0 if start is None else start[0].steps)


def run(sc: Scenario | str | os.PathLike, *, engine: str = "compiled",
        progress: Callable[[int, int], None] | None = None, on_status: Callable[[str], None] | None = None) -> Result:
    """Simulate one scenario.

    From the start: one run has no other column to share its first steps with (:func:`run_batch` does).

    Parameters
    ----------
    sc
        The validated scenario (:func:`ttbsim.load_scenario`), or the path of a scenario file, which is
        loaded with it.
    engine
        ``"compiled"`` (the numba time loop) or ``"reference"`` (the numpy stepper it is tested against).
    progress
        Called with (steps done, steps) as the loop advances.
    on_status
        Called with a short text of what the run is doing (preparing, compiling, integrating).

    Returns
    -------
    Result
        The histories, peaks and :class:`~ttbsim.result.RunInfo`; a run that stops on the way (a state
        that is not finite, a contact that does not converge) comes back with ``status = "failed"``.

    Raises
    ------
    TtbsimError
        On bad input, before any time step.

    Examples
    --------
    >>> import ttbsim
    >>> result = ttbsim.run(ttbsim.load_scenario(None))   # doctest: +SKIP
    >>> result.peaks["load_reduction_ratio_max_evaluated"].max()   # doctest: +SKIP
    """
    return run_batch([as_scenario(sc, "run")], engine=engine, progress=progress, on_status=on_status,
                     share_steps=False)[0]


def as_scenario(sc: object, what: str) -> Scenario:
    """``sc`` as a Scenario: itself, or the scenario file it names; one sentence for anything else."""
    if isinstance(sc, Scenario):
        return sc
    if isinstance(sc, (str, os.PathLike)):
        from ttbsim.scenario.load import load_scenario

        return load_scenario(sc)
    raise TtbsimError(f"ttbsim.{what} needs a Scenario or a scenario file's path, not {type(sc).__name__}; "
                      "ttbsim.load_scenario(None) gives the built-in quickstart")


@dataclass(frozen=True)
class Settling:
    """When a run may end before its scenario does (a settled sweep, ttbsim.sweep.durations): after the
    first of the recorder's chunks at whose end its raw running-safety values (the raw LRR, the lift
    height, contact loss: ttbsim.integrate.recorder.Recorder.raw_settled_s) have grown by no more than
    SETTLE_TOLERANCE for ``margin_s``, and no earlier than its record's significant duration has ended in
    the run (``RunInfo.shaking_end_s``, over the scenario's whole duration) nor than ``not_before_s``.
    A run without a record does not end early."""

    margin_s: float
    not_before_s: float = 0.0


def run_batch(scenarios: list[Scenario], *, engine: str = "compiled",
              progress: Callable[[int, int], None] | None = None, on_status: Callable[[str], None] | None = None,
              share_steps: bool = True, settling: Sequence[Settling | None] | None = None) -> list[Result]:
    """Simulate scenarios that differ only in the earthquake's record and amplitude and the irregularity's
    seed (``BATCH_FIELDS``), together.

    They see the same contact positions at every step, so one engine integrates them as columns of
    one right-hand side, each column with its own ground motion and its own irregularity at the
    contacts; each comes back as the Result it would have alone (bitwise, with the compiled engine).
    When a column fails, it comes back failed with its histories up to the failing step, and the
    others are integrated again without it. The steps before the first earthquake of the batch begins
    are integrated once per irregularity seed and kept for the process's next batches
    (``ttbsim.integrate.prefix``): the results are those of a run from the start, to the bit.

    Parameters
    ----------
    scenarios
        Scenarios that share everything but the earthquake and the irregularity's seed.
    engine, progress, on_status
        As :func:`run`.
    share_steps
        Integrate the steps before the earthquakes once per seed and process (False: every batch from
        the start).
    settling
        One :class:`Settling` (or None: to the scenario's end) a scenario: the batch ends after the first
        chunk at which every one of its runs may end, and each Result is the run of that duration (its
        ``simulation.duration_s``): the first part of its full run. While the run covers less track than its
        random profile's period (ttbsim.sweep.durations.cuts_keep_profile) that is, to the bit, the run of the
        scenario cut there, but for ``RunInfo.shaking_end_s``, which stays over the whole duration.

    Returns
    -------
    list of Result
        One per scenario, in their order.

    Raises
    ------
    TtbsimError
        On bad input, or scenarios that differ in more than the batch's fields.
    """
    if not scenarios:
        return []
    scenarios = [as_scenario(sc, "run_batch") for sc in scenarios]
    with threadpool_limits(limits=BLAS_THREADS, user_api="blas"):
        return _run_batch(scenarios, engine, progress, on_status, share_steps,
                          list(settling) if settling is not None else [None] * len(scenarios))


#: Each step of a run is a chain of small dense and banded operations (32 x 32 solves, 80 x 80
#: products, one banded solve): a threaded BLAS only adds spinning threads, and with two processes on
#: two cores (a sweep, or a run beside the test suite) it made a run ten times slower (measured: 251
#: against 2121 steps/s on the 9-span loop). ``run`` and ``run_batch`` hold BLAS to one thread while
#: they integrate (threadpoolctl, restored afterwards: a notebook keeps its own setting); sweeps
#: parallelise over jobs instead.
BLAS_THREADS = 1


def _run_batch(scenarios: list[Scenario], engine: str, progress, on_status, share_steps: bool,
               settling: list[Settling | None]) -> list[Result]:
    start = time.perf_counter()
    first = scenarios[0]
    signature = batch_signature(first)
    if any(batch_signature(sc) != signature for sc in scenarios[1:]):
        raise TtbsimError(f"scenarios of one batch may differ only in {', '.join(BATCH_FIELDS)}")
    if engine not in ENGINES:
        raise TtbsimError(f"engine '{engine}' is not one of {', '.join(ENGINES)}")
    p = prepare(first)
    if len(scenarios) > 1:
        check_memory(first, p.n_steps, p.train.length_m, len(scenarios))
    if len(settling) != len(scenarios):
        raise TtbsimError(f"run_batch: {len(settling)} settling rules for {len(scenarios)} scenarios; give one each")
    grounds = [(p.record, p.earthquake_start_s, p.ground_m_s2)]
    grounds += [ground_motion(sc, p.entry_time_s, p.n_steps) for sc in scenarios[1:]]
    fines = [fine_ground_motion(sc, g[0], g[1], p.n_steps) for sc, g in zip(scenarios, grounds)]
    built = {_irregularity_key(first): p.profile}  # one profile per distinct irregularity (seed)
    for sc in scenarios[1:]:
        if _irregularity_key(sc) not in built:
            built[_irregularity_key(sc)] = profile_for(sc, p.train)
    profiles = [built[_irregularity_key(sc)] for sc in scenarios]
    results: list[Result | None] = [None] * len(scenarios)
    todo = list(range(len(scenarios)))
    while todo:
        ground = np.column_stack([grounds[j][2] for j in todo])
        fine = None if fines[0] is None else np.column_stack([fines[j] for j in todo])
        # the steps before the earthquake do not depend on the run's end: batches of other durations share them
        shared, before = (_shared_start(p, ground, engine, [scenarios[j] for j in todo], [profiles[j] for j in todo],
                                        batch_signature(first, duration=False), progress, on_status, fine)
                          if share_steps else (None, None))
        until = _settled_by([settling[j] for j in todo], [grounds[j] for j in todo], first.simulation.time_step_s)
        it = integrate(p, ground, engine, progress, on_status, profiles=[profiles[j] for j in todo], start=shared,
                       fine_ground_m_s2=fine, until=until)
        if before is not None:  # the shared steps integrated here: their set-up and compile count too
            it.setup_s += before.setup_s
            it.compile_s += before.compile_s
        failed = set() if it.failure is None else set(it.failure.columns)
        outcomes = it.recorder.finish()
        settled = it.recorder.settled_s(SETTLE_TOLERANCE)
        wall = time.perf_counter() - start
        ended = _ended(p, it)
        for col, j in enumerate(todo):
            if it.failure is None or col in failed:
                histories, peaks = outcomes[col]
                sc = scenarios[j] if ended is p else _cut(scenarios[j], ended.n_steps)
                results[j] = _result(sc, ended, it, col, len(todo), histories, peaks, grounds[j], wall,
                                     None if it.failure is None else it.failure, profiles[j], settled[col])
        todo = [] if it.failure is None else [j for col, j in enumerate(todo) if col not in failed]
        on_status = None
    return [r for r in results if r is not None]


def _settled_by(rules: list[Settling | None], grounds: list[tuple],
                dt: float) -> Callable[[Recorder, int], bool] | None:
    """The ``until`` of :func:`integrate` for a batch's columns under their Settling rules (None: none
    of them may end early, or one must run to its end)."""
    if not rules or any(r is None for r in rules) or any(g[0] is None for g in grounds):
        return None
    floors = [max(significant_end_s(g[2], dt) or 0.0, r.not_before_s) for r, g in zip(rules, grounds)]
    not_before = max(floors)
    margins = np.array([r.margin_s for r in rules])  # type: ignore[union-attr]

    def until(recorder: Recorder, step: int) -> bool:
        t = step * dt
        if t < not_before - 1e-9:
            return False
        raw = recorder.raw_settled_s(SETTLE_TOLERANCE)
        return bool(np.all(t - raw >= margins - 1e-9))  # NaN (not known): not settled

    return until


def _ended(p: Prepared, it: Integration) -> Prepared:
    """``p`` as the prepared run of the duration the integration ended at (``p`` itself at its end)."""
    last = it.recorder.steps
    if it.failure is not None or last >= p.n_steps:
        return p
    return replace(p, n_steps=last, window_end_s=min(p.window_end_s, last * p.scenario.simulation.time_step_s))


def _cut(sc: Scenario, n_steps: int) -> Scenario:
    """``sc`` ending after ``n_steps`` of its steps (a shorter duration alone; nothing else to check)."""
    sim = sc.simulation
    return sc.model_copy(update={"simulation": sim.model_copy(update={"duration_s": round(n_steps * sim.time_step_s,
                                                                                          9)})})


def _irregularity_key(sc: Scenario) -> str:
    return sc.irregularity.model_dump_json()


def _shared_start(p: Prepared, ground: np.ndarray, engine: str, scenarios: list[Scenario], profiles: list[Profile],
                  signature: str, progress, on_status,
                  fine: np.ndarray | None = None) -> tuple[list[Prefix] | None, Integration | None]:
    """One Prefix a column of the batch (ttbsim.integrate.prefix): from the process's cache, or
    integrated here for the seeds it does not hold (one column a seed) and kept; None when the batch
    shares no step or the shared steps failed (the batch then runs from the start, and fails as each
    of its columns would alone). With them, the integration of the shared steps if it ran here."""
    steps = shared_steps(ground)
    if steps == 0:
        return None, None
    keys = [(signature, engine, steps, _irregularity_key(sc)) for sc in scenarios]
    found: dict[tuple, Prefix] = {}
    for key in dict.fromkeys(keys):
        prefix = PREFIXES.get(key)
        if prefix is not None:
            found[key] = prefix
    missing = [key for key in dict.fromkeys(keys) if key not in found]
    it = None
    if missing:
        cols = [keys.index(key) for key in missing]
        it = integrate(p, ground[:, cols], engine, progress, on_status, profiles=[profiles[c] for c in cols],
                       stop_step=steps, fine_ground_m_s2=None if fine is None else fine[:, cols])
        if it.failure is not None:
            return None, None
        state = it.engine.current_state()
        for i, key in enumerate(missing):
            found[key] = Prefix(steps, column(state, i), it.recorder.column(i), int(it.engine.iterations[i]),
                                int(it.engine.most[i]))
            PREFIXES.put(key, found[key])
    return [found[key] for key in keys], it


def _result(sc: Scenario, p: Prepared, it: Integration, col: int, nb: int, histories, peaks, ground,
            wall: float, failure: SimulationError | None, profile: Profile, settled_s: float = math.nan) -> Result:
    record, eq_start, _ = ground
    sim = sc.simulation
    eng = it.engine
    steps_done = it.recorder.steps
    shared = it.shared_steps
    sprung = p.contact is not None
    info = RunInfo(
        method=f"Newmark gamma={sim.newmark_gamma} beta={sim.newmark_beta}, condensed contact Newton, "
               f"{eng.name} engine" + (f"; windows of 128 steps refined at {sim.fine_time_step_s:g} s where an axle "
                                       f"force fell below {sim.refine_margin:g} P0" if sim.fine_time_step_s and sprung
                                       else ""),
        engine=eng.name,
        steps=p.n_steps,
        steps_done=steps_done,
        time_step_s=sim.time_step_s,
        batch_size=nb,
        batch_wall_time_s=wall,
        wall_time_s_is="the batch's wall time divided by its size" if nb > 1 else "the run's wall time",
        half_bandwidth=eng.half_bandwidth,
        newton_iterations_total=int(eng.iterations[col]),
        newton_iterations_max=int(eng.most[col]),
        newton_iterations_mean=float(eng.iterations[col]) / max(steps_done, 1) if sprung else 0.0,
        rail_compliance_columns=it.system.compliance.computed,
        setup_s=it.setup_s,
        compile_s=it.compile_s,
        loop_s=it.loop_s,
        shared_steps=shared,
        steps_per_s=(steps_done - shared) / it.loop_s if it.loop_s > 0 else math.inf,
        entry_time_s=p.entry_time_s,
        earthquake_start_s=eq_start,
        irregularity=profile.description,
        evaluation={key: ev.attrs() for key, ev in evaluations(sc).items()},
        record=None if record is None else record.source,
        fine_time_step_s=sim.fine_time_step_s if sprung else None,  # moving forces: no contact to refine
        refined_steps=getattr(eng, "refined_steps", None),
        settled_s=None if failure is not None or math.isnan(settled_s) else float(settled_s),
        shaking_end_s=None if record is None else significant_end_s(ground[2], sim.time_step_s),
    )
    status, message = ("done", "") if failure is None else ("failed", str(failure))
    # the batch's shared warnings, with the first job's earthquake checks replaced by this job's own
    first = earthquake_warnings(p.scenario, p.earthquake_start_s)
    own = [w for w in p.warnings if w not in first] + earthquake_warnings(sc, eq_start)
    return Result(sc, p.dofs, it.recorder.time_s, histories, peaks, wall / nb, info, p.window_start_s,
                  p.window_end_s, own, status, message)
