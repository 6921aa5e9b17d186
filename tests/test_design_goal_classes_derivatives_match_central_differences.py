"""Each goal class's derivatives are the derivatives of its loss and residuals.

For random equilibrium quantities q and a random direction dq, on every goal
class: the residual tangent equals central differences of the residuals, the
residual cotangent is its transpose (⟨u, J dq⟩ = ⟨Jᵀu, dq⟩), the cotangent of the
loss equals central differences of the loss, and the squared residuals sum to the
loss (every class but the load path, which is no sum of squares).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.design import (
    EqualForce,
    EqualLength,
    LoadPath,
    TargetForce,
    TargetHeight,
    TargetLength,
    TargetPosition,
    TargetReaction,
)
from funicular.design.goals import Quantities, zero_cotangent
from funicular.errors import ModelError
from funicular.examples import grid

MODEL = grid(5, supports=((0, 0), (0, 4), (4, 0), (4, 4)))
SUPPORTS = np.flatnonzero(MODEL.fixed.all(axis=1)).tolist()

GOALS = [
    TargetPosition(
        particles=[6, 7, 12], target=[[0.1, 0.2, -0.3], [1.0, 1.1, -0.5], [2.0, 1.9, -0.8]]
    ),  # fmt: skip
    TargetPosition(particles="free", axes="xz", target=0.25),
    TargetHeight(particles=[6, 8], target=[-1.0, -1.5]),
    TargetForce(springs=[0, 3, 5], target=[2.0, -1.0, 4.0]),
    TargetLength(springs="all", target=1.2),
    EqualForce(springs=[1, 2, 4, 9]),
    EqualLength(springs=[0, 5, 7]),
    TargetReaction(axes="z", target=10.0),
    TargetReaction(particles=SUPPORTS[:2], target=[[1.0, 2.0, 3.0], [0.0, -1.0, 5.0]]),
    LoadPath(springs=[0, 1, 2, 3, 6]),
]


def random_quantities(rng, n, m):
    forces = rng.uniform(0.5, 5.0, m) * rng.choice([-1.0, 1.0], m)  # away from |N|'s kink
    return Quantities(rng.normal(size=(n, 3)), forces, rng.uniform(0.5, 2.0, m),
                      rng.normal(size=(n, 3)))  # fmt: skip


def along(q, dq, h):
    return Quantities(*(a + h * b for a, b in zip(q, dq, strict=True)))


def dot(a, b):
    return sum(float(np.sum(x * y)) for x, y in zip(a, b, strict=True))


@settings(max_examples=60, deadline=None)
@given(which=st.integers(0, len(GOALS) - 1), seed=st.integers(0, 2**32 - 1),
       weight=st.floats(0.01, 100.0))  # fmt: skip
def test_derivatives_of_every_goal_class(which, seed, weight):
    rng = np.random.default_rng(seed)
    n, m = MODEL.n_particles, MODEL.n_springs
    spec = GOALS[which]
    goal = type(spec).spec({**spec.entry(), "weight": weight}).bind(MODEL, which)
    q = random_quantities(rng, n, m)
    dq = Quantities(rng.normal(size=(n, 3)), 0.1 * rng.normal(size=m),
                    0.1 * rng.normal(size=m), rng.normal(size=(n, 3)))  # fmt: skip
    h = 1e-4

    cot = zero_cotangent(n, m)
    goal.add_cotangent(q, cot)
    numeric = (goal.loss(along(q, dq, h)) - goal.loss(along(q, dq, -h))) / (2 * h)
    assert dot(cot, dq) == pytest.approx(numeric, rel=1e-6, abs=1e-9 * abs(goal.loss(q)))

    if not goal.is_least_squares:
        with pytest.raises(ModelError, match=r"a load path is not a sum of squares$"):
            goal.residuals(q)
        return
    r = goal.residuals(q)
    assert r.shape == (goal.n_residuals,)
    assert float(r @ r) == pytest.approx(goal.loss(q), rel=1e-12)
    tangent = goal.residual_tangent(dq)
    numeric = (goal.residuals(along(q, dq, h)) - goal.residuals(along(q, dq, -h))) / (2 * h)
    np.testing.assert_allclose(tangent, numeric, rtol=1e-6,
                               atol=1e-8 * max(1.0, np.abs(numeric).max()))  # fmt: skip
    u = rng.normal(size=goal.n_residuals)
    back = zero_cotangent(n, m)
    goal.add_residual_cotangent(u, back)
    assert dot(back, dq) == pytest.approx(float(u @ tangent), rel=1e-10, abs=1e-12)
    # a batch of cotangents (one per row) is the same transpose, row by row
    batch = zero_cotangent(n, m, (2,))
    goal.add_residual_cotangent(np.stack([u, 2 * u]), batch)
    for row, factor in ((0, 1.0), (1, 2.0)):
        assert dot(Quantities(*(a[row] for a in batch)), dq) == pytest.approx(
            factor * float(u @ tangent), rel=1e-10, abs=1e-12
        )


def test_every_goal_kind_of_the_goals_file_has_a_class_here():
    from funicular.design.goals import GOAL_KINDS

    assert sorted(GOAL_KINDS) == sorted({type(g).kind for g in GOALS})
    assert all(g.scale(MODEL) > 0 for g in GOALS)
