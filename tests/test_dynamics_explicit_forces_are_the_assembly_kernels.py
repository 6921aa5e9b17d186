"""The explicit integrators' forces are the springs' forces, dampers' and drag, to round-off.

They go through the implicit step's kernels (``Incidence``, ``SpringsAt``); here they are
checked against the per-spring formulas of :mod:`funicular.assembly` summed with
``bincount`` (what the explicit schemes used before), on random nets and states.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.assembly import (
    SpringsAt,
    particles_spring_forces,
    springs_axial_forces,
    springs_damping_forces,
    springs_of,
    springs_vectors,
)
from funicular.examples import grid
from funicular.solvers.dynamics import MotionSystem, dynamic_masses


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 3.0))
def test_accelerations_equal_the_per_spring_formulas(seed, drag):
    rng = np.random.default_rng(seed)
    model = grid(5, inset=1)
    model = model.replace(
        springs_damping=rng.uniform(0.0, 4.0, size=model.n_springs)
        * (rng.random(model.n_springs) < 0.5),
        springs_behavior=rng.integers(0, 3, size=model.n_springs),
    )
    model = model.with_released(3).with_fixed(3, "y")  # a partial support
    x = model.positions + 0.3 * rng.normal(size=model.positions.shape)
    v = rng.normal(size=x.shape)
    system = MotionSystem(model, drag=drag)

    springs = springs_of(model)
    d, lengths = springs_vectors(x, springs.ends)
    axial = springs_axial_forces(lengths, springs)[0] + springs_damping_forces(
        d, lengths, v, springs
    )
    force = particles_spring_forces(model.n_particles, springs.ends, d, lengths, axial)
    force += model.external_forces - drag * v
    expected = np.where(model.fixed, 0.0, force / dynamic_masses(model.masses)[:, None])

    ours = system.accelerations(x, v)
    np.testing.assert_allclose(ours, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    assert (ours[model.fixed] == 0).all()

    at = SpringsAt.of(system.incidence, springs, x)  # the implicit step's evaluation
    static = particles_spring_forces(
        model.n_particles, springs.ends, d, lengths, springs_axial_forces(lengths, springs)[0]
    )
    np.testing.assert_allclose(at.forces, static, rtol=0, atol=1e-12 * np.abs(static).max())
