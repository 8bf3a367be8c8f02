"""What a run returns: :class:`Result`, below both the pipeline (``ttbsim.pipeline``) and the file layer
(``ttbsim.io``), so that neither depends on the other.

As scipy's ``solve_ivp`` returns an ``OdeResult``, a run that stops on the way (a state that is not
finite, a contact that does not converge) is not an exception: it comes back with
``status = "failed"``, the ``message`` saying where and why, and every history up to the last step
it completed. Bad input is still an exception (``ttbsim.errors.TtbsimError``), raised before any
time step.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ttbsim.scenario.schema import Scenario


@dataclass(frozen=True)
class RunInfo:
    """How a run was integrated: its method, counters, timings and provenance (HDF5: the ``solver``
    attribute of a run's group, as JSON, with the analysis window). Times in s."""

    method: str = ""                      # the integrator, the contact solution and the engine
    engine: str = ""                      # "compiled" (numba) or "reference" (numpy)
    steps: int = 0                        # time steps the run has
    steps_done: int = 0                   # ... and integrated (fewer for a failed run)
    time_step_s: float = 0.0
    batch_size: int = 1                   # the columns integrated together with this one
    batch_wall_time_s: float = 0.0        # the batch's wall time (a run's own is it over batch_size)
    wall_time_s_is: str = ""              # what Result.wall_time_s is, in words
    half_bandwidth: int = 0               # of the factored track-bridge matrix
    newton_iterations_total: int = 0      # the contact Newton's, this column's own
    newton_iterations_max: int = 0
    newton_iterations_mean: float = 0.0   # per step
    rail_compliance_columns: int = 0      # columns of the rail's compliance computed
    setup_s: float = 0.0
    compile_s: float = 0.0                # the compiled loop's compile (first run after an install)
    loop_s: float = 0.0                   # the time loop's wall time
    shared_steps: int = 0                 # steps taken from the shared first steps of a seed
    steps_per_s: float = 0.0              # the loop's rate
    entry_time_s: float = 0.0             # when the last wheelset is on the bridge
    earthquake_start_s: float | None = None
    irregularity: str = ""                # the profile's spectrum, band and seed
    evaluation: dict[str, Any] = field(default_factory=dict)  # the filters of the evaluated peaks, by kind
    record: str | None = None             # the ground-motion record's source
    histories: str | None = None          # what a sweep kept of the job's histories (None: a run's own file)
    fine_time_step_s: float | None = None  # the finer step where the contact needed it (None: none)
    refined_steps: int | None = None       # ... the steps (at time_step_s) integrated at it, the batch's
    settled_s: float | None = None         # from when no running-safety value grew by more than 0.5 %
                                           # (ttbsim.integrate.recorder.Recorder.settled_s); None: not known
    shaking_end_s: float | None = None     # when 95 % of the run's ground motion's Arias intensity has
                                           # arrived (ttbsim.excitation.intensity.significant_end_s); None: none

    def to_dict(self, window_start_s: float, window_end_s: float) -> dict[str, Any]:
        """The ``solver`` attribute's dict: every field, the window after ``entry_time_s``, ``histories``
        only where a sweep set it."""
        out: dict[str, Any] = {}
        for key, value in asdict(self).items():
            optional = ("histories", "fine_time_step_s", "refined_steps", "settled_s", "shaking_end_s")
            if key in optional and value is None:
                continue
            out[key] = value
            if key == "entry_time_s":
                out["window_start_s"], out["window_end_s"] = window_start_s, window_end_s
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunInfo:
        """The inverse of :meth:`to_dict` (keys a file of another version lacks keep their defaults)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclass
class Result:
    """One run. Histories are keyed by their HDF5 names (ttbsim.channels), peaks by indicator name.

    Peaks cover the part of the analysis window that was integrated: for a failed run, the steps
    before the failure (none if it failed before the window opened).
    """

    scenario: Scenario
    dofs: int
    time_s: np.ndarray
    histories: dict[str, np.ndarray]
    peaks: dict[str, np.ndarray]
    wall_time_s: float
    info: RunInfo
    window_start_s: float            # the analysis window the peaks are taken over
    window_end_s: float
    warnings: list[str] = field(default_factory=list)
    status: Literal["done", "failed"] = "done"
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status == "done"

    def write(self, path: str | Path) -> Path:
        """The run as one HDF5 file, written atomically (:func:`ttbsim.io.hdf5.write_result`; read it back
        with :func:`ttbsim.io.hdf5.read_result`)."""
        from ttbsim.io.hdf5 import write_result

        return write_result(path, result=self)

    def to_xarray(self):
        """The run as an ``xarray.Dataset``: one variable per channel, named by its HDF5 path with ``/``
        as ``_`` (``train_wheel_rail_force``), on the dimensions ``time`` and ``car``, ``wheelset`` or
        ``span`` (1 = the first, front to back), and the peaks as ``peaks_<name>``; units, positive and
        description as attributes, the scenario (JSON), status and message as the dataset's.
        Needs xarray (``pip install 'ttbsim[xarray]'``)."""
        try:
            import xarray as xr
        except ImportError:
            from ttbsim.errors import TtbsimError

            raise TtbsimError("Result.to_xarray needs xarray: pip install 'ttbsim[xarray]'") from None
        from ttbsim.channels import CHANNEL, PEAK, peak_units

        variables: dict[str, tuple] = {}
        sizes: dict[str, int] = {}
        for name, values in self.histories.items():
            ch = CHANNEL[name]
            dims = ("time",) if np.ndim(values) == 1 else ("time", ch.per)
            if len(dims) == 2:
                sizes[ch.per] = np.shape(values)[1]
            attrs = {"units": ch.units, "description": ch.description, **({"positive": ch.positive}
                                                                           if ch.positive else {})}
            variables[name.replace("/", "_")] = (dims, np.asarray(values), attrs)
        for name, values in self.peaks.items():
            p = PEAK[name]
            per = CHANNEL[p.channel].per
            values = np.asarray(values)
            dims = (per,) if values.ndim == 1 else ()
            if dims:
                sizes.setdefault(per, len(values))
            variables[f"peaks_{name}"] = (dims, values, {"units": peak_units(p), "description": p.label})
        coords = {"time": ("time", np.asarray(self.time_s), {"units": "s"})}
        coords |= {dim: (dim, np.arange(1, n + 1)) for dim, n in sizes.items()}
        attrs = {"scenario": self.scenario.model_dump_json(), "status": self.status, "message": self.message,
                 "dofs": self.dofs, "wall_time_s": self.wall_time_s}
        return xr.Dataset(variables, coords=coords, attrs=attrs)
