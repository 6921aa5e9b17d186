"""Reachable targets are reached: a form made by random parameters is found again.

Generate a target form from random parameters, restart from uniform ones, and
recover the target positions to 1e-6 of the span — elastic chain and net
(rest lengths), force-density grid (force densities) — three ways: L-BFGS-B from
the uniform values alone, the least-squares (Gauss–Newton) method from them, and
the default, which first solves for the values that balance the target form.
"""

import numpy as np
import pytest

from funicular import solve
from funicular.design.optimize import optimize
from funicular.examples import chain, compression_grid, grid

WAYS = {
    "l-bfgs-b": {"target_start": False},
    "least-squares": {"target_start": False, "method": "least-squares"},
    "target-form start": {},
}


@pytest.fixture(params=list(WAYS))
def way(request):
    return request.param


def recover(model, target_model, parameters, way):
    target = solve(target_model)
    assert target.converged
    free = np.flatnonzero(~model.fixed.all(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": parameters,
        "goals": [
            {
                "kind": "position",
                "particles": free.tolist(),
                "target": target.positions[free].tolist(),
            }
        ],  # fmt: skip
        "optimizer": {"tolerance": 1e-16, "max_iterations": 5000},
    }
    result = optimize(model, goals, **WAYS[way])
    assert result.report.start == ("target form" if way == "target-form start" else "model")
    if way == "target-form start":
        assert result.start_imbalance <= 1e-9
    span = float(np.ptp(target.positions, axis=0).max())
    miss = float(np.abs(result.equilibrium.positions - target.positions).max())
    assert result.converged, result.reason
    assert miss <= 1e-6 * span, (miss, span, result.reason)
    assert result.loss < 1e-6 * result.loss_initial
    # the optimised model reproduces the form on its own
    again = solve(result.model)
    assert np.abs(again.positions - result.equilibrium.positions).max() <= 1e-9 * span
    return result


def test_elastic_chain_rest_lengths(way):
    rng = np.random.default_rng(4)
    model = chain(12, rest_length=1.0, stiffness=200.0, planar=True)
    target = model.replace(springs_rest_lengths=rng.uniform(0.8, 1.3, model.n_springs))
    recover(model, target, [{"kind": "rest_length", "springs": "all", "min": 0.3, "max": 3.0}], way)


def test_elastic_net_rest_lengths(way):
    rng = np.random.default_rng(5)
    model = grid(7, inset=0, stiffness=80.0)
    target = model.replace(springs_rest_lengths=rng.uniform(0.85, 1.15, model.n_springs))
    recover(model, target, [{"kind": "rest_length", "springs": "all", "min": 0.3, "max": 3.0}], way)


@pytest.mark.parametrize("n", [5, 8])
def test_force_density_grid(n, way):
    rng = np.random.default_rng(n)
    model = compression_grid(n)  # q = -1 everywhere: the uniform start
    target = model.replace(springs_force_density=rng.uniform(-3.0, -0.5, model.n_springs))
    result = recover(
        model,
        target,
        [{"kind": "force_density", "springs": "all", "min": -20.0, "max": -0.01}],
        way,
    )
    assert result.equilibrium.reason.startswith("solved: a force-density network is linear")
