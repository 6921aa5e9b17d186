"""cathedral (Fig. 8) and gridshell (Fig. 9): converge, reactions carry the weight."""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from funicular.examples import build, gridshell


@pytest.mark.parametrize(
    "params", [{}, {"longitudinal": True}, {"longitudinal": True, "towers": True}]
)
def test_cathedral_reactions_balance_the_weight(params):
    model = build("cathedral", **params)
    result = solve(model)
    assert result.converged and result.stable
    weight = model.masses.sum() * 9.81
    assert result.reactions[:, 2].sum() == pytest.approx(weight, rel=1e-8)
    assert np.abs(result.reactions[:, :2].sum(axis=0)).max() < 1e-8 * weight
    assert np.all(result.forces > 0)  # a hanging model of arches: all chains in tension


def test_cathedral_towers_hang_their_lanterns_below_the_nave():
    model = build("cathedral", towers=True)
    result = solve(model)
    lanterns = np.flatnonzero(model.masses == 4.0)
    assert len(lanterns) == 2
    nave = np.flatnonzero(np.char.startswith(model.springs_groups.astype(str), "arch"))
    deepest_arch = result.positions[model.springs_ends[nave].ravel(), 2].min()
    assert np.all(result.positions[lanterns, 2] < deepest_arch)


def test_gridshell_has_tension_and_compression_and_balances():
    model = build("gridshell")
    result = solve(model)
    assert result.converged and result.stable
    f = result.forces
    assert int((f > 0).sum()) == 467 and int((f < 0).sum()) == 13
    weight = model.masses.sum() * 9.81
    assert result.reactions[:, 2].sum() == pytest.approx(weight, rel=1e-8)


def test_gridshell_with_softer_springs_hangs_in_pure_tension():
    result = solve(gridshell(stiffness=1e3))
    assert result.converged and np.all(result.forces > 0)


def test_gridshell_with_pulled_down_columns_still_has_both_signs():
    model = gridshell(drop=4.0)
    result = solve(model)
    assert result.converged and result.stable
    assert (result.forces > 0).any() and (result.forces < 0).any()
