"""ttbsim: vertical train–track–bridge dynamics under vertical earthquakes.

The Python API (what the ``ttbsim`` command itself uses)::

    from ttbsim import load_scenario, run, read_result
    result = run(load_scenario("configs/elcentro-9.toml"))     # a Result: histories, peaks, status
    again = read_result("elcentro-9.h5")                       # the inverse of the HDF5 writer

``run_batch`` integrates scenarios that differ only in the earthquake and the irregularity's seed as
columns of one batch; ``load_sweep_spec`` reads a sweep file into its typed ``SweepSpec``,
``ttbsim.sweep.runner.sweep`` runs one (``ttbsim sweep``; ``run_sweep_file`` does both) and
``read_sweep`` gives its summary as a pandas DataFrame; ``compute_report`` holds a sweep's thresholds
and fragility fits in memory, ``write_report`` writes them and ``build_report`` does both
(``ttbsim report``); ``converge`` is ``ttbsim converge``; ``fit_fragility`` fits a lognormal fragility
curve to per-job peaks (what the report does per limit); ``calibrate_spans`` is
``ttbsim calibrate-spans``. The names are loaded on first use, so ``import ttbsim`` stays light
(and ``ttbsim.report`` and ``ttbsim.sweep`` stay the packages they are: no function is named after a
module).
"""

from importlib import import_module as _import_module
from importlib.metadata import PackageNotFoundError as _PackageNotFoundError
from importlib.metadata import version as _version

try:
    __version__ = _version("ttbsim")
except _PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

#: public name -> the module that defines it
_API = {
    "run": "ttbsim.pipeline",
    "run_batch": "ttbsim.pipeline",
    "prepare": "ttbsim.pipeline",
    "load_scenario": "ttbsim.scenario.load",
    "Scenario": "ttbsim.scenario.schema",
    "Result": "ttbsim.result",
    "read_result": "ttbsim.io.hdf5",
    "write_result": "ttbsim.io.hdf5",
    "TtbsimError": "ttbsim.errors",
    "read_sweep": "ttbsim.sweep.file",
    "run_sweep_file": "ttbsim.sweep.runner",
    "build_report": "ttbsim.report.render",
    "compute_report": "ttbsim.report.compute",
    "write_report": "ttbsim.report.render",
    "load_sweep_spec": "ttbsim.sweep.spec",
    "SweepSpec": "ttbsim.sweep.spec",
    "SweepResult": "ttbsim.sweep.runner",
    "Report": "ttbsim.report.compute",
    "converge": "ttbsim.convergence",
    "Convergence": "ttbsim.convergence",
    "read_convergence": "ttbsim.convergence",
    "fit_fragility": "ttbsim.fragility",
    "calibrate_spans": "ttbsim.calibrate",
    "Calibration": "ttbsim.calibrate",
    "read_calibration": "ttbsim.calibrate",
    "scenario_modes": "ttbsim.modes",
    "read_record": "ttbsim.excitation.ground_motion",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        return getattr(_import_module(_API[name]), name)
    raise AttributeError(f"module 'ttbsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's own names and the public API that ``__getattr__`` loads on first use."""
    return sorted({n for n in globals() if not n.startswith("_")} | set(_API) | {"__version__"})
