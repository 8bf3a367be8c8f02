"""How many spans the closed loop needs, ``ttbsim calibrate-spans``: loops against a long conventional bridge.

- :mod:`ttbsim.calibrate.rules` — the geometry of laps, the comparison and the kinematic bound (numpy);
- :mod:`ttbsim.calibrate.study` — :class:`CalibrateSpec`, :func:`calibrate_spans` and its :class:`Calibration`;
- :mod:`ttbsim.calibrate.file` — the HDF5 file of a calibration, its writer and reader side by side.
"""

from ttbsim.calibrate.file import read_calibration, write_calibration
from ttbsim.calibrate.rules import (
    Comparison,
    DecayBound,
    auto_reference_spans,
    compare,
    decay_bound,
    equivalent_history,
    recommend,
    span_pitch_m,
)
from ttbsim.calibrate.study import CalibrateSpec, Calibration, calibrate_spans, calibrate_spec

__all__ = ["CalibrateSpec", "Calibration", "Comparison", "DecayBound", "auto_reference_spans", "calibrate_spans",
           "calibrate_spec", "compare", "decay_bound", "equivalent_history", "read_calibration", "recommend",
           "span_pitch_m", "write_calibration"]
