"""The checks of a scenario that can be made before anything is integrated or allocated.

ttbsim.pipeline.prepare makes them: warnings for legal input that does nothing or lies outside any
railway (:func:`plausibility_warnings`, :func:`earthquake_warnings`), and the memory a run will need,
by part, refused in one sentence when it exceeds half of the machine's (:func:`memory_estimate`,
:func:`check_memory`).
"""

from __future__ import annotations

import math
import os

from ttbsim.errors import TtbsimError
from ttbsim.excitation.spectra import SPECTRA
from ttbsim.scenario.schema import Scenario

#: Plausibility bounds, beyond which a scenario runs with a warning: the wheel-rail speed record is
#: 574.8 km/h (TGV, 2007) and the largest vertical PGAs recorded are of the order of 2-4 g (background
#: knowledge, to be checked); past these the physics of the model (and its parameters) is untested.
PLAUSIBLE_SPEED_KMH = 600.0
PLAUSIBLE_PGA_G = 5.0


def earthquake_warnings(sc: Scenario, eq_start_s: float | None) -> list[str]:
    """The checks of one job's earthquake (the fields a batch's columns may differ in)."""
    eq, out = sc.earthquake, []
    if eq.record == "none" and eq.amplitude_g > 0:
        out.append(f"earthquake.amplitude_g = {eq.amplitude_g:g} g scales no record (earthquake.record = "
                   "\"none\"): the run has no earthquake")
    if eq.amplitude_g > PLAUSIBLE_PGA_G:
        out.append(f"earthquake.amplitude_g = {eq.amplitude_g:g} g is beyond {PLAUSIBLE_PGA_G:g} g, more than "
                   "any recorded vertical peak ground acceleration")
    if eq.record != "none" and eq_start_s is not None and eq_start_s >= sc.simulation.duration_s:
        out.append(f"the earthquake starts at t = {eq_start_s:.2f} s (earthquake.start_s), after the run ends at "
                   f"{sc.simulation.duration_s:g} s (simulation.duration_s): no ground motion is applied")
    return out


def plausibility_warnings(sc: Scenario) -> list[str]:
    """Legal input that would silently do nothing, or lies far outside any railway: a warning naming the field."""
    irr, out = sc.irregularity, []
    if irr.file and irr.spectrum != "file":
        out.append(f"irregularity.file = '{irr.file}' is not read: irregularity.spectrum is '{irr.spectrum}' "
                   "(set it to \"file\" to use the file)")
    if sc.train.speed_kmh > PLAUSIBLE_SPEED_KMH:
        out.append(f"train.speed_kmh = {sc.train.speed_kmh:g} is beyond {PLAUSIBLE_SPEED_KMH:g} km/h, faster "
                   "than any wheel-rail train has run; the model and its parameters are untested there")
    return out


#: Bytes a station of the track–bridge costs once assembled and factored (the model's sparse matrices,
#: the banded effective matrix and its factor, the system's per-DOF arrays): 7 kB for the model alone
#: and 18-100 kB with the system on the quickstart at 9, 36 and 120 spans (tracemalloc, 2026-12-24),
#: the larger figures with the contact compliance's cache, which has its own cap (COMPLIANCE_CAP_BYTES).
BYTES_PER_STATION = 30_000
COMPLIANCE_CAP_BYTES = 512e6


#: DOFs of one car of the sprung train (car body bounce and pitch, two bogies' bounce and pitch, four
#: wheelsets: docs/explanation/model.md §2), whose matrices the train model holds dense.
DOFS_PER_CAR = 10


def memory_estimate(sc: Scenario, n_steps: int, train_length_m: float, batch: int = 1) -> dict[str, float]:
    """What a run of ``sc`` (a batch of ``batch`` columns) will allocate, in bytes, by part, before it does:

    - ``histories``: the recorded channels (every ``output_every``-th of ``n_steps``), the block sums of the
      evaluated channels and the ground motion at every step (and at every fine step, with
      ``simulation.fine_time_step_s``);
    - ``track_bridge``: the model and the coupled system, per station (:data:`BYTES_PER_STATION`) and the
      compliance cache's cap (twice with a fine step: its system is its own);
    - ``profile``: the irregularity on its grid over the wheels' path, and for a random profile one
      period of its inverse FFT (complex, a power of two of points: ttbsim.excitation.irregularity);
    - ``train``: the train's mass, damping and stiffness matrices, dense (:data:`DOFS_PER_CAR`).
    """
    from ttbsim.excitation.irregularity import PERIOD_M, grid_step_m

    n_cars, n_spans = len(sc.train.cars), sc.bridge.n_spans
    n_rows = n_steps // sc.simulation.output_every + 1
    columns = 2 + n_cars * (1 + 2 * 4) + 2 * n_spans  # ground, time, car bodies, 2 per wheelset, 2 per span
    evaluated = n_cars + 4 * n_cars + n_spans  # block sums: car bodies, wheel forces, deck accelerations
    r = sc.simulation.refinement  # with a fine step: its ground motion, and a second coupled system
    histories = 8.0 * batch * (n_rows * (columns + evaluated) + 3 * (n_steps + 1) + (r > 1) * (r * n_steps + 1))
    stations = float(n_spans) * (sc.bridge.elements_per_span + 1)
    track_bridge = (1 + (r > 1)) * (BYTES_PER_STATION * stations + COMPLIANCE_CAP_BYTES)
    extent = train_length_m + sc.speed_m_s * sc.simulation.duration_s + 2.0
    irr = sc.irregularity
    if irr.spectrum in SPECTRA:
        dx = grid_step_m(irr.min_wavelength_m)
        period = 2.0 ** math.ceil(math.log2(max(PERIOD_M, extent) / dx))
        profile = 40.0 * period + 8.0 * extent / dx  # coefficients, the inverse FFT, its real part; the values
    else:  # x and the values every centimetre, or 64 points a harmonic's wavelength (a file's: as read)
        dx = grid_step_m(irr.wavelength_m) if irr.spectrum == "harmonic" else 0.01
        profile = 16.0 * extent / dx
    train = 3 * 8.0 * (DOFS_PER_CAR * n_cars) ** 2
    return {"histories": histories, "track_bridge": track_bridge, "profile": profile, "train": train}


#: What to change when a part of :func:`memory_estimate` is too large.
MEMORY_FIXES = {"histories": "shorten simulation.duration_s or raise simulation.output_every",
                "track_bridge": "use fewer bridge.n_spans (ttbsim calibrate-spans finds the smallest valid ring) or "
                                "bridge.elements_per_span",
                "profile": "raise irregularity.min_wavelength_m or shorten simulation.duration_s",
                "train": "use fewer train.cars"}


def check_memory(sc: Scenario, n_steps: int, train_length_m: float, batch: int = 1) -> None:
    """Refuse, before allocating, a run (or a batch of ``batch`` columns) that would need more than half of
    this machine's memory (:func:`memory_estimate`; half: two workers run side by side, and numpy's
    temporaries come on top), naming the part and the fields that make it."""
    parts = memory_estimate(sc, n_steps, train_length_m, batch)
    need = sum(parts.values())
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not POSIX: no bound known
        return
    if need > 0.5 * total:
        part = max(parts, key=parts.get)
        what = {"histories": f"its histories ({n_steps} steps of {sc.simulation.time_step_s:g} s)",
                "track_bridge": f"its {sc.bridge.n_spans} spans of {sc.bridge.elements_per_span} elements",
                "profile": f"its irregularity profile (wavelengths from {sc.irregularity.min_wavelength_m or 0:g} m "
                           f"over {sc.speed_m_s * sc.simulation.duration_s:.3g} m of track)",
                "train": f"its train of {len(sc.train.cars)} cars"}[part]
        raise TtbsimError(f"the run needs about {need / 2**30:.3g} GiB, mostly for {what}, more than half of this "
                          f"machine's {total / 2**30:.0f} GiB; {MEMORY_FIXES[part]}")
