"""What a run returns: :class:`Result`, below both the pipeline (``ttbsim.pipeline``) and the file layer
(``ttbsim.io``), so that neither depends on the other.

As scipy's ``solve_ivp`` returns an ``OdeResult``, a run that stops on the way (a state that is not
finite, a contact that does not converge) is not an exception: it comes back with
``status = "failed"``, the ``message`` saying where and why, and every history up to the last step
it completed. Bad input is still an exception (``ttbsim.errors.TtbsimError``), raised before any
time step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ttbsim.scenario.schema import Scenario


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
    solver: dict[str, object]
    warnings: list[str] = field(default_factory=list)
    status: Literal["done", "failed"] = "done"
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status == "done"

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
