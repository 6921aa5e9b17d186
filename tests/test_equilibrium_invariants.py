"""Invariants every equilibrium must satisfy: balance, symmetry, translation invariance."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular import ModelBuilder, solve
from funicular.analysis import load_scale, particles_reactions, reactions_balance
from funicular.examples import chain, grid


def moment_balance(model, result):
    x = result.positions
    forces = result.reactions + model.external_forces
    return np.linalg.norm(np.cross(x, forces).sum(axis=0))


def test_grid_reactions_balance_loads_to_round_off():
    model = grid(12, inset=2, stiffness=1e4)
    result = solve(model)
    assert result.converged
    weight = model.external_forces.sum(axis=0)
    np.testing.assert_allclose(
        result.reactions.sum(axis=0), -weight, rtol=0, atol=1e-9 * abs(weight[2])
    )
    assert reactions_balance(model, result.positions) < 1e-10
    assert moment_balance(model, result) < 1e-9 * abs(weight[2]) * 12
    np.testing.assert_allclose(
        particles_reactions(model, result.positions), result.reactions, atol=1e-12
    )


def test_grid_hung_at_symmetric_supports_has_a_fourfold_symmetric_form():
    n = 11
    result = solve(grid(n, inset=2, stiffness=1e3))
    z = result.positions[:, 2].reshape(n, n)
    scale = np.abs(z).max()
    assert np.abs(z - z.T).max() < 1e-9 * scale
    assert np.abs(z - z[::-1, :]).max() < 1e-9 * scale
    assert np.abs(z - z[:, ::-1]).max() < 1e-9 * scale


def test_chain_between_level_supports_is_mirror_symmetric():
    result = solve(chain(9, rest_length=1.5, span=10, stiffness=500))
    x, z = result.positions[:, 0], result.positions[:, 2]
    np.testing.assert_allclose(x + x[::-1], 10.0, atol=1e-10)
    np.testing.assert_allclose(z, z[::-1], atol=1e-10)
    np.testing.assert_allclose(result.forces, result.forces[::-1], rtol=1e-9)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    shift=st.tuples(*(st.floats(-1e3, 1e3, allow_nan=False) for _ in range(3))),
    k=st.sampled_from([1e2, 1e4, 1e6]),
    n=st.integers(2, 12),
    rise=st.floats(-3, 3),
)
def test_moving_the_whole_model_moves_the_answer_and_changes_no_force(shift, k, n, rise):
    model = chain(n, rest_length=12.0 / n, span=10.0, rise=rise, stiffness=k)
    base = solve(model)
    moved_model = model.replace(positions=model.positions + np.array(shift))
    moved = solve(moved_model)
    assert base.converged and (moved.converged or moved.roundoff_limited)
    span = 10.0
    assert np.abs(moved.positions - np.array(shift) - base.positions).max() < 1e-9 * span
    force_scale = np.abs(base.forces).max()
    tol = 1e-8 + 1e3 * np.finfo(float).eps * k * (np.abs(shift).max() + span) / force_scale
    np.testing.assert_allclose(moved.forces, base.forces, rtol=tol)


@settings(max_examples=25, deadline=None)
@given(
    masses=st.lists(st.floats(0.0, 10.0), min_size=3, max_size=10),
    loads=st.lists(
        st.floats(-50.0, 50.0).filter(lambda p: p == 0 or abs(p) > 1e-6), min_size=3, max_size=10
    ),
)
def test_reactions_balance_loads_for_any_masses_and_point_loads(masses, loads):
    n = len(masses) + 1
    model = chain(n, rest_length=1.1, span=n * 0.9, stiffness=1e4)
    weights = model.masses.copy()
    weights[1:-1] = masses[: n - 1]
    builder = ModelBuilder.from_model(model.replace(masses=weights))
    for i, p in enumerate(loads[: n - 1]):
        builder.add_load(i + 1, [p, 0.0, -abs(p)])
    model = builder.build()
    # Σ reactions + Σ loads = Σ out-of-balance forces, exactly (the springs' forces cancel):
    # reactions balance the loads to the solver's tolerance summed over the free dofs, so
    # solve to round-off
    result = solve(model, tolerance=1e-12)
    assert result.converged or result.roundoff_limited, result.reason
    total = result.reactions.sum(axis=0) + model.external_forces.sum(axis=0)
    # a force k (l − L) carries an error of about k·ε·|x|: loads below that are round-off
    roundoff = 1e3 * np.finfo(float).eps * 1e4 * np.abs(result.positions).max()
    scale = load_scale(model)
    assert np.abs(total - result.residuals.sum(axis=0)).max() < 1e-12 * scale + roundoff
    if result.converged:
        assert reactions_balance(model, result.positions) < 1e-10


def test_supports_restrained_on_one_axis_only_react_on_that_axis():
    m = ModelBuilder()
    a = m.add_particle([0, 0, 0], fixed=True)
    b = m.add_particle([1, 0, 0])
    c = m.add_particle([2, 0, 0], fixed="xz")
    m.add_spring(a, b, stiffness=1e3, rest_length=1.2)
    m.add_spring(b, c, stiffness=1e3, rest_length=1.2)
    m.fix(b, "y")
    result = solve(m.build())
    assert result.converged
    assert result.reactions[c, 1] == 0.0 and result.reactions[b, 0] == 0.0
    assert abs(result.reactions[b, 1]) < 1e-12  # planar: no out-of-plane force
