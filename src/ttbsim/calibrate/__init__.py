"""How many spans the closed loop needs, ``ttbsim calibrate-spans``: loops against a long conventional bridge.

The rules (the laps, the comparison, the kinematic bound; numpy) are in :mod:`ttbsim.calibrate.rules`,
the spec, the runs and the typed result in :mod:`ttbsim.calibrate.study`, the result's HDF5 file (writer
and reader side by side) in :mod:`ttbsim.calibrate.file`.
"""

from ttbsim.calibrate.file import read_calibration, write_calibration
from ttbsim.calibrate.study import CalibrateSpec, Calibration, calibrate_spans, calibrate_spec

__all__ = ["CalibrateSpec", "Calibration", "calibrate_spans", "calibrate_spec", "read_calibration",
           "write_calibration"]
