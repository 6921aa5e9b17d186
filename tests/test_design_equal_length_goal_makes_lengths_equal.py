"""An equal_length goal asks for one length, whichever it is: the optimiser reaches it."""

import numpy as np

from funicular import solve
from funicular.analysis import springs_lengths
from funicular.design import optimize
from funicular.examples import chain


def test_a_hanging_chain_optimised_for_equal_lengths_has_equal_segments():
    model = chain(7, stiffness=200.0)  # soft: the drawn segments stretch unequally
    goals = {
        "format": "funicular-goals", "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all", "min": 0.05, "max": 2.0}],
        "goals": [{"kind": "equal_length", "springs": "all"}],
        "optimizer": {"max_iterations": 300, "tolerance": 1e-16},
    }  # fmt: skip
    before = springs_lengths(model, solve(model).positions)
    result = optimize(model, goals)
    after = springs_lengths(result.model, result.equilibrium.positions)
    assert np.ptp(before) > 1e-2 * before.mean()
    assert np.ptp(after) < 1e-6 * after.mean()
