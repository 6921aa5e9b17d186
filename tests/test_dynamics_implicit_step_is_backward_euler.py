"""The implicit step is the linearised backward-Euler (Baraff–Witkin) step, its matrix is
assembled exactly as the core's scatter assembles the static solver's, and its products
without a matrix, and its conjugate gradients with a recycled direction, solve that system."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import State
from funicular.assembly import (
    SpringsAt,
    particles_spring_forces,
    springs_axial_forces,
    springs_damping_forces,
    springs_of,
    springs_stiffness_blocks,
    springs_vectors,
)
from funicular.examples import grid
from funicular.solvers.dynamics import ImplicitEulerIntegrator
from funicular.solvers.dynamics.step_system import StepMatrix, pcg
from funicular.structure import BlockScatter, build_structure


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 8))
def test_block_assembly_equals_the_core_scatter(seed, fixed_axis_particle):
    model = grid(4, inset=1).with_released(fixed_axis_particle)
    model = model.with_fixed(fixed_axis_particle, "xz")  # partial supports too
    model = model.with_particle([9.0, 9.0, 9.0])  # one with no spring
    structure = build_structure(model.springs_ends, model.fixed)
    rng = np.random.default_rng(seed)
    b = rng.normal(size=(model.n_springs, 3, 3))
    b = b + b.transpose(0, 2, 1)
    diagonal = rng.normal(size=structure.n_free)
    expanded = np.block([[b, -b], [-b, b]])
    reference = structure.scatter(expanded, diagonal)
    ours = BlockScatter(structure).data(b, diagonal)
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-12)


def test_one_step_equals_the_dense_baraff_witkin_step():
    model = grid(4, inset=1).replace(springs_damping=3.0)
    rng = np.random.default_rng(7)
    x = model.positions + 0.05 * rng.normal(size=model.positions.shape)
    x[model.fixed] = model.positions[model.fixed]
    v = np.where(model.fixed, 0.0, 0.3 * rng.normal(size=x.shape))
    h, drag = 0.01, 0.5
    integrator = ImplicitEulerIntegrator(model, drag=drag)
    new, _ = integrator.step(State.of(x, v), h)

    # dense reference: (M + h C + h² K) Δv = h (f − h K v) on the free dofs
    springs = springs_of(model)
    d, lengths = springs_vectors(x, springs.ends)
    axial, active = springs_axial_forces(lengths, springs)
    n = model.n_particles
    pull = axial + springs_damping_forces(d, lengths, v, springs)
    f = particles_spring_forces(n, springs.ends, d, lengths, pull) + model.external_forces
    f -= drag * v
    blocks = springs_stiffness_blocks(d, lengths, axial, active, springs, treatment="pd")
    u = d / lengths[:, None]
    c3 = springs.damping[:, None, None] * u[:, :, None] * u[:, None, :]
    dense_k = np.zeros((3 * n, 3 * n))
    dense_c = np.zeros((3 * n, 3 * n))
    for s, (i, j) in enumerate(springs.ends):
        idx = np.r_[3 * i : 3 * i + 3, 3 * j : 3 * j + 3]
        dense_k[np.ix_(idx, idx)] += blocks[s]
        dense_c[np.ix_(idx, idx)] += np.block([[c3[s], -c3[s]], [-c3[s], c3[s]]])
    dense_c += drag * np.eye(3 * n)
    free = np.flatnonzero(~model.fixed.ravel())
    m = np.repeat(model.masses, 3)
    a = np.diag(m) + h * dense_c + h * h * dense_k
    rhs = h * (f.ravel() - h * dense_k @ v.ravel())
    dv = np.linalg.solve(a[np.ix_(free, free)], rhs[free])
    v_ref = v.ravel().copy()
    v_ref[free] += dv
    x_ref = x.ravel() + h * v_ref
    np.testing.assert_allclose(new.positions.ravel(), x_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(new.velocities.ravel(), v_ref, rtol=0, atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_matrix_free_products_equal_the_assembled_matrix(seed, damped):
    model = grid(5, inset=1).with_released(7).with_fixed(7, "y")  # a partial support too
    rng = np.random.default_rng(seed)
    x = model.positions + 0.2 * rng.normal(size=model.positions.shape)
    integrator = ImplicitEulerIntegrator(model, drag=0.7)
    springs = springs_of(model)
    at = SpringsAt.of(integrator.system.incidence, springs, x)
    d, lengths = springs_vectors(x, springs.ends)
    axial, _ = springs_axial_forces(lengths, springs)
    reference = particles_spring_forces(model.n_particles, springs.ends, d, lengths, axial)
    np.testing.assert_allclose(at.forces, reference, rtol=0, atol=1e-13 * np.abs(reference).max())

    structure = integrator.structure
    h = 0.05
    diagonal = rng.uniform(1.0, 2.0, size=structure.n_free)
    u0 = at.vectors / at.lengths if damped else None
    damping = h * rng.uniform(0.0, 3.0, size=model.n_springs) if damped else None
    system = StepMatrix(at, springs.k, h, diagonal, u0, damping, integrator.system.incidence)
    matrix = integrator.solver.matrix(system).toarray()
    p = rng.normal(size=structure.n_free)
    product = matrix @ p
    np.testing.assert_allclose(system @ p, product, rtol=0, atol=1e-13 * np.abs(product).max())


def test_a_value_edit_is_not_answered_from_the_last_evaluation():
    model = grid(4, inset=1)
    integrator = ImplicitEulerIntegrator(model, drag=0.5)
    state, _ = integrator.step(State.of(model.positions), 0.05)
    stiffer = model.replace(springs_stiffness=3.0 * model.springs_stiffness)
    integrator.update(stiffer)
    ours = integrator.measure(state.positions, state.velocities)
    fresh = ImplicitEulerIntegrator(stiffer, drag=0.5).measure(state.positions, state.velocities)
    assert ours == fresh


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_pcg_corrects_along_the_recycled_direction_before_iterating(seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(30, 30))
    a = q @ q.T + 30 * np.eye(30)
    stale = a + 0.5 * np.diag(rng.uniform(0, 30, size=30))  # the preconditioner's matrix
    b = rng.normal(size=30)

    def precondition(r):
        return np.linalg.solve(stale, r)

    exact = np.linalg.solve(a, b)
    plain, plain_iterations, _ = pcg(a, b, precondition, 1e-6, 30)
    error = exact - precondition(b)
    recycled, iterations, correction = pcg(a, b, precondition, 1e-6, 30, error)
    assert iterations == 0 < plain_iterations  # the one Galerkin step along it is exact
    np.testing.assert_allclose(recycled, exact, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(correction, error, rtol=1e-6, atol=1e-9)
    unhelpful, _, _ = pcg(a, b, precondition, 1e-6, 30, rng.normal(size=30))
    np.testing.assert_allclose(unhelpful, exact, atol=1e-5 * np.abs(exact).max())
    np.testing.assert_allclose(plain, exact, atol=1e-5 * np.abs(exact).max())
