"""ERIK against the least possible posture change, on a small random set it was not tuned on.

The benchmark (`benchmarks/erik_eval.py`) runs this on 200 pairs per set with ikpy beside it; here a
dozen pairs per target kind keep the guarantee in the suite: within 1.15× of the SLSQP oracle's mean
posture error, every answer inside the limits and within ERIK's threshold.
"""

from __future__ import annotations

import numpy as np
import pytest

from avantsatie.config import load_config
from avantsatie.robot import Chain, Erik
from benchmarks.erik_eval import gap_deg, random_set, slsqp_oracle


@pytest.mark.parametrize("full", [False, True], ids=["direction", "full orientation"])
def test_erik_keeps_within_1_15x_the_least_possible_posture_change(full: bool) -> None:
    chain = Chain.from_config(load_config().robot)
    erik = Erik(chain)  # the library's defaults
    postures, targets = random_set(chain, 12, full=full)
    ours, least = [], []
    for posture, target in zip(postures, targets, strict=True):
        bound = slsqp_oracle(erik, posture, target)
        solution = erik.solve(posture, target)
        assert chain.within_limits(solution.angles_rad)
        if np.isfinite(bound):
            assert solution.converged and gap_deg(erik, solution.angles_rad, target) <= 2.0
            ours.append(solution.posture_error)
            least.append(bound)
    assert len(least) >= 10
    assert np.mean(ours) <= 1.15 * np.mean(least), (np.mean(ours), np.mean(least))
