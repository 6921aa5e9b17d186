"""A kind defined outside the package is seen by the time integrators and by design.

The kind is a test-only *angle spring* (``angle_springs.py``): three particles, energy
½ k (cos θ − c₀)², neither convex nor linear, added with
:func:`funicular.elements.with_elements`. The implicit Euler step is checked against
the linearised backward-Euler step written out with a stiffness taken by central
differences, the explicit steps against their update formulas, the explicit schemes'
rate bound against the eigenvalues of the same stiffness, a settled run against the
static equilibrium, and the design's adjoint gradient against central differences of
its loss.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from angle_springs import AngleSprings, angle_energy
from funicular import ModelBuilder, solve
from funicular.elements import with_elements
from funicular.solvers.dynamics import (
    ImplicitEulerIntegrator,
    RK4Integrator,
    SemiImplicitEulerIntegrator,
    StopRules,
    simulate,
)
from funicular.state import State

H = 1e-6


def bent_chain(k_angle: float, n: int = 5, spring_k: float = 50.0, mass: float = 1.0):
    """A chain hanging from particle 0 (fixed), its springs drawn in tension (rest 0.8 of
    their length), particle n−1 also fixed, and an angle spring at rest at each inner
    particle; returns the model and the springs' own data for the oracles."""
    b = ModelBuilder()
    points = [[float(i), 0.0, 0.3 * np.sin(i)] for i in range(n)]
    for i, p in enumerate(points):
        b.add_particle(p, mass=mass, fixed=i in (0, n - 1))
    for i in range(n - 1):
        length = float(np.linalg.norm(np.subtract(points[i + 1], points[i])))
        b.add_spring(i, i + 1, stiffness=spring_k, rest_length=0.8 * length)
    model = b.build()
    tuples = [[i - 1, i, i + 1] for i in range(1, n - 1)]
    angles = AngleSprings.at_rest(tuples, [k_angle] * len(tuples), model.positions)
    return with_elements(model, angles), angles


def oracle_forces(model, angles: AngleSprings, x: np.ndarray) -> np.ndarray:
    """Net force (n, 3): the springs' pulls written out, the angle springs, the loads."""
    out = model.external_forces.copy()
    for (i, j), k, rest in zip(
        model.springs_ends, model.springs_stiffness, model.springs_rest_lengths, strict=True
    ):
        d = x[j] - x[i]
        length = np.linalg.norm(d)
        pull = k * (length - rest) * d / length
        out[i] += pull
        out[j] -= pull
    return out + angles.forces(x)


def oracle_stiffness(model, angles, x: np.ndarray) -> np.ndarray:
    """K = −∂f/∂x on the free coordinates, by central differences of the net force."""
    free = np.flatnonzero(~model.fixed.ravel())
    K = np.zeros((len(free), len(free)))
    for col, dof in enumerate(free):
        up, down = x.copy(), x.copy()
        up.ravel()[dof] += H
        down.ravel()[dof] -= H
        f_up = oracle_forces(model, angles, up).ravel()[free]
        f_down = oracle_forces(model, angles, down).ravel()[free]
        K[:, col] = -(f_up - f_down) / (2 * H)
    return 0.5 * (K + K.T)


def at_rest(model) -> State:
    x = np.array(model.positions)
    return State(x, np.zeros_like(x), 0.0)


@given(k_angle=st.floats(20.0, 200.0), dt=st.floats(1e-2, 5e-2))
@settings(max_examples=10, deadline=None)
def test_the_implicit_euler_step_is_the_linearised_backward_euler_step_with_the_angles(k_angle, dt):
    # from rest, with the angle springs at rest (their exact Hessian is then k ∇c ∇cᵀ,
    # semi-definite, so the step's "pd" treatment is exact): y = x + h² (M + h² K)⁻¹ f(x)
    model, angles = bent_chain(k_angle)
    x = np.array(model.positions)
    free = np.flatnonzero(~model.fixed.ravel())
    K = oracle_stiffness(model, angles, x)
    mass = np.repeat(model.masses, 3)[free]
    f = oracle_forces(model, angles, x).ravel()[free]
    expected = x.copy()
    expected.ravel()[free] += dt * dt * np.linalg.solve(np.diag(mass) + dt * dt * K, f)
    state, _ = ImplicitEulerIntegrator(model).step(at_rest(model), dt)
    scale = np.abs(expected - x).max()
    np.testing.assert_allclose(state.positions, expected, rtol=0, atol=1e-6 * scale)
    # without the angle springs the step is another one, far outside that tolerance
    plain, _ = ImplicitEulerIntegrator(bent_chain(0.0)[0]).step(at_rest(model), dt)
    assert np.abs(plain.positions - expected).max() > 1e-5 * scale


@given(k_angle=st.floats(1.0, 200.0), seed=st.integers(0, 2**32 - 1))
@settings(max_examples=10, deadline=None)
def test_the_explicit_steps_are_their_update_formulas_with_the_angles(k_angle, seed):
    model, angles = bent_chain(k_angle)
    rng = np.random.default_rng(seed)
    x = np.array(model.positions) + np.where(model.fixed, 0.0, 0.05 * rng.normal(size=(5, 3)))
    v = np.where(model.fixed, 0.0, 0.1 * rng.normal(size=(5, 3)))
    masses = model.masses[:, None]

    def a(x_, v_):
        return np.where(model.fixed, 0.0, oracle_forces(model, angles, x_) / masses)

    h = 1e-4  # well inside the stable step: one sub-step
    state, info = SemiImplicitEulerIntegrator(model).step(State(x, v, 0.0), h)
    assert info.substeps == 1
    v1 = v + h * a(x, v)
    np.testing.assert_allclose(state.velocities, v1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(state.positions, x + h * v1, rtol=1e-12, atol=1e-14)
    state, info = RK4Integrator(model).step(State(x, v, 0.0), h)
    a1 = a(x, v)
    x2, v2 = x + 0.5 * h * v, v + 0.5 * h * a1
    a2 = a(x2, v2)
    x3, v3 = x + 0.5 * h * v2, v + 0.5 * h * a2
    a3 = a(x3, v3)
    x4, v4 = x + h * v3, v + h * a3
    a4 = a(x4, v4)
    np.testing.assert_allclose(
        state.velocities, v + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4), rtol=1e-9, atol=1e-12
    )
    np.testing.assert_allclose(
        state.positions, x + (h / 6) * (v + 2 * v2 + 2 * v3 + v4), rtol=1e-12, atol=1e-14
    )


@given(k_angle=st.floats(100.0, 1e5), seed=st.integers(0, 2**32 - 1))
@settings(max_examples=10, deadline=None)
def test_the_explicit_rate_bound_covers_the_angle_springs_stiffness(k_angle, seed):
    # ρ bounds ω = √(largest eigenvalue of M⁻¹K): the angle springs' stiffness included
    model, angles = bent_chain(k_angle)
    rng = np.random.default_rng(seed)
    x = np.array(model.positions) + np.where(model.fixed, 0.0, 0.05 * rng.normal(size=(5, 3)))
    free = np.flatnonzero(~model.fixed.ravel())
    inverse_root = 1 / np.sqrt(np.repeat(model.masses, 3)[free])
    K = oracle_stiffness(model, angles, x)
    omega = np.sqrt(np.abs(np.linalg.eigvalsh(inverse_root[:, None] * K * inverse_root)).max())
    assert SemiImplicitEulerIntegrator(model).rate_bound(x) >= omega * (1 - 1e-6)


def test_a_settled_run_is_the_static_equilibrium_with_the_angles():
    model, angles = bent_chain(30.0)
    run = simulate(
        model,
        integrator="implicit",
        dt=0.05,
        drag=2.0,
        stop=StopRules(relative_residual=1e-10, max_steps=5000),
    )
    assert run.converged
    static = solve(model)
    assert static.converged
    np.testing.assert_allclose(run.positions, static.positions, rtol=0, atol=1e-7)
    free = ~model.fixed
    np.testing.assert_allclose(
        oracle_forces(model, angles, run.positions)[free], 0.0, rtol=0, atol=1e-7
    )
    assert angle_energy(angles.particles, angles.k, angles.c0, run.positions) > 0


@given(k_angle=st.floats(5.0, 100.0))
@settings(max_examples=5, deadline=None)
def test_the_adjoint_gradient_sees_the_angle_springs(k_angle):
    from funicular.design.problem import DesignProblem, compile_design

    model, _ = bent_chain(k_angle)
    doc = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all"}],
        "goals": [
            {"kind": "position", "particles": [1, 2, 3], "target": [[1, 0, -0.5]] * 3},
            {"kind": "reaction", "particles": [0], "axes": "xz", "target": [[1.0, 2.0]]},
        ],
    }
    problem = DesignProblem(model, compile_design(model, doc))
    p = problem.initial() * np.array([1.02, 0.97, 1.01, 0.99])
    loss, gradient = problem.loss_and_gradient(p)
    step = 1e-5
    numeric = np.zeros_like(p)
    for i in range(len(p)):
        up, down = p.copy(), p.copy()
        up[i] += step
        down[i] -= step
        numeric[i] = (problem.loss(up) - problem.loss(down)) / (2 * step)
    np.testing.assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-7 * np.abs(numeric).max())
    # the angle springs change the loss and its gradient: the check is about them
    plain = DesignProblem(bent_chain(0.0)[0], compile_design(model, doc))
    assert np.abs(plain.loss_and_gradient(p)[1] - gradient).max() > 1e-3 * np.abs(gradient).max()


def test_axial_members_with_arrays_of_their_own_solve_move_and_design_as_table_springs():
    # a spring added as a set of its own (index None) is the same spring as one in the
    # table: the static solve, an implicit step and the design's forward solve agree
    from funicular.assembly import Springs
    from funicular.design.forward import Forward
    from funicular.design.parameters import values_of
    from funicular.elements import AxialSprings

    def two_springs(own: bool):
        b = ModelBuilder()
        b.add_particle([0.0, 0.0, 0.0], mass=0.0, fixed=True)
        b.add_particle([1.0, 0.0, -0.1], mass=1.0)
        b.add_particle([2.0, 0.0, 0.0], mass=0.0, fixed=True)
        b.add_spring(0, 1, stiffness=100.0, rest_length=0.9)
        if not own:
            b.add_spring(1, 2, stiffness=60.0, rest_length=0.8)
            return b.build()
        arrays = Springs(np.array([[1, 2]]), np.array([60.0]), np.array([0.8]),
                         np.zeros(1, np.int8), np.zeros(1))  # fmt: skip
        return with_elements(b.build(), AxialSprings(arrays, None))

    own, table = two_springs(True), two_springs(False)
    np.testing.assert_allclose(solve(own).positions, solve(table).positions, rtol=0, atol=1e-9)
    step_own, _ = ImplicitEulerIntegrator(own).step(at_rest(own), 0.02)
    step_table, _ = ImplicitEulerIntegrator(table).step(at_rest(table), 0.02)
    np.testing.assert_allclose(step_own.positions, step_table.positions, rtol=0, atol=1e-11)
    values = values_of(own)
    forward = Forward(own).solve(values)
    np.testing.assert_allclose(forward.positions, solve(table).positions, rtol=0, atol=1e-9)
