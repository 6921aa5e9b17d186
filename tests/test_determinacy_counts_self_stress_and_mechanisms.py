"""s and m from the rank of the equilibrium matrix, on textbook frameworks and the paper's nets."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import Model, ModelError, solve
from funicular.analysis import load_scale, particles_residuals, springs_forces
from funicular.examples import build, grid, three_bar
from funicular.statics.determinacy import (
    add_self_stress,
    determinacy,
    determinacy_summary,
    equilibrium_matrix,
)

PIN, ROLLER, PLANE = [True, True, True], [False, True, True], [False, True, False]


def planar(positions, ends, fixed):
    """A pin-jointed framework in the x-z plane (y restrained everywhere)."""
    xz = [[x, 0.0, z] for x, z in positions]
    return Model(positions=xz, springs_ends=ends, springs_stiffness=[1.0] * len(ends), fixed=fixed)


def check_bases(model, positions, d):
    """Self-stress states need no load, mechanisms stretch no bar, both orthonormal."""
    A = equilibrium_matrix(model, positions, axes=d.axes).toarray()
    if d.self_stress.shape[1]:
        assert np.abs(A @ d.self_stress).max() < 1e-12
        np.testing.assert_allclose(
            d.self_stress.T @ d.self_stress, np.eye(d.self_stress_states), atol=1e-12
        )
    assert d.counting == d.self_stress_states - d.mechanisms
    if len(d.mechanism_modes):
        free = ~model.fixed[:, list(d.axes)]
        modes = d.mechanism_modes[:, :, list(d.axes)]
        flat = np.stack([m[free] for m in modes], axis=1)
        assert np.abs(A.T @ flat).max() < 1e-12


def test_triangle_on_a_pin_and_a_roller_is_determinate_and_rigid():
    m = planar([(0, 0), (2, 0), (1, 1.5)], [[0, 1], [1, 2], [2, 0]], [PIN, ROLLER, PLANE])
    d = determinacy(m)
    assert (d.dimension, d.self_stress_states, d.mechanisms, d.determinate) == (2, 0, 0, True)
    assert (d.bars, d.joints, d.constraints) == (3, 3, 3)
    check_bases(m, m.positions, d)


def test_square_with_both_diagonals_has_one_state_of_self_stress():
    m = planar(
        [(0, 0), (1, 0), (1, 1), (0, 1)],
        [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]],
        [PIN, ROLLER, PLANE, PLANE],
    )
    d = determinacy(m)
    assert (d.self_stress_states, d.mechanisms, d.determinate) == (1, 0, False)
    state = d.self_stress[:, 0] * np.sign(d.self_stress[4, 0])
    # sides in compression, diagonals in tension, in the ratio 1 : sqrt(2)
    np.testing.assert_allclose(state[:4] / state[4], -1 / np.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(state[5], state[4], atol=1e-12)
    check_bases(m, m.positions, d)


def test_four_bar_linkage_is_a_mechanism():
    m = planar(
        [(0, 0), (3, 0), (2.5, 2), (0.5, 1.5)],
        [[0, 3], [3, 2], [2, 1]],
        [PIN, PIN, PLANE, PLANE],
    )
    d = determinacy(m)
    assert (d.self_stress_states, d.mechanisms) == (0, 1)
    mode = d.mechanism_modes[0]
    assert np.abs(mode[[0, 1]]).max() == 0  # the ground link does not move
    check_bases(m, m.positions, d)


def test_papers_chain_network_is_statically_determinate():
    model = build("chains")
    r = solve(model)
    d = determinacy(model, r.positions)
    assert d.dimension == 2 and d.determinate and d.self_stress_states == 0
    assert d.mechanisms == -d.counting > 0  # chains find their form by moving
    check_bases(model, r.positions, d)


def test_prestressable_cable_net_has_states_that_are_all_tension():
    # a flat cross of four cables at a free centre, in space
    anchors = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    m = Model(
        positions=[[0, 0, 0]] + anchors,
        fixed=[[False] * 3] + [[True] * 3] * 4,
        springs_ends=[[0, 1], [0, 2], [0, 3], [0, 4]],
        springs_stiffness=[1.0] * 4,
    )
    d = determinacy(m)
    assert (d.dimension, d.self_stress_states, d.mechanisms) == (3, 2, 1)
    np.testing.assert_allclose(np.abs(d.mechanism_modes[0, 0]), [0, 0, 1], atol=1e-12)
    # a combination of the states pulls in every cable: the net can be prestressed
    t = d.self_stress @ np.linalg.lstsq(d.self_stress, np.ones(4), rcond=None)[0]
    np.testing.assert_allclose(t, 1.0, atol=1e-12)
    check_bases(m, m.positions, d)


def test_sparse_route_agrees_with_the_svd():
    model = grid(12, inset=2)
    r = solve(model)
    for x in (model.positions, r.positions):
        dense = determinacy(model, x, dense_limit=10_000)
        sparse = determinacy(model, x, dense_limit=0)
        assert dense.method == "svd" and sparse.method == "sparse"
        assert (sparse.self_stress_states, sparse.mechanisms, sparse.exact) == (
            dense.self_stress_states,
            dense.mechanisms,
            True,
        )
        A = equilibrium_matrix(model, x).toarray()
        if sparse.self_stress_states:
            assert np.abs(A @ sparse.self_stress).max() < 1e-6
    # a flat grid between supports: the straight lines between supports can be self-stressed
    assert determinacy(model).self_stress_states == 4


def test_counting_rule_only_beyond_the_sparse_limit():
    model = grid(8, inset=1)
    d = determinacy(model, dense_limit=0, sparse_limit=0)
    assert d.method == "counting" and not d.exact
    assert d.mechanisms == -d.counting and d.self_stress_states == 0
    line, warning = determinacy_summary(model)
    assert "s = 4" in line and warning.startswith("warning: ")


def test_adding_self_stress_keeps_the_form_in_equilibrium():
    model = three_bar()
    r = solve(model, tolerance=1e-12)
    d = determinacy(model, r.positions)
    assert d.self_stress_states == 1
    prestressed, forces = add_self_stress(model, r.positions, [25.0], states=d.self_stress)
    residual = np.abs(particles_residuals(prestressed, r.positions)).max()
    assert residual <= 1e-12 * load_scale(model)
    np.testing.assert_allclose(forces, r.forces + 25.0 * d.self_stress[:, 0], atol=1e-12)
    np.testing.assert_allclose(springs_forces(prestressed, r.positions), forces, rtol=1e-9)
    # the prestressed model stays where it is when solved again
    again = solve(prestressed, warm_start=r.positions)
    assert again.converged and again.iterations == 0


def test_self_stress_needs_one_amplitude_per_state_and_positive_rest_lengths():
    model = three_bar()
    r = solve(model)
    with pytest.raises(ModelError, match="1 state"):
        add_self_stress(model, r.positions, [1.0, 2.0])
    with pytest.raises(ModelError, match="rest length"):
        add_self_stress(model, r.positions, [1e9])


def test_bases_are_drawn(tmp_path):
    from funicular.plots.statics import plot_states

    m = planar(
        [(0, 0), (1, 0), (1, 1), (0, 1)],
        [[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]],
        [PIN, ROLLER, PLANE, PLANE],
    )
    fig = plot_states(m, None, determinacy(m), tmp_path / "states.png")
    assert [ax.get_title() for ax in fig.axes] == ["self-stress 1"]
    assert (tmp_path / "states.png").read_bytes().startswith(b"\x89PNG")
    linkage = planar(
        [(0, 0), (3, 0), (2.5, 2), (0.5, 1.5)], [[0, 3], [3, 2], [2, 1]], [PIN, PIN, PLANE, PLANE]
    )
    fig = plot_states(linkage, None, determinacy(linkage))
    assert [ax.get_title() for ax in fig.axes] == ["mechanism 1"]
    rigid = planar([(0, 0), (2, 0), (1, 1.5)], [[0, 2], [1, 2]], [PIN, PIN, PLANE])
    with pytest.raises(ModelError, match="nothing to draw"):
        plot_states(rigid, None, determinacy(rigid))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(3, 9),
    density=st.floats(0.2, 0.9),
    spatial=st.booleans(),
)
def test_rank_obeys_maxwells_rule_on_random_frameworks(seed, n, density, spatial):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    if not spatial:
        x[:, 1] = 0.0
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n) if rng.random() < density]
    if not pairs:
        return
    fixed = rng.random((n, 3)) < 0.25
    m = Model(positions=x, springs_ends=pairs, springs_stiffness=[1.0] * len(pairs), fixed=fixed)
    d = determinacy(m)
    dim = 3 if spatial else 2
    assert d.dimension == dim
    assert d.self_stress_states - d.mechanisms == d.counting
    assert d.counting == len(pairs) - dim * n + int(fixed[:, list(d.axes)].sum())
    assert d.rank <= min(len(pairs), d.free_dofs)
    check_bases(m, x, d)
    assert d.determinate == (d.self_stress_states == 0)
