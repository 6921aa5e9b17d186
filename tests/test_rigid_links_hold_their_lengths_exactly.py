"""Rigid links: lengths held to round-off, forces as multipliers, against exact oracles.

A chain of rigid links under its weight is the inextensible discrete catenary: the
reference's discrete chain (``analytic-solutions.md`` §1) with k → ∞, whose thrust H and
first vertical force V₁ solve Σ a H / T_j = dx, −Σ a V_j / T_j = dz. The constrained
Newton (:mod:`funicular.solvers.constrained`) must reproduce its nodes and its link
forces T_j = √(H² + V_j²), hold every length to 1e-12 and balance the loads with the
reactions. A pendulum pulled sideways, links mixed with springs, the stability verdict
on the reduced Hessian (an arch of links standing up is a saddle) and the refusals of bad
input complete it.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import fsolve

from funicular import solve
from funicular.elements import element_sets, spring_table, with_elements
from funicular.elements.rigid import RigidLinks, link_forces, link_jacobian, net_links
from funicular.errors import ModelError
from funicular.model import Model

G = 9.81


def chain_model(n: int, a: float, dx: float, dz: float, mass: float) -> Model:
    """n links of length a from (0, 0, 0) to (dx, 0, dz), drawn straight between them."""
    x = np.zeros((n + 1, 3))
    x[:, 0] = np.linspace(0, dx, n + 1)
    x[:, 2] = np.linspace(0, dz, n + 1)
    fixed = np.zeros((n + 1, 3), bool)
    fixed[[0, -1]] = True
    masses = np.full(n + 1, mass)
    model = Model(positions=x, masses=masses, fixed=fixed, springs_ends=np.zeros((0, 2), int))
    ends = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return with_elements(model, RigidLinks(ends, np.full(n, a)))


def discrete_catenary(n: int, a: float, dx: float, dz: float, weight: float):
    """Nodes (n + 1, 2) in (x, z) and link tensions (n,) of the inextensible chain."""

    def gaps(unknowns):
        h, v1 = unknowns
        v = v1 - weight * np.arange(n)
        t = np.hypot(h, v)
        return [np.sum(a * h / t) - dx, -np.sum(a * v / t) - dz]

    h, v1 = fsolve(gaps, [weight * n, weight * (n - 1) / 2], xtol=1e-13)
    v = v1 - weight * np.arange(n)
    t = np.hypot(h, v)
    nodes = np.zeros((n + 1, 2))
    nodes[1:, 0] = np.cumsum(a * h / t)
    nodes[1:, 1] = np.cumsum(-a * v / t)
    return nodes, t


@pytest.mark.parametrize(("n", "dx", "dz"), [(10, 7.0, 0.0), (9, 6.0, 2.0), (16, 3.0, -4.0)])
def test_a_chain_of_rigid_links_is_the_inextensible_discrete_catenary(n, dx, dz):
    model = chain_model(n, 1.0, dx, dz, mass=0.7)
    result = solve(model)
    assert result.converged and result.stable
    assert result.stability.startswith("verified")
    nodes, tensions = discrete_catenary(n, 1.0, dx, dz, 0.7 * G)
    np.testing.assert_allclose(result.positions[:, [0, 2]], nodes, atol=1e-9 * dx)
    np.testing.assert_allclose(result.positions[:, 1], 0.0, atol=1e-12)
    links = element_sets(model)[-1]
    np.testing.assert_allclose(links.violations(result.positions), 0.0, atol=1e-12)
    assert result.report.link_error <= 1e-12
    np.testing.assert_allclose(result.report.link_forces, tensions, rtol=1e-9)
    # the reactions balance the weight, the supports' own included
    total = result.state.reactions.sum(axis=0) + model.external_forces.sum(axis=0)
    np.testing.assert_allclose(total, 0.0, atol=1e-9 * np.abs(model.external_forces).sum())
    # and the forces read off the balance are the multipliers
    np.testing.assert_allclose(link_forces(model, result.positions), tensions, rtol=1e-9)


def test_a_pendulum_pulled_sideways_leans_to_the_load_and_keeps_its_length():
    x = np.array([[0.0, 0, 0], [0, 0, -2.0]])
    fixed = np.array([[True] * 3, [False] * 3])
    loads = np.array([[0, 0, 0], [3.0, 0, 0]])
    model = Model(
        positions=x,
        masses=[0.0, 0.5],
        fixed=fixed,
        loads=loads,
        springs_ends=np.zeros((0, 2), int),
    )
    model = with_elements(model, RigidLinks([[0, 1]], [2.0]))
    result = solve(model)
    assert result.converged and result.stable
    weight = 0.5 * G
    angle = np.arctan2(3.0, weight)
    np.testing.assert_allclose(
        result.positions[1], [2 * np.sin(angle), 0, -2 * np.cos(angle)], atol=1e-12
    )
    assert result.report.link_forces[0] == pytest.approx(np.hypot(3.0, weight), rel=1e-12)
    np.testing.assert_allclose(result.state.reactions[0], [-3.0, 0, weight], atol=1e-12)


def test_links_and_springs_share_the_load_as_statics_says():
    # a mass held by a horizontal rigid link and a vertical spring: the spring carries
    # the weight, the link nothing; pulled sideways, the link carries the pull
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 1.0]])
    fixed = np.array([[True] * 3, [False] * 3, [True] * 3])
    model = Model(
        positions=x,
        masses=[0, 2.0, 0],
        fixed=fixed,
        loads=[[0, 0, 0], [-5.0, 0, 0], [0, 0, 0]],
        springs_ends=[[1, 2]],
        springs_stiffness=[1e3],
        springs_rest_lengths=[0.9],
    )
    model = with_elements(model, net_links([[0, 1]], x))
    result = solve(model)
    assert result.converged and result.stable
    p = result.positions[1]
    assert np.linalg.norm(p - x[0]) == pytest.approx(1.0, abs=1e-12)
    # balance of the mass: link force −N u, spring force toward particle 2, loads
    u = (p - x[0]) / np.linalg.norm(p - x[0])
    d = x[2] - p
    spring = 1e3 * (np.linalg.norm(d) - 0.9) * d / np.linalg.norm(d)
    n_link = result.report.link_forces[0]
    net = -n_link * u + spring + np.array([-5.0, 0, -2.0 * G])
    np.testing.assert_allclose(net, 0.0, atol=1e-9)
    assert n_link == pytest.approx((spring[0] - 5.0) / u[0], rel=1e-9)
    assert abs(n_link) > 1.0  # the link carries the pull


def test_an_arch_of_links_standing_up_is_reported_a_saddle():
    n = 8
    hanging = solve(chain_model(n, 1.0, 6.0, 0.0, mass=1.0))
    arch = hanging.positions.copy()
    arch[:, 2] *= -1  # the inverted chain: an equilibrium, in compression
    result = solve(chain_model(n, 1.0, 6.0, 0.0, mass=1.0), warm_start=arch)
    assert result.converged
    np.testing.assert_allclose(result.positions, arch, atol=1e-9)
    assert not result.stable
    assert result.stability.startswith("a saddle: the reduced Hessian has a negative eigenvalue")
    assert np.all(np.asarray(result.report.link_forces) < 0)  # compression


@settings(max_examples=40, deadline=None)
@given(
    ends=st.lists(st.floats(-2, 2), min_size=6, max_size=6),
    force=st.floats(-10, 10),
)
def test_jacobian_and_curvature_blocks_are_the_constraint_derivatives(ends, force):
    x = np.reshape(ends, (2, 3))
    if np.linalg.norm(x[1] - x[0]) < 0.1:
        x[1] += 0.5
    links = RigidLinks([[0, 1]], [1.3])
    eps = 1e-6
    jac = link_jacobian(links, x, 2).toarray()[0]
    block = links.curvature_blocks(x, np.array([force]))[0]
    for a in range(6):
        xp, xm = x.copy(), x.copy()
        xp.ravel()[a] += eps
        xm.ravel()[a] -= eps
        fd = (links.violations(xp) - links.violations(xm))[0] / (2 * eps)
        assert jac[a] == pytest.approx(fd, abs=1e-8)
        column = (
            force
            * (link_jacobian(links, xp, 2).toarray()[0] - link_jacobian(links, xm, 2).toarray()[0])
            / (2 * eps)
        )
        np.testing.assert_allclose(block[:, a], column, atol=1e-6 * (1 + abs(force)))


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: RigidLinks([[2, 2]], [1.0]), "rigid link 0: its ends must differ"),
        (lambda: RigidLinks([[0, 1], [1, 2]], [1.0, 0.0]), "rigid link 1: length must be"),
        (lambda: RigidLinks([[0, 1]], [float("nan")]), "rigid link 0: length must be"),
    ],
)
def test_bad_links_are_refused_naming_the_link(call, message):
    with pytest.raises(ModelError, match="^" + message):
        call()


def test_a_link_between_two_supports_is_held_by_them_or_refused_by_name():
    model = chain_model(3, 1.0, 2.0, 0.0, mass=1.0)
    held = solve(with_elements(model, RigidLinks([[0, 3]], [2.0])))  # the supports' distance
    alone = solve(model)
    assert held.converged and held.stable
    np.testing.assert_allclose(held.positions, alone.positions, atol=1e-12)
    assert held.report.link_forces[3] == 0.0
    np.testing.assert_allclose(held.report.link_forces[:3], alone.report.link_forces, rtol=1e-12)
    wrong = with_elements(model, RigidLinks([[0, 1], [0, 3]], [1.0, 2.5]))
    with pytest.raises(ModelError) as caught:
        solve(wrong)
    assert str(caught.value) == (
        "rigid link 4: both its ends are supported in every direction, 2 apart, which is not "
        "its length 2.5"
    )


def test_short_links_far_from_the_origin_are_held_to_the_round_off_of_their_coordinates():
    far = chain_model(8, 0.01, 0.07, 0.0, mass=1e-3)
    far = with_elements(
        Model(
            positions=far.positions + [1e4, -3e3, 500.0],
            masses=far.masses,
            fixed=far.fixed,
            springs_ends=np.zeros((0, 2), int),
        ),
        element_sets(far)[-1],
    )
    result = solve(far)
    assert result.converged and result.stable
    nodes, tensions = discrete_catenary(8, 0.01, 0.07, 0.0, 1e-3 * G)
    np.testing.assert_allclose(result.positions[:, [0, 2]] - [1e4, 500.0], nodes, atol=1e-10)
    assert result.report.link_error <= 16 * np.finfo(float).eps * 1e4 / 0.01


def test_solvers_that_hold_no_constraints_refuse_links_by_name():
    model = chain_model(3, 1.0, 2.0, 0.0, mass=1.0)
    with pytest.raises(ModelError, match="'rigid_link' elements"):
        spring_table(model, "the time integrators")


def test_the_constrained_solve_keeps_the_iteration_bound_and_its_settings():
    model = chain_model(10, 1.0, 7.0, 0.0, mass=0.7)
    # the bound holds all stages together (the stiff-spring start included), and a
    # spring-less start that runs out of iterations says so rather than fails
    short = solve(model, max_iterations=3)
    assert not short.converged and short.iterations == 3
    assert short.reason == "not converged within 3 iterations"
    assert short.report.stopped_by == "max_iterations"
    seen = []
    answer = solve(model, check_stability=False, progress=lambda i, r: seen.append((i, r)))
    assert answer.converged and not answer.stable and answer.stability == "not checked"
    assert seen and seen[-1][1] <= 1e-9
    again = solve(model, warm_start=answer)
    assert again.converged and again.iterations == 0
    np.testing.assert_array_equal(again.positions, answer.positions)
