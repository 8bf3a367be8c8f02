"""``ttbsim calibrate-spans`` as a study: its spec, its runs and its result (the rules: ttbsim.calibrate.rules).

The loops of each span count and one long conventional reference run in worker processes;
:class:`Calibration` holds each loop's comparison with the reference, the kinematic bound and the
recommendation, and writes and reads itself (ttbsim.calibrate.file).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from ttbsim.calibrate.rules import (
    Comparison,
    DecayBound,
    auto_reference_spans,
    compare,
    decay_bound,
    front_wheelset_x0_m,
    recommend,
    with_bridge,
)
from ttbsim.errors import TtbsimError
from ttbsim.result import Result
from ttbsim.scenario.schema import Scenario
from ttbsim.spec import StudySpec
from ttbsim.workers import IDLE_WORKER_TIMEOUT_S, die_with

#: A comparison's scalar fields and their units (the file's and the xarray view's attributes).
COMPARISON_UNITS = {"dofs": "1", "wall_time_s": "s", "peak_loop_m": "m", "peak_reference_m": "m", "peak_error": "1",
                    "rms_error": "1", "force_error": "1", "carbody_error": "1", "shorter_than_train": "1"}


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate_spans` found: the reference run, one comparison per loop, the bound and
    the recommendation (None: no loop of those tried is within the tolerance)."""

    base: Scenario
    reference_spans: int
    reference_dofs: int
    reference_wall_time_s: float
    time_s: np.ndarray          # the recorded times, s, of the reference and of every loop
    comparisons: list[Comparison]
    bound: DecayBound
    tolerance: float

    @property
    def best(self) -> Comparison | None:
        """The recommended loop: the smallest not shorter than the train within the tolerance (None: none)."""
        return recommend(self.comparisons, self.tolerance)

    def write(self, path: str | Path) -> Path:
        """The calibration as one HDF5 file, written atomically (layout: ttbsim.calibrate.file)."""
        from ttbsim.calibrate.file import write_calibration

        return write_calibration(Path(path), self)

    @classmethod
    def read(cls, path: str | Path) -> Calibration:
        """The calibration a :meth:`write` (or ``ttbsim calibrate-spans``) wrote, back as a :class:`Calibration`."""
        from ttbsim.calibrate.file import read_calibration

        return read_calibration(path)

    def to_xarray(self):
        """The calibration as an ``xarray.Dataset``: on ``spans`` (the loops) the errors, DOFs and wall
        times; on ``time`` x ``spans`` each loop's span-1 midspan history and the reference's equivalent
        (m, positive down). Needs xarray (``pip install 'ttbsim[xarray]'``)."""
        try:
            import xarray as xr
        except ImportError:
            raise TtbsimError("Calibration.to_xarray needs xarray: pip install 'ttbsim[xarray]'") from None
        cs = self.comparisons
        per_loop = {key: (("spans",), np.array([getattr(c, key) for c in cs]), {"units": unit})
                    for key, unit in COMPARISON_UNITS.items()}
        histories = {
            "span1_midspan_displacement": np.column_stack([c.loop_history_m for c in cs]),
            "reference_equivalent_displacement": np.column_stack([c.equivalent_history_m for c in cs]),
        }
        variables = per_loop | {k: (("time", "spans"), v, {"units": "m", "positive": "down"})
                                for k, v in histories.items()}
        coords = {"spans": ("spans", np.array([c.n_spans for c in cs])),
                  "time": ("time", np.asarray(self.time_s), {"units": "s"})}
        best = self.best
        attrs = {"reference_spans": self.reference_spans, "reference_dofs": self.reference_dofs,
                 "tolerance": self.tolerance, "recommended_spans": best.n_spans if best else 0,
                 "scenario": self.base.model_dump_json()}
        return xr.Dataset(variables, coords=coords, attrs=attrs)


def _run_quietly(sc: Scenario, parent_pid: int | None = None) -> Result:
    """One run in a worker that ends with its parent (ttbsim.workers), its warnings dropped."""
    from ttbsim.pipeline import TtbsimWarning, run

    if parent_pid is not None:
        die_with(parent_pid)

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
    pool = joblib.Parallel(n_jobs=jobs, backend="loky", idle_worker_timeout=IDLE_WORKER_TIMEOUT_S)
    results = pool(joblib.delayed(_run_quietly)(s, os.getpid()) for s in scenarios)
    for sc, r in zip(scenarios, results):
        if not r.success:
            raise TtbsimError(f"the {sc.bridge.model} {sc.bridge.n_spans}-span run stopped: {r.message}")
    reference, loops = results[0], results[1:]
    x0 = front_wheelset_x0_m(base, wheel_span)
    comparisons = [compare(r, reference, x0, probe.train.length_m) for r in loops]
    return Calibration(base, n_ref, reference.dofs, reference.wall_time_s, reference.time_s, comparisons,
                       decay_bound(base, probe.train.length_m, tolerance), tolerance)


class CalibrateSpec(StudySpec):
    """What ``ttbsim calibrate-spans`` is asked for, validated in one place (the command's flags load into
    it; ``spans`` may be given as ``"5,7,9,11"``); :func:`calibrate_spans` takes :meth:`options`."""

    COMMAND: ClassVar[str] = "ttbsim calibrate-spans"
    FLAGS: ClassVar[dict[str, str]] = {"spans": "--spans", "reference_spans": "--reference-spans",
                                       "tolerance": "--tolerance", "jobs": "--jobs"}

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
        if isinstance(v, str) and v.strip() != "auto":
            if not v.strip().isdigit():
                raise ValueError(f"--reference-spans '{v}' is not a whole number of spans or 'auto'")
            return int(v)
        return v

    def options(self) -> dict[str, object]:
        """The keywords of :func:`calibrate_spans`."""
        return {"spans": self.spans, "reference_spans": self.reference_spans, "tolerance": self.tolerance,
                "jobs": self.jobs}


#: ``calibrate_spec(**fields)``: :meth:`CalibrateSpec.of`, the spec of a command's flags.
calibrate_spec = CalibrateSpec.of
