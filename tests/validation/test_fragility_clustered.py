"""The stripes' maximum-likelihood fit (ttbsim.fragility) with its cluster bootstrap over events, on
the synthetic clustered IDA data of tests/validation/clustered.py (the same data sets as test_ida.py):
over 200 data sets its 90 % intervals hold θ and β at the rates written beside the assertions.
"""

from __future__ import annotations

import numpy as np
import pytest

from ttbsim.fragility import fit_fragility

from .clustered import BETA, REPS, THETA_G, draw


@pytest.mark.slow  # a statistical coverage check: the tier run apart (docs/explanation/checks.md)
def test_the_stripes_fit_with_events_holds_theta_and_beta() -> None:
    rng = np.random.default_rng(20261223)
    theta_in = beta_in = 0
    for rep in range(REPS):
        events, records, seeds, amplitudes, values = draw(rng)
        m = fit_fragility(records, amplitudes_g=amplitudes, values=values, limit=1.0, n_bootstrap=200, seed=rep,
                          events=[events[r] for r in records])
        assert m.kind == "fit" and m.n_events == 5
        theta_in += m.theta_interval_g[0] <= THETA_G <= m.theta_interval_g[1]
        beta_in += m.beta_interval[0] <= BETA <= m.beta_interval[1]
    # measured with these seeds: theta 167, beta 187 of 200 (without the sqrt(G/(G-1)) factor: 158, 186)
    assert theta_in >= 0.80 * REPS, (theta_in, beta_in)
    assert beta_in >= 0.80 * REPS, (theta_in, beta_in)
