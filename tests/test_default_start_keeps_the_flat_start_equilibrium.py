"""Whatever start the solver takes, it finds the equilibrium the flat start found.

Hanging nets have many equilibria, and a start nearer some answer can land in a
higher one (a folded flap, a different branch). The energies here are the flat
start's answers recorded in ``tests/data/static_newton_reference.npz`` (every
built-in example, the benchmark grid at three stiffnesses, nets on irregular
supports): the default solve must end no higher, and in a verified minimum.
"""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from static_reference import CASES, REFERENCE


@pytest.mark.parametrize("name", list(CASES))
def test_energy_no_higher_than_the_flat_starts_and_stable(name: str) -> None:
    reference = np.load(REFERENCE)
    flat = float(reference[f"pardiso/{name}/energy"])
    result = solve(CASES[name]())
    assert result.converged and result.stable
    assert result.energy <= flat + 1e-9 * abs(flat)
