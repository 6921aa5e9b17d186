"""The Gauss–Newton method's J·v and Jᵀ·u agree with central differences of the residuals.

J·v is the tangent back-solve, Jᵀ·u the adjoint one and the dense Jacobian one adjoint per
residual, all with the equilibrium's factorisation; the oracle is the residuals themselves,
solved again at p ± h v. Both the linear (force-density) and the elastic (Newton) forward
solves, with spring, support and load parameters and every kind of least-squares goal.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.design.gauss_newton import dense_jacobian
from funicular.design.problem import DesignProblem, compile_design
from funicular.examples import compression_grid, grid


def _elastic():
    model = grid(5, inset=0, stiffness=100.0)
    free = np.flatnonzero(~model.fixed.all(axis=1))
    corner = int(np.flatnonzero(model.fixed.all(axis=1))[0])
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [
            {"kind": "rest_length", "springs": "all", "min": 0.5, "max": 2.0},
            {"kind": "support", "particles": [corner], "axes": "z", "min": -1.0, "max": 1.0},
        ],
        "goals": [
            {"kind": "position", "particles": free[:6].tolist(), "axes": "z", "target": -0.5},
            {"kind": "force", "springs": [0, 3, 7], "target": 2.0},
            {"kind": "equal_force", "springs": [1, 2, 5, 9]},
            {"kind": "reaction", "particles": [corner], "axes": "z", "target": 3.0},
        ],
    }
    return model, goals


def _linear():
    model = compression_grid(5)
    free = np.flatnonzero(~model.fixed.any(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [
            {"kind": "force_density", "springs": "all", "min": -20.0, "max": -0.01},
            {"kind": "load", "particles": free[:3].tolist(), "axes": "z", "min": -5.0, "max": 0.0},
        ],
        "goals": [
            {"kind": "position", "particles": free.tolist(), "target": 0.7},
            {"kind": "length", "springs": "all", "target": 2.6},
        ],
    }
    return model, goals


PROBLEMS = {}


def _problem(name):
    if name not in PROBLEMS:
        model, goals = {"elastic": _elastic, "linear": _linear}[name]()
        PROBLEMS[name] = DesignProblem(model, compile_design(model, goals))
    return PROBLEMS[name]


def _central(problem, p, v, h):
    plus = problem.residuals(p + h * v).copy()
    minus = problem.residuals(p - h * v).copy()
    return (plus - minus) / (2 * h)


@settings(max_examples=12, deadline=None)
@given(
    name=st.sampled_from(["elastic", "linear"]),
    seed=st.integers(0, 2**32 - 1),
)
def test_products_and_dense_jacobian_match_central_differences(name, seed):
    problem = _problem(name)
    rng = np.random.default_rng(seed)
    p0 = problem.initial()
    lo, hi = problem.parameters.lower, problem.parameters.upper
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    p = np.clip(p0 + 0.05 * span * rng.uniform(-1, 1, p0.shape), lo, hi)
    v = rng.standard_normal(problem.size) * np.maximum(np.abs(p), 0.1)
    u = rng.standard_normal(problem.n_residuals)
    problem.residuals(p)
    jv = problem.jacobian_product(p, v)
    jtu = problem.jacobian_transpose_product(p, u)
    jac = dense_jacobian(problem, p, chunk=5)  # several blocks of adjoints
    scale = float(np.abs(jv).max())
    fd = _central(problem, p, v, 1e-6)
    np.testing.assert_allclose(jv, fd, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(jac @ v, jv, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(u @ jac, jtu, rtol=0, atol=1e-10 * float(np.abs(jtu).max()))
    assert abs(u @ jv - jtu @ v) <= 1e-10 * (float(np.abs(u).sum()) * scale)
