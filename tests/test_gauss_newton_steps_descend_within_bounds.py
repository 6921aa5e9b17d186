"""The gauss-newton method: the optimum L-BFGS-B finds, a loss that never rises, bounds kept.

Oracles: Rosenbrock's residuals (minimum (1, 1); with x ≤ 0.5 the minimum is (0.5, 0.25)),
and shape matching whose target form comes from known force densities (a zero loss there,
and the same point for L-BFGS-B).
"""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from funicular.design import optimize
from funicular.design.gauss_newton import gauss_newton
from funicular.examples import cable_net, compression_grid


def _rosenbrock(dense: bool, upper: float):
    def residuals(z):
        return np.array([10.0 * (z[1] - z[0] ** 2), 1.0 - z[0]])

    def jac(z):
        return np.array([[-20.0 * z[0], 10.0], [-1.0, 0.0]])

    kwargs = {"jacobian": jac} if dense else {}
    return gauss_newton(
        residuals,
        lambda z, v: jac(z) @ v,
        lambda z, u: u @ jac(z),
        np.array([-1.2, 1.0]),
        np.array([-np.inf, -np.inf]),
        np.array([upper, np.inf]),
        max_iterations=200,
        tolerance=1e-14,
        **kwargs,
    )


@pytest.mark.parametrize("dense", [True, False])
def test_rosenbrock_reaches_its_minimum_and_the_bounded_one(dense):
    free = _rosenbrock(dense, np.inf)
    assert free.success, free.message
    np.testing.assert_allclose(free.z, [1.0, 1.0], atol=1e-7)
    bounded = _rosenbrock(dense, 0.5)
    assert bounded.success, bounded.message
    np.testing.assert_allclose(bounded.z, [0.5, 0.25], atol=1e-7)
    assert bounded.z[0] <= 0.5


def _shape(n: int = 4, seed: int = 3):
    model = compression_grid(n)
    q = np.random.default_rng(seed).uniform(-3.0, -0.5, model.n_springs)
    target = model.replace(springs_force_density=q)
    form = solve(target)
    free = np.flatnonzero(~model.fixed.all(axis=1))
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "force_density", "springs": "all", "min": -20.0, "max": -0.01}],
        "goals": [
            {
                "kind": "position",
                "particles": free.tolist(),
                "target": form.positions[free].tolist(),
            },
            {"kind": "length", "springs": "all", "target": form.lengths.tolist()},
        ],
        "optimizer": {"max_iterations": 3000, "tolerance": 1e-14},
    }
    return model, goals, q


def test_shape_matching_reaches_the_optimum_lbfgsb_reaches():
    model, goals, q = _shape()
    ours = optimize(model, goals, method="gauss-newton", target_start=False)
    theirs = optimize(model, goals, method="L-BFGS-B", target_start=False)
    assert ours.converged, ours.reason
    assert ours.loss < 1e-20
    # a member between two supports moves nothing: its force density is not determined
    moving = ~model.fixed.all(axis=1)[model.springs_ends].all(axis=1)
    np.testing.assert_allclose(ours.parameters[moving], q[moving], rtol=1e-6)
    np.testing.assert_allclose(ours.parameters, theirs.parameters, rtol=1e-3)
    assert ours.iterations < theirs.iterations


def _cable(n: int, low: float, high: float | None):
    model = cable_net(n, size=float(n - 1))
    entry = {"kind": "force_density", "springs": "all", "min": low}
    if high is not None:
        entry["max"] = high
    goals = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [entry],
        "goals": [
            {"kind": "force", "springs": {"group": "boundary"}, "target": 20.0},
            {"kind": "length", "springs": {"group": "interior"}, "target": 1.0},
        ],
        "optimizer": {"max_iterations": 300, "tolerance": 1e-12},
    }
    return model, goals


@pytest.mark.parametrize(("n", "low", "high"), [(5, 0.6, None), (6, 0.6, 12.0), (9, 0.1, None)])
def test_loss_never_rises_and_bounds_hold(n, low, high):
    # 5 and 6: dense Jacobian; 9: 144 parameters × 144 residuals, still dense; the inner
    # conjugate-gradient path is the next test's
    model, goals = _cable(n, low, high)
    losses = []
    result = optimize(
        model, goals, method="gauss-newton", target_start=False,
        callback=lambda step: losses.append(step.loss),
    )  # fmt: skip
    history = np.asarray(result.history)
    assert len(losses) == result.iterations > 0
    assert np.all(np.diff(history) <= 0.0), history
    assert result.converged, result.reason
    # a minimum under the bounds: L-BFGS-B started there finds nothing lower (the goals'
    # scales make this net's loss have more than one minimum once cables sit at a bound,
    # so L-BFGS-B from the drawing may end in another one, lower or higher)
    polish = optimize(
        model, goals, method="L-BFGS-B", target_start=False, warm_start=result,
        max_iterations=3000,
    )  # fmt: skip
    assert polish.loss >= result.loss * (1 - 1e-9)
    p = result.parameters
    assert p.min() >= low
    if high is not None:
        assert p.max() <= high
        assert np.any(p == high)  # the boundary cables want 20 / 1 m: held at the bound
    assert np.any(p == low)  # some interior cables would go slacker than the bound


def test_matrix_free_path_descends_and_keeps_bounds(monkeypatch):
    import funicular.design.gauss_newton as gn

    monkeypatch.setattr(gn, "DENSE_ENTRIES", 0)  # every step by truncated CG
    model, goals = _cable(7, 0.1, 12.0)
    result = optimize(model, goals, method="gauss-newton", target_start=False)
    history = np.asarray(result.history)
    assert np.all(np.diff(history) <= 0.0), history
    assert result.converged, result.reason
    lbfgsb = optimize(model, goals, method="L-BFGS-B", target_start=False, max_iterations=3000)
    assert result.loss <= lbfgsb.loss * (1 + 1e-9)
    assert 0.1 <= result.parameters.min() and result.parameters.max() <= 12.0


def test_iteration_bound_and_stop_reason_in_words():
    model, goals = _cable(5, 0.1, None)
    result = optimize(model, goals, method="gauss-newton", target_start=False, max_iterations=2)
    assert result.iterations == 2
    assert result.report.optimizer_message == "iteration limit 2 reached"
    assert not result.converged
    model, goals, _ = _shape()
    done = optimize(model, goals, method="gauss-newton", target_start=False)
    assert done.report.optimizer_message.startswith("converged: ")
