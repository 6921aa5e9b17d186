"""Rod elements: forces and Hessian blocks are exact derivatives of the rod energy.

The energy (bending about two axes, twist, the frame particles' holds) is checked
against central differences on random rods drawn near straight and bent; the solver's
assembled Hessian of a rod model against central differences of its gradient; and the
reported moments against a rod bent into an arc by hand.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.elements._jet import variables
from funicular.elements.rods import Rods, rod_measures
from funicular.solvers._newton import Problem
from funicular.structure import structure_of
from rod_models import central_gradient, straight_rod


def random_rods(seed: int, m: int):
    """m elements over 8 particles in general position: each tuple (a, b, c, g_a, g_b)
    a bent, twisted pair of edges with frame particles beside them."""
    rng = np.random.default_rng(seed)
    x = np.zeros((5 * m, 3))
    for j in range(m):
        a = rng.normal(size=3)
        t0 = rng.normal(size=3)
        t1 = t0 + 0.8 * rng.normal(size=3)  # turns below 120 degrees mostly
        if t0 @ t1 < 0.2 * np.linalg.norm(t0) * np.linalg.norm(t1):
            t1 = t0 + 0.2 * rng.normal(size=3)
        b = a + t0
        c = b + t1
        x[5 * j : 5 * j + 5] = [
            a,
            b,
            c,
            0.5 * (a + b) + rng.normal(size=3),
            0.5 * (b + c) + rng.normal(size=3),
        ]
    particles = np.arange(5 * m).reshape(m, 5)
    rods = Rods(
        particles,
        EI=rng.uniform(0.5, 2.0, (m, 2)),
        GJ=rng.uniform(0.5, 2.0, m),
        length=rng.uniform(0.5, 1.5, m),
        curvature=0.3 * rng.normal(size=(m, 4)),
        twist=rng.uniform(-0.5, 0.5, m),
        hold=rng.uniform(0.0, 2.0, (m, 2)),
        arm=rng.uniform(0.5, 1.5, (m, 2)),
    )
    return rods, x


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 3))
@settings(max_examples=30, deadline=None)
def test_forces_and_blocks_are_central_differences_of_the_energy(seed, m):
    rods, x = random_rods(seed, m)
    gradient = central_gradient(rods.energy, x, 1e-6)
    scale = np.abs(gradient).max()
    np.testing.assert_allclose(rods.forces(x), -gradient, rtol=0, atol=1e-6 * scale)
    dense = np.zeros((x.size, x.size))
    for block, tuple_ in zip(rods.hessian_blocks(x), rods.particles, strict=True):
        dofs = (3 * tuple_[:, None] + np.arange(3)).ravel()
        np.add.at(dense, (dofs[:, None], dofs[None, :]), block)
    slope = np.zeros_like(dense)
    for k in range(x.size):
        up, down = x.copy(), x.copy()
        up.ravel()[k] += 1e-6
        down.ravel()[k] -= 1e-6
        slope[:, k] = -(rods.forces(up) - rods.forces(down)).ravel() / 2e-6
    np.testing.assert_allclose(dense, slope, rtol=0, atol=1e-5 * np.abs(slope).max())
    pd = rods.hessian_blocks(x, "pd")
    assert np.linalg.eigvalsh(pd).min() >= -1e-9 * np.abs(pd).max()


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=10, deadline=None)
def test_the_solvers_hessian_of_a_rod_model_is_its_gradients_slope(seed):
    rng = np.random.default_rng(seed)
    model, rod = straight_rod(5, EI=1.0, EI2=2.5, GJ=0.7, EA=50.0, start="clamped", end="fork")
    problem = Problem(model, structure_of(model))
    x = model.positions + 0.05 * rng.normal(size=model.positions.shape)
    free = problem.free
    hessian = problem.structure.matrix(problem.hessian(problem.evaluate(x)[2], "exact"))
    slope = np.zeros((len(free), len(free)))
    for col, dof in enumerate(free):
        up, down = x.copy(), x.copy()
        up.ravel()[dof] += 1e-6
        down.ravel()[dof] -= 1e-6
        g_up = -problem.evaluate(up)[1].ravel()[free]
        g_down = -problem.evaluate(down)[1].ravel()[free]
        slope[:, col] = (g_up - g_down) / 2e-6
    np.testing.assert_allclose(hessian.toarray(), slope, rtol=0, atol=1e-6 * np.abs(slope).max())


@given(
    radius=st.floats(0.5, 5.0),
    n=st.integers(3, 12),
    EI1=st.floats(0.1, 10.0),
    EI2=st.floats(0.1, 10.0),
)
@settings(max_examples=25, deadline=None)
def test_an_arc_drawn_by_hand_reports_its_bending_moment_and_no_twist(radius, n, EI1, EI2):
    # the vertices of a regular polygon inscribed in a circle of radius R, frame
    # particles off the plane: each vertex turns by φ = 2π / 3n, so κb = 2 tan(φ/2) about
    # the plane's normal (m1), ℓ is the chord h and M1 = EI1 2 tan(φ/2) / h, M2 = T = 0
    phi = 2 * np.pi / (3 * n)
    angles = phi * np.arange(n + 1)
    centre = np.c_[radius * np.cos(angles), radius * np.sin(angles), 0 * angles]
    chord = 2 * radius * np.sin(phi / 2)
    ghosts = 0.5 * (centre[:-1] + centre[1:]) + [0.0, 0.0, chord]
    x = np.vstack([centre, ghosts])
    g0 = n + 1
    particles = [[i - 1, i, i + 1, g0 + i - 1, g0 + i] for i in range(1, n)]
    rods = Rods(particles, EI=[EI1, EI2], GJ=1.0, length=chord, arm=chord)
    expected = EI1 * 2 * np.tan(phi / 2) / chord
    moments = rods.moments(x)
    np.testing.assert_allclose(moments[:, 0], expected, rtol=1e-12)
    np.testing.assert_allclose(moments[:, 1:], 0.0, atol=1e-12 * expected)
    got = rod_measures(variables(x[np.array(particles)], 0))
    np.testing.assert_allclose(got["twist"], 0.0, atol=1e-12)
