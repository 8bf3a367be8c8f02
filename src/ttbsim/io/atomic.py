"""Files that appear complete or not at all: write to a temporary name beside the target, rename.

A killed process leaves at most a ``NAME.*.tmp`` file (never a file under the target's name that
looks complete); the rename is atomic on POSIX file systems. The file gets the mode a plain
``open()`` would give it (0666 less the umask), not mkstemp's 0600.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit it replaces ``path``, else it is removed.

    >>> with atomic_path("out.h5") as tmp:   # doctest: +SKIP
    ...     h5py.File(tmp, "w").close()
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """``path.write_text(text)`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, "utf-8")
    return Path(path)


#: What each output suffix is, for the sentence that refuses a name without one.
KINDS = {".h5": "HDF5", ".hdf5": "HDF5", ".csv": "CSV", ".png": "PNG"}


def check_output(path: str | Path, suffixes: tuple[str, ...] = (".h5", ".hdf5"),
                 inputs: list[Path] | tuple[Path, ...] = (), *, flag: str = "-o",
                 outputs: list[Path] | tuple[Path, ...] = ()) -> Path:
    """Refuse, before any computation, an output path that cannot be written or would destroy an input:
    a folder, a path under a regular file, a folder without write permission, a name without one of
    ``suffixes``, a file the command reads (``inputs``: the scenario, a record, a profile) or another
    of its outputs (``outputs``). ``flag`` names the option in the sentence. Returns the path."""
    from ttbsim.errors import TtbsimError

    path = Path(path)
    if not path.name or path.name in (".", ".."):
        raise TtbsimError(f"{flag} '{path}' names no file; give a file name such as out{suffixes[0]}")
    if path.is_dir():
        raise TtbsimError(f"{flag} '{path}' is a folder; give a file name inside it, "
                          f"e.g. {path / ('out' + suffixes[0])}")
    if suffixes and path.suffix.lower() not in suffixes:
        beside = "; a sweep's CSV summary is written beside it as NAME.csv" if ".h5" in suffixes else ""
        kind = KINDS.get(suffixes[0], suffixes[0])
        raise TtbsimError(f"{flag} '{path}' must end in {' or '.join(suffixes)} (the file is {kind}{beside})")
    real = path.resolve()
    for source in inputs:
        if source is not None and Path(source).is_file() and Path(source).resolve() == real:
            raise TtbsimError(f"{flag} '{path}' is an input of this command ({source}); writing it would destroy "
                              f"it; give another {flag}")
    for other in outputs:
        if other is not None and Path(other).resolve() == real:
            raise TtbsimError(f"{flag} '{path}' is also another output of this command; give another {flag}")
    parent = real.parent
    ancestor = parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise TtbsimError(f"{flag} '{path}': '{ancestor}' is a file, not a folder; give a path in a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise TtbsimError(f"{flag} '{path}': no permission to write in '{ancestor}'; give a path you can write")
    if path.exists() and not os.access(path, os.W_OK) and not os.access(parent, os.W_OK):
        raise TtbsimError(f"{flag} '{path}' cannot be replaced (no write permission); give another {flag}")
    return path
