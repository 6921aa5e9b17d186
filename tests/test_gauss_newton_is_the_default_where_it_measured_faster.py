"""Which designs get gauss-newton by default, and what it refuses (as least-squares does)."""

from __future__ import annotations

import pytest

from funicular.design import optimize
from funicular.design.problem import compile_design
from funicular.errors import ModelError
from funicular.examples import cable_net, compression_grid, grid

CABLE_GOALS = [
    {"kind": "force", "springs": {"group": "boundary"}, "target": 20.0},
    {"kind": "length", "springs": {"group": "interior"}, "target": 1.0},
]


def _doc(parameters, goals, constraints=()):
    return {"format": "funicular-goals", "version": 1, "parameters": parameters,
            "goals": goals, "constraints": list(constraints),
            "optimizer": {"max_iterations": 1}}  # fmt: skip


def _method(model, doc) -> str:
    return optimize(model, doc, target_start=False).method


def test_small_force_density_designs_default_to_gauss_newton():
    model = cable_net(7, size=6.0)
    q = [{"kind": "force_density", "springs": "all", "min": 0.1}]
    assert _method(model, _doc(q, CABLE_GOALS)) == "gauss-newton"
    # a load path is not a sum of squares: L-BFGS-B
    goals = [*CABLE_GOALS, {"kind": "load_path", "weight": 1e-3}]
    assert _method(model, _doc(q, goals)) == "L-BFGS-B"
    # constraints: SLSQP
    limit = [{"kind": "force", "springs": "all", "min": 0.0}]
    assert _method(model, _doc(q, CABLE_GOALS, limit)) == "SLSQP"


def test_a_large_net_with_unmet_force_and_length_goals_defaults_to_lbfgsb():
    # 1860 residuals × 1860 parameters: past the dense Jacobian, where L-BFGS-B measured faster
    from funicular.design.gauss_newton import prefers_gauss_newton

    model = cable_net(31, size=30.0)
    q = [{"kind": "force_density", "springs": "all", "min": 0.1}]
    assert not prefers_gauss_newton(compile_design(model, _doc(q, CABLE_GOALS)), model)
    # shape matching of the same size: gauss-newton
    shape = compression_grid(31)
    free = [i for i in range(shape.n_particles) if not shape.fixed[i].all()]
    goals = [{"kind": "position", "particles": free, "target": shape.positions[free].tolist()}]
    qs = [{"kind": "force_density", "springs": "all", "min": -20.0, "max": -0.01}]
    assert prefers_gauss_newton(compile_design(shape, _doc(qs, goals)), shape)


def test_elastic_models_default_to_lbfgsb():
    model = grid(5, inset=0, stiffness=100.0)
    free = [i for i in range(model.n_particles) if not model.fixed[i].all()]
    goals = [{"kind": "position", "particles": free[:3], "axes": "z", "target": -0.5}]
    rest = [{"kind": "rest_length", "springs": "all", "min": 0.5, "max": 2.0}]
    assert _method(model, _doc(rest, goals)) == "L-BFGS-B"
    assert optimize(model, _doc(rest, goals), method="gauss-newton").method == "gauss-newton"


def test_gauss_newton_refuses_constraints_and_a_load_path():
    model = cable_net(5, size=4.0)
    q = [{"kind": "force_density", "springs": "all", "min": 0.1}]
    limit = [{"kind": "force", "springs": "all", "min": 0.0}]
    with pytest.raises(
        ModelError,
        match=r"^constraints need a constrained optimiser \(SLSQP or trust-constr\); "
        r"gauss-newton takes bounds only$",
    ):
        optimize(model, _doc(q, CABLE_GOALS, limit), method="gauss-newton")
    goals = [*CABLE_GOALS, {"kind": "load_path", "weight": 1e-3}]
    with pytest.raises(
        ModelError,
        match=r"^goal 3 \(load_path\): the gauss-newton method needs every goal to be a sum "
        r"of squares, and a load path is not \(use L-BFGS-B\)$",
    ):
        optimize(model, _doc(q, goals), method="gauss-newton")
