"""A sweep's summary <-> HDF5, and :func:`read_sweep`, the reader for notebooks (and the report).

The summary is a table, one row per job, written as one dataset per column under ``summary/``, each
on the dimension ``job`` (a dimension scale holding the job keys), so that
``xarray.open_dataset(path, engine="h5netcdf", group="summary")`` gives one variable per column on
the dimension ``job``:

    summary/job              (n,) str   the job keys; the dimension scale
    summary/record           (n,) str   record label ("baseline" for the job without earthquake)
    summary/event            (n,) str   the record's earthquake ("" for the jobs without earthquake)
    summary/amplitude_g      (n,) f8    g
    summary/seed             (n,) i8    the irregularity's random seed
    summary/speed_kmh        (n,) f8    km/h
    summary/status           (n,) str   done | failed | missing
    summary/<peak column>    (n,) f8    ttbsim.channels.summary_peak_columns(), NaN where not computed
    summary/wall_time_s      (n,) f8    s
    summary/message          (n,) str

Each column has ``units`` (and ``description`` where it needs one). Files of ttbsim 0.1 before this
layout hold one compound dataset ``summary`` instead; :func:`read_summary` reads both.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np

from ttbsim.channels import summary_units
from ttbsim.errors import TtbsimError

TEXT_COLUMNS = ("job", "record", "event", "status", "message")
INTEGER_COLUMNS = ("seed",)


def write_summary(out: h5py.File | h5py.Group, columns: dict[str, list]) -> None:
    """The table ``columns`` (name -> one value per job, ``job`` first) as ``summary/`` of ``out``."""
    units = {"amplitude_g": "g", "wall_time_s": "s", "speed_kmh": "km/h", **summary_units()}
    group = out.create_group("summary", track_order=True)  # the columns in the table's order
    text = h5py.string_dtype()
    job = group.create_dataset("job", data=np.array(columns["job"], dtype=object), dtype=text)
    job.make_scale("job")
    job.attrs["description"] = ("job key: RECORD_AMPLITUDEg (then _seedN, _SPEEDkmh on those axes), baseline_0g… "
                                "for the jobs without earthquake")
    for name, values in columns.items():
        if name == "job":
            continue
        if name in TEXT_COLUMNS:
            ds = group.create_dataset(name, data=np.array(values, dtype=object), dtype=text)
        elif name in INTEGER_COLUMNS:
            ds = group.create_dataset(name, data=np.asarray(values, dtype=np.int64))
            ds.attrs["units"] = "1"
        else:
            ds = group.create_dataset(name, data=np.asarray(values, dtype=float))
            ds.attrs["units"] = units.get(name, "1")
        ds.dims[0].attach_scale(job)
    group.attrs["description"] = ("one row per job; peaks over each job's analysis window; NaN where the job did "
                                  "not finish (a failed job's partial peaks are in its group)")


def read_summary(f: h5py.File) -> dict[str, np.ndarray]:
    """The summary of an open sweep file as columns (text columns as str arrays)."""
    node = f["summary"]
    if isinstance(node, h5py.Dataset):  # the compound table of earlier files
        table = node[()]
        return {n: (np.array([v.decode() if isinstance(v, bytes) else str(v) for v in table[n]])
                    if table[n].dtype.kind in "OSU" else np.asarray(table[n])) for n in table.dtype.names}
    out = {"job": node["job"].asstr()[()]}
    for name, ds in node.items():
        if name != "job":
            out[name] = ds.asstr()[()] if ds.dtype.kind == "O" else ds[()]
    return out


def read_sweep(path: str | Path) -> Any:
    """A sweep's summary, one row per job.

    Parameters
    ----------
    path
        The HDF5 file ``ttbsim sweep`` wrote.

    Returns
    -------
    pandas.DataFrame or dict
        Indexed by job where pandas is installed; else a dict of numpy arrays (column -> values, ``job``
        among them).

    Raises
    ------
    TtbsimError
        One sentence when the file is not a sweep's.
    """
    from ttbsim.io.hdf5 import open_hdf5

    with open_hdf5(path, "ttbsim sweep") as f:
        if "summary" not in f or not f.attrs.get("complete", False):
            raise TtbsimError(f"'{path}' has no complete sweep summary; run `ttbsim sweep` to the end first")
        columns = read_summary(f)
    try:
        import pandas as pd
    except ImportError:
        return columns
    return pd.DataFrame(columns).set_index("job")
