"""The file of a time-step proof (``ttbsim converge -o``): its writer and its reader, side by side.

Layout (one HDF5 file, written atomically):

    /                      attrs: ttbsim_version, scenario (JSON), tolerance, duration_s, shortened,
                           recommended_time_step_s (0 when none), force_scale_n, labels (JSON list, the
                           proof's scenarios when there are several; absent from older files), complete
    time_step_s            (n,) the candidates, finest first; attrs units
    output_every, steps, wall_time_s, status, message, agrees   (n,) one entry per candidate
    fine_time_step_s, refined_steps   (n,) with --refine (attrs refine, recommended_fine_time_step_s): each
                           candidate's fine step (0: none) and the steps integrated at it
    warnings               (n,) JSON lists of the warnings of each candidate's runs
    indicators/<column>    (n,) the summary column at each candidate (ttbsim.channels); attrs units,
                           and the dataset changes/<column> beside it: |x - x_finest| / |x_finest|
                           (attrs agrees); a proof of several scenarios has indicators/<LABEL>/<column>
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
from ttbsim.io.hdf5 import open_complete

if TYPE_CHECKING:  # the types live with the study (ttbsim.convergence.study); the file layer needs no runs
    from ttbsim.convergence.study import Convergence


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
        f.create_dataset("fine_time_step_s", data=np.array([r.fine_time_step_s or 0.0 for r in conv.runs]))
        f["fine_time_step_s"].attrs.update({"units": "s", "description": "0: every step at time_step_s"})
        f["refined_steps"] = np.array([r.refined_steps for r in conv.runs], dtype=np.int64)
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
                        "labels": json.dumps(list(conv.labels)), "refine": conv.refine,
                        "recommended_fine_time_step_s": conv.recommended_fine_s or 0.0, "complete": True})
    return path


def _datasets(group: h5py.Group) -> dict[str, np.ndarray]:
    """Every dataset under ``group`` by its path relative to it ("LABEL/column" for a nested one)."""
    out: dict[str, np.ndarray] = {}
    group.visititems(lambda name, obj: out.__setitem__(name, obj) if isinstance(obj, h5py.Dataset) else None)
    return out


def read_convergence(path: str | Path) -> "Convergence":
    """A proof :func:`write_convergence` wrote, back as the :class:`~ttbsim.convergence.study.Convergence`
    it was written from.

    Parameters
    ----------
    path
        A file of ``ttbsim converge -o`` or :meth:`Convergence.write`.

    Returns
    -------
    Convergence
        The candidates' runs, every indicator's change and agreement, and the recommendation.

    Raises
    ------
    TtbsimError
        For a file that is not HDF5, not a proof, or incomplete.
    """
    from ttbsim.convergence.study import CandidateRun, Convergence

    with open_complete(path, "ttbsim converge", datasets=("time_step_s",), attrs=("scenario",)) as f:
        steps = f["time_step_s"][()]
        values = {k: ds[()] for k, ds in _datasets(f["indicators"]).items()} if "indicators" in f else {}
        change_sets = _datasets(f["changes"]) if "changes" in f else {}
        changes = {k: [float(x) for x in ds[()]] for k, ds in change_sets.items()}
        agrees = {k: [bool(x) for x in ds.attrs["agrees"]] for k, ds in change_sets.items()}
        text = lambda name: [x.decode() if isinstance(x, bytes) else str(x) for x in f[name][()]]  # noqa: E731
        status, message = text("status"), text("message")
        caught = [json.loads(w) for w in text("warnings")] if "warnings" in f else [[] for _ in steps]
        fines = f["fine_time_step_s"][()] if "fine_time_step_s" in f else np.zeros(len(steps))  # older files: none
        refined = f["refined_steps"][()] if "refined_steps" in f else np.zeros(len(steps), dtype=np.int64)
        runs = tuple(CandidateRun(float(dt), int(f["output_every"][i]), status[i], message[i],
                                  {k: float(v[i]) for k, v in values.items()}, float(f["wall_time_s"][i]),
                                  int(f["steps"][i]), caught[i], float(fines[i]) or None, int(refined[i]))
                     for i, dt in enumerate(steps))
        a = f.attrs
        recommended = float(a["recommended_time_step_s"]) or None
        return Convergence(runs, float(a["tolerance"]), changes, agrees, recommended, float(a["duration_s"]),
                           bool(a["shortened"]), str(a["scenario"]), tuple(json.loads(a.get("labels", "[]"))),
                           float(a.get("force_scale_n", 0.0)))
