"""The answer is a minimum of the energy, verified, and no higher than damped dynamics reach."""

import numpy as np

from funicular import solve
from funicular.analysis import (
    load_scale,
    particles_residuals,
    springs_forces,
    springs_lengths,
    standing_positions,
)
from funicular.examples import chain, grid


def energy(model, x):
    e = springs_lengths(model, x) - model.springs_rest_lengths
    forces = springs_forces(model, x)
    active = (forces != 0) | (e == 0)
    free = ~model.fixed
    work = (model.external_forces * x)[free].sum()
    return 0.5 * np.sum(np.where(active, model.springs_k * e * e, 0.0)) - work


def dynamic_relaxation(model, steps=50000, tol=1e-8):
    """Kinetic-damping dynamic relaxation (Day 1965), independent of the Newton code."""
    x = model.positions.copy()
    v = np.zeros_like(x)
    free = ~model.fixed
    ends = model.springs_ends
    k = model.springs_k
    weight = np.linalg.norm(model.external_forces, axis=1).sum()
    kinetic_prev = 0.0
    for _ in range(steps):
        d = x[ends[:, 1]] - x[ends[:, 0]]
        lengths = np.linalg.norm(d, axis=1)
        n = springs_forces(model, x)
        # fictitious masses from a Gershgorin bound of the tangent stiffness (unit time step)
        stiff = k + np.abs(n) / lengths
        mass = np.zeros(model.n_particles)
        np.add.at(mass, ends[:, 0], stiff)
        np.add.at(mass, ends[:, 1], stiff)
        mass = 1.0 * mass + 1e-12
        pull = (n / lengths)[:, None] * d
        f = model.external_forces.copy()
        np.add.at(f, ends[:, 0], pull)
        np.add.at(f, ends[:, 1], -pull)
        f[~free] = 0.0
        if np.abs(f).max() < tol * weight:
            return x
        v += f / mass[:, None]
        kinetic = 0.5 * np.sum(mass[:, None] * v * v)
        if kinetic < kinetic_prev:  # a peak of kinetic energy: restart from rest
            v[:] = 0.0
            kinetic = 0.0
        kinetic_prev = kinetic
        x += v
    raise AssertionError("dynamic relaxation did not settle")


def test_newton_is_at_least_as_low_as_dynamic_relaxation_on_a_grid():
    model = grid(7, inset=1, stiffness=50.0)
    result = solve(model)
    assert result.converged and result.stable
    assert "positive definite" in result.stability
    relaxed = dynamic_relaxation(model)
    assert energy(model, result.positions) <= energy(model, relaxed) + 1e-7 * abs(
        energy(model, relaxed)
    )
    np.testing.assert_allclose(result.positions, relaxed, atol=1e-4)


def test_an_arch_drawn_in_unstable_equilibrium_is_left_for_the_hanging_form():
    hanging = solve(chain(10, rest_length=1.3, span=10.0, stiffness=1e3))
    model = chain(10, rest_length=1.3, span=10.0, stiffness=1e3)
    # rest lengths that make the mirrored (standing) form an exact compression equilibrium
    model = model.replace(
        springs_rest_lengths=hanging.lengths + hanging.forces / model.springs_k,
        positions=standing_positions(model, hanging.positions),
    )
    model = model.with_fixed(list(range(model.n_particles)), "y")  # keep it planar
    drawn = np.abs(particles_residuals(model, model.positions)).max() / load_scale(model)
    assert drawn < 1e-9  # the drawn arch is in equilibrium ...
    result = solve(model)
    assert result.converged
    assert result.stable  # ... but the solver does not stop at that saddle
    assert result.positions[1:-1, 2].max() < 0  # it hangs
    assert np.all(result.forces > 0)
    assert energy(model, result.positions) < energy(model, model.positions)


def test_a_saddle_is_reported_when_escape_is_not_allowed():
    hanging = solve(chain(6, rest_length=1.3, span=5.0, stiffness=1e3))
    model = chain(6, rest_length=1.3, span=5.0, stiffness=1e3)
    model = model.replace(
        springs_rest_lengths=hanging.lengths + hanging.forces / model.springs_k,
        positions=standing_positions(model, hanging.positions),
    )
    from funicular.solvers import static

    structure = static.build_structure(model.springs_ends, model.fixed)
    problem = static.Problem(model, structure)
    _, _, cache = problem.evaluate(model.positions)
    stable, words, direction = static._stability(problem, cache, static.Factorizer())
    assert not stable and words.startswith("a saddle") and direction is not None
