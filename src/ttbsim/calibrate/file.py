"""The file of a span calibration (``ttbsim calibrate-spans -o``): its writer and its reader, side by side.

Layout (one HDF5 file, written atomically):

    /                     attrs: ttbsim_version, scenario (JSON), tolerance, reference_spans,
                          reference_dofs, reference_wall_time_s, recommended_spans (0 when none),
                          train_length_m, decay_distance_m, min_spans_train, min_spans_decay, complete
    time                  (n,) s, the recorded times of the reference and of every loop
    loops/<N>/span1_midspan_displacement           (n,) m, positive down: the loop's span 1
    loops/<N>/reference_equivalent_displacement    (n,) m: the reference's spans 1, N+1, 2N+1, ... by lap
                          attrs of loops/<N>: the comparison's scalars (ttbsim.calibrate.study.COMPARISON_UNITS)
                          and laps (JSON list)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from ttbsim import __version__
from ttbsim.calibrate.rules import Comparison, DecayBound
from ttbsim.io.atomic import atomic_path
from ttbsim.io.hdf5 import open_complete

if TYPE_CHECKING:  # the type lives with the study; the file layer needs no runs
    from ttbsim.calibrate.study import Calibration

HISTORIES = (("span1_midspan_displacement", "loop_history_m", "loop span 1 girder midspan displacement"),
             ("reference_equivalent_displacement", "equivalent_history_m",
              "reference span 1, {n}+1, 2x{n}+1, ... stitched by lap"))
SCALARS = ("dofs", "wall_time_s", "peak_loop_m", "peak_reference_m", "peak_error", "rms_error", "force_error",
           "carbody_error", "shorter_than_train")


def write_calibration(path: Path, cal: "Calibration") -> Path:
    """Write ``cal`` to ``path`` (the layout above); the file appears whole or not at all."""
    best, bound = cal.best, cal.bound
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        ds = f.create_dataset("time", data=np.asarray(cal.time_s), compression="gzip")
        ds.attrs["units"] = "s"
        for c in cal.comparisons:
            g = f.create_group(f"loops/{c.n_spans}")
            for name, attr, what in HISTORIES:
                d = g.create_dataset(name, data=getattr(c, attr), compression="gzip")
                d.attrs.update({"units": "m", "positive": "down", "description": what.format(n=c.n_spans)})
            for key in SCALARS:
                g.attrs[key] = getattr(c, key)
            g.attrs["laps"] = json.dumps(c.laps)
        f.attrs.update({
            "ttbsim_version": __version__, "scenario": cal.base.model_dump_json(), "tolerance": cal.tolerance,
            "reference_spans": cal.reference_spans, "reference_dofs": cal.reference_dofs,
            "reference_wall_time_s": cal.reference_wall_time_s, "recommended_spans": best.n_spans if best else 0,
            "train_length_m": bound.train_length_m, "decay_distance_m": bound.decay_distance_m,
            "min_spans_train": bound.min_spans_train, "min_spans_decay": bound.min_spans_decay,
            "complete": True,
        })
    return path


def read_calibration(path: str | Path) -> "Calibration":
    """A calibration :func:`write_calibration` wrote, back as the
    :class:`~ttbsim.calibrate.study.Calibration` it was written from.

    Parameters
    ----------
    path
        A file of ``ttbsim calibrate-spans -o`` or :meth:`Calibration.write`.

    Returns
    -------
    Calibration
        Each loop's comparison with the reference, the kinematic bound and (``best``) the recommendation.

    Raises
    ------
    TtbsimError
        For a file that is not HDF5, not a calibration, or incomplete.
    """
    from ttbsim.calibrate.study import Calibration
    from ttbsim.scenario.schema import Scenario

    with open_complete(path, "ttbsim calibrate-spans", datasets=("loops", "time"), attrs=("scenario",)) as f:
        a = f.attrs
        comparisons = []
        for n in sorted(f["loops"], key=int):
            g = f["loops"][n]
            scalars = {key: g.attrs[key] for key in SCALARS}
            comparisons.append(Comparison(
                n_spans=int(n), dofs=int(scalars["dofs"]), wall_time_s=float(scalars["wall_time_s"]),
                **{k: float(scalars[k]) for k in SCALARS[2:-1]}, laps=json.loads(g.attrs["laps"]),
                loop_history_m=g[HISTORIES[0][0]][()], equivalent_history_m=g[HISTORIES[1][0]][()],
                shorter_than_train=bool(scalars["shorter_than_train"])))
        bound = DecayBound(float(a["train_length_m"]), float(a["decay_distance_m"]), int(a["min_spans_train"]),
                           int(a["min_spans_decay"]))
        return Calibration(Scenario.model_validate_json(str(a["scenario"])), int(a["reference_spans"]),
                           int(a["reference_dofs"]), float(a["reference_wall_time_s"]), f["time"][()],
                           comparisons, bound, float(a["tolerance"]))
