"""Result ↔ HDF5, with the names of ../shared/PRODUCT.md.

Layout of one run (a sweep writes the same layout in one group per job):
    /                 attrs ttbsim_version, scenario (JSON), dofs, wall_time_s, solver (JSON),
                      complete = True (written last), warnings (JSON list)
    time                              (n,)  s
    ground/acceleration               (n,)  m/s^2
    train/carbody_acceleration        (n, n_cars)  m/s^2 absolute (absent for moving-force)
    train/wheel_rail_force            (n, n_wheelsets) N, compression positive
    train/load_reduction_ratio        (n, n_wheelsets) 1
    bridge/midspan_displacement       (n, n_spans) m
    bridge/midspan_acceleration       (n, n_spans) m/s^2 absolute
    peaks/<indicator>                 small datasets, attrs units, max (or min)
Every dataset has ``units`` and, where it has one, ``positive``. A single-run file is written to a
temporary name beside the target and renamed, so a killed run never leaves a file that looks complete.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import h5py
import numpy as np

from ttbsim import __version__
from ttbsim.run import Result

#: name -> (units, positive direction or None, description)
CHANNELS: dict[str, tuple[str, str | None, str]] = {
    "time": ("s", None, "time since the start of the run"),
    "ground/acceleration": ("m/s^2", "down", "vertical ground acceleration a_g(t) as applied"),
    "train/carbody_acceleration": ("m/s^2", "down", "absolute car-body acceleration at the car-body centre, per car"),
    "train/wheel_rail_force": ("N", "compression", "wheel-rail force per wheelset (both wheels)"),
    "train/load_reduction_ratio": ("1", None, "(P0 - P)/P0 per wheelset, P0 the static axle load"),
    "bridge/midspan_displacement": ("m", "down", "girder midspan displacement relative to the ground, per span"),
    "bridge/midspan_acceleration": ("m/s^2", "down", "absolute girder midspan acceleration, per span"),
}

PEAKS: dict[str, tuple[str, str]] = {
    "carbody_acceleration_max_abs": ("m/s^2", "per car"),
    "wheel_rail_force_max": ("N", "per wheelset"),
    "wheel_rail_force_min": ("N", "per wheelset"),
    "load_reduction_ratio_max": ("1", "per wheelset"),
    "midspan_displacement_max_abs": ("m", "per span"),
    "midspan_acceleration_max_abs": ("m/s^2", "per span"),
    "sperling_index": ("1", "per car, vertical, over the analysis window"),
}


def write_group(group: h5py.Group, result: Result) -> None:
    """Write ``result`` into an open group (a file root or a sweep job's group)."""
    _dataset(group, "time", result.time_s)
    for name, values in result.histories.items():
        _dataset(group, name, values)
    peaks = group.create_group("peaks")
    for name, values in result.peaks.items():
        units, per = PEAKS[name]
        ds = peaks.create_dataset(name, data=np.asarray(values))
        ds.attrs["units"] = units
        ds.attrs["index"] = per
        ds.attrs["min" if name.endswith("_min") else "max"] = (
            float(np.min(values)) if name.endswith("_min") else float(np.max(values)))
    peaks.attrs["window_start_s"] = float(result.solver["window_start_s"])
    peaks.attrs["window_end_s"] = float(result.solver["window_end_s"])
    group.attrs["ttbsim_version"] = __version__
    group.attrs["scenario"] = result.scenario.model_dump_json()
    group.attrs["dofs"] = int(result.dofs)
    group.attrs["wall_time_s"] = float(result.wall_time_s)
    group.attrs["solver"] = json.dumps(result.solver)
    group.attrs["warnings"] = json.dumps(result.warnings)
    group.attrs["complete"] = True


def _dataset(group: h5py.Group, name: str, values: np.ndarray) -> None:
    values = np.asarray(values)
    chunks = (min(len(values), 4096),) + values.shape[1:] if values.size else None
    ds = group.create_dataset(name, data=values, chunks=chunks, compression="gzip", compression_opts=4,
                              shuffle=True)
    units, positive, description = CHANNELS[name]
    ds.attrs["units"] = units
    if positive is not None:
        ds.attrs["positive"] = positive
    ds.attrs["description"] = description


def write_result(path: str | Path, result: Result) -> Path:
    """Write one run to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            write_group(f, result)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the user's usual mode
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
