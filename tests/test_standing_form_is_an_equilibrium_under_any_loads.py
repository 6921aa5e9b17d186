"""Hooke's inversion: the standing form, every force negated, is itself an equilibrium."""

import numpy as np

from funicular import solve
from funicular.analysis import (
    particles_residuals,
    springs_forces,
    standing_loads,
    standing_model,
)
from funicular.examples import chain, grid
from funicular.io.exporters import prepare


def test_a_chain_pulled_sideways_stands_as_an_arch_pushed_the_other_way():
    model = chain(8, rest_length=1.4, span=10.0, stiffness=1e4)
    model = model.with_added_load(3, [40.0, 0.0, -5.0])  # a horizontal pull as well as weight
    hanging = solve(model)
    assert hanging.converged
    up = standing_model(model, hanging.positions)
    np.testing.assert_allclose(springs_forces(up, up.positions), -hanging.forces, rtol=1e-12)
    scale = np.abs(hanging.forces).max()
    assert np.abs(particles_residuals(up, up.positions)).max() < 1e-9 * scale
    assert up.loads[3].tolist() == [-40.0, 0.0, -5.0]
    # with the loads left as they were the mirrored form would not balance
    wrong = up.replace(loads=model.loads)
    assert np.abs(particles_residuals(wrong, up.positions)).max() > 1.0


def test_gravity_loads_are_unchanged_by_the_inversion():
    model = grid(6, inset=1)
    gravity, loads = standing_loads(model)
    assert gravity.tolist() == model.gravity.tolist()
    assert np.array_equal(loads, model.loads)


def test_the_exported_standing_form_has_reactions_that_balance_its_loads():
    model = chain(6, rest_length=1.3, span=6.0, stiffness=1e3)
    model = model.with_added_load(2, [10.0, 0.0, 0.0])
    result = solve(model)
    data = prepare(model, result.positions, standing=True)
    total = data.reactions.sum(axis=0) + data.loads.sum(axis=0)
    assert np.abs(total).max() < 1e-9 * np.abs(data.loads).sum()
