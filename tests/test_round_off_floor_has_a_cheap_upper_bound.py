"""The damped Newton's cheap bound on the round-off floor is never below the floor.

The convergence test asks for the round-off floor of the out-of-balance force
(``Problem.noise``, a sum over each particle's springs) only when the residual is at
most ``Problem.noise_bound``, a bound from a few maxima; so the bound must hold on every
net — every spring behaviour, slack springs, partial supports, point loads, springs of
very different stiffness — or the test would stop too late.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.examples import grid
from funicular.solvers._newton import Problem
from funicular.structure import build_structure


@given(
    st.integers(2, 7),
    st.integers(0, 2**31 - 1),
    st.floats(-3, 9),
    st.floats(0, 3),
)
@settings(max_examples=80, deadline=None)
def test_the_bound_is_at_least_the_floor(n, seed, log_k, spread):
    rng = np.random.default_rng(seed)
    model = grid(n, inset=1 if n > 2 else 0, stiffness=10.0**log_k)
    m = model.n_springs
    fixed = model.fixed.copy()
    free = np.flatnonzero(~fixed.all(axis=1))
    if free.size:
        fixed[free[0]] = [False, True, False]
    model = model.replace(
        springs_stiffness=model.springs_stiffness * 10.0 ** rng.uniform(-spread, spread, m),
        springs_behavior=rng.integers(0, 3, size=m),
        loads=rng.normal(size=model.positions.shape) * 10.0 ** rng.uniform(-2, 4),
        fixed=fixed,
    )
    problem = Problem(model, build_structure(model.springs_ends, model.fixed))
    x = model.positions * 10.0 ** rng.uniform(-1, 3) + rng.normal(size=model.positions.shape)
    _, _, cache = problem.evaluate(x)
    floor = problem.noise(x, cache)
    assert 0 < floor <= problem.noise_bound(x, cache)


def test_the_bound_is_within_a_small_factor_on_a_uniform_grid():
    # where every spring and particle is alike the bound is near the floor itself, so it
    # skips the floor's sums only while the residual is clearly above it
    model = grid(12)
    problem = Problem(model, build_structure(model.springs_ends, model.fixed))
    x = model.positions.copy()
    x[:, 2] -= 0.1 * np.hypot(*(x[:, :2] - x[:, :2].mean(axis=0)).T)
    _, _, cache = problem.evaluate(x)
    floor, bound = problem.noise(x, cache), problem.noise_bound(x, cache)
    assert floor <= bound <= 10 * floor
