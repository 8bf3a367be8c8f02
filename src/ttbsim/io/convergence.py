"""``ttbsim converge`` results <-> HDF5: the candidates, every indicator at each, its change, the verdict.

Layout (one file, written atomically):

    /                      attrs: ttbsim_version, scenario (JSON), tolerance, duration_s, shortened,
                           recommended_time_step_s (0 when none), complete
    time_step_s            (n,) the candidates, finest first; attrs units
    output_every, steps, wall_time_s, status, message, agrees   (n,) one entry per candidate
    indicators/<column>    (n,) the summary column at each candidate (ttbsim.channels); attrs units,
                           and the dataset changes/<column> beside it: |x - x_finest| / |x_finest|
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from ttbsim import __version__
from ttbsim.channels import summary_units
from ttbsim.io.atomic import atomic_path

if TYPE_CHECKING:  # the types live with the rules (ttbsim.convergence); the file layer needs no runs
    from ttbsim.convergence import Convergence


def write_convergence(path: Path, conv: "Convergence") -> Path:
    units = summary_units()
    text = h5py.string_dtype()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.create_dataset("time_step_s", data=np.array(conv.time_steps_s)).attrs["units"] = "s"
        f["output_every"] = np.array([r.output_every for r in conv.runs])
        f["steps"] = np.array([r.steps for r in conv.runs])
        f.create_dataset("wall_time_s", data=np.array([r.wall_time_s for r in conv.runs])).attrs["units"] = "s"
        f.create_dataset("status", data=[r.status for r in conv.runs], dtype=text)
        f.create_dataset("message", data=[r.message for r in conv.runs], dtype=text)
        f.create_dataset("warnings", data=[json.dumps(r.warnings) for r in conv.runs], dtype=text)
        f["agrees"] = np.array(conv.passes())
        for key, changes in conv.changes.items():
            ds = f.create_dataset(f"indicators/{key}", data=np.array([r.values[key] for r in conv.runs]))
            ds.attrs["units"] = units.get(key, "")
            ch = f.create_dataset(f"changes/{key}", data=np.array(changes, dtype=float))
            ch.attrs["units"] = "1"
            ch.attrs["agrees"] = np.array(conv.agrees[key])
        if "changes" in f:
            f["changes"].attrs["description"] = ("|x - x_0| / |x_0| from the finest step x_0; the wheel-rail forces "
                                                 "/ max(|x_0|, force_scale_n), the static axle load")
        f.attrs.update({"ttbsim_version": __version__, "scenario": conv.scenario_json, "tolerance": conv.tolerance,
                        "duration_s": conv.duration_s, "shortened": conv.shortened,
                        "recommended_time_step_s": conv.recommended_s or 0.0, "force_scale_n": conv.force_scale_n,
                        "complete": True})
    return path
