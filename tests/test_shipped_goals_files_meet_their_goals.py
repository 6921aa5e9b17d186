"""The goals files that ship with funicular meet their goals on their examples."""

import numpy as np
import pytest

from funicular.design import optimize, read_goals
from funicular.design.goals_file import shipped_goals, shipped_goals_path
from funicular.examples import build
from funicular.statics.remedies import tension_only


def test_the_three_issue_examples_ship():
    assert shipped_goals() == ["cable-net", "cathedral-crowns", "grid-25-rise"]


def test_cathedral_crowns_reach_their_heights():
    model = build("cathedral")
    result = optimize(model, shipped_goals_path("cathedral-crowns"))
    assert result.converged, result.reason
    crowns = [9, 26, 43, 60, 77]
    np.testing.assert_allclose(result.equilibrium.positions[crowns, 2],
                               [-3.0, -3.75, -4.5, -3.75, -3.0], atol=1e-8)  # fmt: skip


def test_cable_net_boundary_forces_and_interior_lengths():
    model = build("cable-net")
    result = optimize(model, shipped_goals_path("cable-net"))
    assert result.converged, result.reason
    boundary = model.springs_groups == "boundary"
    forces = result.equilibrium.forces
    assert np.abs(forces[boundary] - 20.0).max() < 0.05
    assert (forces > 0).all()  # q >= 0.1 keeps every cable in tension
    assert result.loss < 2e-4 * result.loss_initial


@pytest.mark.slow
def test_grid25_rises_to_8_at_its_centre_in_pure_tension():
    model = tension_only(build("grid-25"))
    design = read_goals(shipped_goals_path("grid-25-rise"), model)
    result = optimize(model, design)
    assert result.converged, result.reason
    np.testing.assert_allclose(result.equilibrium.positions[[324, 325, 350, 351], 2], -8.0,
                               atol=1e-8)  # fmt: skip
    assert result.equilibrium.forces.min() >= 0.0
