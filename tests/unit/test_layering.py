"""Imports point downward: the numerical core never pulls in the I/O and CLI libraries."""

from __future__ import annotations

import subprocess
import sys


def test_core_imports_numpy_and_scipy_only() -> None:
    code = (
        "import sys, ttbsim.run, ttbsim.model.track_bridge, ttbsim.contact.hertz, ttbsim.integrate.driver;"
        "bad = [m for m in ('h5py', 'rich', 'typer', 'matplotlib', 'joblib') if m in sys.modules];"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
