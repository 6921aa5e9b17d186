"""The adjoint gradient equals central finite differences of the loss (1e-6 relative).

The differences are Richardson-extrapolated over two steps, and their own disagreement
(the equilibrium's solve tolerance carried over the step) is allowed on top.

Every parameter kind × every goal kind, on elastic, tension-only and force-density
nets (tension and compression), over random small nets.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from design_nets import random_net, settled_differences
from funicular.design.problem import DesignProblem, compile_design

SPRING_KINDS = {
    "elastic": ["rest_length", "stiffness"],
    "tension_only": ["rest_length", "stiffness"],
    "force_density": ["force_density"],
    "compression": ["force_density"],
}
GOALS = ["position", "force", "length", "equal_force", "equal_length", "reaction", "load_path"]


def parameter(kind: str, model) -> dict:
    corners = np.flatnonzero(model.fixed.all(axis=1)).tolist()
    if kind == "support":
        return {"kind": "support", "particles": corners[:2], "axes": "xyz"}
    if kind == "load":
        return {"kind": "load", "particles": "free", "axes": "xz"}
    return {"kind": kind, "springs": "all"}


def goal(kind: str, model, rng) -> dict:
    free = np.flatnonzero(~model.fixed.any(axis=1))
    corners = np.flatnonzero(model.fixed.all(axis=1))
    m = model.n_springs
    if kind == "position":
        picked = free[: max(2, len(free) // 2)]
        return {"kind": kind, "particles": picked.tolist(),
                "target": rng.normal(size=(len(picked), 3)).tolist()}  # fmt: skip
    if kind == "force":
        return {"kind": kind, "springs": list(range(0, m, 2)), "target": float(rng.uniform(1, 5))}
    if kind == "length":
        return {"kind": kind, "springs": "all", "target": 1.0, "weight": 3.0}
    if kind in ("equal_force", "equal_length"):
        return {"kind": kind, "springs": list(range(min(m, 6)))}
    if kind == "reaction":
        return {"kind": kind, "particles": corners[:3].tolist(), "axes": "yz",
                "target": rng.normal(size=(3, 2)).tolist()}  # fmt: skip
    return {"kind": "load_path", "weight": 0.1}


def check(model, parameter_entry, goal_entry, shared=False):
    if shared:
        parameter_entry = {**parameter_entry, "shared": True}
    doc = {"format": "funicular-goals", "version": 1,
           "parameters": [parameter_entry], "goals": [goal_entry]}  # fmt: skip
    problem = DesignProblem(model, compile_design(model, doc))
    rng = np.random.default_rng(7)
    p = problem.initial() * (1 + 0.02 * rng.uniform(-1, 1, problem.size))
    if parameter_entry["kind"] in ("support", "load"):
        p = p + 0.02 * rng.uniform(-1, 1, problem.size)
    loss, gradient = problem.loss_and_gradient(p)

    def central(step):
        out = np.zeros_like(p)
        for i in range(len(p)):
            h = step * max(1.0, abs(p[i]))
            up, down = p.copy(), p.copy()
            up[i] += h
            down[i] -= h
            out[i] = (problem.loss(up) - problem.loss(down)) / (2 * h)
        return out

    numeric, noise, size = settled_differences(central)
    assert size > 0, "the goal does not depend on the parameter: the check proves nothing"
    assert noise <= 1e-3 * size, "the differences are noise: the check proves nothing"
    assert np.abs(gradient - numeric).max() <= 1e-6 * size + noise, (gradient, numeric)
    return loss


@pytest.mark.parametrize("goal_kind", GOALS)
@pytest.mark.parametrize(
    "model_kind, parameter_kind",
    [(mk, pk) for mk, kinds in SPRING_KINDS.items() for pk in kinds + ["support", "load"]],
)
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nx=st.integers(3, 4), ny=st.integers(3, 4), seed=st.integers(0, 10_000))
def test_gradient_matches_central_differences(model_kind, parameter_kind, goal_kind, nx, ny, seed):
    model = random_net(model_kind, nx, ny, seed)
    rng = np.random.default_rng(seed)
    check(model, parameter(parameter_kind, model), goal(goal_kind, model, rng))


@pytest.mark.parametrize("model_kind", ["elastic", "force_density"])
def test_a_shared_parameter_gets_the_sum_of_its_slots(model_kind):
    model = random_net(model_kind, 3, 4, 11)
    kind = SPRING_KINDS[model_kind][0]
    rng = np.random.default_rng(1)
    check(model, parameter(kind, model), goal("position", model, rng), shared=True)
