"""A kind of element defined outside the package joins a model and its static solution.

The kind here is the one ``docs/extending.md`` builds: a *midpoint spring* over three
particles (a, b, c) that pulls c towards the midpoint of a and b, with energy
½ k |x_c − (x_a + x_b)/2|². It follows :class:`funicular.elements.ElementSet` and is
added with :func:`funicular.elements.with_elements`; nothing in ``funicular.solvers``
knows it. Its equilibria are checked against hand calculations, its forces and Hessian
blocks against central differences of its energy, and the solver's assembled Hessian
(springs and midpoint springs together) against central differences of the gradient.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import ModelBuilder, solve
from funicular.elements import ElementSet, element_sets, psd_part, with_elements
from funicular.errors import ModelError
from funicular.solvers._newton import Problem
from funicular.structure import structure_of

G = 9.81
WEIGHTS = np.array([-0.5, -0.5, 1.0])  # r = Σ w_slot x_slot = x_c − (x_a + x_b)/2


class MidpointSprings:
    """Springs of zero rest length from particle c to the midpoint of a and b."""

    kind = "midpoint_spring"
    file_block = "midpoint_springs"
    arity = 3
    convex = True  # a positive semi-definite quadratic
    index = None  # holds its own arrays (not rows of the spring table)

    def __init__(self, particles, k) -> None:
        self.particles = np.asarray(particles, np.int64).reshape(-1, 3)
        self.k = np.asarray(k, float).reshape(len(self.particles))

    def __len__(self) -> int:
        return len(self.particles)

    def _r(self, x: np.ndarray) -> np.ndarray:
        return np.einsum("s,msi->mi", WEIGHTS, x[self.particles])

    def energy(self, x: np.ndarray) -> float:
        r = self._r(x)
        return 0.5 * float(np.sum(self.k * np.einsum("mi,mi->m", r, r)))

    def forces(self, x: np.ndarray) -> np.ndarray:
        pull = -self.k[:, None] * self._r(x)  # minus the gradient by r
        out = np.zeros((len(x), 3))
        for slot, w in enumerate(WEIGHTS):
            np.add.at(out, self.particles[:, slot], w * pull)
        return out

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        block = np.kron(np.outer(WEIGHTS, WEIGHTS), np.eye(3))  # (9, 9), convex: "pd" alike
        return self.k[:, None, None] * block[None]

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        return self.k * np.linalg.norm(self._r(x), axis=1)

    def scaled(self, factor: float) -> MidpointSprings:
        return MidpointSprings(self.particles, self.k * factor)

    def attributes(self, j: int) -> list[tuple[str, float]]:
        return [("stiffness", float(self.k[j]))]


def two_levels(k1: float, k2: float, mass: float):
    """Supports s0 (0, 0, 0), s1 (4, 0, 0); a pulled to the midpoint of s0 and s1, c to
    the midpoint of a and s1; both free with ``mass``."""
    b = ModelBuilder()
    s0 = b.add_particle([0, 0, 0], mass=0.0, fixed=True)
    s1 = b.add_particle([4, 0, 0], mass=0.0, fixed=True)
    a = b.add_particle([2, 0, 0], mass=mass)
    c = b.add_particle([3, 0, 0], mass=mass)
    return with_elements(b.build(), MidpointSprings([[s0, s1, a], [a, s1, c]], [k1, k2]))


def test_the_toy_follows_the_protocol_and_joins_the_model():
    model = two_levels(10.0, 20.0, 1.0)
    assert isinstance(MidpointSprings([[0, 1, 2]], [1.0]), ElementSet)
    assert [s.kind for s in element_sets(model)] == ["midpoint_spring"]


@given(
    k1=st.floats(1.0, 1e4),
    k2=st.floats(1.0, 1e4),
    mass=st.floats(0.1, 10.0),
)
@settings(max_examples=20, deadline=None)
def test_the_static_solver_finds_the_hand_calculated_equilibrium(k1, k2, mass):
    # c: k2 r2 = m g; a: k1 r1 = m g + k2 r2 / 2 (c's element pulls a by half its force)
    r2 = mass * G / k2
    r1 = (mass * G + 0.5 * k2 * r2) / k1
    a = np.array([2.0, 0.0, -r1])
    c = 0.5 * (a + np.array([4.0, 0.0, 0.0])) + np.array([0.0, 0.0, -r2])
    result = solve(two_levels(k1, k2, mass))
    assert result.converged and result.least_energy  # a convex energy: its one minimum
    scale = 1.0 + r1 + r2
    np.testing.assert_allclose(result.positions[2], a, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(result.positions[3], c, rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(result.reactions[:2, 2].sum(), 2 * mass * G, rtol=1e-8)


@given(k1=st.floats(1.0, 1e3), k2=st.floats(1.0, 1e3), mass=st.floats(0.1, 10.0))
@settings(max_examples=20, deadline=None)
def test_a_spring_and_a_midpoint_spring_share_the_load_by_hand(k1, k2, mass):
    # a hangs from p (1, 0, 1) by a spring of rest length 1 and is pulled to the midpoint
    # (1, 0, 0) of s0 and s1: on the line x = 1, -k1 z - k2 z = m g
    b = ModelBuilder()
    s0 = b.add_particle([0, 0, 0], mass=0.0, fixed=True)
    s1 = b.add_particle([2, 0, 0], mass=0.0, fixed=True)
    p = b.add_particle([1, 0, 1], mass=0.0, fixed=True)
    a = b.add_particle([1, 0, -0.5], mass=mass)
    b.add_spring(p, a, stiffness=k1, rest_length=1.0)
    model = with_elements(b.build(), MidpointSprings([[s0, s1, a]], [k2]))
    result = solve(model)
    assert result.converged
    z = -mass * G / (k1 + k2)
    np.testing.assert_allclose(result.positions[a], [1.0, 0.0, z], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.forces, [-k1 * z], rtol=1e-7)


def positions_of(seed: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(n, 3))


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 4))
@settings(max_examples=40, deadline=None)
def test_forces_and_hessian_blocks_are_central_differences_of_the_energy(seed, m):
    rng = np.random.default_rng(seed)
    n = 5
    x = positions_of(seed, n)
    elements = MidpointSprings(rng.integers(0, n, size=(m, 3)), rng.uniform(0.5, 2.0, m))
    h = 1e-5
    gradient = np.zeros((n, 3))
    for i in range(n):
        for axis in range(3):
            up, down = x.copy(), x.copy()
            up[i, axis] += h
            down[i, axis] -= h
            gradient[i, axis] = (elements.energy(up) - elements.energy(down)) / (2 * h)
    np.testing.assert_allclose(elements.forces(x), -gradient, rtol=0, atol=1e-7)
    # the blocks summed over each element's coordinates (a particle named twice in one
    # element gets both its slots' entries) against the slope of the forces
    dense = np.zeros((3 * n, 3 * n))
    for block, tuple_ in zip(elements.hessian_blocks(x), elements.particles, strict=True):
        dofs = (3 * tuple_[:, None] + np.arange(3)).ravel()
        np.add.at(dense, (dofs[:, None], dofs[None, :]), block)
    slope = np.zeros((3 * n, 3 * n))
    for dof in range(3 * n):
        up, down = x.copy(), x.copy()
        up.ravel()[dof] += h
        down.ravel()[dof] -= h
        slope[:, dof] = -(elements.forces(up) - elements.forces(down)).ravel() / (2 * h)
    np.testing.assert_allclose(dense, slope, rtol=0, atol=1e-6)


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=25, deadline=None)
def test_the_solvers_hessian_of_springs_and_midpoint_springs_is_their_gradients_slope(seed):
    rng = np.random.default_rng(seed)
    n = 6
    b = ModelBuilder()
    for i, point in enumerate(positions_of(seed, n)):
        b.add_particle(point, mass=1.0, fixed=i == 0)
    for i in range(1, n):
        b.add_spring(i - 1, i, stiffness=float(rng.uniform(1, 10)), rest_length=0.5)
    tuples = np.array([rng.choice(n, 3, replace=False) for _ in range(3)])
    model = with_elements(b.build(), MidpointSprings(tuples, rng.uniform(1, 10, 3)))
    problem = Problem(model, structure_of(model))
    x = model.positions + 0.1 * rng.normal(size=(n, 3))
    free = problem.free
    _, _, cache = problem.evaluate(x)
    hessian = problem.structure.matrix(problem.hessian(cache, "exact")).toarray()
    h = 1e-6
    slope = np.zeros((len(free), len(free)))
    for col, dof in enumerate(free):
        up, down = x.copy(), x.copy()
        up.ravel()[dof] += h
        down.ravel()[dof] -= h
        g_up = -problem.evaluate(up)[1].ravel()[free]
        g_down = -problem.evaluate(down)[1].ravel()[free]
        slope[:, col] = (g_up - g_down) / (2 * h)
    np.testing.assert_allclose(hessian, slope, rtol=1e-5, atol=1e-5 * np.abs(slope).max())


def test_an_element_naming_a_missing_particle_is_refused():
    b = ModelBuilder()
    for i in range(3):
        b.add_particle([i, 0, 0], mass=1.0, fixed=i == 0)
    with pytest.raises(ModelError) as error:
        with_elements(b.build(), MidpointSprings([[0, 1, 2], [0, 1, 7]], [1.0, 1.0]))
    assert str(error.value) == (
        "element set 'midpoint_spring': element 1 names particle 7, which does not exist "
        "(the model has 3 particles)"
    )


def test_particles_of_the_wrong_shape_are_refused():
    b = ModelBuilder()
    b.add_particle([0, 0, 0], mass=1.0)
    toy = MidpointSprings([[0, 0, 0]], [1.0])
    toy.particles = np.zeros((1, 2), np.int64)
    with pytest.raises(ModelError) as error:
        with_elements(b.build(), toy)
    assert str(error.value) == (
        "element set 'midpoint_spring': particles must be integers of shape (m, 3), got (1, 2)"
    )


class TwoPointSprings:
    """Springs of rest length L written through the protocol alone (not the spring table):
    energy ½ k (|x_j − x_i| − L)², not convex shorter than the rest length."""

    kind = "two_point_spring"
    file_block = "two_point_springs"
    arity = 2
    convex = False
    index = None

    def __init__(self, particles, k, rest) -> None:
        self.particles = np.asarray(particles, np.int64).reshape(-1, 2)
        self.k, self.rest = np.asarray(k, float), np.asarray(rest, float)

    def __len__(self) -> int:
        return len(self.particles)

    def _d(self, x):
        d = x[self.particles[:, 1]] - x[self.particles[:, 0]]
        return d, np.linalg.norm(d, axis=1)

    def energy(self, x):
        _, length = self._d(x)
        return 0.5 * float(np.sum(self.k * (length - self.rest) ** 2))

    def forces(self, x):
        d, length = self._d(x)
        pull = (self.k * (length - self.rest) / length)[:, None] * d
        out = np.zeros((len(x), 3))
        np.add.at(out, self.particles[:, 0], pull)
        np.add.at(out, self.particles[:, 1], -pull)
        return out

    def hessian_blocks(self, x, treatment="exact"):
        d, length = self._d(x)
        u = d / length[:, None]
        uu = u[:, :, None] * u[:, None, :]
        tension = (self.k * (length - self.rest) / length)[:, None, None]
        b = self.k[:, None, None] * uu + tension * (np.eye(3) - uu)
        blocks = np.block([[b, -b], [-b, b]])
        return blocks if treatment == "exact" else psd_part(blocks)

    def member_forces(self, x):
        return self.k * (self._d(x)[1] - self.rest)

    def scaled(self, factor):
        return TwoPointSprings(self.particles, self.k * factor, self.rest)

    def attributes(self, j):
        return [("stiffness", float(self.k[j])), ("rest_length", float(self.rest[j]))]


@given(
    k=st.floats(10.0, 1e3),
    rest=st.floats(0.5, 2.0),
    mass=st.floats(0.1, 5.0),
    inside=st.floats(0.1, 0.9),
)
@settings(max_examples=20, deadline=None)
def test_a_compressed_non_convex_kind_still_finds_the_hand_calculated_hanging_point(
    k, rest, mass, inside
):
    # drawn inside its rest length (compressed, the exact Hessian indefinite), the particle
    # comes to rest straight below the support at a distance L + m g / k
    b = ModelBuilder()
    top = b.add_particle([0.0, 0.0, 0.0], mass=0.0, fixed=True)
    p = b.add_particle([0.3 * inside * rest, 0.0, -inside * rest], mass=mass)
    model = with_elements(b.build(), TwoPointSprings([[top, p]], [k], [rest]))
    result = solve(model)
    assert result.converged and not result.least_energy  # the relaxation does not cover it
    expected = [0.0, 0.0, -(rest + mass * G / k)]
    np.testing.assert_allclose(result.positions[p], expected, rtol=0, atol=1e-8 * (1 + rest))


@given(seed=st.integers(0, 2**32 - 1))
@settings(max_examples=50, deadline=None)
def test_the_psd_part_is_positive_semi_definite_and_keeps_what_already_is(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(4, 6, 6))
    symmetric = a + a.transpose(0, 2, 1)
    part = psd_part(symmetric)
    assert np.linalg.eigvalsh(part).min() >= -1e-12 * np.abs(symmetric).max()
    square = np.einsum("mij,mkj->mik", a, a)
    np.testing.assert_allclose(psd_part(square), square, rtol=0, atol=1e-10 * np.abs(square).max())


def test_a_kind_that_is_not_convex_never_passes_its_exact_hessian_off_as_semi_definite():
    # a compressed two-point spring: its exact Hessian is indefinite, so the Newton step
    # must not offer it as the "pd" fallback (the springs' own test is their compression)
    from funicular.linalg import Factorizer
    from funicular.solvers._newton import Budget, DampedNewton, NewtonRun

    b = ModelBuilder()
    top = b.add_particle([0.0, 0.0, 0.0], mass=0.0, fixed=True)
    p = b.add_particle([0.2, 0.0, -0.5], mass=1.0)
    model = with_elements(b.build(), TwoPointSprings([[top, p]], [10.0], [1.0]))
    problem = Problem(model, structure_of(model))
    settings = NewtonRun(1e-9, Budget(10), Factorizer(), None, [])
    run = DampedNewton(problem, model.positions, settings, False, None)
    h_exact, h_pd = run.hessians()
    assert np.linalg.eigvalsh(problem.structure.matrix(h_exact).toarray()).min() < 0
    assert h_pd is None  # made with treatment "pd" when the exact one fails
