"""Time-step convergence, ``ttbsim converge``: the largest time step that changes no indicator.

- :mod:`ttbsim.convergence.rules` — what "agrees" means (numpy only), the recommendation;
- :mod:`ttbsim.convergence.study` — :class:`ConvergeSpec`, :func:`converge` and its :class:`Convergence`;
- :mod:`ttbsim.convergence.file` — the HDF5 file of a proof, its writer and reader side by side.
"""

from ttbsim.convergence.file import read_convergence, write_convergence
from ttbsim.convergence.rules import (
    COUNT_COLUMNS,
    DEFAULT_TIME_STEPS_S,
    DEFAULT_TOLERANCE,
    RULES_VERSION,
    TIME_COLUMNS,
    agreement,
    check_candidates,
    elongation_step_s,
    parse_time_steps,
    proof_rows,
    recommend,
    relative_change,
)
from ttbsim.convergence.study import CandidateRun, Convergence, ConvergeSpec, at_time_step, converge, converge_spec

__all__ = ["COUNT_COLUMNS", "DEFAULT_TIME_STEPS_S", "DEFAULT_TOLERANCE", "RULES_VERSION", "TIME_COLUMNS",
           "CandidateRun", "ConvergeSpec", "Convergence", "agreement", "at_time_step", "check_candidates",
           "converge", "converge_spec", "elongation_step_s", "parse_time_steps", "proof_rows",
           "read_convergence", "recommend", "relative_change", "write_convergence"]
