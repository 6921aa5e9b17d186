"""The goals' residual Jacobian, applied both ways, is the derivative of the residuals.

The least-squares optimiser never forms d(residuals)/dp: it applies it forwards
(one tangent back-solve) and transposed (one adjoint back-solve). For every
parameter kind × every sum-of-squares goal kind, on elastic, tension-only and
force-density nets:

- the forward product equals central finite differences of the residuals;
- ⟨u, J v⟩ = ⟨Jᵀ u, v⟩ to round-off (the two products are each other's transpose);
- the squared residuals sum to the loss, and 2 Jᵀ r is the adjoint gradient.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from design_nets import random_net, settled_differences
from funicular.design.problem import DesignProblem, compile_design
from test_design_gradient_equals_finite_differences import GOALS, SPRING_KINDS, goal, parameter

SQUARES = [g for g in GOALS if g != "load_path"]


def problem_for(model, parameter_entry, goal_entry, shared=False):
    if shared:
        parameter_entry = {**parameter_entry, "shared": True}
    doc = {"format": "funicular-goals", "version": 1,
           "parameters": [parameter_entry], "goals": [goal_entry]}  # fmt: skip
    return DesignProblem(model, compile_design(model, doc))


def check(problem, seed):
    rng = np.random.default_rng(seed)
    p = problem.initial() * (1 + 0.02 * rng.uniform(-1, 1, problem.size))
    r = problem.residuals(p)
    assert r @ r == pytest.approx(problem.loss(p), rel=1e-12)
    v = rng.normal(size=p.size) * np.maximum(np.abs(p), 1e-2)
    u = rng.normal(size=r.size)
    jv = problem.jacobian_product(p, v)
    jtu = problem.jacobian_transpose_product(p, u)
    assert u @ jv == pytest.approx(
        jtu @ v, rel=1e-9, abs=1e-12 * np.abs(u).sum() * np.abs(jv).max()
    )
    np.testing.assert_allclose(
        2 * problem.jacobian_transpose_product(p, r), problem.gradient(p),
        rtol=0, atol=1e-10 * np.abs(problem.gradient(p)).max(),
    )  # fmt: skip

    def central(h):
        return (problem.residuals(p + h * v) - problem.residuals(p - h * v)) / (2 * h)

    numeric, noise, size = settled_differences(central)
    jv = problem.jacobian_product(p, v)
    assert size > 0, "the goal does not depend on the parameter: the check proves nothing"
    assert noise <= 1e-3 * size, "the differences are noise: the check proves nothing"
    assert np.abs(jv - numeric).max() <= 1e-6 * size + noise, (jv, numeric)


@pytest.mark.parametrize("goal_kind", SQUARES)
@pytest.mark.parametrize(
    "model_kind, parameter_kind",
    [(mk, pk) for mk, kinds in SPRING_KINDS.items() for pk in kinds + ["support", "load"]],
)
@settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nx=st.integers(3, 4), ny=st.integers(3, 4), seed=st.integers(0, 10_000))
def test_jacobian_products_match_central_differences(
    model_kind, parameter_kind, goal_kind, nx, ny, seed
):
    model = random_net(model_kind, nx, ny, seed)
    rng = np.random.default_rng(seed)
    check(problem_for(model, parameter(parameter_kind, model), goal(goal_kind, model, rng)), seed)


@pytest.mark.parametrize("model_kind", ["elastic", "force_density"])
def test_a_shared_parameter_moves_every_slot(model_kind):
    model = random_net(model_kind, 3, 4, 11)
    kind = SPRING_KINDS[model_kind][0]
    rng = np.random.default_rng(1)
    check(problem_for(model, parameter(kind, model), goal("position", model, rng), shared=True), 3)


def test_several_goals_stack_their_residuals():
    model = random_net("elastic", 4, 4, 2)
    rng = np.random.default_rng(2)
    doc = {"format": "funicular-goals", "version": 1,
           "parameters": [parameter("rest_length", model), parameter("load", model)],
           "goals": [goal(k, model, rng) for k in SQUARES]}  # fmt: skip
    problem = DesignProblem(model, compile_design(model, doc))
    assert problem.n_residuals == sum(g.n_residuals for g in problem.design.goals)
    check(problem, 5)
