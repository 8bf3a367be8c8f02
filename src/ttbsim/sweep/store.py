"""Where a sweep keeps its jobs, so that it can be killed at any moment and resumed.

Only the sweep's main process writes. Each finished job is written at once to its own file in
``OUT.jobs/`` (temporary name, then rename: a job file that exists is complete). A job whose run
stopped on the way (a diverging state, a contact that did not converge: an outcome, not an error)
is written the same way, its group marked ``status = "failed"``, ``complete = False``, with its
histories up to the failure and the partial peaks; it is not run again (the same plan would fail
the same way). A job that produced no result (a record that does not read, a worker that died)
leaves ``OUT.jobs/KEY.failed.json`` with its message and is tried again by the next run. When the sweep
ends, the single output file is assembled — one group per job under ``jobs/``, plus ``summary`` —
again under a temporary name and renamed, with the summary also written as CSV beside it. After a
complete assembly the per-job files are removed; a later run reads finished jobs back from the
assembled file. A lock (``OUT.lock``, flock) refuses a second sweep on the same output.
"""

from __future__ import annotations

import dataclasses
import fcntl
import glob
import json
import math
import os
import shutil
from pathlib import Path

import h5py

from ttbsim import __version__
from ttbsim.errors import TtbsimError
from ttbsim.io.atomic import atomic_path, check_output, write_text
from ttbsim.io.hdf5 import read_group, write_result
from ttbsim.result import Result
from ttbsim.sweep.file import (
    JobRow,
    assembled_jobs,
    job_values,
    read_plan_stamp,
    read_proof,
    read_summary,
    write_summary_csv,
    write_sweep_file,
)
from ttbsim.sweep.spec import DECIMATION


def beside(output: Path) -> dict[str, Path]:
    """The files and the folder a sweep writes beside its output: the CSV summary, the jobs folder, the lock."""
    output = Path(output)
    return {"its CSV summary": output.with_suffix(".csv"), "its jobs folder": output.with_name(output.name + ".jobs"),
            "its lock": output.with_name(output.name + ".lock")}


def check_beside(output: Path, inputs: list[Path]) -> None:
    """Refuse an output whose CSV, jobs folder or lock is an input of the sweep, or holds one (the jobs
    folder is removed once the sweep is assembled): one sentence, before anything runs. Beside the file
    the output resolves to, as the store writes them (a symlinked -o writes beside its target)."""
    for what, path in beside(Path(output).resolve()).items():
        real = path.resolve()
        for source in inputs:
            if source is None or not Path(source).exists():
                continue
            src = Path(source).resolve()
            if src == real or real in src.parents:
                raise TtbsimError(f"-o '{output}' would write {what} '{path}' over an input of this sweep "
                                  f"({source}); give another -o")


class SweepStore:
    def __init__(self, output: Path) -> None:
        check_output(output)
        # the file, not the name: a symlink to an output another sweep writes shares its lock and jobs
        output = Path(output).resolve()
        self.output = output
        paths = beside(output)
        self.csv_path, self.jobs_dir, self.lock_path = (paths["its CSV summary"], paths["its jobs folder"],
                                                        paths["its lock"])
        self._lock_fd: int | None = None

    # -- lock -----------------------------------------------------------------------------------
    def __enter__(self) -> "SweepStore":
        self.output.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise TtbsimError(f"another sweep is writing '{self.output}' (it holds '{self.lock_path.name}'); "
                                  "wait for it to finish or give another -o") from None
            try:  # the holder before us may have removed the file between our open and our lock
                same = os.stat(self.lock_path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._lock_fd = fd
        self.jobs_dir.mkdir(exist_ok=True)
        self._remove_stale_temporaries()
        return self

    def _remove_stale_temporaries(self) -> None:
        """Temporary files a killed sweep left (ttbsim.io.atomic names them NAME.*.tmp): the output's, the
        CSV's and the jobs'. Only the lock's holder writes them, so under the lock none is in use."""
        stale = [*self.output.parent.glob(glob.escape(self.output.name) + ".*.tmp"),
                 *self.csv_path.parent.glob(glob.escape(self.csv_path.name) + ".*.tmp"),
                 *self.jobs_dir.glob("*.tmp")]
        for path in stale:
            path.unlink(missing_ok=True)

    def __exit__(self, *exc: object) -> None:
        if self._lock_fd is not None:
            self.lock_path.unlink(missing_ok=True)  # before unlocking: a waiter re-checks the inode
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def claim(self, fingerprint: str, records: dict[str, str] | None = None,
              finished: set[str] | None = None) -> None:
        """Refuse to resume jobs made from another plan; record the plan for later runs.

        ``fingerprint`` covers what every job depends on (the base scenario, --histories, the ttbsim
        version); ``records`` maps each record label to a hash of its file's content, so that a record
        replaced or edited under the same path is refused by name when it has ``finished`` jobs (a record
        new to the sweep, or one whose jobs all failed without a result and are to be retried, is fine).
        """
        plan = self.jobs_dir / "plan.json"
        previous: dict | None = json.loads(plan.read_text()) if plan.is_file() else None
        if previous is None:
            previous = read_plan_stamp(self.output)
        records = records or {}
        if previous is not None:
            if previous.get("ttbsim", __version__) != __version__:
                raise TtbsimError(f"'{self.output}' holds jobs made by ttbsim {previous['ttbsim']}, this is "
                                  f"{__version__}; give another -o, or delete it (and its .jobs folder) to start "
                                  "afresh")
            if previous["fingerprint"] != fingerprint:
                raise TtbsimError(f"'{self.output}' holds jobs of another scenario or --histories setting; give "
                                  "another -o, or delete it (and its .jobs folder) to start afresh")
            changed = [label for label, h in records.items()
                       if label in (finished or set()) and previous.get("records", {}).get(label, h) != h]
            if changed:
                raise TtbsimError(f"record '{changed[0]}' is not the file the finished jobs of '{self.output}' were "
                                  "made from (its content changed); give another -o, or delete the output (and its "
                                  ".jobs folder) to start afresh")
        known = {**(previous or {}).get("records", {}), **records}
        self.record_hashes = known
        write_text(plan, json.dumps({"fingerprint": fingerprint, "records": known, "ttbsim": __version__}))

    # -- jobs -----------------------------------------------------------------------------------
    def _job_file(self, key: str) -> Path:
        return self.jobs_dir / f"{key}.h5"

    def _failed_file(self, key: str) -> Path:
        return self.jobs_dir / f"{key}.failed.json"

    def _assembled_keys(self) -> set[str]:
        return assembled_jobs(self.output)

    def completed(self) -> set[str]:
        """Keys of the jobs that ran to an outcome (done, or failed on the way) in an earlier (or this) run."""
        done = {p.name[:-3] for p in self.jobs_dir.glob("*.h5")} if self.jobs_dir.is_dir() else set()
        return done | self._assembled_keys()

    def stored_proof(self) -> tuple[str | None, dict | None]:
        """The time-step proof an earlier run of this output kept (``time_step_s = "auto"``): its key and
        the proof (ttbsim.convergence.Convergence.to_json), from the jobs folder of a sweep under way or
        the assembled file; (None, None) without one."""
        saved = self.jobs_dir / "time-step-proof.json"
        if saved.is_file():
            stored = json.loads(saved.read_text())
            return stored.get("key"), stored.get("proof")
        return read_proof(self.output)

    def summary_rows(self, keys: set[str]) -> dict[str, dict[str, float] | None]:
        """The summary row (ttbsim.sweep.file.job_values: the peaks, duration_s, settled_s, shaking_end_s) of each
        finished job of ``keys``, None for one that failed on the way: from the jobs folder, else from the
        assembled file."""
        out: dict[str, dict[str, float] | None] = {}
        for key in keys:
            path = self._job_file(key)
            if path.is_file():
                with h5py.File(path, "r") as f:
                    result = read_group(f)
                out[key] = job_values(result) if isinstance(result, Result) and result.success else None
        left = keys - set(out)
        if left and self.output.is_file():
            with h5py.File(self.output, "r") as f:
                columns = read_summary(f)
                for i, key in enumerate(columns["job"]):
                    if key in left:
                        done = columns["status"][i] == "done"
                        row = {name: float(v[i]) for name, v in columns.items() if v.dtype.kind == "f"}
                        if done:  # what job_values reads of the run's solver attribute besides the summary
                            shaking = json.loads(str(f["jobs"][key].attrs.get("solver", "{}"))).get("shaking_end_s")
                            row["shaking_end_s"] = math.nan if shaking is None else float(shaking)
                        out[key] = row if done else None
        return out

    def save(self, key: str, result: Result) -> None:
        """Write a job's result, done or failed on the way (already trimmed to the sweep's histories,
        see :func:`trim`)."""
        self._failed_file(key).unlink(missing_ok=True)
        write_result(self._job_file(key), result=result)

    def save_failure(self, key: str, message: str) -> None:
        """Record a job that produced no result (retried by the next run); a result an earlier run of it
        left (a job run again for longer, ttbsim.sweep.durations) goes, so that it is not taken for this one."""
        self._job_file(key).unlink(missing_ok=True)
        write_text(self._failed_file(key), json.dumps({"key": key, "message": message}))

    def failure(self, key: str) -> str | None:
        path = self._failed_file(key)
        return json.loads(path.read_text())["message"] if path.is_file() else None

    # -- assembly -------------------------------------------------------------------------------
    def assemble(self, jobs: list[tuple[str, str, float, int, float]], attrs: dict[str, str],
                 events: dict[str, str] | None = None) -> list[JobRow]:
        """Write the single output file (jobs in the given order: key, record, amplitude g, irregularity
        seed, speed km/h) and the CSV; ``events`` maps a record label to its earthquake. Returns the rows."""
        events = events or {}
        previous = self._assembled_keys()
        with atomic_path(self.output) as tmp:
            old = h5py.File(self.output, "r") if previous else None
            try:
                def sources():
                    for key, record, amplitude, seed, speed in jobs:
                        source = self._job_file(key)
                        # read back and written again, not h5py's copy: a copy keeps the dimension scales'
                        # object references of the source file, which then point nowhere
                        if source.is_file():
                            with h5py.File(source, "r") as src:
                                result: Result | str | None = read_group(src)
                        elif self._failed_file(key).is_file():  # this run's attempt failed (an earlier result
                            result = self.failure(key)           # of it, run again for longer, is not this)
                        elif old is not None and key in previous:
                            result = read_group(old["jobs"][key])
                        else:
                            result = self.failure(key)
                        yield (key, record, amplitude, seed, speed, events.get(record, "")), result

                rows = write_sweep_file(tmp, sources(), attrs)
            finally:
                if old is not None:
                    old.close()
        write_summary_csv(self.csv_path, rows)
        if not any(self._failed_file(r.key).is_file() or r.status == "missing" for r in rows):
            shutil.rmtree(self.jobs_dir, ignore_errors=True)
        return rows


def trim(result: Result, histories: str) -> Result:
    """The result with the histories the sweep keeps (full, every 10th row, or none)."""
    if histories == "full":
        return result
    step = DECIMATION if histories == "decimated" else len(result.time_s) + 1
    return dataclasses.replace(result, time_s=result.time_s[::step],
                               histories={k: v[::step] for k, v in result.histories.items()},
                               info=dataclasses.replace(result.info, histories=histories))
