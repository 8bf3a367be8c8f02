"""Time-step convergence, ``ttbsim converge``: the largest time step that changes no indicator.

- :mod:`ttbsim.convergence.rules` — what "agrees" means (numpy only), the recommendation;
- :mod:`ttbsim.convergence.study` — the spec, the run and its typed result;
- :mod:`ttbsim.convergence.file` — the HDF5 file of a proof, its writer and reader side by side.

The study's names are here; the rules are imported from their module.
"""

from ttbsim.convergence.file import read_convergence, write_convergence
from ttbsim.convergence.study import CandidateRun, Convergence, ConvergeSpec, at_time_step, converge, converge_spec

__all__ = ["CandidateRun", "ConvergeSpec", "Convergence", "at_time_step", "converge", "converge_spec",
           "read_convergence", "write_convergence"]
