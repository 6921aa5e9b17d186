"""The linear force-density solve equals compas_fd's ``fd_numpy`` and balances every dof."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.errors import SolverError
from funicular.linalg import available_backends
from funicular.solvers.force_density import FDSystem, force_density_form

fd_numpy = pytest.importorskip("compas_fd.solvers").fd_numpy


def grid(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (nx·ny, 3) and edges of a flat nx × ny grid of unit spacing."""
    x, y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float), indexing="ij")
    nodes = np.column_stack([x.ravel(), y.ravel(), np.zeros(nx * ny)])
    index = np.arange(nx * ny).reshape(nx, ny)
    edges = np.vstack(
        [
            np.column_stack([index[:-1, :].ravel(), index[1:, :].ravel()]),
            np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()]),
        ]
    )
    return nodes, edges


@settings(max_examples=25, deadline=None)
@given(
    nx=st.integers(2, 6),
    ny=st.integers(2, 6),
    sign=st.sampled_from([1.0, -1.0]),
    seed=st.integers(0, 2**31 - 1),
    backend=st.sampled_from(available_backends()),
)
def test_equilibrium_equals_fd_numpy(nx, ny, sign, seed, backend):
    rng = np.random.default_rng(seed)
    nodes, edges = grid(nx, ny)
    nodes[:, 2] = rng.uniform(-1, 1, len(nodes))  # supports at random heights
    n = len(nodes)
    boundary = [i for i in range(n) if i // ny in (0, nx - 1) or i % ny in (0, ny - 1)]
    supports = sorted(rng.choice(boundary, size=min(len(boundary), 4), replace=False).tolist())
    q = sign * rng.uniform(0.2, 5.0, len(edges))
    loads = rng.normal(size=(n, 3))
    fixed = np.zeros((n, 3), bool)
    fixed[supports] = True
    ours = force_density_form(
        positions=nodes, fixed=fixed, ends=edges, q=q, loads=loads, backend=backend
    )
    theirs = fd_numpy(
        vertices=nodes.tolist(),
        fixed=supports,
        edges=edges.tolist(),
        forcedensities=q.tolist(),
        loads=loads.tolist(),
    )
    span = float(np.ptp(np.asarray(theirs.vertices), axis=0).max()) + 1.0
    np.testing.assert_allclose(ours.positions, theirs.vertices, rtol=0, atol=1e-9 * span)
    np.testing.assert_allclose(ours.forces, np.ravel(theirs.forces), rtol=1e-9, atol=1e-9)
    free = ~fixed
    assert np.abs(ours.residuals).max() < 1e-9 * (np.abs(loads).sum() + 1)
    # the reactions take what the springs bring to the supports: the loads balance
    np.testing.assert_allclose(ours.reactions.sum(axis=0), -loads.sum(axis=0), atol=1e-9)
    assert np.all(ours.reactions[free] == 0)
    expected = "none" if fixed.all() else "positive" if sign > 0 else "negative"
    assert ours.factorization.definiteness == expected


def test_per_axis_supports_each_axis_its_own_matrix():
    """A roller (held on z only) against a dense solve of the same equations."""
    nodes, edges = grid(4, 4)
    n = len(nodes)
    fixed = np.zeros((n, 3), bool)
    fixed[[0, 3, 12, 15]] = True
    fixed[5, 2] = True  # a roller: free in x and y, held in z
    fixed[6, [0, 1]] = True  # held in plan, free to rise
    rng = np.random.default_rng(3)
    q = rng.uniform(0.5, 2.0, len(edges))
    loads = rng.normal(size=(n, 3))
    form = force_density_form(positions=nodes, fixed=fixed, ends=edges, q=q, loads=loads)
    laplacian = np.zeros((n, n))
    for (i, j), qs in zip(edges, q, strict=True):
        laplacian[[i, j], [i, j]] += qs
        laplacian[i, j] -= qs
        laplacian[j, i] -= qs
    for axis in range(3):
        f = ~fixed[:, axis]
        s = fixed[:, axis]
        rhs = loads[f, axis] - laplacian[np.ix_(f, s)] @ nodes[s, axis]
        expected = np.linalg.solve(laplacian[np.ix_(f, f)], rhs)
        np.testing.assert_allclose(form.positions[f, axis], expected, atol=1e-12)
        np.testing.assert_array_equal(form.positions[s, axis], nodes[s, axis])


def test_the_factorisation_solves_again_for_the_adjoint():
    nodes, edges = grid(5, 5)
    n = len(nodes)
    fixed = np.zeros((n, 3), bool)
    fixed[[0, 4, 20, 24]] = True
    q = np.full(len(edges), 2.0)
    system = FDSystem(edges, fixed)
    form = system.solve(q, nodes, np.tile([0.0, 0.0, -1.0], (n, 1)))
    rhs = np.random.default_rng(1).normal(size=(2, n, 3))
    u = form.factorization.solve(rhs)
    lu = system.laplacian_product(q, u[1])
    np.testing.assert_allclose(lu[~fixed], rhs[1][~fixed], atol=1e-12)
    assert np.all(u[:, fixed] == 0)


def test_a_part_held_by_no_support_is_refused():
    nodes, edges = grid(3, 3)
    fixed = np.zeros((9, 3), bool)
    fixed[0] = True
    q = np.ones(len(edges))
    q_mixed = q.copy()
    keep = edges[:, 0] != 0
    nodes2 = np.vstack([nodes, [[10.0, 10.0, 0.0], [11.0, 10.0, 0.0]]])
    edges2 = np.vstack([edges[keep], [[9, 10]]])
    fixed2 = np.vstack([fixed, np.zeros((2, 3), bool)])
    with pytest.raises(SolverError, match="the force-density system is singular"):
        force_density_form(
            positions=nodes2,
            fixed=fixed2,
            ends=edges2,
            q=q_mixed[keep].tolist() + [1.0],
            loads=np.zeros((11, 3)),
        )


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_solve_hands_a_force_density_model_to_the_linear_solve(sign):
    """funicular.solve on a model of force-density springs equals fd_numpy, and says how."""
    from funicular import Model, solve

    nodes, edges = grid(6, 5)
    rng = np.random.default_rng(9)
    n = len(nodes)
    supports = [0, 4, 25, 29, 12]
    fixed = np.zeros((n, 3), bool)
    fixed[supports] = True
    nodes[supports, 2] = rng.uniform(-1, 1, len(supports))
    q = sign * rng.uniform(0.5, 3.0, len(edges))
    masses = rng.uniform(0.5, 2.0, n)
    model = Model(positions=nodes, masses=masses, fixed=fixed, springs_ends=edges,
                  springs_force_density=q)  # fmt: skip
    result = solve(model)
    theirs = fd_numpy(vertices=nodes.tolist(), fixed=supports, edges=edges.tolist(),
                      forcedensities=q.tolist(),
                      loads=model.external_forces.tolist())  # fmt: skip
    span = float(np.ptp(np.asarray(theirs.vertices), axis=0).max())
    np.testing.assert_allclose(result.positions, theirs.vertices, rtol=0, atol=1e-9 * span)
    np.testing.assert_allclose(result.forces, np.ravel(theirs.forces), rtol=1e-9, atol=1e-9)
    assert result.converged and result.relative_residual < 1e-12
    assert result.reason == (
        "solved: a force-density network is linear — one factorisation of the q-weighted Laplacian"
    )
    assert result.stable
    if sign > 0:
        assert result.stability.startswith("verified: the q-weighted Laplacian is positive")
    else:
        assert result.stability.startswith("verified as a compression form standing up")
    np.testing.assert_allclose(result.reactions.sum(axis=0), -model.external_forces.sum(axis=0),
                               atol=1e-9 * np.abs(model.external_forces).sum())  # fmt: skip
